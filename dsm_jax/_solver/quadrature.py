"""A soft impact as quadratures in the crushed length `s` (MODEL.md section 8).

On a rigid target the half-sine pulses do not act on the motion, which is then
`d(v^2)/ds = -2 P_c(s) / m(s)` and `dt/ds = 1 / v`. Every jump of the right-hand side sits at
a known `s` (the structure's piece bounds and each component's contact threshold
`a_i - dplas_i`), so these become nodes of a fixed grid in `s`: the mass steps need no
smoothing, and the solve is a fixed, loop-free sequence of array operations, the same for
every velocity. On each grid interval, `v^2` is the Gauss-Legendre collocation polynomial of
its slope, and `t` and the impulse `J = integral (P_c + mu v^2) dt` are its quadratures.
Where the rear part stops (`v^2` reaches 0 inside an interval), the stop `s*` is the root of
that polynomial, and `dt/ds` has an integrable `1 / sqrt(s* - s)` singularity: `t` and `J`
are then integrated in `u = sqrt(s* - s)`, in which their integrands are smooth.

The output grid is filled by quintic Hermite interpolation of `s(t)` between the nodes (`v`
and `dv/dt` there); the contact times and velocities are the nodes' `t` and `v` at the
thresholds. What still needs smoothing lives in time: the end of the crush (`smooth_step`
over `smoothing L / v_i` around it). The pulses are closed-form functions of `t - t0_i`.

All quantities are scaled as in the ODE solver: lengths by `L`, velocities by `v_i`, times by
`L / v_i`.
"""

from typing import NamedTuple

import diffrax
import jax
import jax.numpy as jnp
import numpy as np

from .._physics.model import DroneStrikeModel
from .._physics.smooth import smooth_step
from .solve import ImpactSolution, _local_max, _pulse_integral, _step_index

#: Evenly spaced nodes in `s` over `[0, L]`, merged with the structure's piece bounds, the
#: contact thresholds and the graded nodes below.
NODES = 96
#: Nodes at `L (1 - 2^-k)`, `k = 1..GRADED`: where the rigid mass runs out at `s = L`, `1 / m(s)`
#: grows like `1 / (L - s)` (down to the mass floor), which no polynomial on an even grid
#: follows; on intervals halving towards `L` it is smooth again.
GRADED = 20

#: Gauss-Legendre points per interval (collocation of order 10); the weights and points on [0, 1].
POINTS = 5
_C, _B = (x / 2.0 for x in np.polynomial.legendre.leggauss(POINTS))
_C = _C + 0.5


def _lagrange():
    """Coefficients in `theta` (lowest first) of the Lagrange basis `l_j` on the points `_C`
    and of their integrals `L_j(theta) = integral_0^theta l_j`."""
    basis, integrals = [], []
    for j in range(POINTS):
        others = [c for k, c in enumerate(_C) if k != j]
        l_j = np.polynomial.Polynomial.fromroots(others) / np.prod([_C[j] - c for c in others])
        basis.append(l_j.coef)
        integrals.append(l_j.integ().coef)
    return np.array(basis), np.array(integrals)


_LB, _L = _lagrange()


def _horner(theta, coef):
    """The polynomial with coefficients `coef[..., n]` (lowest first) at `theta`."""
    value = coef[..., -1]
    for n in range(coef.shape[-1] - 2, -1, -1):
        value = coef[..., n] + theta * value
    return value


def _root(x):
    """`sqrt(max(x, 0))` with a finite derivative at and below 0 (where it is not used)."""
    return jnp.where(x > 0, jnp.sqrt(jnp.where(x > 0, x, 1.0)), 0.0)


def _basis(theta, samples):
    """The polynomial through `samples` (`(..., POINTS)`, at `_C`) at `theta`."""
    return _horner(theta, samples @ jnp.asarray(_LB, samples.dtype))


def _partial(theta, samples):
    """`integral_0^theta p` of the polynomial `p` through `samples` (`(..., POINTS)`) at `_C`."""
    return _horner(theta, samples @ jnp.asarray(_L, samples.dtype))


