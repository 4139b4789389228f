"""Benchmark of the core model against the sharp scipy baseline, run in one process.

Substitute structure on the rigid target (examples/substitute_k6.toml), 2,001 output
points on [0, 1.5 ms]. Baseline: the sharp event-driven `solve_ivp` RK45 (rtol 1e-6) of
tests/sharp_reference.py, the user's alternative. Prints a Markdown table; with
`--write` replaces the table in benchmarks/README.md.

    python -m benchmarks.bench_core [--quick] [--write]
"""

import argparse
import dataclasses
import functools
import os
import platform
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import dsm_jax
from benchmarks.readme_section import write_section
from benchmarks.timing import best_interleaved

ROOT = Path(__file__).resolve().parents[1]
from dsm_reference.sharp import sharp_simulate  # noqa: E402
from tests.helpers import case_from_model  # noqa: E402

EXAMPLE = ROOT / "examples" / "substitute_k6.toml"
CONTACT_LAW = "substitute_rigid_k6_elastic_plastic"
JOINT_STUDY = ROOT / "calibration" / "substitute_ep_joint.toml"
TS = np.linspace(0.0, 1.5e-3, 2001)


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t)
    return min(times)


def contact_law(quick: bool) -> str:
    """The substitute structure with the contact law (MODEL.md 9) against the half-sine model,
    in this process: batch throughput, the gradient against the forward solve, one joint
    calibration (three curves) as a fresh process, compile included."""
    import subprocess
    import sys
    import tempfile

    half = dsm_jax.load_config(EXAMPLE).model
    law = dsm_jax.preset(CONTACT_LAW).model
    ts = jnp.asarray(TS)
    n = 256 if quick else 1024
    vs = jnp.linspace(85.0, 150.0, n)
    solvers = {"half-sine": dsm_jax.force_solver(half, ts), "contact law": dsm_jax.force_solver(law, ts)}
    for solver in solvers.values():
        jax.block_until_ready(solver(vs))
    batch = best_interleaved({k: (lambda s=s: s(vs)) for k, s in solvers.items()}, 3)
    steps = {
        k: int(dsm_jax.solve(m, jnp.asarray(107.4), ts).num_steps)
        for k, m in (("half-sine", half), ("contact law", law))
    }

    weights = jnp.asarray(np.sin(np.linspace(0, np.pi, TS.size)))
    chosen = lambda m: (  # noqa: E731
        m.projectile.components.stiffness,
        m.projectile.components.yield_force,
        m.projectile.components.hardening,
        m.stack_hardening,
    )
    arrays, static = eqx.partition(law, eqx.is_array)

    def functional(params, arrays, v):
        m = eqx.tree_at(chosen, eqx.combine(arrays, static), params)
        return jnp.sum(dsm_jax.solve(m, v, ts, uniform=True).force * weights)

    jit = functools.partial(jax.jit, compiler_options=dsm_jax.compiler_options())
    params = chosen(law)
    v_one, v_batch = jnp.asarray(101.0), jnp.linspace(85.0, 150.0, 64 if quick else 256)
    programs = {
        "fwd": (jit(functional), v_one),
        "rev": (jit(jax.grad(functional)), v_one),
        "fwd_b": (jit(jax.vmap(functional, in_axes=(None, None, 0))), v_batch),
        "rev_b": (jit(jax.vmap(jax.grad(functional), in_axes=(None, None, 0))), v_batch),
    }
    calls = {k: (lambda fn=fn, v=v: fn(params, arrays, v)) for k, (fn, v) in programs.items()}
    for call in calls.values():
        jax.block_until_ready(call())
    timed = best_interleaved({k: calls[k] for k in ("fwd", "rev")}, 50) | best_interleaved(
        {k: calls[k] for k in ("fwd_b", "rev_b")}, 3
    )

    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                "-m",
                "dsm_jax._cli.main",
                "calibrate",
                str(JOINT_STUDY),
                "--output",
                out,
                "--force",
            ],
            check=True,
            capture_output=True,
            cwd=ROOT,
        )
        t_calibrate = time.perf_counter() - t
    per = {k: batch[k] / n for k in batch}
    return "\n".join(
        [
            f"Substitute structure at 85-150 m/s, {TS.size} output points, `force_solver` batch of {n:,}:",
            "",
            "| model | time per curve | steps at 107.4 m/s | vs half-sine |",
            "|---|---:|---:|---:|",
            *(
                f"| {k} | {per[k] * 1e6:,.0f} µs | {steps[k]} | {per[k] / per['half-sine']:.2f}x |"
                for k in per
            ),
            "",
            f"- gradient w.r.t. (k_el of both motors, F_y, k_p, stack_hardening), reverse mode: one "
            f"curve {timed['rev'] * 1e3:.2f} ms against {timed['fwd'] * 1e3:.2f} ms forward, "
            f"**{timed['rev'] / timed['fwd']:.2f}x**; in a batch of {v_batch.size} "
            f"{timed['rev_b'] / timed['fwd_b']:.2f}x",
            f"- one joint calibration (calibration/substitute_ep_joint.toml: three curves, 4 starts), "
            f"a fresh `dsm-jax calibrate` process, compile included: {t_calibrate:.1f} s wall",
        ]
    )


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="smaller batches (smoke run)")
    parser.add_argument("--write", action="store_true", help="write the table into benchmarks/README.md")
    args = parser.parse_args()
    sizes = [1, 100, 1000] if args.quick else [1, 1000, 10000]

    model = dsm_jax.load_config(EXAMPLE).model
    case = case_from_model(model)
    ts = jnp.asarray(TS)

    # --- baseline: sharp scipy, per curve -------------------------------------------------
    n_base = 5 if args.quick else 20
    v_base = np.linspace(85.0, 150.0, n_base)
    t = time.perf_counter()
    for v in v_base:
        sharp_simulate(case, float(v), TS, rtol=1e-6)
    t_base = (time.perf_counter() - t) / n_base
    rows = [("scipy solve_ivp RK45, sharp, events, rtol 1e-6 (baseline)", 1, t_base, 1.0, None)]

    # --- dsm-jax: compile, then accuracy against the sharp solution (rtol 1e-10) ---------
    t = time.perf_counter()
    solver = dsm_jax.force_solver(model, ts)
    jax.block_until_ready(solver(100.0))
    t_compile = time.perf_counter() - t
    errors = []
    for v in (85.0, 107.4, 150.0):
        exact = sharp_simulate(case, v, TS, rtol=1e-10)["force"]
        errors.append(np.max(np.abs(np.asarray(solver(v)) - exact)) / np.max(exact))
    accuracy = max(errors)

    # --- dsm-jax: single curve, batches (chunks of 1,024 through one compiled program) -----
    t_single = best_of(lambda: solver(101.0), 200)
    rows.append(
        ("dsm-jax `force_solver`, one curve (after compile)", 1, t_single, t_base / t_single, accuracy)
    )
    compile_batch = {}
    for n in sizes[1:]:
        vs = jnp.linspace(85.0, 150.0, n)
        t = time.perf_counter()
        jax.block_until_ready(solver(vs))
        compile_batch[n] = time.perf_counter() - t
        t_n = best_of(lambda vs=vs: solver(vs), 3 if n <= 1000 else 2) / n
        rows.append((f"dsm-jax `force_solver`, batch of {n:,}", n, t_n, t_base / t_n, accuracy))

    # --- gradient of a curve functional against the forward functional -------------------
    weights = jnp.asarray(np.sin(np.linspace(0, np.pi, TS.size)))
    chosen = lambda m: (  # noqa: E731
        m.projectile.components.stiffness,
        m.projectile.components.duration,
        m.x_plas,
        m.projectile.structure.burst_scale,
    )
    params = chosen(model)
    v_grad = jnp.asarray(101.0)
    v_batch = jnp.linspace(85.0, 150.0, 64 if args.quick else 256)
    in_batch = (None, None, 0)
    programs, compile_grad = {}, {}
    for adjoint in ("reverse", "checkpoint"):
        arrays, static = eqx.partition(dataclasses.replace(model, adjoint=adjoint), eqx.is_array)

        def functional(params, arrays, v, static=static):
            m = eqx.tree_at(chosen, eqx.combine(arrays, static), params)
            return jnp.sum(dsm_jax.solve(m, v, ts, uniform=True).force * weights)

        jit = functools.partial(jax.jit, compiler_options=dsm_jax.compiler_options())
        fwd, rev = jit(functional), jit(jax.grad(functional))
        fwd_b = jit(jax.vmap(functional, in_axes=in_batch))
        rev_b = jit(jax.vmap(jax.grad(functional), in_axes=in_batch))
        jax.block_until_ready(fwd(params, arrays, v_grad))
        t = time.perf_counter()
        jax.block_until_ready(rev(params, arrays, v_grad))
        compile_grad[adjoint] = time.perf_counter() - t
        programs[adjoint] = [
            (fwd, v_grad, arrays),
            (rev, v_grad, arrays),
            (fwd_b, v_batch, arrays),
            (rev_b, v_batch, arrays),
        ]
        for fn, v, a in programs[adjoint][2:]:
            jax.block_until_ready(fn(params, a, v))
    single = {
        (adjoint, i): (lambda fn=fn, v=v, a=a: fn(params, a, v))
        for adjoint, progs in programs.items()
        for i, (fn, v, a) in enumerate(progs[:2])
    }
    batched = {
        (adjoint, i): (lambda fn=fn, v=v, a=a: fn(params, a, v))
        for adjoint, progs in programs.items()
        for i, (fn, v, a) in enumerate(progs[2:], start=2)
    }
    timed = best_interleaved(single, 200) | best_interleaved(batched, 5)
    gradients = {
        adjoint: (
            *(timed[(adjoint, i)] for i in range(2)),
            compile_grad[adjoint],
            *(timed[(adjoint, i)] for i in (2, 3)),
        )
        for adjoint in programs
    }

    machine = f"{platform.machine()}, {os.cpu_count()} cores, {platform.processor() or 'cpu'}"
    lines = [
        f"Machine: {machine}; jax {jax.__version__} on {jax.devices()[0].platform}; "
        f"float64; substitute structure, {TS.size} output points.",
        "",
        "| method | batch | time per curve | curves per second | speed-up vs scipy | max error / peak |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, n, t_c, speedup, err in rows:
        err_text = "0 (reference)" if err is None else f"{err:.2e}"
        lines.append(
            f"| {name} | {n:,} | {t_c * 1e6:,.1f} µs | {1 / t_c:,.0f} | {speedup:,.1f}x | {err_text} |"
        )
    lines += [
        "",
        f"- compile time, one curve: {t_compile:.2f} s; first call of a batch (compile of the "
        "chunked program + run): " + ", ".join(f"{n:,}: {c:.2f} s" for n, c in compile_batch.items()),
        "- gradient of a curve functional (the force weighted by a half-sine window) w.r.t. "
        "(k_e, t_f) of both motors, x_plas and the burst scale, reverse mode, against the forward "
        "functional; one curve at 101 m/s, and per curve in a batch of "
        f"{v_batch.size} velocities (`vmap`):",
    ]
    names = {
        "reverse": '`adjoint = "reverse"` (stored steps, default)',
        "checkpoint": '`adjoint = "checkpoint"` (diffrax)',
    }
    for adjoint, (t_fwd, t_rev, t_c, t_fwd_b, t_rev_b) in gradients.items():
        lines.append(
            f"  - {names[adjoint]}: one curve {t_rev * 1e3:.2f} ms against {t_fwd * 1e3:.2f} ms, "
            f"**{t_rev / t_fwd:.2f}x**; in the batch {t_rev_b / v_batch.size * 1e6:.0f} µs against "
            f"{t_fwd_b / v_batch.size * 1e6:.0f} µs a curve, {t_rev_b / t_fwd_b:.2f}x; compile {t_c:.1f} s"
        )
    lines += [
        f"- accuracy: max |force - sharp| / sharp peak over v = 85, 107.4, 150 m/s at the default "
        f"smoothing (1e-3) and tolerances: {accuracy:.2e}",
    ]
    table = "\n".join(lines)
    print(table)
    law_table = contact_law(args.quick)
    print(law_table)
    if args.write:
        write_section("core", table, "Core model (`python -m benchmarks.bench_core --write`)")
        write_section(
            "core-contact-law", law_table, "Contact law (`python -m benchmarks.bench_core --write`)"
        )


if __name__ == "__main__":
    main()
