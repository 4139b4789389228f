"""Benchmark of the core model against the scipy baseline, run in one process.

Substitute structure on the rigid target (examples/substitute_k6.toml), 2,001 output
points on [0, 1.5 ms]; then the throughput table over the soft, hard and quadcopter cases,
and the contact law. Baseline: the event-driven `solve_ivp` RK45 (rtol 1e-6) of
benchmarks/scipy_baseline.py, the user's alternative written for speed; the sharp
reference of the tests (dsm_reference/sharp.py, general and slower) gives the accuracy.
Prints Markdown tables; with `--write` replaces them in benchmarks/README.md.

    python -m benchmarks.bench_core [--quick] [--write] [--quadrature-only]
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
from benchmarks.scipy_baseline import scipy_force
from benchmarks.timing import best_interleaved
from dsm_reference.sharp import sharp_simulate
from tests.helpers import case_from_model, max_rel_error

ROOT = Path(__file__).resolve().parents[1]

EXAMPLE = ROOT / "examples" / "substitute_k6.toml"
CONTACT_LAW = "substitute_rigid_k6_elastic_plastic"
JOINT_STUDY = ROOT / "calibration" / "substitute_ep_joint.toml"
TS = np.linspace(0.0, 1.5e-3, 2001)
#: The throughput table's cases (presets; 2,001 output points over each one's default duration).
THROUGHPUT = {
    "substitute, soft (rigid target)": "substitute_rigid_k6",
    "substitute, hard (plate K10)": "substitute_plate_k10",
    "quadcopter 0 deg, soft": "quadcopter_0deg_rigid",
}


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t)
    return min(times)


BASELINE = "scipy solve_ivp RK45, events, rtol 1e-6 (benchmarks/scipy_baseline.py; baseline)"


def scipy_per_curve(solve, case, ts, velocities, repeats=3):
    """Seconds per curve of a scipy solve at rtol 1e-6: the best of `repeats` loops over `velocities`."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for v in velocities:
            solve(case, float(v), ts, rtol=1e-6)
        times.append((time.perf_counter() - t) / len(velocities))
    return min(times)


def _cases_sizes(quick: bool):
    """Batch size, single calls timed, and the baseline's velocities of the tables by case."""
    return (1_000 if quick else 10_000), 50, np.linspace(85.0, 150.0, 4 if quick else 10)


def _cases_head(n: int, *columns: str) -> list[str]:
    """The opening lines of a table by case (the case column first)."""
    return [
        f"2,001 output points over each preset's default duration; velocities 85-150 m/s; batch of {n:,}.",
        "",
        "| case | " + " | ".join(columns) + " |",
        "|---|" + "---:|" * len(columns),
    ]


def throughput(quick: bool) -> str:
    """Soft, hard and quadcopter cases against the scipy baseline: one curve and a batch, each
    the best of 4 runs taken in turn with the baseline's (blocks of 10 curves and of 50 calls)."""
    n, ones, v_base = _cases_sizes(quick)
    lines = _cases_head(
        n,
        "scipy baseline",
        "dsm-jax one curve",
        "speed-up",
        "dsm-jax batch, per curve",
        "speed-up",
        "max error / peak",
    )
    for label, name in THROUGHPUT.items():
        scenario = dsm_jax.preset(name)
        case = case_from_model(scenario.model)
        ts = np.linspace(0.0, float(dsm_jax.time_grid(scenario)[-1]), 2001)
        solver = dsm_jax.force_solver(scenario.model, jnp.asarray(ts))
        vs = jnp.linspace(85.0, 150.0, n)
        jax.block_until_ready(solver(vs))
        error = max(
            max_rel_error(solver(v), sharp_simulate(case, v, ts, rtol=1e-10)["force"])
            for v in (85.0, 107.4, 150.0)
        )
        timed = best_interleaved(  # in turn, so that the machine's load hits all three alike
            {
                "base": lambda case=case, ts=ts: [scipy_force(case, v, ts) for v in v_base],
                "one": lambda solver=solver: [solver(101.0) for _ in range(ones)],
                "batch": lambda solver=solver, vs=vs: solver(vs),
            },
            4,
        )
        t_base, t_one, t_batch = timed["base"] / v_base.size, timed["one"] / ones, timed["batch"] / n
        lines.append(
            f"| {label} | {t_base * 1e3:,.2f} ms | {t_one * 1e6:,.0f} µs | {t_base / t_one:,.1f}x "
            f"| {t_batch * 1e6:,.0f} µs | {t_base / t_batch:,.1f}x | {error:.2e} |"
        )
    return "\n".join(lines)