def _loads(model: DroneStrikeModel, s, velocity):
    """Scaled `-2 P_c / m`, `P_c` and `mu` at the scaled crushed lengths `s` (sharp contacts)."""
    proj = model.projectile
    st, length = proj.structure, proj.length
    x = s * length
    hit = (model.contact_thresholds() < x[..., None]).astype(x.dtype)
    burst, mu = st.burst_load(x), st.mass_per_length(x)
    if model.relative_velocity == "variable":
        slope = -2.0 * burst * length / (model._rigid_mass(x, hit) * velocity**2)
    else:
        slope = jnp.zeros_like(x)
    force = proj.total_mass * velocity**2 / length  # the scale of P_c and mu v^2
    return slope, burst / force, mu * length / proj.total_mass


def _stop(w_a, h, slope):
    """Fraction `theta*` of the interval where `v^2 = w_a + h integral_0^theta p` reaches 0.

    Newton's method from the linear guess; the last update is written so that its derivative
    is the implicit-function one.
    """

    def value(theta):
        return w_a + h * _partial(theta, slope)

    def rate(theta):
        return h * _basis(theta, slope)

    def safe(x):
        return jnp.where(jnp.abs(x) > 1e-30, x, -1e-30)

    theta = jax.lax.stop_gradient(jnp.clip(w_a / safe(w_a - value(1.0)), 0.0, 1.0))
    for _ in range(6):
        theta = jax.lax.stop_gradient(jnp.clip(theta - value(theta) / safe(rate(theta)), 0.0, 1.0))
    return theta - value(theta) / jax.lax.stop_gradient(safe(rate(theta)))


class _Crush(NamedTuple):
    """The crush on the node grid (scaled): `s`, `t`, `v`, `J` at each node; `count` nodes hold
    it (the last is its end: the stop or `L`); per node interval the acceleration `dv/dt` at
    its two ends (one-sided: it jumps at the structure's bounds and the contacts); per grid
    interval its start `a`, length `h` and the `J` integrand at its Gauss points (in `s`, or
    in `u` where the rear part `stopped`); the interval `k` holding the stop (the number of
    intervals if none) and the stop `s*` (1 if none)."""

    s: jnp.ndarray
    t: jnp.ndarray
    v: jnp.ndarray
    acceleration: jnp.ndarray
    j: jnp.ndarray
    count: jnp.ndarray
    a: jnp.ndarray
    h: jnp.ndarray
    j_samples: jnp.ndarray
    k: jnp.ndarray
    stopped: jnp.ndarray
    s_stop: jnp.ndarray


