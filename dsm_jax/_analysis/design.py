r"""Design study: the drone design that minimises the peak contact force at one velocity.

The design inputs are component positions and masses, the burst-load scale and the
fragmenting mass scale (names as in [`dsm_jax._analysis.inputs`][]), each in a box `[low, high]`.
The total mass `M = m_pf + sum m_i` is linear in them and is held by projection: after each
optax Adam step (in coordinates scaled to `[0, 1]` by the bounds) the design is projected
exactly onto `{M(x) = M_0} ∩ box` (or `{M(x) <= M_0} ∩ box`) by a bisection on the
multiplier of the constraint.

The peak of the grid force is a max over samples, non-smooth where the peak moves from
one pulse to another. The objective is its log-sum-exp smoothing

$$\tilde P = T \log \sum_k \exp(P_k / T) \in [\max_k P_k, \max_k P_k + T \log n],$$

with the temperature `T` a fraction (`temperature`, default 1 %) of the initial peak:
pulses within a few `T` of the peak share the gradient. Every reported peak is the true grid
maximum, and the result is the best design visited.
"""

import dataclasses
import functools

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from .._errors import ConfigError, SolveError
from .._physics.classify import classify, warn_if_invalid
from .._solver.simulate import Scenario, time_grid
from .._solver.solve import solve
from . import inputs as _inputs

#: Quantities a design may change.
DESIGN_QUANTITIES = ("position", "mass", "burst_scale", "mass_scale")
_BISECTIONS = 80


@dataclasses.dataclass(frozen=True)
class DesignResult:
    """Outcome of [`minimise_peak_force`][] (SI units).

    - `inputs`, `units`: design input names and units; `initial`, `design`: their values.
    - `initial_peak_N`, `peak_N`: true grid peak force of the initial and the best design.
    - `initial_mass_kg`, `total_mass_kg`: total projectile mass of both.
    - `history`: per step, `peak_N` (true) and `smooth_peak_N` (the objective).
    - `temperature_N`: `T` of the smooth max; `model`: the best design's model.
    - `classification`: soft/hard class and validity of the best design at the velocity (a
      [`ValidityWarning`][] says when it left the validity range, e.g. `v_ls` above `v_i`).
    """

    inputs: tuple[str, ...]
    units: tuple[str, ...]
    initial: np.ndarray
    design: np.ndarray
    initial_peak_N: float
    peak_N: float
    initial_mass_kg: float
    total_mass_kg: float
    history: dict
    temperature_N: float
    model: object
    classification: object = None

    def as_dict(self) -> dict:
        return {
            "inputs": {
                n: {"initial": float(a), "design": float(b), "unit": u}
                for n, a, b, u in zip(self.inputs, self.initial, self.design, self.units, strict=True)
            },
            "initial_peak_N": self.initial_peak_N,
            "peak_N": self.peak_N,
            "initial_mass_kg": self.initial_mass_kg,
            "total_mass_kg": self.total_mass_kg,
            "temperature_N": self.temperature_N,
        }


def _mass_weights(model, inputs) -> np.ndarray:
    """`dM/dx_j` [kg per input unit]: 1 for a component mass, `m_pf` at scale 1 for `mass_scale`."""
    unit_structure = float(model.projectile.structure.mass / model.projectile.structure.mass_scale)
    return np.asarray(
        [
            1.0 if i.quantity == "mass" else unit_structure if i.quantity == "mass_scale" else 0.0
            for i in inputs
        ]
    )


