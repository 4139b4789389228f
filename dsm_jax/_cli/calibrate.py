"""`dsm-jax calibrate`: fit model parameters to reference curves (a study file)."""

import warnings
from pathlib import Path

from .._errors import ConfigError
from .common import prefetch_figures, print_warnings


def run(args) -> int:
    from .._analysis.calibration.fit import calibrate
    from .._io.calibration_study import load_study
    from .._io.outputs import check_folder

    study = load_study(args.study)
    prefetch_figures()
    if getattr(args, "posterior", False) and study.fit.method != "nuts":
        import dataclasses

        optimiser = study.fit.method
        study = dataclasses.replace(
            study, fit=dataclasses.replace(study.fit, method="nuts", optimiser=optimiser)
        )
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
    if result.posterior is not None:
        _print_posterior(result.posterior)
    for note in result.notes:
        print(f"note: {note}")
    if result.warnings:
        print(f'{len(result.warnings)} warning(s): see above and report.json "warnings"')
    files = ["report.json", "fit.png"]
    if result.posterior is not None:
        files += ["posterior.nc", "posterior_band.png", "corner.png", "trace.png"]
    print(f"wrote {', '.join(str(output / f) for f in files)}")
    return 0


def _print_posterior(post: dict) -> None:
    print(f"posterior: {post['chains']} chains x {post['draws']} draws in {post['time_s']:.1f} s, "
          f"{post['divergences']} divergences")  # fmt: skip
    print(
        f"{'parameter':>18} {'optimum':>12} {'mean':>12} {'5 %':>12} {'95 %':>12} {'R-hat':>6} {'ESS':>6} unit"
    )
    for name, p in post["parameters"].items():
        lo, hi = p["interval_90"]
        print(f"{name:>18} {p['optimum']:12.6g} {p['mean']:12.6g} {lo:12.6g} {hi:12.6g} {p['r_hat']:6.3f} "
              f"{min(p['ess_bulk'], p['ess_tail']):6.0f} {p['unit']}")  # fmt: skip
    for c in post.get("peak_force_at", []):
        lo, hi = c["interval_90_N"]
        print(f"peak force at {c['velocity_m_s']:.4g} m/s: {c['median_N'] / 1e3:.4g} kN "
              f"(90 %: {lo / 1e3:.4g}-{hi / 1e3:.4g} kN)")  # fmt: skip
