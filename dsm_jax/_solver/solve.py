"""The solution of one impact on the caller's time grid.

The solver saves its own steps (with the state's time derivatives); the output grid is
filled afterwards by cubic Hermite interpolation between steps. Saving at every output
time inside the solver's loop costs several times the integration itself.
"""

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._physics import contact
from .._physics.model import DroneStrikeModel
from .batch import curve_chunk, in_chunks
from .compile import jit
from .integrate import integrate

#: Approach velocity (share of `v_i`) under which a body meeting another has no restitution:
#: a stacked body touching the other from the start rides with it, it does not strike it.
APPROACH_FLOOR = 1e-3


class ImpactSolution(eqx.Module):
    """The force-time curve of one impact and its diagnostics (SI units).

    **Fields:**

    - `ts` [s], `force` [N]: the normal contact force on the output grid.
    - `crushed_length` [m], `relative_velocity` [m/s]: `s(t)` and `v(t)`.
    - `target_displacement` [m]: `y(t)` (zeros for a rigid target).
    - `contact_time` [s], `contact_velocity` [m/s]: `t0_i` and `V_i` of each component
      (NaN where `reached` is false: the crush front never got there in the simulated time).
      Soft impact: `t0_i` is where `s(t)` crosses the component's start (less its offset) on
      the cubic interpolant of the solver's steps; hard impact: from the integrated `tau_i`.
    - `crush_end_time` [s]: first output time with `v <= 0`, `s >= L` or the crush latch
      `z` set (`z > smoothing L / v_i`; at `smoothing = 0` the rear part can stop one
      solver rounding above `v = 0`), when the rear part stopped or was used up (NaN if
      not within `ts`).
    - `peak_force` [N], `peak_time` [s]: the force's maximum on the interpolant of the
      solver's steps, near the grid maximum (a Newton refinement; at a kink or jump the
      largest of a finer sampling), so that they and their derivatives are those of the
      peak, not of the nearest sample.
    - `impulse` [N s]: `integral of P dt` over `[ts[0], ts[-1]]`: the half-sine pulses in
      closed form, the rest integrated by the solver with the motion.
    - `max_deflection` [m]: the maximum of `y` on the interpolant, like the peak force.
    - `restitution`: coefficient of restitution of each component: implied by `k_e, t_f`
      for a half-sine pulse; for an elastic-plastic body its separation velocity over its
      approach velocity (relative to what it meets); NaN if still in contact at `ts[-1]`, or
      if it met the other body at under [`APPROACH_FLOOR`][] of `v_i` (touching it from the
      start: no impact to restitute).
    - `in_contact`: whether each elastic-plastic body is still pressed on what it meets at
      `ts[-1]` (False for half-sine pulses and bodies not reached).
    - `component_peak` [N]: each component's peak axial force: `V_i sqrt(k_e m_i)` for a
      half-sine pulse, the largest force at its front for an elastic-plastic body (on the
      target, or on the body it stacks on; on the interpolant, like the peak force); 0
      where not reached.
    - `flattening` [m]: permanent flattening of each elastic-plastic contact at `ts[-1]`
      (`h - F_env(h) / k_u`, MODEL.md 9.1); NaN for half-sine components.
    - `result`: the diffrax result code; `num_steps`: accepted solver steps.
    """

    ts: jnp.ndarray
    force: jnp.ndarray
    crushed_length: jnp.ndarray
    relative_velocity: jnp.ndarray
    target_displacement: jnp.ndarray
    contact_time: jnp.ndarray
    contact_velocity: jnp.ndarray
    reached: jnp.ndarray
    crush_end_time: jnp.ndarray
    peak_force: jnp.ndarray
    peak_time: jnp.ndarray
    impulse: jnp.ndarray
    max_deflection: jnp.ndarray
    restitution: jnp.ndarray
    in_contact: jnp.ndarray
    component_peak: jnp.ndarray
    flattening: jnp.ndarray
    result: diffrax.RESULTS
    num_steps: jnp.ndarray