def quadrature(quick: bool) -> str:
    """The soft cases with `model.solver = "quadrature"` (MODEL.md 8) against the baseline and
    the default Dopri5 solve, in this process (best of 4 runs taken in turn)."""
    n, ones, v_base = _cases_sizes(quick)
    lines = _cases_head(
        n,
        "scipy baseline",
        "Dopri5 batch, per curve",
        "quadrature one curve",
        "speed-up",
        "quadrature batch, per curve",
        "speed-up",
        "max error / peak",
    )
    for label, name in THROUGHPUT.items():
        scenario = dsm_jax.preset(name)
        if scenario.model.hard:
            continue
        case = case_from_model(scenario.model)
        ts = np.linspace(0.0, float(dsm_jax.time_grid(scenario)[-1]), 2001)
        ode = dsm_jax.force_solver(scenario.model, jnp.asarray(ts))
        quad = dsm_jax.force_solver(dataclasses.replace(scenario.model, solver="quadrature"), jnp.asarray(ts))
        vs = jnp.linspace(85.0, 150.0, n)
        jax.block_until_ready((ode(vs), quad(vs), quad(101.0)))
        error = max(
            max_rel_error(quad(v), sharp_simulate(case, v, ts, rtol=1e-10)["force"])
            for v in (85.0, 107.4, 150.0)
        )
        timed = best_interleaved(
            {
                "base": lambda case=case, ts=ts: [scipy_force(case, v, ts) for v in v_base],
                "ode": lambda ode=ode, vs=vs: ode(vs),
                "one": lambda quad=quad: [quad(101.0) for _ in range(ones)],
                "batch": lambda quad=quad, vs=vs: quad(vs),
            },
            4,
        )
        t_base, t_ode = timed["base"] / v_base.size, timed["ode"] / n
        t_one, t_batch = timed["one"] / ones, timed["batch"] / n
        lines.append(
            f"| {label} | {t_base * 1e3:,.2f} ms | {t_ode * 1e6:,.0f} µs ({t_base / t_ode:,.1f}x) "
            f"| {t_one * 1e6:,.0f} µs | {t_base / t_one:,.1f}x | {t_batch * 1e6:,.0f} µs "
            f"| {t_base / t_batch:,.1f}x | {error:.2e} |"
        )
    return "\n".join(lines + ["", *quadrature_gradient(quick)])


def chosen(m):
    """The inputs of the gradient tables: (k_e, t_f) of every component, x_plas, burst scale."""
    return (
        m.projectile.components.stiffness,
        m.projectile.components.duration,
        m.x_plas,
        m.projectile.structure.burst_scale,
    )


