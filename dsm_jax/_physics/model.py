"""The drone strike model (DSM) as an equinox module: options, state layout and vector fields.

Symbols (MODEL.md sections 1-2): crushed length `s` [m], relative velocity `v = ds/dt`
[m/s] of the uncrushed rear part, rigid mass `m(s)` [kg], burst load `P_c(s)` [N], mass per
length `mu(s)` [kg/m]; for a deformable target the rear part's absolute velocity `u`,
target displacement `y` and velocity `w`. Per component `i`: `V_i`, the relative velocity
frozen at contact [m/s], and (hard impact) `tau_i`, the time since contact [s]. In a soft
impact the half-sine pulses do not act on the motion, so the contact times are found
afterwards, where `s(t)` crosses each component's start (see `_solver/solve.py`), and need
no state. An elastic-plastic component (MODEL.md 9, `contact.py`) is a body of its own: its
overlap `p_i` [m] with the surface it meets (negative: the gap before contact), its velocity
`r_i` [m/s] relative to the target surface and its recovered overlap `d_i = h_i - p_i` [m]
(`h_i` the largest overlap so far) are states. `J` [N s] is the impulse of the axial load
less the half-sine pulses (those have a closed form), integrated with the motion; the
contact force's impulse is `f J` (`f` the target's normal factor).

The ODE is integrated in scaled variables (lengths by `L`, velocities by `v_i`, times by
`L / v_i`) so that one tolerance fits every state and float32 stays usable.
"""

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .. import _check
from .._errors import ConfigError
from . import contact
from .projectile import Projectile
from .smooth import smooth_step
from .target import AbstractTarget, DeformableTarget

#: Floor of the rigid mass as a fraction of the total mass, so that `dv/dt` stays finite.
MASS_FLOOR = 1e-6

RELATIVE_VELOCITY = ("variable", "constant")
TARGET_LOAD = ("full", "aim_only")
ADJOINTS = ("reverse", "checkpoint", "forward")
STACKING = ("offset", "geometric")
SOLVERS = ("dopri5", "quadrature")
#: Weight of the elastic-plastic bodies' states in the error norm: unweighted, the re-contact of
#: a body pushed back onto the target by the one behind it is mistimed (1 % of peak on the
#: substitute at 100 m/s, 0.08 % weighted 10x, for about 45 % more steps).
BODY_WEIGHT = 10.0


#: Taylor coefficients of `cos(x)` in `x^2`, up to `x^20`: on `|x| <= pi/2` the error is below
#: `(pi/2)^22 / 22! = 2e-17`.
_COS_TAYLOR = tuple((-1.0) ** n / math.factorial(2 * n) for n in range(11))


def _sin_pi(phase):
    """`sin(pi phase)` for `phase` in `[0, 1]`, as `cos(pi (phase - 1/2))` by its Taylor
    polynomial (error < 1e-15): on a CPU, XLA's float64 `sin` costs several times as much, and
    the pulses are evaluated at every output time."""
    x2 = (jnp.pi * (phase - 0.5)) ** 2
    value = jnp.full_like(x2, _COS_TAYLOR[-1])
    for c in _COS_TAYLOR[-2::-1]:
        value = c + x2 * value
    return value


