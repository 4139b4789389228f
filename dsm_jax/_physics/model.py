"""The drone strike model (DSM) as an equinox module: options, state layout and vector fields.

Symbols (MODEL.md sections 1-2): crushed length `s` [m], relative velocity `v = ds/dt`
[m/s] of the uncrushed rear part, rigid mass `m(s)` [kg], burst load `P_c(s)` [N], mass per
length `mu(s)` [kg/m]; for a deformable target the rear part's absolute velocity `u`,
target displacement `y` and velocity `w`. Per component `i`: `V_i`, the relative velocity
frozen at contact [m/s], and (hard impact) `tau_i`, the time since contact [s]. In a soft
impact the pulses do not act on the motion, so the contact times are found afterwards, where
`s(t)` crosses each component's start (see `_simulate.py`), and need no state.

The ODE is integrated in scaled variables (lengths by `L`, velocities by `v_i`, times by
`L / v_i`) so that one tolerance fits every state and float32 stays usable.
"""

import equinox as eqx
import jax.numpy as jnp

from .. import _check
from .._errors import ConfigError
from .projectile import Projectile
from .smooth import smooth_step
from .target import AbstractTarget, DeformableTarget

#: Floor of the rigid mass as a fraction of the total mass, so that `dv/dt` stays finite.
MASS_FLOOR = 1e-6

RELATIVE_VELOCITY = ("variable", "constant")
TARGET_LOAD = ("full", "aim_only")
ADJOINTS = ("reverse", "checkpoint", "forward")