def _step_index(t_steps, valid, n_saved, tq, uniform: bool):
    """Index `k` of the solver interval `[t_k, t_k+1]` holding each query time.

    On a uniform grid each step's position among the queries is arithmetic, and a count
    of steps up to each query (a cumulative sum) replaces the binary search.
    """
    if uniform:
        n = tq.shape[0]
        spacing = (tq[-1] - tq[0]) / (n - 1)
        pos = jnp.clip(jnp.ceil((t_steps - tq[0]) / spacing), 0, n).astype(jnp.int32)
        pos = jnp.where(valid, pos, n)
        # A step time within rounding of a query must count as <= it (side="right").
        pos = jnp.where((pos > 0) & (pos <= n) & (tq[jnp.clip(pos - 1, 0, n - 1)] >= t_steps), pos - 1, pos)
        count = jnp.zeros(n + 1, jnp.int32).at[pos].add(1)
        idx = jnp.cumsum(count)[:-1] - 1
    else:
        idx = jnp.searchsorted(t_steps, tq, side="right") - 1
    return jnp.clip(idx, 0, n_saved - 2)


def _cubic(y_a, y_b, hd_a, hd_b):
    """Coefficients `c0..c3` in `theta` of the cubic Hermite through `y_a`, `y_b` with slopes
    `hd_a`, `hd_b` (per unit `theta`: the interval length times dy/dt)."""
    return y_a, hd_a, 3.0 * (y_b - y_a) - 2.0 * hd_a - hd_b, 2.0 * (y_a - y_b) + hd_a + hd_b


def _hermite(t_steps, n_saved, y_steps, dy_steps, tq, uniform: bool = False):
    """Cubic Hermite interpolation of `y` at the query times `tq`.

    `t_steps` holds `n_saved` increasing step times followed by padding (`inf`). The
    padding is replaced by the last valid step (so that no `inf` meets a derivative). Each
    query gathers the values and slopes at its interval's two ends and forms the cubic
    itself: gathering one packed row of precomputed coefficients per query instead costs
    twice as much (the wide gathered rows are written out in full, in a batch 14 values a
    query).
    """
    valid = jnp.arange(t_steps.shape[0]) < n_saved
    last = n_saved - 1
    t = jnp.where(valid, t_steps, t_steps[last])
    y = jnp.where(valid[:, None], y_steps, y_steps[last])
    d = jnp.where(valid[:, None], dy_steps, 0.0)
    i = _step_index(t_steps, valid, n_saved, tq, uniform)
    t_a, t_b = t[i], t[i + 1]
    h = (t_b - t_a)[:, None]
    theta = jnp.clip((tq[:, None] - t_a[:, None]) / h, 0.0, 1.0)
    c0, c1, c2, c3 = _cubic(y[i], y[i + 1], h * d[i], h * d[i + 1])
    return c0 + theta * (c1 + theta * (c2 + theta * c3))


def _crossing_times(t_steps, n_saved, s_steps, ds_steps, thresholds):
    """First time `s(t)` reaches each threshold, on the cubic Hermite interpolant of the steps.

    Returns the (scaled) times and whether each threshold was reached by the last step.
    Newton's method on the interval's cubic; the last update is written so that its
    derivative is the implicit-function one, `dt0 = -(ds at fixed t - d threshold) / (ds/dt)`.
    """
    valid = jnp.arange(t_steps.shape[0]) < n_saved
    above = valid[None, :] & (s_steps[None, :] >= thresholds[:, None])
    reached = jnp.any(above, axis=1)
    last = n_saved - 1
    j = jnp.where(reached, jnp.argmax(above, axis=1), last)
    a, b = jnp.maximum(j - 1, 0), jnp.maximum(j, 1)
    t_a, t_b = t_steps[a], jnp.where(valid[b], t_steps[b], t_steps[a] + 1.0)
    h = t_b - t_a
    s_a, s_b = s_steps[a], s_steps[b]
    c0, c1, c2, c3 = _cubic(s_a, s_b, h * ds_steps[a], h * ds_steps[b])

    def cubic(theta):
        return c0 + theta * (c1 + theta * (c2 + theta * c3))

    def slope(theta):
        return c1 + theta * (2.0 * c2 + 3.0 * theta * c3)

    def safe(x):
        return jnp.where(jnp.abs(x) > 1e-30, x, 1e-30)

    theta = jax.lax.stop_gradient(jnp.clip((thresholds - s_a) / safe(s_b - s_a), 0.0, 1.0))
    for _ in range(4):
        theta = jnp.clip(theta - (cubic(theta) - thresholds) / safe(slope(theta)), 0.0, 1.0)
        theta = jax.lax.stop_gradient(theta)
    theta = theta - (cubic(theta) - thresholds) / jax.lax.stop_gradient(safe(slope(theta)))
    t0 = jnp.where(j == 0, t_steps[0], t_a + theta * h)
    return t0, reached