def _crush(model: DroneStrikeModel, velocity) -> _Crush:
    """Integrate the crush over the node grid (see the module's text)."""
    proj = model.projectile
    st, length = proj.structure, proj.length
    dtype = length.dtype
    bounds = jnp.concatenate(
        [
            st.lo,
            st.hi,
            model.contact_thresholds(),
            jnp.linspace(0.0, 1.0, NODES, dtype=dtype) * length,
            (1.0 - 0.5 ** jnp.arange(1, GRADED + 1, dtype=dtype)) * length,
        ]
    )
    s = jnp.sort(jnp.clip(bounds / length, 0.0, 1.0))
    a, h = s[:-1], s[1:] - s[:-1]
    c, b = jnp.asarray(_C, dtype), jnp.asarray(_B, dtype)
    slope, burst, mu = _loads(model, a[:, None] + h[:, None] * c, velocity)
    w = 1.0 + jnp.concatenate([jnp.zeros((1,), dtype), jnp.cumsum(h * (slope @ b))])
    stops = w[1:] <= 0.0
    stopped = jnp.any(stops)
    k = jnp.where(stopped, jnp.argmax(stops), a.shape[0])
    i = jnp.minimum(k, a.shape[0] - 1)
    theta_stop = _stop(w[i], h[i], slope[i])
    s_stop = jnp.where(stopped, a[i] + h[i] * theta_stop, 1.0)
    # t and J in u = sqrt(s* - s) where the rear part stops (dt/ds ~ 1/u there; in u the
    # integrands are smooth), in s otherwise; on each interval at the Gauss-Legendre points.
    index = jnp.arange(a.shape[0])
    u_a = _root(s_stop - a)
    u_b = jnp.where(index >= k, 0.0, _root(s_stop - a - h))
    span = jnp.where(stopped, u_a - u_b, h)
    u = u_b[:, None] + (u_a - u_b)[:, None] * c
    points = jnp.where(stopped, s_stop - u**2, a[:, None] + h[:, None] * c)
    jacobian = jnp.where(stopped, 2.0 * u, 1.0)
    theta = jnp.where(h[:, None] > 0, (points - a[:, None]) / jnp.where(h > 0, h, 1.0)[:, None], 0.0)
    if_stopped = _loads(model, points, velocity)[1:]
    burst, mu = (jnp.where(stopped, x, y) for x, y in zip(if_stopped, (burst, mu), strict=True))
    w_points = w[:-1, None] + h[:, None] * _horner(theta, (slope @ jnp.asarray(_L, dtype))[:, None, :])
    moving = (index <= k)[:, None]
    root = jnp.where(moving, jnp.sqrt(jnp.where(moving & (w_points > 0), w_points, 1.0)), 1.0)
    t_samples = jnp.where(moving, jacobian / root, 0.0)
    j_samples = jnp.where(moving, jacobian * (burst / root + mu * root), 0.0)
    dt, dj = span * (t_samples @ b), span * (j_samples @ b)
    zero = jnp.zeros((1,), dtype)
    after = jnp.arange(s.shape[0]) > k
    # dv/dt = (1/2) d(v^2)/ds, from each interval's slope polynomial at its ends.
    end = jnp.where(index == k, theta_stop, 1.0)
    acceleration = 0.5 * jnp.stack([_basis(jnp.zeros_like(end), slope), _basis(end, slope)], axis=1)
    return _Crush(
        s=jnp.where(after, s_stop, s),
        t=jnp.concatenate([zero, jnp.cumsum(dt)]),
        v=_root(jnp.where(after, 0.0, w)),
        acceleration=jnp.where((index > k)[:, None], 0.0, acceleration),
        j=jnp.concatenate([zero, jnp.cumsum(dj)]),
        count=jnp.minimum(k + 2, s.shape[0]),
        a=a,
        h=h,
        j_samples=j_samples,
        k=k,
        stopped=stopped,
        s_stop=s_stop,
    )


def _quintic(y0, y1, d0, d1, e0, e1):
    """Coefficients in `theta` of the quintic on `[0, 1]` with values `y`, first derivatives
    `d` and second derivatives `e` at its ends."""
    return (
        y0,
        d0,
        0.5 * e0,
        10.0 * (y1 - y0) - 6.0 * d0 - 4.0 * d1 - 1.5 * e0 + 0.5 * e1,
        15.0 * (y0 - y1) + 8.0 * d0 + 7.0 * d1 + 1.5 * e0 - e1,
        6.0 * (y1 - y0) - 3.0 * (d0 + d1) - 0.5 * (e0 - e1),
    )


def _interpolate(crush: _Crush, tq, uniform: bool):
    """`s`, `v = ds/dt` and the node interval at the scaled times `tq`: the quintic Hermite
    between nodes (`s`, `v`, `dv/dt` at both ends), frozen at the crush's end after it."""
    n, count = crush.t.shape[0], crush.count
    valid = jnp.arange(n) < count
    last = count - 1
    t = jnp.where(valid, crush.t, crush.t[last])
    h = t[1:] - t[:-1]
    inverse = jnp.where(h > 0, 1.0 / jnp.where(h > 0, h, 1.0), 0.0)
    y0, y1 = crush.s[:-1], crush.s[1:]
    d0, d1 = h * crush.v[:-1], h * crush.v[1:]
    e0, e1 = h**2 * crush.acceleration[:, 0], h**2 * crush.acceleration[:, 1]
    coef = _quintic(y0, y1, d0, d1, e0, e1)
    i = _step_index(jnp.where(valid, crush.t, jnp.inf), valid, count, tq, uniform)
    c = [x[i] for x in coef]
    scale = inverse[i]
    theta = jnp.clip((tq - t[i]) * scale, 0.0, 1.0)
    position = c[0] + theta * (c[1] + theta * (c[2] + theta * (c[3] + theta * (c[4] + theta * c[5]))))
    rate = c[1] + theta * (2.0 * c[2] + theta * (3.0 * c[3] + theta * (4.0 * c[4] + theta * 5.0 * c[5])))
    rate = jnp.where((scale > 0) & (tq < crush.t[last]), rate * scale, crush.v[last])
    return position, rate, i


