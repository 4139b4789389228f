r"""Local sensitivities: exact derivatives of the summary outputs and normalised elasticities.

For inputs `p_j` (names as in [`dsm_jax._analysis.inputs`][]) and summary outputs `y_k`
([`dsm_jax._solver.summary.summarize`][]) at a nominal case, the Jacobian `dy_k/dp_j` is computed
by forward-mode automatic differentiation through the solver (`jax.jacfwd`, diffrax
`ForwardMode`) and the elasticity

$$e_{kj} = \frac{p_j}{y_k} \frac{\partial y_k}{\partial p_j}$$

(the % change of `y_k` per % change of `p_j`). Along a velocity sweep the Jacobian is
`vmap`ped over the velocities.

`peak_force_N`, `t_peak_s` and `max_deflection_m` are those of the maximum on the solution's
interpolant (a Newton step on the cubic of the solver's steps), not of a grid sample: the
value's derivative is the partial one at the optimum time, the time's the implicit
function's, `dt_peak = -d(P') / P''`. Where the largest peak moves from one pulse to another
(two local maxima equally high) the peak force has a kink and `t_peak_s` a jump; there
neither has a derivative, and the one reported is that of one side. Where the peak sits on
a jump of the force (a burst-load step up) it is taken at a sample time, and the
derivative of `t_peak_s` there is 0, not that of the jump's time.

`time_above_threshold_s` has its threshold crossings found between the output samples
([`dsm_jax._solver.summary.time_above`][]): it moves with them, and its derivative is that
of the crossing times, `-(dP/dp) / (dP/dt)` at each.

An elasticity is undefined where `y_k = 0` (no deflection on a rigid target, a component
never reached) or `p_j = 0` (e.g. `c_t = 0`, `x_plas = 0`): it is NaN there, with a note in
`notes`, and the derivative stands.
"""

import dataclasses
import functools

import diffrax
import jax
import jax.numpy as jnp
import numpy as np

from .._errors import ConfigError, SolveError
from .._quantities import column_unit
from .._solver.batch import in_chunks
from .._solver.compile import filter_jit
from .._solver.simulate import Scenario, failure_reasons, time_grid
from .._solver.solve import solve
from .._solver.summary import OUTPUTS, component_column, summarize
from . import inputs as _inputs

#: Solver tolerances of the sensitivity solves: diffrax freezes the step sizes under
#: differentiation, so the derivative is that of the primal's discretisation; tight
#: tolerances make it the converged one (tests/test_gradients.py).
RTOL, ATOL, MAX_STEPS = 1e-9, 1e-12, 8192


def output_unit(name: str) -> str:
    """SI unit of a summary output, read from its name (`peak_force_N` -> `N`; `1` without a unit)."""
    return column_unit(name) or "1"


def derivative_unit(output: str, inp: _inputs.Input) -> str:
    """Unit of `d output / d input`, e.g. `N/(N/m)`."""
    return f"{output_unit(output)}/({inp.unit})"


@dataclasses.dataclass(frozen=True)
class LocalSensitivity:
    """Derivatives and elasticities of the summary outputs (SI units).

    - `velocity` [m/s]: the impact velocity, shape `()` or `(n,)` along a sweep; every
      array below then has that leading axis.
    - `inputs`, `outputs`: names; `input_units`, `output_units`: their SI units.
    - `nominal` `(..., n_in)`: input values; `values` `(..., n_out)`: output values.
    - `derivatives`, `elasticities` `(..., n_out, n_in)`: NaN where not meaningful.
    - `notes`: why, keyed by output or by `"output / input"`.
    """

    velocity: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    input_units: tuple[str, ...]
    output_units: tuple[str, ...]
    nominal: np.ndarray
    values: np.ndarray
    derivatives: np.ndarray
    elasticities: np.ndarray
    notes: dict

    def table(self) -> str:
        """The elasticities at the nominal case (or the first velocity) as a text table."""
        e = self.elasticities if self.velocity.ndim == 0 else self.elasticities[0]
        width = max(12, *(len(n) for n in self.inputs))
        lines = [f"{'elasticity':<24}" + "".join(f"{n:>{width + 1}}" for n in self.inputs)]
        for k, out in enumerate(self.outputs):
            cells = "".join(f"{'n/a' if np.isnan(x) else f'{x:+.4f}':>{width + 1}}" for x in e[k])
            lines.append(f"{out:<24}{cells}")
        return "\n".join(lines)

    def as_dict(self) -> dict:
        """JSON-ready: `elasticities`, `derivatives` (`{output: {input: value}}`), `units`, ..."""

        def nested(arr):
            return {
                out: {inp: _json(arr[..., k, j]) for j, inp in enumerate(self.inputs)}
                for k, out in enumerate(self.outputs)
            }

        return {
            "velocity_m_s": _json(self.velocity),
            "nominal": {inp: _json(self.nominal[..., j]) for j, inp in enumerate(self.inputs)},
            "values": {out: _json(self.values[..., k]) for k, out in enumerate(self.outputs)},
            "elasticities": nested(self.elasticities),
            "derivatives": nested(self.derivatives),
            "units": {
                "inputs": dict(zip(self.inputs, self.input_units, strict=True)),
                "outputs": dict(zip(self.outputs, self.output_units, strict=True)),
                "derivatives": {
                    out: {inp: f"{ou}/({iu})" for inp, iu in zip(self.inputs, self.input_units, strict=True)}
                    for out, ou in zip(self.outputs, self.output_units, strict=True)
                },
                "elasticities": "1 (% change of the output per % change of the input)",
            },
            "notes": dict(self.notes),
        }


