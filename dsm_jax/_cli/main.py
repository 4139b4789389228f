"""The `dsm-jax` command line: `predict`, `classify`, `compare`, `calibrate`, `sweep`, `sweep-merge`,
`sensitivity`, `presets`."""

import argparse
import csv
import json
import sys
import warnings
from pathlib import Path

import numpy as np

from .._errors import ConfigError, DurationWarning, SolveError, ValidityWarning


def _scenario(args):
    from .._io.config import load_config, preset

    if (args.config is None) == (args.preset is None):
        raise ConfigError("give either CONFIG.toml or --preset NAME (not both, not neither)")
    return preset(args.preset) if args.preset else load_config(args.config)


def _write_csv(path: Path, prediction) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        if prediction.velocity.ndim == 0:
            writer.writerow(["time_s", "force_N"])
            writer.writerows(zip(prediction.ts.tolist(), prediction.force.tolist(), strict=True))
        else:
            writer.writerow(["velocity_m_s", "time_s", "force_N"])
            for v, f in zip(prediction.velocity.tolist(), prediction.force, strict=True):
                writer.writerows((v, t, x) for t, x in zip(prediction.ts.tolist(), f.tolist(), strict=True))


def _print_diagnostics(prediction, out) -> None:
    rows = prediction.diagnostics()
    print(
        f"{'v_i [m/s]':>10} {'peak [kN]':>10} {'t_peak [ms]':>11} {'impulse [N s]':>13} "
        f"{'max y [mm]':>10} {'crush end [ms]':>14} {'impact':>6} {'valid':>5}",
        file=out,
    )
    for r in rows:
        print(
            f"{r['velocity_m_s']:10.4g} {r['peak_force_N'] / 1e3:10.4g} {r['t_peak_s'] * 1e3:11.4g} "
            f"{r['impulse_Ns']:13.4g} {r['max_deflection_m'] * 1e3:10.4g} "
            f"{r['crush_end_s'] * 1e3:14.4g} {r['impact']:>6} {str(r['valid']):>5}",
            file=out,
        )
    if rows and rows[0]["components"]:
        print(f"{'component':>18} {'v_i [m/s]':>10} {'t0 [ms]':>9} {'V [m/s]':>9} {'e':>6}", file=out)
        for r in rows:
            for c in r["components"]:
                print(
                    f"{c['name']:>18} {r['velocity_m_s']:10.4g} {c['t0_s'] * 1e3:9.4g} "
                    f"{c['V_m_s']:9.4g} {c['restitution']:6.3f}",
                    file=out,
                )


def _predict(args) -> int:
    from .._plot.curves import plot_prediction
    from .._solver.simulate import simulate

    scenario = _scenario(args)
    velocity = None if args.velocity is None else np.asarray(args.velocity, dtype=float)
    if velocity is not None and velocity.size == 1:
        velocity = velocity[0]
    if args.out is not None and Path(args.out).exists() and not args.force:
        raise ConfigError(f"--out = {args.out!r}: the file exists; pass --force to overwrite it")
    if args.plot is not None and Path(args.plot).exists() and not args.force:
        raise ConfigError(f"--plot = {args.plot!r}: the file exists; pass --force to overwrite it")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ValidityWarning)
        warnings.simplefilter("always", DurationWarning)
        prediction = simulate(scenario, velocity=velocity)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    _print_diagnostics(prediction, sys.stdout)
    if args.out is not None:
        _write_csv(Path(args.out), prediction)
        print(f"wrote {args.out}")
    if args.plot is not None:
        plot_prediction(prediction, args.plot, title=scenario.name)
        print(f"wrote {args.plot}")
    return 0


def _classify(args) -> int:
    from .._physics.classify import classify

    scenario = _scenario(args)
    velocities = [scenario.velocity] if args.velocity is None else args.velocity
    for v in velocities:
        if not v > 0:
            raise ConfigError(f"--velocity = {v!r}: must be > 0 m/s")
    results = [classify(scenario.model, scenario.classification, v).as_dict() for v in velocities]
    print(json.dumps(results[0] if len(results) == 1 else results, indent=2))
    return 0


def _presets(args) -> int:
    from .._io.config import preset, preset_names

    for name in preset_names():
        sc = preset(name)
        description = sc.about.get("description", sc.name)
        print(f"{name:24s} {sc.velocity:7.4g} m/s  {description}")
    return 0


