"""Traced programs kept between processes (dsm_jax/_solver/kept.py).

Each case runs fresh interpreters on one small program, an equinox module with a static field
and array fields, as dsm-jax's own programs are. Whether a process traced the function is
counted in the function itself (its Python body runs only while it is traced).
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

PROGRAM = textwrap.dedent(
    """
    import json, sys

    import equinox as eqx
    import jax.numpy as jnp

    from dsm_jax._solver.compile import filter_jit

    traced = []

    class Spring(eqx.Module):
        stiffness: jnp.ndarray
        law: str = eqx.field(static=True)

    def force(spring, x, scale):
        traced.append(1)
        f = spring.stiffness * x if spring.law == "linear" else spring.stiffness * x**3
        return {"force": scale * f, "law": spring.law}

    law, stiffness, static_scale = sys.argv[1], float(sys.argv[2]), sys.argv[3]
    scale = eval(static_scale)  # a Python value: a static part of the arguments
    run = filter_jit(force, kept="test/force")
    out = run(Spring(jnp.asarray(stiffness), law), jnp.linspace(0.0, 1.0, 5), scale)
    print(json.dumps({"force": out["force"].tolist(), "law": out["law"], "traces": len(traced)}))
    """
)


def run(tmp_path: Path, law="linear", stiffness=2.0, scale="3.0", cache=None) -> dict:
    """One fresh process running the program; its JSON."""
    env = {k: v for k, v in os.environ.items() if k not in ("DSM_JAX_CACHE_DIR", "XDG_CACHE_HOME")}
    env["DSM_JAX_CACHE_DIR"] = str(tmp_path / "cache") if cache is None else cache
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
    out = subprocess.run(
        [sys.executable, "-c", PROGRAM, law, str(stiffness), scale],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def programs(tmp_path: Path) -> list[Path]:
    folder = tmp_path / "cache" / "programs"
    return sorted(folder.rglob("*.program")) if folder.exists() else []


def expected(law, stiffness, scale):
    xs = [i / 4 for i in range(5)]
    return [scale * stiffness * (x if law == "linear" else x**3) for x in xs]


def test_a_second_process_runs_the_kept_program_without_tracing(tmp_path):
    first = run(tmp_path)
    assert first["traces"] == 1 and len(programs(tmp_path)) == 1
    assert first["force"] == pytest.approx(expected("linear", 2.0, 3.0), rel=1e-15)
    second = run(tmp_path, stiffness=5.0)  # other array values, the same shapes: the same program
    assert second["traces"] == 0 and len(programs(tmp_path)) == 1
    assert second["force"] == pytest.approx(expected("linear", 5.0, 3.0), rel=1e-15)
    assert second["law"] == "linear"  # the output's static parts come back too


def test_other_static_parts_are_other_programs(tmp_path):
    run(tmp_path)
    cubic = run(tmp_path, law="cubic")  # a static field
    assert cubic["traces"] == 1 and cubic["force"] == pytest.approx(expected("cubic", 2.0, 3.0), rel=1e-15)
    scaled = run(tmp_path, scale="4.0")  # a static (non-array) argument
    assert scaled["traces"] == 1 and scaled["force"] == pytest.approx(expected("linear", 2.0, 4.0), rel=1e-15)
    assert len(programs(tmp_path)) == 3
    assert run(tmp_path, law="cubic")["traces"] == 0


def test_a_damaged_file_is_exported_again(tmp_path):
    run(tmp_path)
    (path,) = programs(tmp_path)
    path.write_bytes(path.read_bytes()[:100])
    again = run(tmp_path)
    assert again["traces"] == 1 and again["force"] == pytest.approx(expected("linear", 2.0, 3.0), rel=1e-15)
    assert run(tmp_path)["traces"] == 0


def test_nothing_is_kept_when_the_cache_is_off(tmp_path):
    assert run(tmp_path, cache="off")["traces"] == 1
    assert run(tmp_path, cache="off")["traces"] == 1
    assert not (tmp_path / "cache").exists() and not (tmp_path / "xdg").exists()


def test_a_static_part_with_an_address_is_not_kept(tmp_path):
    """A static value whose text differs in every process (an object's address) is never a key."""
    out = run(tmp_path, scale="type('Scale', (float,), {'__repr__': object.__repr__})(3.0)")
    assert out["traces"] == 1 and out["force"] == pytest.approx(expected("linear", 2.0, 3.0), rel=1e-15)
    assert programs(tmp_path) == []


SIMULATE = textwrap.dedent(
    """
    import json
    import numpy as np

    import dsm_jax
    from dsm_jax._solver import simulate as sim

    calls = []
    solve = sim.solve
    sim.solve = lambda *a, **k: calls.append(1) or solve(*a, **k)
    scenario = dsm_jax.preset("substitute_rigid_k6")
    one = dsm_jax.simulate(scenario)
    batch = dsm_jax.simulate(scenario, velocity=np.array([90.0, 107.4]))
    print(json.dumps({
        "force": one.force.tolist(), "peak": float(one.peak_force), "impulse": float(one.impulse),
        "batch": batch.force.tolist(), "t0": np.asarray(batch.contact_time).tolist(), "traces": len(calls),
    }))
    """
)


@pytest.mark.slow
def test_simulate_from_kept_programs_equals_a_fresh_trace(tmp_path):
    """`simulate` in a warm process traces no solve, and its curves and diagnostics are those of
    a process that traces everything (the cache off), bit for bit."""
    env = {k: v for k, v in os.environ.items() if k not in ("DSM_JAX_CACHE_DIR", "XDG_CACHE_HOME")}

    def simulate(cache: str) -> dict:
        out = subprocess.run(
            [sys.executable, "-c", SIMULATE],
            capture_output=True,
            text=True,
            env={**env, "DSM_JAX_CACHE_DIR": cache},
            check=False,
        )
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout.strip().splitlines()[-1])

    fresh = simulate("off")
    first = simulate(str(tmp_path / "cache"))
    warm = simulate(str(tmp_path / "cache"))
    assert fresh["traces"] == 2 and first["traces"] == 2 and warm["traces"] == 0
    for key in ("force", "peak", "impulse", "batch", "t0"):
        assert warm[key] == fresh[key] == first[key], key


def test_programs_of_old_environments_are_removed(tmp_path):
    """A new dsm-jax source or library set keeps its programs in a folder of its own; the
    least recently used beyond `ENVIRONMENTS` are removed when a new one starts."""
    from dsm_jax._solver.kept import ENVIRONMENTS

    folder = tmp_path / "cache" / "programs"
    old = [folder / f"old-{i}" for i in range(ENVIRONMENTS)]
    for i, path in enumerate(old):
        path.mkdir(parents=True)
        (path / "a.program").write_bytes(b"x")
        os.utime(path, (1e9 + i, 1e9 + i))
    run(tmp_path)
    left = sorted(p.name for p in folder.iterdir())
    assert len(left) == ENVIRONMENTS and "old-0" not in left and "old-1" in left
    assert run(tmp_path)["traces"] == 0
