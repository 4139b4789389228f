"""Benchmark of a calibration posterior: 4 parameters on one curve, 4 chains x 1,000 draws.

Two problems, both with AR(1) noise and NUTS warm-started at the Adam + Levenberg-Marquardt
optimum:

- `half-sine` (the paper's model): `k_e` and `t_f` of each motor of the substitute structure
  (reference_curves/substitute.toml) on `ss_rigid_v100.csv`, solved by `--solver`
  (`[model] solver`; default `quadrature`, the soft-impact route of MODEL.md section 8);
- `contact-law`: the elastic-plastic law of the single motor (`stiffness`, `yield_force`,
  `hardening`, `hardening_exponent`; calibration/models/motor_elastic_plastic.toml) on
  `motor_rigid_v100.csv`.

Wall time of `dsm_jax.calibrate` in this process (compiles included), split into the optimiser
and the posterior (compile + warmup + draws per chain + summaries); the optimiser is the
baseline of the ratio. Prints a Markdown table; `--write` puts it into benchmarks/README.md
(one section per problem).

    python -m benchmarks.bench_posterior [--problem half-sine|contact-law] [--solver dopri5|quadrature] [--write]

`--write` records each problem with its default solver only.
"""

import argparse
import datetime
import os
import platform
import tempfile
import time
import tomllib
from pathlib import Path

from benchmarks.readme_section import write_section

ROOT = Path(__file__).resolve().parents[1]

CURVE = """
[study]
config = "{config}"
[[study.curve]]
file = "{root}/reference_curves/{curve}"
velocity = "100 m/s"
"""
PROBLEMS = {
    "half-sine": dict(
        config="reference_curves/substitute.toml",
        curve="ss_rigid_v100.csv",
        label="`k_e` and `t_f` of each motor (half-sine model) on `ss_rigid_v100.csv`",
        parameters="""
[parameters.k_e]
initial = "9000 kN/m"
bounds = ["2000 kN/m", "50000 kN/m"]
per_component = true
[parameters.t_f]
initial = "0.13 ms"
bounds = ["0.03 ms", "0.3 ms"]
per_component = true
""",
    ),
    "contact-law": dict(
        config="calibration/models/motor_elastic_plastic.toml",
        curve="motor_rigid_v100.csv",
        label="the 4 parameters of the elastic-plastic law on `motor_rigid_v100.csv`",
        parameters="""
[parameters.stiffness]
initial = "100000 kN/m"
bounds = ["20000 kN/m", "2000000 kN/m"]
[parameters.yield_force]
initial = "5 kN"
bounds = ["0.1 kN", "20 kN"]
[parameters.hardening]
initial = "3000 kN/m"
bounds = ["100 kN/m", "100000 kN/m"]
[parameters.hardening_exponent]
initial = 1.0
bounds = [0.5, 2.5]
""",
    ),
}
FIT = """
[fit]
method = "nuts"
starts = 4
max_steps = 2000
chains = {chains}
draws = {draws}
warmup = {warmup}
noise = "ar1"
predict_velocities = ["80 m/s", "150 m/s"]
"""


def with_solver(config: Path, solver: str, folder: Path) -> Path:
    """`config`, or a copy of it in `folder` with `[model] solver = solver`."""
    if solver == "dopri5":
        return config
    lines = config.read_text(encoding="utf-8").splitlines()
    at = lines.index("[model]") + 1
    copy = folder / config.name
    copy.write_text("\n".join(lines[:at] + [f'solver = "{solver}"'] + lines[at:]) + "\n", encoding="utf-8")
    assert tomllib.loads(copy.read_text(encoding="utf-8"))["model"]["solver"] == solver
    return copy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="write the table into benchmarks/README.md")
    ap.add_argument("--problem", choices=sorted(PROBLEMS), default="half-sine")
    ap.add_argument("--chains", type=int, default=4)
    ap.add_argument("--draws", type=int, default=1000)
    ap.add_argument("--warmup", type=int, default=1000)
    ap.add_argument("--solver", choices=["dopri5", "quadrature"], default=None,
                    help="[model] solver of the half-sine problem (default quadrature)")  # fmt: skip
    args = ap.parse_args()
    default = "quadrature" if args.problem == "half-sine" else "dopri5"
    solver = args.solver or default
    if args.problem == "contact-law" and solver == "quadrature":
        ap.error("--solver quadrature: the contact-law problem needs dopri5 (elastic-plastic bodies)")
    if args.write and solver != default:
        ap.error(f"--write records the default solver of --problem {args.problem} only ({default})")
    t0 = time.perf_counter()
    import warnings

    import dsm_jax

    t_import = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "study.toml"
        problem = PROBLEMS[args.problem]
        config = with_solver(ROOT / problem["config"], solver, Path(tmp))
        fit = FIT.format(chains=args.chains, draws=args.draws, warmup=args.warmup)
        path.write_text(
            CURVE.format(root=ROOT.as_posix(), config=config.as_posix(), curve=problem["curve"])
            + problem["parameters"]
            + fit
        )
        t1 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = dsm_jax.calibrate(path)
        wall = time.perf_counter() - t1
    post = result.posterior
    params = post["parameters"]
    rhat = max(p["r_hat"] for p in params.values())
    ess = min(min(p["ess_bulk"], p["ess_tail"]) for p in params.values())
    fit, sampling = result.timing["fit"], result.timing["posterior"]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, {datetime.date.today()}, load average {load:.1f} at the end. "
        f'{problem["label"]}, `solver = "{solver}"`, AR(1) noise, '
        f"{args.chains} chains x {args.draws} draws after {args.warmup} warmup steps each.",
        "",
        "| step | wall | ratio to the optimiser |",
        "|---|---:|---:|",
        f"| import dsm_jax | {t_import:.1f} s | – |",
        f"| optimiser (Adam + LM polish, 4 starts; compile included) | {fit:.1f} s | 1 |",
        f"| posterior (compile + warmup + draws + summaries) | {sampling:.1f} s | {sampling / fit:.1f} |",
        f"| `calibrate` in all (with bands and peak predictions) | {wall:.1f} s | {wall / fit:.1f} |",
        "",
        f"Worst R-hat {rhat:.4f}, smallest ESS (bulk/tail) {ess:.0f}, {post['divergences']} divergences; "
        f"noise rho {post['noise'].get('rho', {}).get('median', float('nan')):.3f}.",
        "",
        "| parameter | optimum | posterior mean | 5 % | 95 % | R-hat | ESS bulk |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, p in params.items():
        lo, hi = p["interval_90"]
        lines.append(f"| {name} [{p['unit']}] | {p['optimum']:.5g} | {p['mean']:.5g} | {lo:.5g} | {hi:.5g} | "
                     f"{p['r_hat']:.4f} | {p['ess_bulk']:.0f} |")  # fmt: skip
    if result.warnings:
        lines += ["", "Warnings: " + "; ".join(result.warnings)]
    table = "\n".join(lines)
    print(table)
    if args.write:
        write_section(
            f"posterior-{args.problem}",
            table,
            f"Calibration posterior, {args.problem} (`python -m benchmarks.bench_posterior --problem {args.problem} --write`)",
        )
    del caught


if __name__ == "__main__":
    main()