#: Sub-samples per output interval searched for a maximum, and Newton iterations after it.
_SUBSAMPLES = 8
_NEWTON = 3


def _local_max(g, ts, i):
    """The maximum of `g(t)` on `[ts[i-1], ts[i+1]]` and its time (`g`: times -> values).

    `ts[i]` is the grid maximum. The interval is sampled `2 * _SUBSAMPLES` times finer,
    then Newton's method on `g'` (derivatives by `jvp` in `t`) refines the best sample
    within its two neighbours. An interior maximum (`g'' < 0`, Newton inside the bracket)
    is differentiated as one: the value at the fixed optimum time (its derivative is the
    partial one, `g' = 0`), the time by the implicit function, `dt* = -d(g') / g''`. Where
    the maximum sits at a kink or jump (a pulse start, a burst-load step, `t = 0`), the
    best sample is taken, at a fixed time.

    The search carries no derivatives, and `g` appears in the program three times (the
    samples, the loop's second order, the optimum's first order): each copy costs compile
    time, and no transformation of the solve (`jvp`, `grad`) differentiates the search.
    """
    n = ts.shape[0]
    lo, hi = ts[jnp.maximum(i - 1, 0)], ts[jnp.minimum(i + 1, n - 1)]
    m = 2 * _SUBSAMPLES
    grid = jax.lax.stop_gradient(lo + (hi - lo) * jnp.linspace(0.0, 1.0, m + 1, dtype=ts.dtype))

    def held(fn, *example):
        """`fn` with what it closes over held constant (no derivatives flow through it)."""
        converted, consts = jax.closure_convert(fn, *example)
        consts = jax.lax.stop_gradient(consts)
        return lambda *args: converted(*args, *consts)

    def one(t):
        return g(t[None])[0]

    search = held(one, grid[0])
    values = held(g, grid)(grid)
    j = jnp.argmax(values)
    a, b = grid[jnp.maximum(j - 1, 0)], grid[jnp.minimum(j + 1, m)]

    def at(t):
        """`g`, `g'` and `g''` at `t` (nested `jvp`s: one trace for all three)."""

        def first(t):
            return jax.jvp(search, (t,), (jnp.ones_like(t),))

        (value, g1), (_, g2) = jax.jvp(first, (t,), (jnp.ones_like(t),))
        return value, g1, g2

    def newton(_, carry):  # a loop, not unrolled: the second-order `at` is traced once
        t, _, g1, g2 = carry
        t = jnp.clip(t - g1 / jnp.where(g2 < 0, g2, -jnp.inf), a, b)
        return (t, *at(t))

    # The first pass only evaluates at the best sample (g' = 0, g'' = -1: no move).
    start = jax.lax.stop_gradient(grid[j])
    init = (start, values[j], jnp.zeros_like(start), -jnp.ones_like(start))
    t, g_t, g1, g2 = jax.lax.fori_loop(0, _NEWTON + 1, newton, init)
    interior = (g2 < 0) & (t > a) & (t < b) & (jnp.abs(g1) * (b - a) <= 1e-6 * jnp.abs(values[j]) + 1e-300)
    interior = interior & (g_t >= values[j])
    t_star = jnp.where(interior, t, grid[j])
    # The value and slope that carry the derivatives need first order only: the curvature
    # at the optimum is the loop's, held fixed.
    value, g1 = jax.jvp(one, (t_star,), (jnp.ones_like(t_star),))
    curvature = jnp.where(interior, g2, -1.0)
    time = jnp.where(interior, t_star - g1 / curvature, t_star)
    return value, time


def _pulse_integral(model, phase_lo, phase_hi, V):
    """Integral [N s] of each half-sine pulse between the phases `tau / t_f` given (closed form,
    0 for elastic-plastic components)."""
    comp = model.projectile.components
    amplitude = V * jnp.sqrt(comp.stiffness * comp.mass)
    lo, hi = jnp.clip(phase_lo, 0.0, 1.0), jnp.clip(phase_hi, 0.0, 1.0)
    area = amplitude * comp.duration / jnp.pi * (jnp.cos(jnp.pi * lo) - jnp.cos(jnp.pi * hi))
    return jnp.where(comp.half_sine, area, 0.0)


