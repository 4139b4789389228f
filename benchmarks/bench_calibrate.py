"""Benchmark of one calibration against `scipy.optimize.least_squares` on the scipy model.

The problem: `k_e`, `t_f` (shared by both motors), `x_plas` and the burst-load scale fitted
to the substitute-structure virtual test `reference_curves/ss_rigid_v107.csv` (2,001
points), 8 starts. dsm-jax runs in a fresh subprocess per method, so that its first
calibration pays every compile: wall time = import + compile + run; a second calibration in
the same process gives the run alone. The baseline runs `least_squares` (trust-region
reflective, 2-point finite-difference Jacobian, the same bounds, scaled parameters) from the
same 8 starting points on benchmarks/scipy_baseline.py in this process. Prints a Markdown table;
`--write` puts it into benchmarks/README.md.

    python -m benchmarks.bench_calibrate [--write]
"""

import argparse
import copy
import json
import os
import platform
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

from benchmarks.readme_section import write_section

ROOT = Path(__file__).resolve().parents[1]

STUDY = """
[study]
config = "{root}/reference_curves/substitute.toml"
[[study.curve]]
file = "{root}/reference_curves/ss_rigid_v107.csv"
velocity = "107.4 m/s"
[parameters.k_e]
initial = "10000 kN/m"
bounds = ["2000 kN/m", "50000 kN/m"]
[parameters.t_f]
initial = "0.1 ms"
bounds = ["0.03 ms", "0.3 ms"]
[parameters.x_plas]
initial = "5 mm"
bounds = ["0 mm", "30 mm"]
[parameters.burst_scale]
initial = 1.0
bounds = [0.2, 5.0]
[fit]
method = "{method}"
starts = 8
max_steps = {max_steps}
"""

CHILD = """
import json, sys, time
t0 = time.perf_counter()
import dsm_jax
t1 = time.perf_counter()
first = dsm_jax.calibrate(sys.argv[1])
t2 = time.perf_counter()
second = dsm_jax.calibrate(sys.argv[1])
t3 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "first": t2 - t1, "second": t3 - t2, "loss": first.loss,
                  "r2": first.curves[0]["r2"], "steps": first.timing["steps"],
                  "values": {k: v["value"] for k, v in first.parameters.items()}}))
"""


def run_dsm(method: str, max_steps: int, folder: Path) -> dict:
    study = folder / f"{method}.toml"
    study.write_text(STUDY.format(root=ROOT.as_posix(), method=method, max_steps=max_steps))
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(CHILD), str(study)], capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def run_scipy(folder: Path) -> dict:
    """least_squares on the event-driven scipy model from the same 8 starting points."""
    import jax.numpy as jnp
    from scipy.optimize import least_squares

    import dsm_jax
    from benchmarks.scipy_baseline import scipy_force
    from dsm_jax._analysis.calibration.fit import _build_problem, _initial_points, to_physical
    from dsm_jax._analysis.inputs import apply, resolve
    from tests.helpers import case_from_model

    study = dsm_jax.load_study(folder / "adam.toml")
    problem, curves, scenarios = _build_problem(study)
    slots = problem.slots
    model = next(iter(scenarios.values())).model
    inputs = [resolve(s.name, model) for s in slots]
    lower = np.array([s.lower for s in slots])
    upper = np.array([s.upper for s in slots])
    log = np.array([s.log for s in slots])
    starts = np.asarray(
        to_physical(jnp.asarray(_initial_points(slots, study.fit, study.fit.seed)), lower, upper, log)
    )
    curve = curves[0]
    peak = np.max(np.abs(curve.force))

    def physical(z):  # z in [0, 1]^p: log or linear between the bounds
        return np.where(log, lower * (upper / np.where(log, lower, 1.0)) ** z, lower + (upper - lower) * z)

    nominal = case_from_model(model)

    def case_at(x):  # the case dict at parameters x, written directly, as a scipy user would
        values = dict(zip([s.name for s in slots], x, strict=True))
        case = copy.deepcopy(nominal) | {"burst_scale": values["burst_scale"]}
        for c in case["components"]:
            c["stiffness"], c["duration"] = values["k_e"], values["t_f"]
            if c["stacks_on"] is not None:
                c["plastic_offset"] = values["x_plas"]
        return case

    x = [float(v) for v in starts[0]]
    assert case_at(x) == case_from_model(apply(model, None, inputs, x)[0]), "case_at is the model's case"

    def residuals(z):
        force = scipy_force(case_at(physical(z)), 107.4, curve.t)
        return (force - curve.force) / peak / np.sqrt(curve.t.size)

    def unit(x):
        with np.errstate(divide="ignore", invalid="ignore"):
            frac_log = np.log(x / lower) / np.log(upper / np.where(log, lower, 1.0))
        return np.where(log, frac_log, (x - lower) / (upper - lower))

    t = time.perf_counter()
    fits = [least_squares(residuals, np.clip(unit(x), 0, 1), bounds=(0.0, 1.0), method="trf") for x in starts]
    elapsed = time.perf_counter() - t
    best = min(fits, key=lambda f: f.cost)
    r = residuals(best.x) * peak * np.sqrt(curve.t.size)
    r2 = 1 - np.sum(r**2) / np.sum((curve.force - curve.force.mean()) ** 2)
    return {"wall": elapsed, "loss": 2 * best.cost, "r2": float(r2), "nfev": sum(f.nfev for f in fits),
            "values": dict(zip([s.label for s in slots], physical(best.x).tolist(), strict=True))}  # fmt: skip


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--write", action="store_true", help="write the table into benchmarks/README.md")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        adam = run_dsm("adam", 2000, folder)
        lm = run_dsm("levenberg-marquardt", 200, folder)
        base = run_scipy(folder)
    machine = f"{platform.machine()}, {os.cpu_count()} cores"
    lines = [
        f"Machine: {machine}. `k_e`, `t_f`, `x_plas`, burst scale on `ss_rigid_v107.csv` (2,001 points), 8 starts.",
        "",
        "| method | wall, compile included | import | compile (first − second run) | run | loss | R² |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, r in (
        ("dsm-jax Adam + LM polish (default)", adam),
        ("dsm-jax Levenberg-Marquardt alone", lm),
    ):
        lines.append(
            f"| {name} | {r['import'] + r['first']:.1f} s | {r['import']:.1f} s | {r['first'] - r['second']:.1f} s "
            f"| {r['second']:.1f} s | {r['loss']:.5f} | {r['r2']:.3f} |"
        )
    lines.append(
        f"| scipy `least_squares` (TRF, finite differences) on the scipy baseline, {base['nfev']} solves "
        f"| {base['wall']:.1f} s | – | – | {base['wall']:.1f} s | {base['loss']:.5f} | {base['r2']:.3f} |"
    )
    lines += ["", "Fitted values (SI):", ""]
    for name, r in (("Adam", adam), ("LM", lm), ("scipy", base)):
        lines.append(f"- {name}: " + ", ".join(f"{k} = {v:.5g}" for k, v in r["values"].items()))
    table = "\n".join(lines)
    print(table)
    if args.write:
        write_section("calibrate", table, "Calibration (`python -m benchmarks.bench_calibrate --write`)")


if __name__ == "__main__":
    main()