def _check_windows(model, inputs, low, high) -> None:
    """Windows stay apart over the bounds: a designed start range may not reach a neighbour."""
    comp = model.projectile.components
    start, width = np.asarray(comp.start), np.asarray(comp.end - comp.start)
    lo, hi = start.copy(), start.copy()
    moved = np.zeros(comp.count, dtype=bool)
    for inp, a, b in zip(inputs, low, high, strict=True):
        if inp.quantity == "position":
            lo[inp.index], hi[inp.index], moved[inp.index] = a, b, True
    order = np.argsort(start, kind="stable")
    for i, j in zip(order[:-1], order[1:], strict=True):
        if (moved[i] or moved[j]) and hi[i] + width[i] > lo[j] * (1 + 1e-12):
            raise ConfigError(
                f"bounds of position[{comp.names[i]}] / position[{comp.names[j]}]: the windows may overlap "
                f"({comp.names[i]!r} can reach {hi[i] + width[i]:.6g} m, {comp.names[j]!r} can start at "
                f"{lo[j]:.6g} m); keep the start ranges apart by the window width"
            )


def _project(y, w, c, inequality: bool, has_mass: bool):
    """Euclidean projection of `y` onto `{w . u = c} ∩ [0, 1]^d` (or `<= c`), `w >= 0`."""
    box = jnp.clip(y, 0.0, 1.0)
    if not has_mass:
        return box
    ratio = jnp.where(w > 0, y / jnp.where(w > 0, w, 1.0), 0.0)
    span = jnp.max(jnp.abs(ratio)) + 1.0 / jnp.min(jnp.where(w > 0, w, jnp.inf))
    lam_lo, lam_hi = -span, span  # the mass w . clip(y - lam w) falls from sum(w) to 0 over this range

    def body(_, bracket):
        lo, hi = bracket
        mid = 0.5 * (lo + hi)
        heavy = jnp.dot(w, jnp.clip(y - mid * w, 0.0, 1.0)) > c
        return jnp.where(heavy, mid, lo), jnp.where(heavy, hi, mid)

    lo, hi = jax.lax.fori_loop(0, _BISECTIONS, body, (lam_lo, lam_hi))
    projected = jnp.clip(y - 0.5 * (lo + hi) * w, 0.0, 1.0)
    if inequality:
        return jnp.where(jnp.dot(w, box) <= c, box, projected)
    return projected


@functools.cache
def _programs(inputs: tuple, inequality: bool, has_mass: bool, learning_rate: float):
    """Optimiser, jitted step, projection and peak of a design (one compile per configuration)."""
    optimiser = optax.adam(learning_rate)

    def force(u, model, velocity, low, high, ts):
        m, v = _inputs.apply(model, velocity, inputs, low + (high - low) * u)
        sol = solve(m, v, ts, uniform=True)
        ok = diffrax.is_successful(sol.result) & jnp.all(jnp.isfinite(sol.force))
        return sol.force, (ok, sol.result)

    def smooth_peak(u, model, velocity, low, high, ts, temperature):
        f, status = force(u, model, velocity, low, high, ts)
        return temperature * jax.nn.logsumexp(f / temperature), (jnp.max(f), status)

    def project(y, w, c):
        return _project(y, w, c, inequality, has_mass)

    @eqx.filter_jit
    def step(u, state, model, velocity, low, high, ts, temperature, w, c):
        (smooth, (peak, status)), grad = jax.value_and_grad(smooth_peak, has_aux=True)(
            u, model, velocity, low, high, ts, temperature
        )
        if has_mass:
            # Along the constraint's tangent only: Adam's per-coordinate scaling would
            # otherwise move two masses alike and the projection take it back, so no mass
            # would move from one component to another.
            along = jnp.dot(grad, w) / jnp.dot(w, w)
            tangent = grad - along * w
            active = (jnp.dot(w, u) >= c - 1e-9 * jnp.sum(w)) & (along < 0) if inequality else True
            grad = jnp.where(active, tangent, grad)
        # the objective in units of T: Adam is scale invariant, but its epsilon is not
        updates, state = optimiser.update(grad / temperature, state, u)
        return project(optax.apply_updates(u, updates), w, c), state, smooth, peak, status

    def peak_and_status(u, *args):
        f, status = force(u, *args)
        return jnp.max(f), status

    peak = eqx.filter_jit(peak_and_status)
    return optimiser, step, eqx.filter_jit(project), peak