def _impulse(model, states, ts, t0, V):
    """`integral of P dt` over `[ts[0], ts[-1]]` [N s], from the solution itself.

    The half-sine pulses by their closed form (soft impact: in `t - t0_i`; hard impact: in
    the integrated `tau_i`, `V_i` being fixed once in contact); the rest of the force (crush
    load, elastic-plastic bodies) is the state `J`, integrated by the solver along the steps
    that resolve its switches, so it moves smoothly with the inputs, unlike a sum over output
    samples. Both are axial; the normal factor `f` makes them normal. `states` are the
    physical states at `ts[0]` and `ts[-1]` (read from the steps, not from the whole grid).
    """
    j = model.impulse_index
    rest = states[-1, j] - states[0, j]
    duration = model.projectile.components.duration
    if model.hard:
        tau = states[jnp.asarray([0, -1])][:, j + 1 : j + 1 + model.n_components]
        phases = tau[0] / duration, tau[1] / duration
    else:
        phases = (ts[0] - t0) / duration, (ts[-1] - t0) / duration
    return model.target.normal_factor() * (rest + jnp.sum(_pulse_integral(model, *phases, V)))


def solve(model: DroneStrikeModel, velocity, ts, *, uniform: bool = False) -> ImpactSolution:
    """Solve one impact: pure, differentiable, `jit`- and `vmap`-able.

    **Arguments:**

    - `model`: the [`DroneStrikeModel`][].
    - `velocity`: impact velocity `v_i` [m/s], a scalar.
    - `ts`: output times [s], strictly increasing, `ts[0] >= 0`.
    - `uniform`: promise that `ts` is evenly spaced (as from `linspace`), which makes the
      output interpolation several times cheaper; [`simulate`][dsm_jax.simulate] checks and sets it.

    **Returns:** an [`ImpactSolution`][]. Failures are reported in `result` (and as
    non-finite values), not raised: use [`simulate`][dsm_jax.simulate] for checked results.
    With `model.solver = "quadrature"` the crush is integrated in `s` instead
    (`_solver/quadrature.py`).
    """
    if model.solver == "quadrature":
        from .quadrature import solve_quadrature  # it builds on this module's interpolation

        return solve_quadrature(model, velocity, ts, uniform=uniform)
    dtype = model.projectile.length.dtype
    velocity = jnp.asarray(velocity, dtype=dtype)
    ts = jnp.asarray(ts, dtype=dtype)
    scale, time = model.scales(velocity)
    x0 = model.initial_state(velocity) / scale
    t1 = ts[-1] / time

    k = 5 if model.hard else 3
    n_interp = x0.shape[0] if model.hard else model.n_interpolated
    steps = integrate(model, x0, (velocity, scale, time), t1, n_interp)
    t_steps, n_saved = steps.ts, steps.count
    x_steps, dx_steps = steps.xs[:, :n_interp], steps.rates
    x_end = steps.xs[n_saved - 1] * scale

    n, b = model.n_components, model.n_bodies
    if model.hard:
        tau_end, V_end = x_end[k + 3 * b + 1 : k + 3 * b + 1 + n], x_end[k + 3 * b + 1 + n :]
        reached = tau_end > 0
        t0 = ts[-1] - tau_end
    else:
        V_end = x_end[k + 3 * b + 1 :]
        thresholds = model.contact_thresholds() / model.projectile.length
        t0, reached = _crossing_times(t_steps, n_saved, x_steps[:, 0], dx_steps[:, 0], thresholds)
        for m, i in enumerate(model.projectile.components.elastic_plastic):
            # A body is hit where its overlap p (the gap before contact, negated) reaches 0.
            t0_i, reached_i = _crossing_times(
                t_steps, n_saved, x_steps[:, k + m], dx_steps[:, k + m], jnp.zeros((1,), dtype)
            )
            t0, reached = t0.at[i].set(t0_i[0]), reached.at[i].set(reached_i[0])
        t0 = t0 * time

    tq = ts / time
    states = _hermite(t_steps, n_saved, x_steps, dx_steps, tq, uniform) * scale[:n_interp]
    p, r, d = (states[:, k + j * b : k + (j + 1) * b] for j in range(3))

    def states_at(t):
        """Physical states at the physical times `t`, on the interpolant of the steps."""
        return _hermite(t_steps, n_saved, x_steps, dx_steps, t / time) * scale[:n_interp]

    if model.hard:

        def force_at(t):
            return jax.vmap(model.force, in_axes=(0, None))(states_at(t), velocity)

        force = jax.vmap(model.force, in_axes=(0, None))(states, velocity)
        s, v, z = states[:, 0], states[:, 1] - model.target.normal_factor() * states[:, 3], states[:, 4]
        y = states[:, 2]
    else:

        def force_at(t):
            x = states_at(t)
            pp, dd = x[:, k : k + b], x[:, k + 2 * b : k + 3 * b]
            return jax.vmap(model.soft_force, in_axes=(0, 0, 0, 0, 0, 0, None, None, None))(
                x[:, 0], x[:, 1], x[:, 2], pp, dd, t, t0, V_end, velocity
            )

        s, v, z = states[:, 0], states[:, 1], states[:, 2]
        force = jax.vmap(model.soft_force, in_axes=(0, 0, 0, 0, 0, 0, None, None, None))(
            s, v, z, p, d, ts, t0, V_end, velocity
        )
        y = jnp.zeros_like(ts)
    # The crush has ended where the rear part stopped or was used up, or where the latch z
    # (time since the end) has saturated: at smoothing 0 the rear part can stop at v = +1e-9
    # m/s, one solver rounding above 0, with the latch already set (z > 0).
    latched = z > model.smoothing * model.projectile.length / velocity
    ended = (v <= 0) | (s >= model.projectile.length) | latched
    crush_end = jnp.where(jnp.any(ended), ts[jnp.argmax(ended)], jnp.nan)
    peak_force, peak_time = _local_max(force_at, ts, jnp.argmax(force))
    if model.hard:
        max_deflection = _local_max(lambda t: states_at(t)[:, 2], ts, jnp.argmax(y))[0]
    else:
        max_deflection = jnp.max(y)
    impulse = _impulse(model, states_at(ts[jnp.asarray([0, -1])]), ts, t0, V_end)
    peak, restitution, in_contact, flattening = _component_diagnostics(
        model, reached, V_end, x_end, p, d, t_steps, n_saved, x_steps, dx_steps, t0 / time, scale
    )
    if b:
        # Each body's peak force on the interpolant, around its largest force on the grid.
        comp_idx = model.projectile.components.elastic_plastic
        forces = jax.vmap(model.body_forces)(p, d)
        for m, i in enumerate(comp_idx):

            def body_force(t, m=m):
                x = states_at(t)
                return jax.vmap(model.body_forces)(x[:, k : k + b], x[:, k + 2 * b : k + 3 * b])[:, m]

            value = _local_max(body_force, ts, jnp.argmax(forces[:, m]))[0]
            peak = peak.at[i].set(jnp.where(reached[i], value, 0.0))
    return ImpactSolution(
        ts=ts,
        force=force,
        crushed_length=s,
        relative_velocity=v,
        target_displacement=y,
        contact_time=jnp.where(reached, t0, jnp.nan),
        contact_velocity=jnp.where(reached, V_end, jnp.nan),
        reached=reached,
        crush_end_time=crush_end,
        peak_force=peak_force,
        peak_time=peak_time,
        impulse=impulse,
        max_deflection=max_deflection,
        restitution=restitution,
        in_contact=in_contact,
        component_peak=peak,
        flattening=flattening,
        result=steps.result,
        num_steps=n_saved - 1,
    )


