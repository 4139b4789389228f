"""`dsm-jax predict`: force-time curve(s) and diagnostics of a scenario."""

import csv
import sys
import warnings
from pathlib import Path

from .common import flag_terms, prefetch_figures, print_warnings, scenario


def write_csv(path, prediction) -> None:
    """`time_s,force_N`; several velocities: the long format `velocity_m_s,time_s,force_N`."""
    from .._io.outputs import atomic_path

    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        writer = csv.writer(fh)
        if prediction.velocity.ndim == 0:
            writer.writerow(["time_s", "force_N"])
            writer.writerows(zip(prediction.ts.tolist(), prediction.force.tolist(), strict=True))
        else:
            writer.writerow(["velocity_m_s", "time_s", "force_N"])
            for v, f in zip(prediction.velocity.tolist(), prediction.force, strict=True):
                writer.writerows((v, t, x) for t, x in zip(prediction.ts.tolist(), f.tolist(), strict=True))


def print_diagnostics(prediction, out) -> None:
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
                flag = "" if c["restitution_physical"] else "  (unphysical: e outside [0, 1])"
                note = f"  ({c['note']})" if c["note"] else ""
                print(
                    f"{c['name']:>18} {r['velocity_m_s']:10.4g} {c['t0_s'] * 1e3:9.4g} "
                    f"{c['V_m_s']:9.4g} {c['restitution']:6.3f}{flag}{note}",
                    file=out,
                )


def run(args) -> int:
    import numpy as np

    from .._errors import DurationWarning, ValidityWarning
    from .._io.outputs import check_file, check_plot
    from .._plot.curves import plot_prediction
    from .._solver.simulate import simulate

    sc = scenario(args)
    velocity = None if args.velocity is None else np.asarray(args.velocity, dtype=float)
    if velocity is not None and velocity.size == 1:
        velocity = velocity[0]
    if args.out is not None:
        check_file(args.out, args.force, "--out")
    if args.plot is not None:
        check_plot(args.plot, args.force, "--plot")
        prefetch_figures()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ValidityWarning)
        warnings.simplefilter("always", DurationWarning)
        with flag_terms({"velocity": "--velocity"} if velocity is not None else {}):
            prediction = simulate(sc, velocity=velocity)
    print_warnings(caught)
    print_diagnostics(prediction, sys.stdout)
    if args.out is not None:
        write_csv(Path(args.out), prediction)
        print(f"wrote {args.out}")
    if args.plot is not None:
        plot_prediction(prediction, args.plot, title=sc.name)
        print(f"wrote {args.plot}")
    return 0
