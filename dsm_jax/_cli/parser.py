"""The `dsm-jax` argument parser: every command and flag (no command module, no JAX imported)."""

import argparse

#: Command -> the module of `dsm_jax._cli` whose `run(args)` carries it out.
COMMANDS = {
    "predict": "predict",
    "classify": "classify",
    "compare": "compare",
    "calibrate": "calibrate",
    "sweep": "sweep",
    "sweep-merge": "sweep_merge",
    "sensitivity": "sensitivity",
    "presets": "presets",
}


def _scenario_args(p) -> None:
    p.add_argument("config", nargs="?", help="input file (TOML with units)")
    p.add_argument("--preset", help="a shipped preset instead of a file (see `dsm-jax presets`)")
    p.add_argument("--velocity", type=float, nargs="+", metavar="V", help="impact velocity [m/s]")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dsm-jax", description="Drone strike model: contact force-time curves of sUAV impacts."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("predict", help="force-time curve(s) and diagnostics")
    _scenario_args(p)
    p.add_argument("--out", help="CSV file: time_s,force_N (several velocities: long format)")
    p.add_argument("--plot", help="image file of the force-time curve(s)")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")

    p = sub.add_parser("classify", help="soft/hard classification and validity range (JSON)")
    _scenario_args(p)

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

    p = sub.add_parser("calibrate", help="fit k_e, t_f, x_plas, burst scale, ... to reference curves")
    p.add_argument("study", help="study file (TOML)")
    p.add_argument("--output", help="output folder (default: the study's output)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output folder")
    p.add_argument(
        "--posterior",
        action="store_true",
        help='also sample the Bayesian posterior (NUTS; as [fit] method = "nuts"): pip install "dsm-jax[posterior]"',
    )

    p = sub.add_parser("sweep", help="batched predictions over a grid or sample of inputs (CSV or .npz)")
    p.add_argument("study", help="sweep study file (TOML, [sweep] table)")
    p.add_argument("--output", help="output file, .csv or .npz (default: the study's output)")
    p.add_argument("--shard", metavar="I/N", help="run only shard I (from 0) of N; merge with sweep-merge")
    p.add_argument(
        "--ray",
        nargs="?",
        const="",
        metavar="ADDRESS",
        help="run the chunks as tasks on a Ray cluster at ADDRESS (auto, host:6379, ray://host:10001); "
        'without ADDRESS a local Ray instance on 127.0.0.1 (pip install "dsm-jax[ray]")',
    )
    p.add_argument("--plot", metavar="FILE.png", help="load envelope: peak force against velocity")
    p.add_argument("--heatmap", metavar="FILE.png", help="peak force over the first two varied inputs")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")

    p = sub.add_parser("sweep-merge", help="merge the shard outputs of `sweep --shard` into one table")
    p.add_argument("study", help="the sweep study file the shards ran")
    p.add_argument("parts", nargs="+", help="the shard outputs (.csv or .npz)")
    p.add_argument("--output", help="merged output file (default: the study's output)")
    p.add_argument("--plot", metavar="FILE.png", help="load envelope of the merged table")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")

    p = sub.add_parser("sensitivity", help="local derivatives, elasticities and Sobol indices (JSON, plots)")
    p.add_argument("study", help="sensitivity study file (TOML, [sensitivity] table)")
    p.add_argument("--output", help="JSON report (default: the study's output); plots beside it")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")

    sub.add_parser("presets", help="list the shipped presets")
    return parser
