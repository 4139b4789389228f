"""Model against a reference curve: the model on the curve's own grid, the same filter, metrics."""

import functools

import diffrax
import jax.numpy as jnp
import numpy as np

from .._curves.curve import ReferenceCurve
from .._errors import ConfigError, SolveError
from .._io.calibration_study import check_filter
from .._solver.compile import filter_jit
from .._solver.solve import solve


def jax_filter(spec: str, dt: float):
    """The differentiable filter named by `spec` (`"cfc1000"`, `"butterworth:1000"`, `"none"`)."""
    spec = check_filter(spec, "filter")
    if spec == "none":
        return lambda force: force
    from .._curves.filters import butterworth_filter_jax, cfc_filter_jax

    if spec.startswith("cfc"):
        return lambda force: cfc_filter_jax(force, dt, float(spec[3:]))
    return lambda force: butterworth_filter_jax(force, dt, float(spec.split(":", 1)[1]))


def model_force(model, velocity, t, shift=0.0):
    """Model force [N] at times `t` [s] with first contact at `t = shift` (0 before it).

    Pure and differentiable (also in `shift`); NaN where the solve failed.
    """
    tq = t - shift
    sol = solve(model, velocity, jnp.maximum(tq, 0.0))
    ok = diffrax.is_successful(sol.result) & jnp.all(jnp.isfinite(sol.force))
    return jnp.where(ok, jnp.where(tq >= 0, sol.force, 0.0), jnp.nan)


@functools.cache
def _compiled_model_force():
    """[`model_force`][] as one compiled program (run op by op, a solve takes tens of seconds)."""
    return filter_jit(model_force, kept="compare/model_force")


def compare(scenario, curve: ReferenceCurve, velocity=None, filter="none", data_filtered=False, shift=0.0):
    """Compare the scenario's prediction with `curve` on the curve's own time grid.

    **Arguments:**

    - `scenario`: a [`Scenario`][]; `velocity` [m/s] defaults to the curve's `meta["velocity"]`,
      then to the scenario's.
    - `curve`: a [`ReferenceCurve`][] (uniform sampling when a filter is used).
    - `filter`: filter applied to the model and (unless `data_filtered`) to the data.
    - `shift` [s]: time of first contact on the curve's time axis.

    **Returns:** `(metrics, model_force, data_curve)`: `metrics` has `r2`, `impulse_error`,
    `impulse_model_Ns`, `impulse_data_Ns` and `peaks` (see [`compare_curves`][]).
    """
    from .._curves.metrics import compare_curves
    from .._curves.preprocess import filter_curve

    velocity = velocity or curve.meta.get("velocity") or scenario.velocity
    if not velocity > 0:
        raise ConfigError(f"velocity = {velocity!r}: must be > 0 m/s")
    spec = check_filter(filter, "filter")
    data = curve
    if spec != "none" and not data_filtered:
        data = filter_curve(curve, spec)
    dtype = scenario.model.projectile.length.dtype
    t, v, shift = (jnp.asarray(x, dtype=dtype) for x in (data.t, float(velocity), shift))
    force = _compiled_model_force()(scenario.model, v, t, shift)
    force = np.asarray(jax_filter(spec, data.dt)(force))
    if not np.all(np.isfinite(force)):
        raise SolveError(f"{scenario.name}: the solve failed at v_i = {velocity:.6g} m/s")
    return compare_curves(data.t, force, data), force, data
