"""`simulate` (the documented, checked entry point) against `force_solver` (the bare compiled
curve), in one process: one curve and a batch, the same model, grid and velocities.

`simulate` checks its inputs, guards memory, solves with the model as an argument (not
compiled in as a constant), reads the result codes, classifies every velocity and returns
the diagnostics; `force_solver` returns the force alone. Issue 14 asks for `simulate` within
1.25x of `force_solver`. Prints a Markdown table; `--write` puts it into benchmarks/README.md.

    python -m benchmarks.bench_simulate [--write]
"""

import argparse
import os
import platform
import time
from pathlib import Path

import jax
import numpy as np

import dsm_jax
from benchmarks.readme_section import write_section
from benchmarks.timing import best_interleaved

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "substitute_k6.toml"
TS = np.linspace(0.0, 1.5e-3, 2001)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--write", action="store_true", help="write the table into benchmarks/README.md")
    parser.add_argument("--batch", type=int, default=1000, help="velocities in the batch")
    args = parser.parse_args()
    scenario = dsm_jax.load_config(EXAMPLE)
    solver = dsm_jax.force_solver(scenario.model, TS)
    one = float(scenario.velocity)
    many = np.linspace(85.0, 150.0, args.batch)
    calls = {
        ("one curve", "force_solver"): lambda: solver(one),
        ("one curve", "simulate"): lambda: dsm_jax.simulate(scenario, one, TS, warn=False).force,
        ("batch", "force_solver"): lambda: solver(many),
        ("batch", "simulate"): lambda: dsm_jax.simulate(scenario, many, TS, warn=False).force,
    }
    for call in calls.values():  # compile
        call()
    # The two programs round differently (one has the model as constants), which at the
    # default rtol can flip a step near a switch: agreement to 1e-6 of the peak, as in tests/test_solver.py.
    reference = np.asarray(calls["batch", "force_solver"]())
    np.testing.assert_allclose(calls["batch", "simulate"](), reference, rtol=0, atol=1e-6 * reference.max())
    best = best_interleaved({k: v for k, v in calls.items() if k[0] == "one curve"}, 30)
    best |= best_interleaved({k: v for k, v in calls.items() if k[0] == "batch"}, 5)
    rows = []
    for case, n in (("one curve", 1), ("batch", args.batch)):
        fs, sim = best[case, "force_solver"] / n, best[case, "simulate"] / n
        rows.append(f"| {case} ({n:,}) | {fs * 1e6:,.0f} µs | {sim * 1e6:,.0f} µs | {sim / fs:.2f}x |")
    load = os.getloadavg()[0]
    table = "\n".join(
        [
            f"Machine: {platform.machine()}, {os.cpu_count()} cores, load average {load:.1f}; jax "
            f"{jax.__version__}; {time.strftime('%Y-%m-%d')}; substitute structure (examples/substitute_k6.toml), "
            f"{TS.size} output points, 85-150 m/s.",
            "",
            "| case | `force_solver` per curve | `simulate` per curve | ratio |",
            "|---|---:|---:|---:|",
            *rows,
        ]
    )
    print(table)
    if args.write:
        write_section(
            "simulate", table, "simulate against force_solver (`python -m benchmarks.bench_simulate --write`)"
        )


if __name__ == "__main__":
    main()