def minimise_peak_force(
    scenario: Scenario,
    velocity: float,
    design_inputs,
    bounds: dict,
    *,
    total_mass: float | None = None,
    mass_constraint: str = "equal",
    steps: int = 60,
    learning_rate: float = 0.05,
    temperature: float = 0.01,
    ts=None,
) -> DesignResult:
    """Minimise the peak force at `velocity` [m/s] over `design_inputs` (projected Adam).

    **Arguments:**

    - `scenario`: the [`Scenario`][]; its values are the initial design.
    - `design_inputs`: names, e.g. `["position[motor 1]", "mass[motor 1]", "burst_scale"]`.
    - `bounds`: `{name: (low, high)}` [SI] for every design input.
    - `total_mass`: the total mass `M` [kg] to keep (default: the scenario's).
    - `mass_constraint`: `"equal"` (`M = total_mass`) or `"at_most"` (`M <= total_mass`).
    - `steps`, `learning_rate`: Adam iterations and step in the `[0, 1]`-scaled inputs.
    - `temperature`: `T` of the smooth max as a fraction of the initial peak force.
    - `ts`: output grid [s], evenly spaced (default: [`time_grid`][] at `velocity`).

    **Returns:** a [`DesignResult`][]; the initial design is the scenario's, projected onto
    the constraint if it does not meet it.

    **Raises:** `ConfigError` before any solve: an input that is not a design input,
    bounds missing, inverted or breaking the input's rule, windows that may overlap, an
    infeasible `total_mass`; `SolveError` naming the design whose solve failed.
    """
    model = scenario.model
    names = list(design_inputs)
    if not names or len(set(names)) != len(names):
        raise ConfigError(f"design_inputs = {names!r}: must name distinct inputs")
    inputs = tuple(_inputs.resolve(n, model, "design_inputs") for n in names)
    for inp in inputs:
        if inp.quantity not in DESIGN_QUANTITIES:
            raise ConfigError(
                f"design_inputs: {inp.name!r} is not a design input (use {', '.join(DESIGN_QUANTITIES)})"
            )
    if set(bounds) != set(names):
        raise ConfigError(f"bounds: keys {sorted(bounds)} must be the design inputs {sorted(names)}")
    low = np.asarray([float(bounds[n][0]) for n in names])
    high = np.asarray([float(bounds[n][1]) for n in names])
    for inp, a, b in zip(inputs, low, high, strict=True):
        if not b > a:
            raise ConfigError(f"bounds[{inp.name!r}] = ({a!r}, {b!r}): high must be > low")
        _inputs.check_values(inp, [a, b], model, field=f"bounds[{inp.name!r}]")
        if inp.quantity in ("mass", "mass_scale", "burst_scale") and not a > 0:
            raise ConfigError(f"bounds[{inp.name!r}] = ({a!r}, {b!r}): low must be > 0")
    _check_windows(model, inputs, low, high)
    if mass_constraint not in ("equal", "at_most"):
        raise ConfigError(f"mass_constraint = {mass_constraint!r}: must be 'equal' or 'at_most'")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ConfigError(f"steps = {steps!r}: must be an integer >= 1")
    if not (learning_rate > 0 and 0 < temperature < 1):
        raise ConfigError(
            f"learning_rate = {learning_rate!r}, temperature = {temperature!r}: need > 0 and in (0, 1)"
        )
    if not velocity > 0:
        raise ConfigError(f"velocity = {velocity!r}: must be > 0 m/s")

    x0 = np.asarray([_inputs.nominal(model, velocity, i) for i in inputs])
    if np.any(x0 < low) or np.any(x0 > high):
        raise ConfigError(
            f"bounds: the scenario's design {dict(zip(names, x0.tolist(), strict=True))} lies outside them"
        )
    weights = _mass_weights(model, inputs)
    mass0 = float(model.projectile.total_mass)
    target = mass0 if total_mass is None else float(total_mass)
    w = weights * (high - low)
    c = target - (mass0 - float(weights @ x0)) - float(weights @ low)  # w . u = c on the constraint
    if not np.any(w > 0) and not np.isclose(target, mass0, rtol=1e-12):
        raise ConfigError(f"total_mass = {target!r} kg: no design input changes the mass ({mass0:.6g} kg)")
    if np.any(w > 0) and not (
        c <= w.sum() * (1 + 1e-12) and (c >= 0 or mass_constraint == "at_most") and c >= -1e-12 * w.sum()
    ):
        raise ConfigError(
            f"total_mass = {target!r} kg: not reachable within the bounds ({mass_constraint}, masses fixed "
            f"outside the design: {mass0 - float(weights @ x0):.6g} kg)"
        )

    ts = time_grid(scenario, velocity) if ts is None else np.asarray(ts, dtype=float)
    dtype = model.projectile.length.dtype
    optimiser, step, project, peak_of = _programs(
        inputs, mass_constraint == "at_most", bool(np.any(w > 0)), float(learning_rate)
    )
    args = [jnp.asarray(a, dtype) for a in (velocity, low, high, ts)]
    w, c = jnp.asarray(w, dtype), jnp.asarray(c, dtype)
    u = project(jnp.asarray((x0 - low) / (high - low), dtype), w, c)
    peak0, status = peak_of(u, model, *args)
    _check_solve(status, names, low + (high - low) * np.asarray(u), velocity, scenario, "initial design")
    temp = jnp.asarray(temperature * float(peak0), dtype)
    state = optimiser.init(u)
    visited, smooth_hist, peak_hist = [], [], []
    for k in range(steps):
        visited.append(np.asarray(u))
        u, state, smooth, peak, status = step(u, state, model, *args, temp, w, c)
        _check_solve(status, names, low + (high - low) * visited[-1], velocity, scenario, f"step {k}")
        smooth_hist.append(float(smooth))
        peak_hist.append(float(peak))
    best = int(np.argmin(peak_hist))
    x_best = low + (high - low) * visited[best]
    x_init = low + (high - low) * visited[0]
    best_model, _ = _inputs.apply(model, velocity, inputs, jnp.asarray(x_best, dtype))
    init_model, _ = _inputs.apply(model, velocity, inputs, jnp.asarray(x_init, dtype))
    return DesignResult(
        inputs=tuple(names),
        units=tuple(i.unit for i in inputs),
        initial=x_init,
        design=x_best,
        initial_peak_N=peak_hist[0],
        peak_N=peak_hist[best],
        initial_mass_kg=float(init_model.projectile.total_mass),
        total_mass_kg=float(best_model.projectile.total_mass),
        history={"peak_N": np.asarray(peak_hist), "smooth_peak_N": np.asarray(smooth_hist)},
        temperature_N=float(temp),
        model=best_model,
        classification=_classified(best_model, scenario, velocity),
    )


def _check_solve(status, names, x, velocity, scenario: Scenario, when: str) -> None:
    """A `SolveError` naming the design (its inputs) whose solve failed: never a result from it."""
    ok, result = status
    if bool(ok):
        return
    values = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, np.asarray(x).tolist(), strict=True))
    reason = diffrax.RESULTS[result] if not bool(diffrax.is_successful(result)) else "non-finite force"
    raise SolveError(
        f"{scenario.name or 'scenario'}: the design study's solve failed at the {when} "
        f"(v_i = {float(velocity):.6g} m/s; {values} [SI]): {reason or 'non-finite force'}. Raise "
        "model.max_steps or narrow the bounds."
    )


def _classified(model, scenario: Scenario, velocity: float):
    """Classification of a design, with a ValidityWarning when it is outside the range."""
    result = classify(model, scenario.classification, float(velocity))
    warn_if_invalid(result)
    return result