def _component_diagnostics(model, reached, V, x_end, p, d, t_steps, n_saved, x_steps, dx_steps, t0, scale):
    """Per-component peak force [N], restitution, contact at the end and flattening [m]
    (see [`ImpactSolution`][]).

    `p`, `d` are the bodies' states on the output grid, `x_end` the physical end state and
    `t0` the scaled contact times.
    """
    comp = model.projectile.components
    V_hit = jnp.where(reached, V, 0.0)
    peak = jnp.where(comp.half_sine, V_hit * jnp.sqrt(comp.stiffness * comp.mass), 0.0)
    restitution = jnp.where(comp.half_sine, comp.restitution(), jnp.nan)
    flattening = jnp.full((comp.count,), jnp.nan, dtype=V.dtype)
    in_contact = jnp.zeros((comp.count,), dtype=bool)
    if not model.n_bodies:
        return peak, restitution, in_contact, flattening
    k, b = (5 if model.hard else 3), model.n_bodies
    idx = jnp.asarray(comp.elastic_plastic, dtype=int)
    p_end, r_end, d_end = (x_end[k + j * b : k + (j + 1) * b] for j in range(3))
    laws = model.body_laws()
    forces = jax.vmap(model.body_forces)(p, d)
    peak = peak.at[idx].set(jnp.where(reached[idx], jnp.max(forces, axis=0), 0.0))
    flattening = flattening.at[idx].set(contact.flattening(p_end + d_end, *laws))
    # Approach and separation velocities relative to what each body meets.
    base_r_end = jnp.zeros_like(r_end)
    base_r_hit = jnp.zeros_like(r_end)
    pos = {c: m for m, c in enumerate(comp.elastic_plastic)}
    for j, i in model._stacked():
        r_i = _hermite(t_steps, n_saved, x_steps, dx_steps, t0[j : j + 1])[0, k + b + pos[i]]
        base_r_hit = base_r_hit.at[pos[j]].set(r_i * scale[k + b + pos[i]])
        base_r_end = base_r_end.at[pos[j]].set(r_end[pos[i]])
    separated = (contact.force(p_end, p_end + d_end, *laws) <= 0) & (r_end - base_r_end < 0) & reached[idx]
    approach = jnp.where(reached[idx], V[idx] - base_r_hit, 1.0)
    met = approach > APPROACH_FLOOR * scale[1]  # scale[1]: v_i
    e = jnp.where(separated & met, -(r_end - base_r_end) / jnp.where(met, approach, 1.0), jnp.nan)
    in_contact = in_contact.at[idx].set(reached[idx] & ~separated)
    return peak, restitution.at[idx].set(e), in_contact, flattening


