"""`dsm-jax sweep-merge`: the shard outputs of `sweep --shard` merged into one table."""

from pathlib import Path

from .._errors import ConfigError
from .sweep import write_plots


def run(args) -> int:
    from .._io.outputs import check_plot
    from .._io.sweep_study import check_output, load_sweep, merge_tables, write_table

    study = load_sweep(args.study)
    output = Path(args.output) if args.output else study.output
    if output is None:
        raise ConfigError("sweep.output: missing; give it in [sweep] or pass --output FILE")
    check_output(output, args.force, "--output" if args.output else "sweep.output")
    if args.plot is not None:
        check_plot(args.plot, args.force, "--plot")
    table = merge_tables(study, args.parts)
    write_table(table, output)
    print(f"merged {len(args.parts)} parts, {table['case_index'].size} cases; wrote {output}")
    write_plots(args, table)
    return 0
