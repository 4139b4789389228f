"""Benchmark: a full local-sensitivity table against a finite-difference scipy baseline.

Substitute structure on the rigid target (examples/substitute_k6.toml) at 107.4 m/s; 7
inputs (velocity, k_e, t_f, x_plas, burst_scale, mass and position of a motor) and every
summary output. dsm-jax: `local_sensitivity` (forward-mode Jacobian through the solver,
rtol 1e-9) once compiled, and the compile; a velocity sweep of the table (`vmap`).
Baseline: central differences of the event-driven scipy model (benchmarks/scipy_baseline.py,
RK45 at rtol 1e-6, as in bench_core.py), 2 solves per input, run here. Prints a Markdown
table; `--write` puts it into benchmarks/README.md between the sensitivity markers.

    python -m benchmarks.bench_sensitivity [--write]
"""

import argparse
import copy
import os
import platform
import time
from pathlib import Path

import jax
import numpy as np

import dsm_jax
from benchmarks.readme_section import write_section
from benchmarks.scipy_baseline import scipy_force
from tests.helpers import case_from_model

ROOT = Path(__file__).resolve().parents[1]

EXAMPLE = ROOT / "examples" / "substitute_k6.toml"
INPUTS = ["velocity", "k_e", "t_f", "x_plas", "burst_scale", "mass[motor 1]", "position[motor 2]"]


def _perturbed(case, velocity, name, delta):
    """The scipy case and velocity with one input moved by `delta` (SI)."""
    case = copy.deepcopy(case)
    comps = case["components"]
    if name == "velocity":
        velocity += delta
    elif name in ("k_e", "t_f"):
        for c in comps:
            c["stiffness" if name == "k_e" else "duration"] += delta
    elif name == "x_plas":
        for c in comps:
            if c["plastic_offset"] > 0:
                c["plastic_offset"] += delta
    elif name == "burst_scale":
        case["burst_scale"] += delta
    elif name == "mass[motor 1]":
        comps[0]["mass"] += delta
    elif name == "position[motor 2]":
        comps[1]["start"] += delta
    return case, velocity


def _summary(force, ts):
    return np.array([force.max(), ts[np.argmax(force)], np.trapezoid(force, ts)])


def baseline(scenario, ts, nominal):
    """Central differences of (peak, t_peak, impulse) of the scipy model: 2 solves per input."""
    case = case_from_model(scenario.model)
    t = time.perf_counter()
    for name, x in zip(INPUTS, nominal, strict=True):
        h = 1e-4 * abs(x)
        for sign in (1.0, -1.0):
            c, v = _perturbed(case, scenario.velocity, name, sign * h)
            _summary(scipy_force(c, v, ts), ts)
    return time.perf_counter() - t


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--write", action="store_true", help="write the table into benchmarks/README.md")
    args = parser.parse_args()
    sc = dsm_jax.load_config(EXAMPLE)
    ts = dsm_jax.time_grid(sc)

    t = time.perf_counter()
    res = dsm_jax.local_sensitivity(sc, INPUTS, ts=ts)
    t_first = time.perf_counter() - t
    t_table = best_of(lambda: dsm_jax.local_sensitivity(sc, INPUTS, 101.0, ts=ts), 5)
    velocities = np.linspace(85.0, 150.0, 32)
    t = time.perf_counter()
    dsm_jax.velocity_sensitivity(sc, INPUTS, velocities, ts=ts)
    t_sweep_first = time.perf_counter() - t
    t_sweep = best_of(lambda: dsm_jax.velocity_sensitivity(sc, INPUTS, velocities + 0.1, ts=ts), 2)
    t_base = min(baseline(sc, ts, res.nominal) for _ in range(3))
    n_out = len(res.outputs)

    machine = f"{platform.machine()}, {os.cpu_count()} cores, {platform.processor() or 'cpu'}"
    lines = [
        f"Machine: {machine}; jax {jax.__version__} on {jax.devices()[0].platform}; float64; substitute "
        f"structure at 107.4 m/s, {ts.size} output points; {len(INPUTS)} inputs x {n_out} outputs.",
        "",
        "| method | table(s) | seconds | per table | vs baseline |",
        "|---|---:|---:|---:|---:|",
        f"| scipy RK45 rtol 1e-6, central differences, {2 * len(INPUTS)} solves (baseline) | 1 | "
        f"{t_base:.3f} | {t_base:.3f} | 1.0x |",
        f"| dsm-jax `local_sensitivity` (jacfwd, rtol 1e-9), after compile | 1 | {t_table:.3f} | {t_table:.3f} | "
        f"{t_base / t_table:.1f}x |",
        f"| dsm-jax `local_sensitivity`, first call (compile + run) | 1 | {t_first:.1f} | {t_first:.1f} | "
        f"{t_base / t_first:.2f}x |",
        f"| dsm-jax `velocity_sensitivity`, {velocities.size} velocities, after compile | {velocities.size} | "
        f"{t_sweep:.3f} | {t_sweep / velocities.size:.3f} | {t_base * velocities.size / t_sweep:.1f}x |",
        "",
        f"- velocity sweep, first call (compile + run): {t_sweep_first:.1f} s",
        "- the baseline's derivatives are finite differences of the unsmoothed scipy model (step 1e-4 of the value); "
        "dsm-jax's are exact derivatives of the smoothed model at rtol 1e-9 (tests/test_sensitivity.py)",
    ]
    table = "\n".join(lines)
    print(table)
    if args.write:
        write_section(
            "sensitivity", table, "Local sensitivities (`python -m benchmarks.bench_sensitivity --write`)"
        )


if __name__ == "__main__":
    main()
