"""Benchmark of batched predictions (`evaluate_cases`) against the scipy baseline loop, in one process.

Substitute structure on the rigid target (examples/substitute_k6.toml), default options,
one time grid for the study (`study_grid`). Baseline: the event-driven `solve_ivp` RK45
(rtol 1e-6) of benchmarks/scipy_baseline.py on the same grid, with the peak force and the
impulse of each curve, a few dozen curves, per curve (a sweep with it is a loop over
cases). Peak memory is the process's maximum resident set size (`resource.getrusage`),
read after each sweep. Prints a Markdown table; `--write` replaces the sweep section of
benchmarks/README.md.

    python -m benchmarks.bench_sweep [--quick] [--write] [--devices N]
"""

import argparse
import os

parser = argparse.ArgumentParser()
parser.add_argument("--quick", action="store_true", help="1,000 and 10,000 cases only (smoke run)")
parser.add_argument("--write", action="store_true", help="write the table into benchmarks/README.md")
parser.add_argument("--devices", type=int, default=1, help="CPU devices to shard over (XLA host devices)")
ARGS = parser.parse_args()
if ARGS.devices > 1:  # must be set before jax is imported
    os.environ["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={ARGS.devices}"

import platform  # noqa: E402
import resource  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import jax  # noqa: E402
import numpy as np  # noqa: E402

import dsm_jax  # noqa: E402
from benchmarks.readme_section import write_section  # noqa: E402
from benchmarks.scipy_baseline import scipy_force  # noqa: E402
from tests.helpers import case_from_model  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

EXAMPLE = ROOT / "examples" / "substitute_k6.toml"
V_RANGE = (85.0, 150.0)


def max_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def main():
    sizes = [1_000, 10_000] if ARGS.quick else [1_000, 10_000, 100_000]
    scenario = dsm_jax.load_config(EXAMPLE)
    ts = dsm_jax.study_grid(scenario, ["velocity"], np.array([[V_RANGE[0]]]))
    warnings.simplefilter("ignore", dsm_jax.DurationWarning)

    # --- baseline: scipy, blocks of a dozen curves on the same grid, run between the
    # dsm-jax measurements (the machine's load varies: the ratio uses the median block) --------
    case = case_from_model(scenario.model)
    base_v = np.linspace(*V_RANGE, 12)
    blocks = []

    def summary(v):
        force = scipy_force(case, float(v), ts)
        return np.max(force), np.trapezoid(force, ts)

    def baseline():
        _, t = timed(lambda: [summary(v) for v in base_v])
        blocks.append(t / base_v.size)

    # --- dsm-jax: compile once (first chunk), then sweeps through the same program ---------
    def sweep(names, values):
        return dsm_jax.evaluate_cases(scenario, names, values, ts=ts, threshold=50e3)

    rss_import = max_rss_mb()
    baseline()
    _, t_compile = timed(lambda: sweep(["velocity"], np.linspace(*V_RANGE, 1024)[:, None]))
    rss_start = max_rss_mb()
    rows, rss = [], {}
    for n in sizes:
        _, t_n = timed(lambda n=n: sweep(["velocity"], np.linspace(*V_RANGE, n)[:, None]))
        rows.append((f"dsm-jax `evaluate_cases`, {n:,} velocities", n, t_n / n))
        rss[n] = max_rss_mb()
        baseline()

    # --- a 3-input grid: velocity x gamma x k_e (20 x 5 x 10) -------------------------------
    names = ["velocity", "gamma", "k_e"]
    axes = [np.linspace(*V_RANGE, 20), np.deg2rad(np.linspace(30, 90, 5)), np.geomspace(5e6, 25e6, 10)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    _, t_grid_first = timed(lambda: sweep(names, grid))
    _, t_grid = timed(lambda: sweep(names, grid))
    baseline()
    rows.append(
        (
            f"dsm-jax `evaluate_cases`, 3-input grid {grid.shape[0]:,} cases",
            grid.shape[0],
            t_grid / grid.shape[0],
        )
    )
    t_base = float(np.median(blocks))
    rows.insert(
        0,
        ("scipy solve_ivp RK45, events, rtol 1e-6 (baseline loop)", base_v.size * len(blocks), t_base),
    )

    devices = jax.local_devices()
    machine = f"{platform.machine()}, {os.cpu_count()} cores"
    lines = [
        f"Machine: {machine}; jax {jax.__version__} on {devices[0].platform} ({len(devices)} device(s)); "
        f"float64; substitute structure on the rigid target, {ts.size} output points on "
        f"[0, {ts[-1] * 1e3:.3g} ms]; chunks of 1,024 cases; summary outputs only (no curves).",
        "",
        "| method | cases | time per case | cases per second | speed-up vs scipy |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, n, t_c in rows:
        lines.append(f"| {name} | {n:,} | {t_c * 1e6:,.1f} µs | {1 / t_c:,.0f} | {t_base / t_c:,.1f}x |")
    lines += [
        "",
        f"- compile + first 1,024 cases: {t_compile:.2f} s (once per study); the 3-input grid's first "
        f"call (its own program): {t_grid_first:.2f} s",
        f"- baseline per curve in its {len(blocks)} blocks of {base_v.size} (between the dsm-jax runs): "
        + ", ".join(f"{t * 1e3:.1f}" for t in blocks)
        + " ms; the table uses the median (the machine's load varies)",
        f"- peak memory (max RSS of the process): {rss_import:,.0f} MB after import, "
        f"{rss_start:,.0f} MB after compiling and running the first chunk; "
        + ", ".join(f"{rss[n]:,.0f} MB after {n:,} cases" for n in sizes)
        + " (the chunk bounds the working memory; the results are a few columns per case)",
    ]
    table = "\n".join(lines)
    print(table)
    if ARGS.write:
        write_section("sweep", table, "Batched predictions (`python -m benchmarks.bench_sweep --write`)")


if __name__ == "__main__":
    main()
