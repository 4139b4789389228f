"""Scalar summary outputs of one impact (what sweeps tabulate and sensitivities differentiate)."""

import jax
import jax.numpy as jnp

from .._physics.model import DroneStrikeModel
from .solve import ImpactSolution, _cubic

#: Summary outputs that every case has (units in the names) -> their field of `ImpactSolution`.
OUTPUT_FIELDS = {
    "peak_force_N": "peak_force",
    "t_peak_s": "peak_time",
    "impulse_Ns": "impulse",
    "max_deflection_m": "max_deflection",
}
OUTPUTS = tuple(OUTPUT_FIELDS)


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
      on the output grid, crossings interpolated ([`time_above`][]).
    """
    out = {name: getattr(sol, field) for name, field in OUTPUT_FIELDS.items()}
    comp = model.projectile.components
    if comp.count:
        amplitude = model.target.normal_factor() * sol.component_peak
        for i, name in enumerate(comp.names):
            out[component_column(name)] = amplitude[i]
    if threshold is not None:
        out["time_above_threshold_s"] = time_above(sol.ts, sol.force, threshold)
    return out


def time_above(ts, force, threshold):
    """Time [s] with `force > threshold` [N], crossings found between the samples.

    An interval whose ends lie on either side counts by the share before or after its
    crossing, which is the root of the cubic Hermite through the interval's two samples with
    central-difference slopes (Newton from the linear guess; the last step's derivative is
    the implicit-function one). So the result and its derivative move with the crossing
    times, not by whole samples: with linear interpolation the derivative in the velocity is
    3 % off on the substitute's 1 us grid (the shifts of the two crossings nearly cancel).
    """
    a, b = force[:-1] - threshold, force[1:] - threshold
    crosses = (a > 0) != (b > 0)
    dt = jnp.diff(ts)
    slope = jnp.gradient(force, ts)
    c0, c1, c2, c3 = _cubic(a, b, dt * slope[:-1], dt * slope[1:])
    span = jnp.where(crosses, a - b, 1.0)
    theta = jax.lax.stop_gradient(jnp.clip(a / span, 0.0, 1.0))
    for i in range(4):
        value = c0 + theta * (c1 + theta * (c2 + theta * c3))
        rate = c1 + theta * (2.0 * c2 + 3.0 * theta * c3)
        rate = jnp.where(crosses & (jnp.abs(rate) > 0), rate, -span)
        theta = jnp.clip(theta - value / rate, 0.0, 1.0)
        if i < 3:
            theta = jax.lax.stop_gradient(theta)
    share = jnp.where(crosses, jnp.where(a > 0, theta, 1.0 - theta), jnp.where(a > 0, 1.0, 0.0))
    return jnp.sum(share * dt)
