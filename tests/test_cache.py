"""JAX's persistent compilation cache: on by default, `DSM_JAX_CACHE_DIR` moves or disables it.

Each case runs fresh interpreters (the heavier of them under `-m slow`) (the cache is read from the environment when dsm-jax first
configures JAX). Whether a second process reuses the first one's programs is read from JAX's
own monitoring events (`/jax/compilation_cache/cache_hits`, `.../cache_misses`), not timed.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

# A program jitted as dsm-jax jits its own (per-program compiler options), and one of
# dsm-jax's public JAX functions; the events JAX records while they compile and run.
PROGRAMS = textwrap.dedent(
    """
    import json
    from collections import Counter

    import jax
    import numpy as np

    events = Counter()
    jax.monitoring.register_event_listener(lambda name, **kw: events.update([name]))

    import dsm_jax
    from dsm_jax._solver.compile import compiler_options, jit

    doubled = jit(lambda x: 2.0 * x + 1.0)(np.arange(4.0))
    t = np.arange(2001) * 1e-6
    filtered = dsm_jax.cfc_filter_jax(np.sin(2e3 * np.pi * t), 1e-6, 600)
    print(json.dumps({
        "cache_dir": jax.config.jax_compilation_cache_dir,
        "x64": bool(jax.config.jax_enable_x64),
        "options": compiler_options(),
        "doubled": np.asarray(doubled).tolist(),
        "filtered": float(np.asarray(filtered).sum()),
        "requests": events["/jax/compilation_cache/compile_requests_use_cache"],
        "hits": events["/jax/compilation_cache/cache_hits"],
        "misses": events["/jax/compilation_cache/cache_misses"],  # counted when written
    }))
    """
)

_JAX_CACHE_VARS = ("DSM_JAX_CACHE_DIR", "JAX_COMPILATION_CACHE_DIR", "XDG_CACHE_HOME", "DSM_JAX_ENABLE_X64")


def run(code: str, **env) -> dict:
    """Run `code` in a fresh interpreter with `env` (the cache variables cleared first); its JSON."""
    environ = {k: v for k, v in os.environ.items() if k not in _JAX_CACHE_VARS}
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**environ, **env},
        check=False,
    )
    assert out.returncode == 0, out.stderr
    return {**json.loads(out.stdout.strip().splitlines()[-1]), "stderr": out.stderr}


def entries(folder: Path) -> set[str]:
    return {p.name for p in folder.rglob("*") if p.is_file()} if folder.exists() else set()


def test_second_process_loads_the_programs_of_the_first(tmp_path):
    cache = tmp_path / "cache"
    first = run(PROGRAMS, DSM_JAX_CACHE_DIR=str(cache), XDG_CACHE_HOME=str(tmp_path / "xdg"))
    assert first["cache_dir"] == str(cache)
    assert first["x64"]
    assert first["doubled"] == [1.0, 3.0, 5.0, 7.0]
    assert first["misses"] >= 2  # (a program traced twice in one process may already hit)
    assert first["requests"] == first["misses"] + first["hits"]
    written = entries(cache)
    assert len(written) >= first["misses"]  # every program written, however small or quick

    second = run(PROGRAMS, DSM_JAX_CACHE_DIR=str(cache), XDG_CACHE_HOME=str(tmp_path / "xdg"))
    # the same programs, per-program compiler options included, found under the same keys
    assert second["misses"] == 0 and second["requests"] == first["requests"]
    assert second["hits"] == first["misses"] + first["hits"]
    assert entries(cache) == written
    assert second["doubled"] == first["doubled"] and second["filtered"] == first["filtered"]
    assert not entries(tmp_path / "xdg")


# `dsm_jax.simulate` on a preset, as a user's script runs it; the cache events and the
# programs JAX declined to write (its log says which, and why: host callbacks, ...).
SIMULATE = textwrap.dedent(
    """
    import json
    import logging
    from collections import Counter

    import jax
    import numpy as np

    events = Counter()
    jax.monitoring.register_event_listener(lambda name, **kw: events.update([name]))
    declined = []

    class Declined(logging.Handler):
        def emit(self, record):
            if record.getMessage().startswith("Not writing persistent cache entry"):
                declined.append(record.getMessage())

    compiler_log = logging.getLogger("jax._src.compiler")
    compiler_log.addHandler(Declined(logging.DEBUG))
    compiler_log.setLevel(logging.DEBUG)

    import dsm_jax

    prediction = dsm_jax.simulate(dsm_jax.preset("substitute_rigid_k6"))
    print(json.dumps({
        "peak": float(np.max(prediction.force)),
        "requests": events["/jax/compilation_cache/compile_requests_use_cache"],
        "hits": events["/jax/compilation_cache/cache_hits"],
        "misses": events["/jax/compilation_cache/cache_misses"],
        "declined": declined,
    }))
    """
)


def test_no_host_callbacks_in_the_solve_program():
    """JAX writes no program with a host callback (`pure_callback`, `io_callback`, an equinox
    run-time check) to its cache: the solve, one curve and a batch, has none."""
    import jax
    import jax.extend.core as jex
    import jax.numpy as jnp

    import dsm_jax

    def callbacks(jaxpr) -> list[str]:
        found = []
        for eqn in jaxpr.eqns:
            if "callback" in eqn.primitive.name:
                found.append(eqn.primitive.name)
            for param in eqn.params.values():
                for sub in param if isinstance(param, (list, tuple)) else [param]:
                    if isinstance(sub, jex.ClosedJaxpr):
                        found += callbacks(sub.jaxpr)
                    elif isinstance(sub, jex.Jaxpr):
                        found += callbacks(sub)
        return found

    model = dsm_jax.preset("substitute_rigid_k6").model
    ts = jnp.linspace(0.0, 4e-3, 101)
    one = jax.make_jaxpr(lambda v: dsm_jax.solve(model, v, ts, uniform=True))(100.0)
    batch = jax.make_jaxpr(jax.vmap(lambda v: dsm_jax.solve(model, v, ts, uniform=True)))(jnp.ones(2))
    assert callbacks(one.jaxpr) == [] and callbacks(batch.jaxpr) == []


@pytest.mark.slow
def test_second_process_loads_the_solve_program_from_the_cache(tmp_path):
    """A second `dsm_jax.simulate` process compiles nothing: every program of the first one,
    the solve included, was written, and is found again."""
    env = {"DSM_JAX_CACHE_DIR": str(tmp_path / "cache"), "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    first = run(SIMULATE, **env)
    assert first["declined"] == []
    assert first["requests"] >= 1 and first["requests"] == first["misses"] + first["hits"]
    second = run(SIMULATE, **env)
    assert second["declined"] == []
    # (fewer requests: the kept solve program is not traced again, nor the eager operations
    # its tracing ran; tests/test_kept.py)
    assert second["misses"] == 0 and second["hits"] == second["requests"] <= first["requests"]
    assert second["peak"] == first["peak"]


@pytest.mark.slow
@pytest.mark.skipif(sys.platform in ("win32", "darwin"), reason="the XDG cache folder is the Linux default")
def test_default_folder_is_the_users_cache_folder(tmp_path):
    out = run(PROGRAMS, XDG_CACHE_HOME=str(tmp_path))
    folder = tmp_path / "dsm-jax" / "jax"
    assert out["cache_dir"] == str(folder)
    assert out["misses"] >= 2
    assert len(entries(folder)) >= out["misses"]


def test_off_disables_the_cache(tmp_path):
    out = run(PROGRAMS, DSM_JAX_CACHE_DIR="off", XDG_CACHE_HOME=str(tmp_path))
    assert out["cache_dir"] is None
    assert out["hits"] == out["misses"] == 0  # (JAX counts requests even without a folder)
    assert out["x64"] and out["doubled"] == [1.0, 3.0, 5.0, 7.0]
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("value", ["off", "OFF", " Off ", "0", "false", "no", "none"])
def test_spellings_of_off(monkeypatch, value):
    from dsm_jax import _precision

    monkeypatch.setenv("DSM_JAX_CACHE_DIR", value)
    assert _precision.cache_dir() is None


def test_dsm_jax_cache_dir_names_a_folder(monkeypatch, tmp_path):
    from dsm_jax import _precision

    monkeypatch.setenv("DSM_JAX_CACHE_DIR", str(tmp_path / "here"))
    assert _precision.cache_dir() == tmp_path / "here"
    monkeypatch.setenv("DSM_JAX_CACHE_DIR", "~/dsm-cache")
    assert _precision.cache_dir() == Path.home() / "dsm-cache"
    monkeypatch.setenv("DSM_JAX_CACHE_DIR", "")
    assert _precision.cache_dir() == _precision.default_cache_dir()


@pytest.mark.slow
def test_a_folder_given_to_jax_is_kept(tmp_path):
    mine = tmp_path / "jax-own"
    out = run(PROGRAMS, JAX_COMPILATION_CACHE_DIR=str(mine), XDG_CACHE_HOME=str(tmp_path / "xdg"))
    assert out["cache_dir"] == str(mine)
    assert out["requests"] >= 2  # consulted (written under JAX's own thresholds, the user's choice)
    assert not entries(tmp_path / "xdg")


@pytest.mark.slow
def test_cache_applies_when_jax_compiled_before_dsm_jax(tmp_path):
    """A user who ran JAX code (with JAX's own cache folder) before importing dsm-jax: the
    folder `DSM_JAX_CACHE_DIR` names takes over, and dsm-jax's programs are written there."""
    early = "import jax, jax.numpy as jnp\njax.jit(lambda x: x - 1.0)(jnp.ones(3)).block_until_ready()\n"
    cache = tmp_path / "cache"
    mine = tmp_path / "jax-own"
    out = run(early + PROGRAMS, DSM_JAX_CACHE_DIR=str(cache), JAX_COMPILATION_CACHE_DIR=str(mine))
    assert out["cache_dir"] == str(cache)
    assert out["misses"] >= 2
    assert len(entries(cache)) >= out["misses"]


def test_a_folder_that_cannot_be_created_is_a_warning_not_an_error(tmp_path):
    import jax

    from dsm_jax import _precision

    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    before = jax.config.jax_compilation_cache_dir
    with pytest.warns(UserWarning, match="DSM_JAX_CACHE_DIR") as record:
        assert _precision.enable_cache(blocker / "cache") is None
    assert str(blocker / "cache") in str(record[0].message)
    assert jax.config.jax_compilation_cache_dir == before


def test_ray_workers_are_given_the_same_setting(monkeypatch, tmp_path):
    """The Ray workers' cache is `DSM_JAX_CACHE_DIR` too: `cache_dir=` or this process's value."""
    from dsm_jax._analysis import distributed

    monkeypatch.delenv("DSM_JAX_CACHE_DIR", raising=False)
    assert distributed._worker_env(None) is None
    assert distributed._worker_env(tmp_path) == {"env_vars": {"DSM_JAX_CACHE_DIR": str(tmp_path)}}
    monkeypatch.setenv("DSM_JAX_CACHE_DIR", "off")
    assert distributed._worker_env(None) == {"env_vars": {"DSM_JAX_CACHE_DIR": "off"}}
    assert distributed._worker_env(tmp_path) == {"env_vars": {"DSM_JAX_CACHE_DIR": str(tmp_path)}}