def _json(x):
    """A float, a list of floats or None (for NaN) for JSON."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0:
        return float(arr) if np.isfinite(arr) else None
    return [_json(a) for a in arr]


@functools.cache
def _compiled(inputs: tuple, with_threshold: bool):
    """Jitted `(model, x, velocity, ts, threshold) -> (outputs, jacobian)`, vmapped over rows."""

    def outputs(x, model, velocity, ts, threshold):
        m, v = _inputs.apply(model, velocity, inputs, x)
        sol = solve(m, v, ts, uniform=True)
        y = summarize(m, sol, threshold if with_threshold else None)
        return y, (y, sol.result, jnp.all(jnp.isfinite(sol.force)))

    def one(model, x, velocity, ts, threshold):
        jac, (y, result, finite) = jax.jacfwd(outputs, has_aux=True)(x, model, velocity, ts, threshold)
        return y, jac, result, finite

    batched = jax.vmap(one, in_axes=(None, 0, 0, None, None))
    return filter_jit(batched, kept=f"sensitivity/inputs={inputs}/threshold={with_threshold}")


def _output_names(model, with_threshold: bool) -> tuple[str, ...]:
    """The summary outputs in table order: the common ones, each component's peak, the threshold's."""
    names = [*OUTPUTS, *(component_column(n) for n in model.projectile.components.names)]
    return tuple(names + ["time_above_threshold_s"] if with_threshold else names)


def _elasticity_notes(outputs, inputs, x, y, e) -> dict:
    notes = {}
    for k, out in enumerate(outputs):
        zero = y[..., k] == 0
        if np.any(zero):
            where = "" if zero.size == 1 else f" at {int(np.sum(zero))} of {zero.size} velocities"
            notes[out] = f"{out} = 0{where}: elasticities undefined there; see the derivatives"
        for j, inp in enumerate(inputs):
            bad = np.isnan(e[..., k, j]) & ~zero
            if not np.any(bad):
                continue
            where = "" if bad.size == 1 else f" at {int(np.sum(bad))} of {bad.size} velocities"
            if np.any(x[..., j] == 0):
                why = f"{inp.name} = 0{where}: relative change undefined; see the derivative"
            else:
                why = f"non-finite derivative{where} (solve failed?)"
            notes[f"{out} / {inp.name}"] = why
    return notes


def _raise_failures(scenario, inputs, x, velocities, result, finite, model) -> None:
    """A `SolveError` naming the velocities and input values whose solve (or derivative) failed."""
    failed = ~np.asarray(diffrax.is_successful(result)) | ~finite
    if not np.any(failed):
        return
    shown = []
    for i in np.flatnonzero(failed)[:5]:
        values = ", ".join(f"{inp.name} = {x[i, j]:.6g} {inp.unit}" for j, inp in enumerate(inputs))
        shown.append(f"v_i = {velocities[i]:.6g} m/s ({values})")
    more = f" and {int(failed.sum()) - 5} more" if failed.sum() > 5 else ""
    reason = "; ".join(failure_reasons(result, failed)) or "non-finite force"
    raise SolveError(
        f"{scenario.name or 'scenario'}: the sensitivity solve failed at {int(failed.sum())} of "
        f"{failed.size} velocities: {'; '.join(shown)}{more}: {reason}. No derivatives are reported; "
        f"raise model.max_steps (used: {model.max_steps}) or check the inputs."
    )


def _run(scenario: Scenario, names, velocities: np.ndarray, ts, threshold, rtol, atol, chunk):
    model = scenario.model
    names = list(names)
    if not names:
        raise ConfigError("inputs = []: name at least one input")
    if len(set(names)) != len(names):
        raise ConfigError(f"inputs = {names!r}: an input is named twice")
    inputs = tuple(_inputs.resolve(n, model, "inputs") for n in names)
    velocities = np.asarray(velocities, dtype=float)
    if velocities.ndim != 1 or velocities.size == 0 or not np.all(np.isfinite(velocities) & (velocities > 0)):
        raise ConfigError(f"velocity = {velocities!r}: must be finite and > 0 m/s")
    x = np.stack([[_inputs.nominal(model, v, inp) for inp in inputs] for v in velocities])
    for j, inp in enumerate(inputs):
        _inputs.check_values(inp, x[:, j], model)
    ts = time_grid(scenario, float(velocities.min())) if ts is None else np.asarray(ts, dtype=float)
    tuned = dataclasses.replace(
        model, adjoint="forward", rtol=rtol, atol=atol, max_steps=max(model.max_steps, MAX_STEPS)
    )
    fn = _compiled(inputs, threshold is not None)
    dtype = model.projectile.length.dtype
    jts = jnp.asarray(ts, dtype=dtype)
    thr = jnp.asarray(0.0 if threshold is None else threshold, dtype=dtype)
    xs = (x.astype(dtype), velocities.astype(dtype))
    out = in_chunks(lambda b: fn(tuned, b[0], b[1], jts, thr), xs, chunk, host=True)
    _raise_failures(scenario, inputs, x, velocities, out[2], np.asarray(out[3]), tuned)
    outputs = _output_names(model, threshold is not None)
    y = np.stack([out[0][o] for o in outputs], axis=-1)
    jac = np.stack([out[1][o] for o in outputs], axis=-2)
    with np.errstate(divide="ignore", invalid="ignore"):
        e = jac * x[:, None, :] / y[:, :, None]
    e[(y[:, :, None] == 0) | (x[:, None, :] == 0) | ~np.isfinite(e)] = np.nan
    return inputs, outputs, x, y, jac, e


def local_sensitivity(
    scenario: Scenario,
    inputs,
    velocity: float | None = None,
    *,
    ts=None,
    threshold: float | None = None,
    rtol: float = RTOL,
    atol: float = ATOL,
) -> LocalSensitivity:
    """Derivatives and elasticities of every summary output at one impact velocity.

    **Arguments:**

    - `scenario`: the [`Scenario`][]; its model values are the nominal inputs.
    - `inputs`: input names, e.g. `["velocity", "k_e", "t_f", "x_plas", "burst_scale"]`.
    - `velocity`: impact velocity [m/s] (default: the scenario's).
    - `ts`: output grid [s], evenly spaced (default: [`time_grid`][] at `velocity`).
    - `threshold`: load threshold [N] of `time_above_threshold_s` (default: not computed).
    - `rtol`, `atol`: solver tolerances of the sensitivity solves (see `RTOL`).

    **Returns:** a [`LocalSensitivity`][] with `velocity` of shape `()`.

    **Raises:** `ConfigError` (unknown input, bad value) before any solve; `SolveError`
    naming the inputs when the solve fails (never derivatives of a failed solve).
    """
    v = scenario.velocity if velocity is None else velocity
    inputs, outputs, x, y, jac, e = _run(scenario, inputs, np.asarray([v]), ts, threshold, rtol, atol, 1)
    return _result(np.asarray(float(v)), inputs, outputs, x[0], y[0], jac[0], e[0])


def velocity_sensitivity(
    scenario: Scenario,
    inputs,
    velocities,
    *,
    ts=None,
    threshold: float | None = None,
    rtol: float = RTOL,
    atol: float = ATOL,
    chunk: int = 32,
) -> LocalSensitivity:
    """[`local_sensitivity`][] along a velocity sweep: the Jacobian `vmap`ped over `velocities` [m/s].

    One grid `ts` serves all velocities (default: [`time_grid`][] at the smallest), and
    `chunk` velocities are solved per compiled call. The result's arrays have a leading
    axis of length `len(velocities)`.
    """
    velocities = np.asarray(velocities, dtype=float).reshape(-1)
    inputs, outputs, x, y, jac, e = _run(scenario, inputs, velocities, ts, threshold, rtol, atol, chunk)
    return _result(velocities, inputs, outputs, x, y, jac, e)


def nominal_and_sweep(
    scenario: Scenario,
    inputs,
    velocity: float,
    velocities,
    *,
    threshold: float | None = None,
    rtol: float = RTOL,
    atol: float = ATOL,
    chunk: int = 32,
) -> tuple[LocalSensitivity, LocalSensitivity]:
    """[`local_sensitivity`][] at `velocity` and [`velocity_sensitivity`][] along `velocities`
    [m/s] as one batch: the nominal case is one more row of the sweep, so the two share one
    compiled program and one grid ([`time_grid`][] at the smallest velocity).

    **Returns:** `(local, sweep)`, as the two functions return them.
    """
    velocities = np.asarray(velocities, dtype=float).reshape(-1)
    rows = np.concatenate([[float(velocity)], velocities])
    inputs, outputs, x, y, jac, e = _run(scenario, inputs, rows, None, threshold, rtol, atol, chunk)
    local = _result(np.asarray(rows[0]), inputs, outputs, x[0], y[0], jac[0], e[0])
    sweep = _result(velocities, inputs, outputs, x[1:], y[1:], jac[1:], e[1:])
    return local, sweep


def _result(velocity, inputs, outputs, x, y, jac, e) -> LocalSensitivity:
    return LocalSensitivity(
        velocity=velocity,
        inputs=tuple(i.name for i in inputs),
        outputs=outputs,
        input_units=tuple(i.unit for i in inputs),
        output_units=tuple(output_unit(o) for o in outputs),
        nominal=x,
        values=y,
        derivatives=jac,
        elasticities=e,
        notes=_elasticity_notes(outputs, inputs, x, y, e),
    )
