"""`dsm-jax sweep`: batched predictions over a grid or sample of inputs (a study file)."""

import dataclasses
import time
import warnings
from pathlib import Path

from .._errors import ConfigError
from .common import prefetch_figures, print_warnings


def write_plots(args, table) -> None:
    """The `--plot` envelope and (`sweep` only) the `--heatmap` of a finished table."""
    from .._plot.sweep import plot_envelope, plot_heatmap

    if args.plot is not None:
        plot_envelope(table, args.plot)
        print(f"wrote {args.plot}")
    if getattr(args, "heatmap", None) is not None:
        x, y = list(table)[2:4]  # the columns of the first two varied inputs, after case_index, case
        plot_heatmap(table, args.heatmap, x, y)
        print(f"wrote {args.heatmap}")


def run(args) -> int:
    import numpy as np

    from .._io.outputs import check_plot
    from .._io.sweep_study import check_output, load_sweep, parse_shard, run_sweep, shard_path, write_table

    study = load_sweep(args.study)
    if args.ray is not None:
        from .._analysis.distributed import import_ray

        import_ray()  # the ConfigError naming the extra, before any solve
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
        if path is not None:
            check_plot(path, args.force, f"--{option}")
    if args.heatmap is not None and len(study.names) < 2:
        raise ConfigError(f"--heatmap: needs two varied inputs (the study varies {list(study.names)})")
    if args.plot is not None or args.heatmap is not None:
        prefetch_figures()
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if args.ray is None:
            table = run_sweep(study, shard, progress=study.n_cases > study.chunk)
        else:
            table = run_sweep(
                study, shard, progress=study.n_cases > study.chunk, backend="ray", address=args.ray or None
            )
    print_warnings(caught)
    write_table(table, output)
    n = table["case_index"].size
    elapsed = time.perf_counter() - start
    print(
        f"{n} cases in {elapsed:.1f} s ({n / elapsed:.0f} cases/s); {int((~table['valid']).sum())} outside "
        f"the validity range; max peak force {np.nanmax(table['peak_force_N']) / 1e3:.4g} kN"
    )
    print(f"wrote {output}")
    write_plots(args, table)
    return report_failures(table)


#: Exit status of a sweep that wrote its table but had cases whose solve failed.
FAILED_CASES = 3


def report_failures(table, most: int = 10) -> int:
    """Print the failed cases (by their inputs) to stderr; `FAILED_CASES` if any, else 0."""
    import sys

    import numpy as np

    if "status" not in table:
        return 0
    failed = np.flatnonzero(table["status"] == "failed")
    if failed.size == 0:
        return 0
    n = table["case_index"].size
    skip = {"case_index", "case", "status", "error", "impact", "valid", "in_velocity_range"}
    inputs = [k for k in table if k not in skip and not k.startswith(("peak_", "t_peak", "impulse"))]
    inputs = inputs[: inputs.index("max_deflection_m")] if "max_deflection_m" in inputs else inputs
    print(
        f"error: the solve failed for {failed.size} of {n} cases (written as rows with status = failed, "
        "NaN outputs and the solver's message in error):",
        file=sys.stderr,
    )
    for i in failed[:most]:
        values = ", ".join(f"{k} = {table[k][i]:.6g}" for k in inputs)
        print(
            f"  case {table['case_index'][i]} ({table['case'][i]}: {values}): {table['error'][i]}",
            file=sys.stderr,
        )
    if failed.size > most:
        print(f"  ... and {failed.size - most} more", file=sys.stderr)
    print(
        "  raise max_steps or loosen rtol in the study's [model] table (or the config's) and rerun",
        file=sys.stderr,
    )
    return FAILED_CASES