#: Most output intervals per interval of the coarse grid of `_on_uniform_grid`.
REFINEMENT = 8


def _refinement(n: int) -> int:
    """The largest `r <= REFINEMENT` that divides the `n - 1` intervals of an output grid."""
    return max(r for r in range(1, REFINEMENT + 1) if (n - 1) % r == 0)


def _on_uniform_grid(model: DroneStrikeModel, crush: _Crush, tq, velocity):
    """`s` and `v` on an evenly spaced output grid, as blocks `(m, r)` of the first `n - 1`
    output times and the last one.

    The node interpolant gives `s`, `v` (and the loads `dv/dt`) at every `r`-th output time;
    on each of these `m` coarse intervals the quintic Hermite of its two ends is evaluated at
    its `r` output times, a broadcast instead of a search and gathers per output time. Where
    `dv/dt` jumps inside a coarse interval (a structure bound, a contact, the crush end) the
    quintic would not follow, so those intervals (and the ones before them, in case the jump
    sits on their common end) are filled from the node interpolant. The blocks stay 2-D: in
    a batch, flattening each of them costs as much as computing it.
    """
    n = tq.shape[0]
    r = _refinement(n)
    m = (n - 1) // r
    coarse = tq[::r]
    s_c, v_c, _ = _interpolate(crush, coarse, True)
    last = crush.count - 1
    acceleration = jnp.where(coarse >= crush.t[last], 0.0, 0.5 * _loads(model, s_c, velocity)[0])
    h = (coarse[1:] - coarse[:-1])[:, None]
    y0, y1, d0, d1 = s_c[:-1, None], s_c[1:, None], h * v_c[:-1, None], h * v_c[1:, None]
    e0, e1 = h**2 * acceleration[:-1, None], h**2 * acceleration[1:, None]
    c = _quintic(y0, y1, d0, d1, e0, e1)
    theta = (jnp.arange(r, dtype=tq.dtype) / r)[None, :]
    s = c[0] + theta * (c[1] + theta * (c[2] + theta * (c[3] + theta * (c[4] + theta * c[5]))))
    v = c[1] + theta * (2.0 * c[2] + theta * (3.0 * c[3] + theta * (4.0 * c[4] + theta * 5.0 * c[5])))
    blocks = tq[:-1].reshape(m, r)
    v = jnp.where(blocks >= crush.t[last], crush.v[last], v / h)

    st = model.projectile.structure
    jumps = jnp.concatenate([st.lo, st.hi, model.contact_thresholds()]) / model.projectile.length
    at = jnp.minimum(jnp.searchsorted(crush.s, jnp.clip(jumps, 0.0, 1.0)), last)
    times = jnp.concatenate([crush.t[at], crush.t[last][None]])
    k = jnp.clip(jnp.floor((times - tq[0]) / (tq[-1] - tq[0]) * m).astype(jnp.int32), 0, m - 1)
    k = jnp.concatenate([k, jnp.maximum(k - 1, 0)])
    s_exact, v_exact, _ = _interpolate(crush, blocks[k].ravel(), False)
    s = s.at[k].set(s_exact.reshape(k.shape[0], r))
    v = v.at[k].set(v_exact.reshape(k.shape[0], r))
    return (s, v), (s_c[-1:], jnp.where(tq[-1] >= crush.t[last], crush.v[last], v_c[-1:]))


def _impulse(crush: _Crush, tq):
    """Scaled `J` at the scaled times `tq`: the node's `J` plus the quadrature of the interval
    up to `s(t)` (on the polynomial through its samples, in `s` or in `u = sqrt(s* - s)`), `J`'s
    end value after the crush."""
    s, _, i = _interpolate(crush, tq, False)
    a, h, samples = crush.a[i], crush.h[i], crush.j_samples[i]
    u_a = _root(crush.s_stop - a)
    u_b = jnp.where(i >= crush.k, 0.0, _root(crush.s_stop - a - h))
    du = u_a - u_b
    tau = jnp.clip((_root(crush.s_stop - s) - u_b) / jnp.where(du > 0, du, 1.0), 0.0, 1.0)
    in_u = crush.j[i] + du * (_partial(1.0, samples) - _partial(tau, samples))
    theta = jnp.where(h > 0, (s - a) / jnp.where(h > 0, h, 1.0), 0.0)
    in_s = crush.j[i] + h * _partial(theta, samples)
    value = jnp.where(crush.stopped, in_u, in_s)
    return jnp.where(tq >= crush.t[crush.count - 1], crush.j[crush.count - 1], value)