def still_running(model: DroneStrikeModel, sol: ImpactSolution):
    """Whether the impact is still going on at `ts[-1]` (traceable, one solution): the crush
    has not ended, a half-sine pulse ends later, or an elastic-plastic body is still in contact."""
    comp = model.projectile.components
    ends = jnp.where(comp.half_sine, sol.contact_time + comp.duration, -jnp.inf)
    late = jnp.nan_to_num(ends, nan=-jnp.inf) > sol.ts[-1]
    return jnp.isnan(sol.crush_end_time) | jnp.any(late | sol.in_contact)


def is_uniform(ts: np.ndarray) -> bool:
    """Whether the grid is evenly spaced to rounding."""
    steps = np.diff(ts)
    return bool(np.all(np.abs(steps - steps.mean()) <= 1e-9 * steps.mean()))


def force_solver(model: DroneStrikeModel, ts, *, uniform: bool | None = None, chunk: int | None = None):
    """A compiled `velocity -> force` function for repeated solves of one model.

    The model and the grid are compiled in as constants, so XLA folds everything that does
    not depend on the velocity out of the solver's loop, and a call goes straight to
    `jax.jit`'s dispatch. Build a new solver for another model (or use [`solve`][], which
    takes the model as an argument, for gradients and sweeps over model inputs).
    `velocity` [m/s] is a scalar or an array of shape `(n,)` (`vmap`ped in chunks of
    `chunk` curves; by default, on a CPU, 64 with Dopri5 and 128 with the quadrature, which
    keep the working arrays in cache, and 1,024 on an accelerator); the result is the force
    [N] on `ts` (for an array of velocities a NumPy array `(n, len(ts))`: the chunks are
    joined on the host, which on a CPU costs a fifth of what joining them as a JAX array
    does), NaN where a solve failed: use [`simulate`][dsm_jax.simulate] for checked results.
    """
    ts = jnp.asarray(ts, dtype=model.projectile.length.dtype)
    if uniform is None:
        uniform = is_uniform(np.asarray(ts))
    chunk = curve_chunk(model) if chunk is None else chunk

    def one(velocity):
        sol = solve(model, velocity, ts, uniform=uniform)
        ok = diffrax.is_successful(sol.result) & jnp.all(jnp.isfinite(sol.force))
        return jnp.where(ok, sol.force, jnp.nan)

    single = jit(one)
    batch = jit(jax.vmap(one))

    def run(velocity):
        if np.ndim(velocity) == 1:
            return in_chunks(batch, jnp.asarray(velocity, dtype=ts.dtype), chunk, host=True)
        # One curve: straight to the compiled solve (`solve` casts inside it); a cast out
        # here would be a dispatch of its own, a fifth of the time of the solve.
        return single(velocity)

    return run