def quadrature_gradient(quick: bool) -> list[str]:
    """The core table's gradient (its curve functional w.r.t. k_e, t_f, x_plas and the burst
    scale, reverse mode) with each solver, against its own forward functional."""
    model = dsm_jax.load_config(EXAMPLE).model
    ts = jnp.asarray(TS)
    weights = jnp.asarray(np.sin(np.linspace(0, np.pi, TS.size)))
    params = chosen(model)
    v_batch = jnp.linspace(85.0, 150.0, 64 if quick else 256)
    jit = functools.partial(jax.jit, compiler_options=dsm_jax.compiler_options())
    single, batched = {}, {}
    for solver in ("dopri5", "quadrature"):
        arrays, static = eqx.partition(dataclasses.replace(model, solver=solver), eqx.is_array)

        def functional(params, v, arrays=arrays, static=static):
            m = eqx.tree_at(chosen, eqx.combine(arrays, static), params)
            return jnp.sum(dsm_jax.solve(m, v, ts, uniform=True).force * weights)

        for kind, fn in (("forward", functional), ("gradient", jax.grad(functional))):
            one, many = jit(fn), jit(jax.vmap(fn, in_axes=(None, 0)))
            jax.block_until_ready((one(params, 101.0), many(params, v_batch)))
            single[solver, kind] = lambda one=one: one(params, 101.0)
            batched[solver, kind, "batch"] = lambda many=many: many(params, v_batch)
    timed = best_interleaved(single, 200) | {
        k: t / v_batch.size for k, t in best_interleaved(batched, 5).items()
    }
    lines = [
        "Gradient of the core table's curve functional (the substitute structure, the force "
        "weighted by a half-sine window) w.r.t. (k_e, t_f) of both motors, x_plas and the burst "
        f"scale, reverse mode, against the forward functional; one curve at 101 m/s, and per curve "
        f"in a batch of {v_batch.size} velocities (`vmap`):",
        "",
        "| solver | forward, one curve | gradient | ratio | forward, in the batch | gradient | ratio |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for solver in ("dopri5", "quadrature"):
        f1, g1 = timed[solver, "forward"], timed[solver, "gradient"]
        fb, gb = timed[solver, "forward", "batch"], timed[solver, "gradient", "batch"]
        lines.append(
            f"| {solver} | {f1 * 1e3:.3f} ms | {g1 * 1e3:.3f} ms | {g1 / f1:.2f}x "
            f"| {fb * 1e6:.0f} µs | {gb * 1e6:.0f} µs | {gb / fb:.2f}x |"
        )
    return lines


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
    parser.add_argument(
        "--quadrature-only", action="store_true", help='only the table of model.solver = "quadrature"'
    )
    args = parser.parse_args()
    machine = f"{platform.machine()}, {os.cpu_count()} cores, {platform.processor() or 'cpu'}"
    quadrature_table = f"Machine: {machine}; jax {jax.__version__}; float64.\n\n" + quadrature(args.quick)
    print(quadrature_table)
    if args.write:
        write_section(
            "core-quadrature",
            quadrature_table,
            'Soft impacts by quadrature (`model.solver = "quadrature"`; `python -m benchmarks.bench_core --write`)',
        )
    if args.quadrature_only:
        return
    sizes = [1, 100, 1000] if args.quick else [1, 1000, 10000]

    model = dsm_jax.load_config(EXAMPLE).model
    case = case_from_model(model)
    ts = jnp.asarray(TS)

    # --- dsm-jax: compile; accuracy of every method against the sharp solution (rtol 1e-10) --
    t = time.perf_counter()
    solver = dsm_jax.force_solver(model, ts)
    jax.block_until_ready(solver(100.0))
    t_compile = time.perf_counter() - t
    exact = {v: sharp_simulate(case, v, TS, rtol=1e-10)["force"] for v in (85.0, 107.4, 150.0)}

    def accuracy_of(solve):
        return max(max_rel_error(solve(v), reference) for v, reference in exact.items())

    accuracy = accuracy_of(solver)

    # --- baseline: scipy per curve, and the tests' sharp reference at the same rtol ---------
    v_base = np.linspace(85.0, 150.0, 5 if args.quick else 20)
    t_base = scipy_per_curve(scipy_force, case, TS, v_base)
    t_sharp = scipy_per_curve(sharp_simulate, case, TS, v_base)
    rows = [
        (BASELINE, 1, t_base, 1.0, accuracy_of(lambda v: scipy_force(case, v, TS))),
        (
            "sharp reference of the tests (dsm_reference/sharp.py), rtol 1e-6",
            1,
            t_sharp,
            t_base / t_sharp,
            accuracy_of(lambda v: sharp_simulate(case, v, TS, rtol=1e-6)["force"]),
        ),
    ]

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

    lines = [
        f"Machine: {machine}; jax {jax.__version__} on {jax.devices()[0].platform}; "
        f"float64; substitute structure, {TS.size} output points.",
        "",
        "| method | batch | time per curve | curves per second | speed-up vs scipy | max error / peak |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, n, t_c, speedup, err in rows:
        lines.append(
            f"| {name} | {n:,} | {t_c * 1e6:,.1f} µs | {1 / t_c:,.0f} | {speedup:,.1f}x | {err:.2e} |"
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
    cases_table = f"Machine: {machine}; jax {jax.__version__}; float64.\n\n" + throughput(args.quick)
    print(cases_table)
    law_table = contact_law(args.quick)
    print(law_table)
    if args.write:
        write_section("core", table, "Core model (`python -m benchmarks.bench_core --write`)")
        write_section(
            "core-throughput", cases_table, "Throughput by case (`python -m benchmarks.bench_core --write`)"
        )
        write_section(
            "core-contact-law", law_table, "Contact law (`python -m benchmarks.bench_core --write`)"
        )


if __name__ == "__main__":
    main()