class DroneStrikeModel(eqx.Module):
    """The DSM for one projectile and one target.

    **Fields:**

    - `projectile`: the drone for one flight orientation.
    - `target`: a [`RigidTarget`][] (soft impact) or [`DeformableTarget`][] (hard impact).
    - `x_plas`: plastic offset [m] of components that stack on a flattened one
      (`stacking = "offset"`).
    - `stacking`: `"offset"` (the paper: a component that `stacks_on` another hits the
      target `x_plas` earlier) or `"geometric"` (MODEL.md 9.2: it meets the other's rear
      face, both elastic-plastic free bodies; no `x_plas`).
    - `stack_hardening`: factor on the hardening of the component-on-component law
      (`"geometric"`).
    - `smoothing`: width of the smoothed switches relative to `L` (positions),
      `v_i` (velocities) and `L / v_i` (times); 0 gives the sharp model.
    - `relative_velocity`: `"variable"` (the validated model) or `"constant"`
      (`dv/dt = 0`, `V_i = v_i`; soft impact only).
    - `target_load`: `"full"` drives the target with the whole contact force (Newton's
      third law, the default) or `"aim_only"` with the AIM terms only (printed Eq. 7).
    - `rtol`, `atol`, `max_steps`: Dopri5 / PID controller settings (scaled variables);
      `simulate` and `evaluate_cases` solve a case that runs out of `max_steps` again with
      `RETRY_STEPS` (8) times as many.
    - `pcoeff`, `icoeff`: the PID controller's proportional and integral gains; the
      default (0, 1) is the plain integral controller, which takes the fewest steps
      through the smoothed switches of the presets.
    - `contact_weight`: weight of the contact states (`V_i`; hard impact also `tau_i`) in
      the controller's error norm. The smoothed contact switch changes them most, and a
      step can straddle it with both embedded solutions wrong alike; weighted 100x the
      steps resolve it: contact times within 0.05 us of the converged solution over
      +-10 % of the presets' velocities (1x: up to 10 us).
    - `solver`: `"dopri5"` (the ODE in time, every case) or `"quadrature"` (a soft impact
      with half-sine components only: the crush as quadratures in `s` with the contact
      thresholds as nodes, MODEL.md section 8; sharp mass steps, no step control, several
      times faster; `_solver/quadrature.py`).
    - `adjoint`: how the solve is differentiated. `"reverse"` (`jax.grad`, `jacrev`): the
      discrete adjoint of the accepted steps, from their saved states (`_integrate.py`);
      `"checkpoint"`: the same derivative by diffrax's `RecursiveCheckpointAdjoint` (slower,
      kept as the reference); `"forward"` (`jax.jvp`, `jacfwd`, Levenberg-Marquardt):
      diffrax's `ForwardMode`.
    """

    projectile: Projectile
    target: AbstractTarget
    x_plas: jnp.ndarray = eqx.field(converter=jnp.asarray, default=0.0)
    stack_hardening: jnp.ndarray = eqx.field(converter=jnp.asarray, default=1.0)
    stacking: str = eqx.field(static=True, default="offset")
    smoothing: jnp.ndarray = eqx.field(converter=jnp.asarray, default=1e-3)
    relative_velocity: str = eqx.field(static=True, default="variable")
    target_load: str = eqx.field(static=True, default="full")
    rtol: float = eqx.field(static=True, default=1e-6)
    atol: float = eqx.field(static=True, default=1e-10)
    max_steps: int = eqx.field(static=True, default=1024)
    pcoeff: float = eqx.field(static=True, default=0.0)
    icoeff: float = eqx.field(static=True, default=1.0)
    contact_weight: float = eqx.field(static=True, default=100.0)
    adjoint: str = eqx.field(static=True, default="reverse")
    solver: str = eqx.field(static=True, default="dopri5")

    def __check_init__(self):
        if self.relative_velocity not in RELATIVE_VELOCITY:
            raise ConfigError(
                f"model.relative_velocity = {self.relative_velocity!r}: must be one of {RELATIVE_VELOCITY}"
            )
        if self.target_load not in TARGET_LOAD:
            raise ConfigError(f"model.target_load = {self.target_load!r}: must be one of {TARGET_LOAD}")
        if self.relative_velocity == "constant" and self.hard:
            raise ConfigError(
                "model.relative_velocity = 'constant': only defined for a soft impact on a rigid "
                "target (MODEL.md section 2.3); use 'variable' with a deformable target"
            )
        _check.non_negative("model.x_plas", self.x_plas)
        _check.positive("model.stack_hardening", self.stack_hardening)
        self._check_stacking()
        _check.in_range("model.smoothing", self.smoothing, 0.0, 0.1, "must lie in [0, 0.1]")
        _check.require(self.rtol > 0, "model.rtol", self.rtol, "must be > 0")
        _check.require(self.atol > 0, "model.atol", self.atol, "must be > 0")
        _check.require(self.pcoeff >= 0, "model.pcoeff", self.pcoeff, "must be >= 0")
        _check.require(self.icoeff > 0, "model.icoeff", self.icoeff, "must be > 0")
        _check.require(self.contact_weight > 0, "model.contact_weight", self.contact_weight, "must be > 0")
        _check.require(self.max_steps >= 16, "model.max_steps", self.max_steps, "must be >= 16")
        if self.adjoint not in ADJOINTS:
            raise ConfigError(f"model.adjoint = {self.adjoint!r}: must be one of {ADJOINTS}")
        self._check_solver()

    def _check_solver(self):
        if self.solver not in SOLVERS:
            raise ConfigError(f"model.solver = {self.solver!r}: must be one of {SOLVERS}")
        if self.solver != "quadrature":
            return
        if self.hard:
            raise ConfigError(
                "model.solver = 'quadrature': only for a soft impact (rigid target); a deformable "
                "target couples the pulses to the motion (MODEL.md section 8): use 'dopri5'"
            )
        comp = self.projectile.components
        if comp.elastic_plastic:
            name = comp.names[comp.elastic_plastic[0]]
            raise ConfigError(
                f"component {name!r}: contact = 'elastic-plastic'; model.solver = 'quadrature' "
                "needs half-sine components (an elastic-plastic body moves with the motion): use 'dopri5'"
            )

    def _check_stacking(self):
        if self.stacking not in STACKING:
            raise ConfigError(f"model.stacking = {self.stacking!r}: must be one of {STACKING}")
        if self.stacking != "geometric":
            return
        comp = self.projectile.components
        if any(comp.override):
            name = comp.names[comp.override.index(True)]
            raise ConfigError(
                f"component {name!r}: plastic_offset is not used with model.stacking = 'geometric' "
                "(the stacked component meets the other's rear face); drop it"
            )
        x_plas = _check.concrete(self.x_plas)
        if x_plas is not None:
            _check.require(
                bool(np.all(x_plas == 0.0)),
                "model.x_plas",
                x_plas,
                "is not used with model.stacking = 'geometric'; drop it",
            )
        for j, i in enumerate(comp.base):
            if i < 0:
                continue
            for k in (i, j):
                if comp.contact[k] != "elastic-plastic":
                    raise ConfigError(
                        f"component {comp.names[k]!r}: contact = {comp.contact[k]!r}; geometric "
                        f"stacking ({comp.names[j]!r} on {comp.names[i]!r}) needs both elastic-plastic"
                    )
            start, end = _check.concrete(comp.start[j]), _check.concrete(comp.end[i])
            length = _check.concrete(self.projectile.length)
            if start is not None and end is not None and length is not None:
                _check.require(
                    bool(start >= end - 1e-9 * length),
                    f"component {comp.names[j]!r}.start",
                    start,
                    f"must be >= the end of {comp.names[i]!r} ({float(end):.6g} m) to stack on it",
                )

    @property
    def hard(self) -> bool:
        """Whether the target is deformable (hard impact, Eq. 13)."""
        return isinstance(self.target, DeformableTarget)

    @property
    def n_components(self) -> int:
        return self.projectile.components.count

    # --- state layout -------------------------------------------------------------------
    # soft: [s, v, z, p, r, d, J, V_1..n]; hard: [s, u, y, w, z, p, r, d, J, tau_1..n, V_1..n].
    # z is the time spent since the crush ended; it latches the end (no rebound): its clock
    # runs while the crush is off or already ending, so a target swinging back into a
    # stopped rear part does not restart the crush. p, r, d hold one entry per
    # elastic-plastic component (none without them). J is the impulse.

    @property
    def _n_motion(self) -> int:
        return 5 if self.hard else 3

    @property
    def n_bodies(self) -> int:
        """Number of elastic-plastic components (each a body with states `p, r, d`)."""
        return len(self.projectile.components.elastic_plastic)

    @property
    def impulse_index(self) -> int:
        """Position of the impulse `J` in the state."""
        return self._n_motion + 3 * self.n_bodies

    @property
    def n_interpolated(self) -> int:
        """Leading state entries the output interpolates (soft impact: motion, bodies, `J`)."""
        return self.impulse_index + 1

    def scales(self, velocity):
        """Scale of each state entry and the time scale `L / v_i` [s]."""
        length = self.projectile.length
        time = length / velocity
        n, b = self.n_components, self.n_bodies
        motion = [length, velocity, length, velocity, time] if self.hard else [length, velocity, time]
        bodies = [jnp.full((b,), 1.0) * length, jnp.full((b,), 1.0) * velocity, jnp.full((b,), 1.0) * length]
        impulse = self.projectile.total_mass * velocity
        clocks = [jnp.full((n,), time)] if self.hard else []
        scale = jnp.concatenate(
            [jnp.stack(motion), *bodies, impulse[None], *clocks, jnp.full((n,), 1.0) * velocity]
        )
        return scale, time

    def error_norm(self, error):
        """The step-size controller's norm of a (scaled) error estimate: the weighted RMS over
        the states that steer the motion, plus the impulse `J`'s error on top. Where a used-up
        drone's load drops at speed the motion barely changes and only `J` sees the step that
        jumps the drop; added on top (not averaged in), `J` can only shorten the steps the
        motion needs."""
        n = self.n_components
        n_contact = 2 * n if self.hard else n
        weights = jnp.concatenate(
            [
                jnp.ones(self._n_motion),
                jnp.full((3 * self.n_bodies,), BODY_WEIGHT),
                jnp.ones(1),
                jnp.full((n_contact,), self.contact_weight),
            ]
        ).astype(error.dtype)
        return jnp.sqrt(jnp.sum((weights * error) ** 2) / (error.shape[0] - 1))

    def initial_state(self, velocity):
        """The physical state at first contact, `t = 0`."""
        n, b = self.n_components, self.n_bodies
        zero = jnp.zeros_like(velocity)
        motion = [zero, velocity, zero, zero, zero] if self.hard else [zero, velocity, zero]
        bodies = [self._initial_overlap(), jnp.full((b,), 1.0) * velocity, jnp.zeros((b,), velocity.dtype)]
        clocks = [jnp.zeros((n,), velocity.dtype)] if self.hard else []
        return jnp.concatenate(
            [jnp.stack(motion), *bodies, zero[None], *clocks, jnp.full((n,), 1.0) * velocity]
        )

    def _initial_overlap(self):
        """Overlap `p_i(0)` [m] of each body: minus its gap to the surface it meets."""
        comp = self.projectile.components
        idx = jnp.asarray(comp.elastic_plastic, dtype=int)
        gap = jnp.maximum(self.contact_thresholds(), 0.0)
        for j, i in self._stacked():
            gap = gap.at[j].set(comp.start[j] - comp.end[i])
        return -gap[idx]

    def _stacked(self) -> tuple[tuple[int, int], ...]:
        """`(j, i)` component index pairs of geometric stacking (`j` meets `i`'s rear face)."""
        if self.stacking != "geometric":
            return ()
        return tuple((j, i) for j, i in enumerate(self.projectile.components.base) if i >= 0)

    # --- physics ------------------------------------------------------------------------

    def contact_thresholds(self):
        """Crushed length at which each component is hit [m]: its start less its offset."""
        comp = self.projectile.components
        return comp.start - comp.offsets(self.x_plas)

    def _contact(self, s, velocity, p=None, d=None):
        """Smoothed indicator that each component has been hit (half-sine: the crush front
        reached it; elastic-plastic: its largest overlap `h = p + d` is positive)."""
        width = self.smoothing * self.projectile.length
        hit = smooth_step(s - self.contact_thresholds(), width)
        if self.n_bodies:
            # Assembled from static slices: a scatter would be a kernel of its own at every stage.
            body = smooth_step(p + d, width)
            pos = {c: k for k, c in enumerate(self.projectile.components.elastic_plastic)}
            hit = jnp.stack(
                [body[..., pos[c]] if c in pos else hit[..., c] for c in range(hit.shape[-1])], axis=-1
            )
        return hit

    def body_laws(self):
        """`(k_el, F_y, k_p, k_u, n)` of the law each body's front meets, arrays `(n_bodies,)`.

        A body stacked geometrically meets a copy of its own law in series (MODEL.md 9.2):
        half the stiffnesses and hardening, the same yield force, the hardening times
        `stack_hardening`.
        """
        comp = self.projectile.components
        idx = jnp.asarray(comp.elastic_plastic, dtype=int)
        series = jnp.zeros(comp.count, dtype=bool)
        for j, _ in self._stacked():
            series = series.at[j].set(True)
        factor = jnp.where(series, 0.5, 1.0)
        hardening = comp.hardening * jnp.where(series, 0.5 * self.stack_hardening, 1.0)
        laws = (
            comp.stiffness * factor,
            comp.yield_force,
            hardening,
            comp.unloading_stiffness * factor,
            comp.exponent,
        )
        return tuple(x[idx] for x in laws)

    def body_forces(self, p, d):
        """Contact force [N] at each body's front, from its overlap `p` and recovered overlap `d`."""
        k, f_y, k_p, k_u, n = self.body_laws()
        return contact.force(p, p + d, k, f_y, k_p, k_u, n)

    def _wall_bodies(self):
        """Mask over bodies: those whose front meets the target surface (not another body)."""
        stacked = {j for j, _ in self._stacked()}
        return jnp.asarray([i not in stacked for i in self.projectile.components.elastic_plastic], dtype=bool)

    def _body_rates(self, p, r, d, F, hit_b, dv, frame):
        """`dp, dr, dd` of the bodies: each rides with the rear part until hit, then moves under
        the force at its front less the forces of bodies stacked on it (`frame`: the target
        surface's acceleration term, 0 on a rigid target)."""
        comp = self.projectile.components
        pos = {c: k for k, c in enumerate(comp.elastic_plastic)}
        base_r = jnp.zeros_like(r)
        behind = jnp.zeros_like(F)
        for j, i in self._stacked():
            base_r = base_r.at[pos[j]].set(r[pos[i]])
            behind = behind.at[pos[i]].add(F[pos[j]])
        mass = comp.mass[jnp.asarray(comp.elastic_plastic, dtype=int)]
        dp = r - base_r
        dr = (1.0 - hit_b) * dv + hit_b * ((behind - F) * (1.0 / mass) - frame)
        # d follows the unloading (dp < 0) and returns to 0 on re-loading; it stays 0 while
        # the body is loaded on its envelope (d = 0, dp > 0). The switch is smoothed over a
        # share of the elastic overlap F_y / k_el: re-loading (a body pushed back onto the
        # target by the one behind it) is sensitive to overlaps of that size.
        stiffness, yield_force = self.body_laws()[:2]
        width = self.smoothing * yield_force / stiffness
        loaded = 1.0 - smooth_step(d - 0.5 * width, width)
        dd = -dp + jnp.maximum(dp, 0.0) * loaded
        return dp, dr, dd

    def _rigid_mass(self, s, hit):
        """`m(s) = integral_s^L mu + sum of components not yet hit`, floored [kg]."""
        proj = self.projectile
        st = proj.structure
        mass = st.mass - st.mass_ahead(s) + jnp.sum(proj.components.mass * (1.0 - hit), axis=-1)
        return jnp.maximum(mass, MASS_FLOOR * proj.total_mass)

    def _crushing(self, s, v, z, velocity):
        """Raw crush indicator (rear part moving and not used up) and its latched value."""
        eps = self.smoothing
        length = self.projectile.length
        raw = smooth_step(length - s, eps * length)
        if self.relative_velocity == "variable":
            raw = raw * smooth_step(v, eps * velocity)
        time = length / velocity
        alive = 1.0 - smooth_step(z - 0.5 * eps * time, eps * time)
        return raw, alive

    def pulses(self, tau, V):
        """Component pulses `P_FM,i = V_i sqrt(k_e m_i) sin(pi tau_i / t_f)` [N] (Eq. 12).

        The phase is clipped to `[0, 1]`: the sharp pulse is continuous (zero at both
        ends), so the clip is exact and adds no smoothing error.
        """
        comp = self.projectile.components
        phase = jnp.clip(tau * (1.0 / comp.duration), 0.0, 1.0)
        return V * jnp.sqrt(comp.stiffness * comp.mass) * _sin_pi(phase)

    def _unpack(self, state):
        n, b = self.n_components, self.n_bodies
        k = self._n_motion
        p, r, d = state[k : k + b], state[k + b : k + 2 * b], state[k + 2 * b : k + 3 * b]
        rest = state[k + 3 * b + 1 :]
        if self.hard:
            tau, V = rest[:n], rest[n:]
            s, u, y, w, z = state[0], state[1], state[2], state[3], state[4]
            v = u - self.target.normal_factor() * w
        else:
            s, v, z = state[0], state[1], state[2]
            y = w = tau = None
            V = rest
        return s, v, z, y, w, tau, V, (p, r, d)

    def _aim(self, s, v, z, velocity):
        """Latched crush indicator pieces and the AIM load `P_c + mu v^2` while crushing [N]."""
        st = self.projectile.structure
        raw, alive = self._crushing(s, v, z, velocity)
        burst = st.burst_load(s)
        aim = raw * alive * (burst + st.mass_per_length(s) * v**2)
        return raw, alive, burst, aim

    def _bodies_load(self, p, d):
        """Axial load [N] of the elastic-plastic bodies whose front meets the target surface."""
        if not self.n_bodies:
            return jnp.zeros((), p.dtype)
        return jnp.sum(jnp.where(self._wall_bodies(), self.body_forces(p, d), 0.0))

    def _wall_load(self, pulses, p, d):
        """Axial load of the components on the target surface [N]: the half-sine pulses and the
        elastic-plastic bodies whose front meets it."""
        return jnp.sum(jnp.where(self.projectile.components.half_sine, pulses, 0.0)) + self._bodies_load(p, d)

    def rates(self, state, velocity):
        """Time derivatives of the physical state (Eqs. 11, 13, MODEL.md 9, smoothed switches)."""
        s, v, z, y, w, tau, V, (p, r, d) = self._unpack(state)
        hit = self._contact(s, velocity, p, d)
        raw, alive, burst, aim = self._aim(s, v, z, velocity)
        f = self.target.normal_factor()
        if self.relative_velocity == "variable":
            decel = -burst * raw * alive / self._rigid_mass(s, hit)
        else:
            decel = jnp.zeros_like(s)
        ending = 1.0 - raw * alive  # the latch's clock, once started, runs on: no re-crush
        hit_b = hit[jnp.asarray(self.projectile.components.elastic_plastic, dtype=int)]
        if self.hard:
            tgt = self.target
            load = aim + self._wall_load(self.pulses(tau, V), p, d) if self.target_load == "full" else aim
            dw = (f * load - tgt.damping * w - tgt.stiffness * y) * (1.0 / tgt.mass)
            dv = decel - f * dw
            motion = [v * alive, decel, w, dw, ending]
            frame = f * dw
        else:
            dv = decel
            motion = [v * alive, decel, ending]
            frame = 0.0
        bodies = []
        if self.n_bodies:
            bodies = list(self._body_rates(p, r, d, self.body_forces(p, d), hit_b, dv, frame))
        impulse = aim + self._bodies_load(p, d)
        clocks = [hit] if self.hard else []
        return jnp.concatenate([jnp.stack(motion), *bodies, impulse[None], *clocks, (1.0 - hit) * dv])

    def scaled_vector_field(self, t, x, args):
        """The vector field in scaled variables (for diffrax); `args = (v_i, *self.scales(v_i))`."""
        velocity, scale, time = args
        return self.rates(x * scale, velocity) * (time / scale)  # a factor fixed for the solve

    def force(self, state, velocity):
        """Normal contact force `P = f (P_c + mu v^2 + sum of component loads)` [N] at a
        hard-impact state."""
        s, v, z, _, _, tau, V, (p, _, d) = self._unpack(state)
        aim = self._aim(s, v, z, velocity)[3]
        return self.target.normal_factor() * (aim + self._wall_load(self.pulses(tau, V), p, d))

    def soft_force(self, s, v, z, p, d, t, t0, V, velocity):
        """Soft-impact force from `(s, v, z)`, the bodies' `p, d` and closed-form pulses of
        contact times `t0`.

        In a soft impact the half-sine pulses do not act on the motion; each is a function of
        its contact time `t0_i` and velocity `V_i` only (MODEL.md section 8).
        """
        aim = self._aim(s, v, z, velocity)[3]
        tau = jnp.maximum(t - t0, 0.0)
        return self.target.normal_factor() * (aim + self._wall_load(self.pulses(tau, V), p, d))
