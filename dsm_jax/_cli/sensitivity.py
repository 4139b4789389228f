"""`dsm-jax sensitivity`: local derivatives, elasticities and Sobol indices (a study file)."""

import sys
import warnings
from pathlib import Path

from .._errors import ConfigError
from .common import prefetch_figures


def run(args) -> int:
    from .._io.sensitivity_study import check_outputs, load_sensitivity_study, run_sensitivity_study

    study = load_sensitivity_study(args.study)
    prefetch_figures()
    output = Path(args.output) if args.output else study.output
    if output is None:
        raise ConfigError("sensitivity.output: missing; give it in [sensitivity] or pass --output FILE")
    check_outputs(output, study, args.force, "--output" if args.output else "sensitivity.output")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        report = run_sensitivity_study(study, output=output, force=args.force)
    for message in sorted({str(w.message) for w in caught}):
        print(f"warning: {message}", file=sys.stderr)
    for out, row in report["elasticities"].items():
        cells = "  ".join(f"{k} {'n/a' if v is None else f'{v:+.3f}'}" for k, v in row.items())
        print(f"{out:>22}: {cells}")
    for out, ix in report.get("sobol", {}).items():
        cells = "  ".join(f"{k} {'n/a' if v is None else f'{v:.3f}'}" for k, v in ix["ST"].items())
        print(f"{'ST ' + out:>22}: {cells}")
    print(f"wrote {output} and {', '.join(report['plots'].values())}")
    return 0