class DroneStrikeModel(eqx.Module):
    """The DSM for one projectile and one target.

    **Fields:**

    - `projectile`: the drone for one flight orientation.
    - `target`: a [`RigidTarget`][] (soft impact) or [`DeformableTarget`][] (hard impact).
    - `x_plas`: plastic offset [m] of components that stack on a flattened one.
    - `smoothing`: width of the smoothed switches relative to `L` (positions),
      `v_i` (velocities) and `L / v_i` (times); 0 gives the sharp model.
    - `relative_velocity`: `"variable"` (the validated model) or `"constant"`
      (`dv/dt = 0`, `V_i = v_i`; soft impact only).
    - `target_load`: `"full"` drives the target with the whole contact force (Newton's
      third law, the default) or `"aim_only"` with the AIM terms only (printed Eq. 7).
    - `rtol`, `atol`, `max_steps`: Dopri5 / PID controller settings (scaled variables).
    - `pcoeff`, `icoeff`: the PID controller's proportional and integral gains; the
      default (0, 1) is the plain integral controller, which takes the fewest steps
      through the smoothed switches of the presets.
    - `contact_weight`: weight of the contact states (`V_i`; hard impact also `tau_i`) in
      the controller's error norm. The smoothed contact switch changes them most, and a
      step can straddle it with both embedded solutions wrong alike; weighted 100x the
      steps resolve it: contact times within 0.05 us of the converged solution over
      +-10 % of the presets' velocities (1x: up to 10 us).
    - `adjoint`: how the solve is differentiated. `"reverse"` (`jax.grad`, `jacrev`): the
      discrete adjoint of the accepted steps, from their saved states (`_integrate.py`);
      `"checkpoint"`: the same derivative by diffrax's `RecursiveCheckpointAdjoint` (slower,
      kept as the reference); `"forward"` (`jax.jvp`, `jacfwd`, Levenberg-Marquardt):
      diffrax's `ForwardMode`.
    """

    projectile: Projectile
    target: AbstractTarget
    x_plas: jnp.ndarray = eqx.field(converter=jnp.asarray, default=0.0)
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
        _check.in_range("model.smoothing", self.smoothing, 0.0, 0.1, "must lie in [0, 0.1]")
        _check.require(self.rtol > 0, "model.rtol", self.rtol, "must be > 0")
        _check.require(self.atol > 0, "model.atol", self.atol, "must be > 0")
        _check.require(self.pcoeff >= 0, "model.pcoeff", self.pcoeff, "must be >= 0")
        _check.require(self.icoeff > 0, "model.icoeff", self.icoeff, "must be > 0")
        _check.require(self.contact_weight > 0, "model.contact_weight", self.contact_weight, "must be > 0")
        _check.require(self.max_steps >= 16, "model.max_steps", self.max_steps, "must be >= 16")
        if self.adjoint not in ADJOINTS:
            raise ConfigError(f"model.adjoint = {self.adjoint!r}: must be one of {ADJOINTS}")

    @property
    def hard(self) -> bool:
        """Whether the target is deformable (hard impact, Eq. 13)."""
        return isinstance(self.target, DeformableTarget)

    @property
    def n_components(self) -> int:
        return self.projectile.components.count

    # --- state layout -------------------------------------------------------------------
    # soft: [s, v, z, V_1..n]; hard: [s, u, y, w, z, tau_1..n, V_1..n].
    # z is the time spent since the crush ended; it latches the end (no rebound).

    @property
    def _n_motion(self) -> int:
        return 5 if self.hard else 3

    def scales(self, velocity):
        """Scale of each state entry and the time scale `L / v_i` [s]."""
        length = self.projectile.length
        time = length / velocity
        n = self.n_components
        motion = [length, velocity, length, velocity, time] if self.hard else [length, velocity, time]
        clocks = [jnp.full((n,), time)] if self.hard else []
        scale = jnp.concatenate([jnp.stack(motion), *clocks, jnp.full((n,), 1.0) * velocity])
        return scale, time

    def error_weights(self):
        """Weight of each (scaled) state entry in the step-size controller's error norm."""
        n = self.n_components
        n_contact = 2 * n if self.hard else n
        return jnp.concatenate([jnp.ones(self._n_motion), jnp.full((n_contact,), self.contact_weight)])

    def initial_state(self, velocity):
        """The physical state at first contact, `t = 0`."""
        n = self.n_components
        zero = jnp.zeros_like(velocity)
        motion = [zero, velocity, zero, zero, zero] if self.hard else [zero, velocity, zero]
        clocks = [jnp.zeros((n,), velocity.dtype)] if self.hard else []
        return jnp.concatenate([jnp.stack(motion), *clocks, jnp.full((n,), 1.0) * velocity])

    # --- physics ------------------------------------------------------------------------

    def contact_thresholds(self):
        """Crushed length at which each component is hit [m]: its start less its offset."""
        comp = self.projectile.components
        return comp.start - comp.offsets(self.x_plas)

    def _contact(self, s, velocity):
        """Smoothed indicator that the crush front has reached each component."""
        return smooth_step(s - self.contact_thresholds(), self.smoothing * self.projectile.length)

    def _rigid_mass(self, s, hit):
        """`m(s) = integral_s^L mu + sum of components not yet hit`, floored [kg]."""
        proj = self.projectile
        st = proj.structure
        mass = st.mass - st.mass_ahead(s) + jnp.sum(proj.components.mass * (1.0 - hit))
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
        phase = jnp.clip(tau / comp.duration, 0.0, 1.0)
        return V * jnp.sqrt(comp.stiffness * comp.mass) * jnp.sin(jnp.pi * phase)

    def _unpack(self, state):
        n = self.n_components
        k = self._n_motion
        if self.hard:
            tau, V = state[k : k + n], state[k + n :]
            s, u, y, w, z = state[0], state[1], state[2], state[3], state[4]
            v = u - self.target.normal_factor() * w
        else:
            s, v, z = state[0], state[1], state[2]
            y = w = tau = None
            V = state[k:]
        return s, v, z, y, w, tau, V

    def _aim(self, s, v, z, velocity):
        """Latched crush indicator pieces and the AIM load `P_c + mu v^2` while crushing [N]."""
        st = self.projectile.structure
        raw, alive = self._crushing(s, v, z, velocity)
        burst = st.burst_load(s)
        aim = raw * alive * (burst + st.mass_per_length(s) * v**2)
        return raw, alive, burst, aim

    def rates(self, state, velocity):
        """Time derivatives of the physical state (Eqs. 11, 13 with smoothed switches)."""
        s, v, z, y, w, tau, V = self._unpack(state)
        hit = self._contact(s, velocity)
        raw, alive = self._crushing(s, v, z, velocity)
        burst = self.projectile.structure.burst_load(s)
        if self.relative_velocity == "variable":
            decel = -burst * raw * alive / self._rigid_mass(s, hit)
        else:
            decel = jnp.zeros_like(s)
        if self.hard:
            tgt = self.target
            f = tgt.normal_factor()
            aim = raw * alive * (burst + self.projectile.structure.mass_per_length(s) * v**2)
            load = aim + jnp.sum(self.pulses(tau, V)) if self.target_load == "full" else aim
            dw = (f * load - tgt.damping * w - tgt.stiffness * y) / tgt.mass
            dv = decel - f * dw
            motion = [v * alive, decel, w, dw, 1.0 - raw]
        else:
            dv = decel
            motion = [v * alive, decel, 1.0 - raw]
        clocks = [hit] if self.hard else []
        return jnp.concatenate([jnp.stack(motion), *clocks, (1.0 - hit) * dv])

    def scaled_vector_field(self, t, x, args):
        """The vector field in scaled variables (for diffrax); `args = (v_i, *self.scales(v_i))`."""
        velocity, scale, time = args
        return self.rates(x * scale, velocity) * time / scale

    def force(self, state, velocity):
        """Normal contact force `P = f (P_c + mu v^2 + sum P_FM,i)` [N] at a hard-impact state."""
        s, v, z, _, _, tau, V = self._unpack(state)
        aim = self._aim(s, v, z, velocity)[3]
        return self.target.normal_factor() * (aim + jnp.sum(self.pulses(tau, V)))

    def soft_force(self, s, v, z, t, t0, V, velocity):
        """Soft-impact force from `(s, v, z)` and closed-form pulses of contact times `t0`.

        In a soft impact the pulses do not act on the motion; each is a function of its
        contact time `t0_i` and velocity `V_i` only (MODEL.md section 8).
        """
        aim = self._aim(s, v, z, velocity)[3]
        tau = jnp.maximum(t - t0, 0.0)
        return self.target.normal_factor() * (aim + jnp.sum(self.pulses(tau, V)))