def _compare(args) -> int:
    from .._analysis.compare import compare
    from .._curves.readers import read_curve
    from .._plot.curves import plot_comparison

    scenario = _scenario(args)
    if args.plot is not None and Path(args.plot).exists() and not args.force:
        raise ConfigError(f"--plot = {args.plot!r}: the file exists; pass --force to overwrite it")
    options = {k: v for k, v in (("unit_system", args.unit_system),) if v is not None}
    curve = read_curve(args.curve, time_unit=args.time_unit, force_unit=args.force_unit, **options)
    velocity = args.velocity[0] if args.velocity else None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        metrics, model, data = compare(
            scenario, curve, velocity=velocity, filter=args.filter, data_filtered=args.data_filtered
        )
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    if args.json:
        print(json.dumps(metrics, indent=2))
    else:
        print(f"R^2 = {metrics['r2']:.4f}   impulse error = {metrics['impulse_error']:+.2%}")
        print(f"{'model [kN]':>11} {'data [kN]':>10} {'error':>8} {'t model [ms]':>13} {'dt [ms]':>9}")
        for p in metrics["peaks"]:
            print(
                f"{p['model_N'] / 1e3:11.4g} {p['data_N'] / 1e3:10.4g} {p['force_error']:+8.2%} "
                f"{p['time_model_s'] * 1e3:13.4g} {p['time_error_s'] * 1e3:+9.4f}"
            )
    if args.plot is not None:
        plot_comparison(data, model, metrics, args.plot, title=scenario.name)
        print(f"wrote {args.plot}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _calibrate(args) -> int:
    from .._analysis.calibration.fit import calibrate
    from .._io.calibration_study import load_study

    study = load_study(args.study)
    output = Path(args.output) if args.output else study.output
    if output is None:
        raise ConfigError("study.output: missing; give it in [study] or pass --output DIR")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = calibrate(study, output=output, force=args.force)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    print(f"{'parameter':>18} {'value':>12} {'stderr':>12} unit")
    for name, p in result.parameters.items():
        stderr = "n/a" if p["stderr"] is None else f"{p['stderr']:.4g}"
        flag = "  (fixed)" if p.get("fixed") else "  (at bound)" if p["at_bound"] else ""
        print(f"{name:>18} {p['value']:12.6g} {stderr:>12} {p['unit']}{flag}")
    for c in result.curves:
        print(f"R^2 = {c['r2']:.4f}  impulse error {c['impulse_error']:+.2%}  {Path(c['file']).name}")
    print(f"loss {result.loss:.4g} after {result.timing['steps']} steps in {result.timing['fit']:.1f} s")
    print(f"wrote {output / 'report.json'} and {output / 'fit.png'}")
    return 0


def _sweep(args) -> int:
    import dataclasses
    import time

    from .._io.sweep_study import check_output, load_sweep, parse_shard, run_sweep, shard_path, write_table
    from .._plot.sweep import plot_envelope, plot_heatmap

    study = load_sweep(args.study)
    shard = None if args.shard is None else parse_shard(args.shard)
    output = Path(args.output) if args.output else study.output
    if output is None:
        raise ConfigError("sweep.output: missing; give it in [sweep] or pass --output FILE")
    if shard is not None and not args.output:
        output = shard_path(output, shard)
    check_output(output, args.force, "--output" if args.output else "sweep.output")
    study = dataclasses.replace(study, output=output)
    if study.curves and output.suffix != ".npz":
        raise ConfigError(f"output = {str(output)!r}: curves = true needs an .npz output")
    for option in ("plot", "heatmap"):
        path = getattr(args, option)
        if path is not None and Path(path).exists() and not args.force:
            raise ConfigError(f"--{option} = {path!r}: the file exists; pass --force to overwrite it")
    if args.heatmap is not None and len(study.names) < 2:
        raise ConfigError(f"--heatmap: needs two varied inputs (the study varies {list(study.names)})")
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        table = run_sweep(study, shard, progress=study.n_cases > study.chunk)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    write_table(table, output)
    n = table["case_index"].size
    elapsed = time.perf_counter() - start
    print(
        f"{n} cases in {elapsed:.1f} s ({n / elapsed:.0f} cases/s); {int((~table['valid']).sum())} outside "
        f"the validity range; max peak force {np.nanmax(table['peak_force_N']) / 1e3:.4g} kN"
    )
    print(f"wrote {output}")
    _sweep_plots(args, table, plot_envelope, plot_heatmap)
    return 0


def _sweep_plots(args, table, plot_envelope, plot_heatmap) -> None:
    if args.plot is not None:
        plot_envelope(table, args.plot)
        print(f"wrote {args.plot}")
    if args.heatmap is not None:
        x, y = list(table)[2:4]  # the columns of the first two varied inputs, after case_index, case
        plot_heatmap(table, args.heatmap, x, y)
        print(f"wrote {args.heatmap}")


def _sweep_merge(args) -> int:
    from .._io.sweep_study import check_output, load_sweep, merge_tables, write_table
    from .._plot.sweep import plot_envelope

    study = load_sweep(args.study)
    output = Path(args.output) if args.output else study.output
    if output is None:
        raise ConfigError("sweep.output: missing; give it in [sweep] or pass --output FILE")
    check_output(output, args.force, "--output" if args.output else "sweep.output")
    table = merge_tables(study, args.parts)
    write_table(table, output)
    print(f"merged {len(args.parts)} parts, {table['case_index'].size} cases; wrote {output}")
    if args.plot is not None:
        plot_envelope(table, args.plot)
        print(f"wrote {args.plot}")
    return 0


def _sensitivity(args) -> int:
    from .._io.sensitivity_study import load_sensitivity_study, run_sensitivity_study

    study = load_sensitivity_study(args.study)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        report = run_sensitivity_study(study, output=args.output, force=args.force)
    for message in sorted({str(w.message) for w in caught}):
        print(f"warning: {message}", file=sys.stderr)
    for out, row in report["elasticities"].items():
        cells = "  ".join(f"{k} {'n/a' if v is None else f'{v:+.3f}'}" for k, v in row.items())
        print(f"{out:>22}: {cells}")
    for out, ix in report.get("sobol", {}).items():
        cells = "  ".join(f"{k} {'n/a' if v is None else f'{v:.3f}'}" for k, v in ix["ST"].items())
        print(f"{'ST ' + out:>22}: {cells}")
    output = Path(args.output) if args.output else study.output
    print(f"wrote {output} and {', '.join(report['plots'].values())}")
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dsm-jax", description="Drone strike model: contact force-time curves of sUAV impacts."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    def scenario_args(p):
        p.add_argument("config", nargs="?", help="input file (TOML with units)")
        p.add_argument("--preset", help="a shipped preset instead of a file (see `dsm-jax presets`)")
        p.add_argument("--velocity", type=float, nargs="+", metavar="V", help="impact velocity [m/s]")

    p = sub.add_parser("predict", help="force-time curve(s) and diagnostics")
    scenario_args(p)
    p.add_argument("--out", help="CSV file: time_s,force_N (several velocities: long format)")
    p.add_argument("--plot", help="image file of the force-time curve(s)")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.set_defaults(run=_predict)

    p = sub.add_parser("classify", help="soft/hard classification and validity range (JSON)")
    scenario_args(p)
    p.set_defaults(run=_classify)

    p = sub.add_parser("compare", help="model against a force-time curve: R^2, peaks, impulse")
    p.add_argument("config", nargs="?", help="input file (TOML with units)")
    p.add_argument("curve", help="force-time curve (CSV, rcforc, Radioss, Abaqus .rpt, HyperGraph)")
    p.add_argument("--preset", help="a shipped preset instead of a file")
    p.add_argument("--velocity", type=float, nargs=1, metavar="V", help="impact velocity [m/s]")
    p.add_argument("--filter", default="none", help="cfc1000, cfc600, ..., butterworth:HZ or none")
    p.add_argument("--data-filtered", action="store_true", help="the curve is already filtered")
    p.add_argument("--time-unit", help="time unit of the curve if its header has none (s, ms, us)")
    p.add_argument("--force-unit", help="force unit of the curve if its header has none (N, kN, MN)")
    p.add_argument("--unit-system", help="FE unit system of the curve, e.g. mm-ms-kg-kN")
    p.add_argument("--plot", help="image file: model against curve")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--force", action="store_true", help="overwrite an existing plot")
    p.set_defaults(run=_compare)

    p = sub.add_parser("calibrate", help="fit k_e, t_f, x_plas, burst scale, ... to reference curves")
    p.add_argument("study", help="study file (TOML)")
    p.add_argument("--output", help="output folder (default: the study's output)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output folder")
    p.set_defaults(run=_calibrate)

    p = sub.add_parser("sweep", help="batched predictions over a grid or sample of inputs (CSV or .npz)")
    p.add_argument("study", help="sweep study file (TOML, [sweep] table)")
    p.add_argument("--output", help="output file, .csv or .npz (default: the study's output)")
    p.add_argument("--shard", metavar="I/N", help="run only shard I (from 0) of N; merge with sweep-merge")
    p.add_argument("--plot", metavar="FILE.png", help="load envelope: peak force against velocity")
    p.add_argument("--heatmap", metavar="FILE.png", help="peak force over the first two varied inputs")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.set_defaults(run=_sweep)

    p = sub.add_parser("sweep-merge", help="merge the shard outputs of `sweep --shard` into one table")
    p.add_argument("study", help="the sweep study file the shards ran")
    p.add_argument("parts", nargs="+", help="the shard outputs (.csv or .npz)")
    p.add_argument("--output", help="merged output file (default: the study's output)")
    p.add_argument("--plot", metavar="FILE.png", help="load envelope of the merged table")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.set_defaults(run=_sweep_merge)

    p = sub.add_parser("sensitivity", help="local derivatives, elasticities and Sobol indices (JSON, plots)")
    p.add_argument("study", help="sensitivity study file (TOML, [sensitivity] table)")
    p.add_argument("--output", help="JSON report (default: the study's output); plots beside it")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.set_defaults(run=_sensitivity)

    p = sub.add_parser("presets", help="list the shipped presets")
    p.set_defaults(run=_presets)
    return parser


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return args.run(args)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except SolveError as err:
        print(f"solve failed: {err}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