def solve_quadrature(model: DroneStrikeModel, velocity, ts, *, uniform: bool = False) -> ImpactSolution:
    """[`solve`][dsm_jax.solve] for `model.solver = "quadrature"` (a soft impact with half-sine
    components): the same [`ImpactSolution`][]; `num_steps` counts the node intervals."""
    proj = model.projectile
    length, dtype = proj.length, proj.length.dtype
    comp = proj.components
    velocity = jnp.asarray(velocity, dtype=dtype)
    ts = jnp.asarray(ts, dtype=dtype)
    time = length / velocity
    tq = ts / time
    crush = _crush(model, velocity)
    last = crush.count - 1
    t_end = crush.t[last]

    thresholds = model.contact_thresholds() / length
    at = jnp.minimum(jnp.searchsorted(crush.s, jnp.clip(thresholds, 0.0, 1.0)), last)
    reached = ((thresholds < crush.s[last]) & (crush.t[at] <= tq[-1])) | (thresholds <= 0.0)
    t0 = jnp.where(reached, crush.t[at], 2.0 * tq[-1] + 1.0)
    V = jnp.where(reached, crush.v[at], 0.0) * velocity

    f = model.target.normal_factor()
    inner = 1.0 - jnp.finfo(dtype).eps  # the structure's left limit at s = L
    force_scale = proj.total_mass * velocity**2 / length

    def force_of(x, s, v):
        """Normal force [N] at the scaled times `x` and states `s`, `v` (arrays of one shape)."""
        _, burst, mu = _loads(model, jnp.minimum(s, inner), velocity)
        crushing = 1.0 - smooth_step(x - t_end, model.smoothing)
        pulses = jnp.sum(model.pulses(jnp.maximum(x[..., None] - t0, 0.0) * time, V), axis=-1)
        return f * ((burst + mu * v**2) * crushing * force_scale + pulses)

    def force_at(t):
        x = t / time
        s, v, _ = _interpolate(crush, x, False)
        return force_of(x, s, v)

    if uniform:
        blocks, ends = _on_uniform_grid(model, crush, tq, velocity)
        x = tq[:-1].reshape(blocks[0].shape)
        force = jnp.concatenate([force_of(x, *blocks).ravel(), force_of(tq[-1:], *ends)])
        s, v = (jnp.concatenate([b.ravel(), e]) for b, e in zip(blocks, ends, strict=True))
    else:
        s, v, _ = _interpolate(crush, tq, False)
        force = force_of(tq, s, v)
    peak_force, peak_time = _local_max(force_at, ts, jnp.argmax(force))
    ended = tq >= t_end
    j_ends = _impulse(crush, tq[jnp.asarray([0, -1])])
    phases = (ts[0] - t0 * time) / comp.duration, (ts[-1] - t0 * time) / comp.duration
    impulse = f * ((j_ends[1] - j_ends[0]) * force_scale * time + jnp.sum(_pulse_integral(model, *phases, V)))
    return ImpactSolution(
        ts=ts,
        force=force,
        crushed_length=s * length,
        relative_velocity=v * velocity,
        target_displacement=jnp.zeros_like(ts),
        contact_time=jnp.where(reached, t0 * time, jnp.nan),
        contact_velocity=jnp.where(reached, V, jnp.nan),
        reached=reached,
        crush_end_time=jnp.where(jnp.any(ended), ts[jnp.argmax(ended)], jnp.nan),
        peak_force=peak_force,
        peak_time=peak_time,
        impulse=impulse,
        max_deflection=jnp.zeros((), dtype),
        restitution=comp.restitution(),
        in_contact=jnp.zeros((comp.count,), dtype=bool),
        component_peak=jnp.where(reached, V * jnp.sqrt(comp.stiffness * comp.mass), 0.0),
        flattening=jnp.full((comp.count,), jnp.nan, dtype=dtype),
        result=diffrax.RESULTS.successful,
        num_steps=last,
    )
