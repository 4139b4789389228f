"""`dsm-jax compare`: the model against a measured or simulated force-time curve."""

import json
import sys
import warnings

from .common import flag_terms, in_flags, prefetch_figures, scenario

#: The Python arguments of `read_curve` and `compare` that are flags here.
FLAGS = {
    "time_unit": "--time-unit",
    "force_unit": "--force-unit",
    "unit_system": "--unit-system",
    "filter": "--filter",
    "data_filtered": "--data-filtered",
}


def run(args) -> int:
    from .._analysis.compare import compare
    from .._curves.readers import read_curve
    from .._io.outputs import check_plot
    from .._plot.curves import plot_comparison

    sc = scenario(args)
    if args.plot is not None:
        check_plot(args.plot, args.force, "--plot")
        prefetch_figures()
    flags = {**FLAGS, "velocity": "--velocity"} if args.velocity else FLAGS
    options = {k: v for k, v in (("unit_system", args.unit_system),) if v is not None}
    velocity = args.velocity[0] if args.velocity else None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with flag_terms(flags):
            curve = read_curve(args.curve, time_unit=args.time_unit, force_unit=args.force_unit, **options)
            metrics, model, data = compare(
                sc, curve, velocity=velocity, filter=args.filter, data_filtered=args.data_filtered
            )
    for w in caught:
        print(f"warning: {in_flags(str(w.message), flags)}", file=sys.stderr)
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
        plot_comparison(data, model, metrics, args.plot, title=sc.name)
        print(f"wrote {args.plot}", file=sys.stderr if args.json else sys.stdout)
    return 0
