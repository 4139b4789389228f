"""Scalar summary outputs of one impact (what sweeps tabulate and sensitivities differentiate)."""

import jax.numpy as jnp

from .._physics.model import DroneStrikeModel
from .solve import ImpactSolution

#: Summary outputs that every case has, with their units in the names.
OUTPUTS = ("peak_force_N", "t_peak_s", "impulse_Ns", "max_deflection_m")


def component_column(name: str) -> str:
    """Column of a component's pulse peak, e.g. `peak_motor_1_N`."""
    return "peak_" + "_".join(name.replace("-", " ").split()) + "_N"


def summarize(model: DroneStrikeModel, sol: ImpactSolution, threshold=None) -> dict:
    """Scalar outputs of one solution (traceable; SI units in the keys).

    - `peak_force_N`, `t_peak_s`, `impulse_Ns`, `max_deflection_m` (0 on a rigid target):
      from the solution's interpolant, not the output samples (see [`ImpactSolution`][]),
      so that their derivatives are those of the physics;
    - `peak_<component>_N`: the normal peak of each component's force, `f V_i sqrt(k_e m_i)`
      for a half-sine pulse, the largest contact force at an elastic-plastic body's front
      on the interpolant (0 where the crush front never reached it);
    - `time_above_threshold_s` when `threshold` [N] is given: time with `P > threshold`
      on the output grid.
    """
    out = {
        "peak_force_N": sol.peak_force,
        "t_peak_s": sol.peak_time,
        "impulse_Ns": sol.impulse,
        "max_deflection_m": sol.max_deflection,
    }
    comp = model.projectile.components
    if comp.count:
        amplitude = model.target.normal_factor() * sol.component_peak
        for i, name in enumerate(comp.names):
            out[component_column(name)] = amplitude[i]
    if threshold is not None:
        dt = jnp.diff(sol.ts)
        above = (sol.force > threshold).astype(sol.force.dtype)
        # Each interval counts by the share of its two ends above the threshold.
        out["time_above_threshold_s"] = jnp.sum(0.5 * (above[1:] + above[:-1]) * dt)
    return out
