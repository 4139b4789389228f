"""`dsm-jax calibrate`: fit model parameters to reference curves (a study file)."""

import warnings
from pathlib import Path

from .._errors import ConfigError
from .common import print_warnings


def run(args) -> int:
    from .._analysis.calibration.fit import calibrate
    from .._io.calibration_study import load_study
    from .._io.outputs import check_folder

    study = load_study(args.study)
    output = Path(args.output) if args.output else study.output
    if output is None:
        raise ConfigError("study.output: missing; give it in [study] or pass --output DIR")
    check_folder(output, args.force, "--output" if args.output else "study.output")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = calibrate(study, output=output, force=args.force)
    print_warnings(caught)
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
