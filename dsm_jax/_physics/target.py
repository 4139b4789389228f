"""Targets: rigid (soft impact, Eq. 11) or a spring-mass-damper (hard impact, Eqs. 6, 7, 13).

The inclination angles enter through the normal-force factor `f = sin(gamma) cos(xi)`
(Eq. 5): `gamma = 90 deg`, `xi = 0` is a normal impact.
"""

import equinox as eqx
import jax.numpy as jnp

from .. import _check


class AbstractTarget(eqx.Module):
    """A target struck by the projectile. `gamma`, `xi` [rad] give its inclination."""

    gamma: eqx.AbstractVar[jnp.ndarray]
    xi: eqx.AbstractVar[jnp.ndarray]

    def normal_factor(self):
        """`f = sin(gamma) cos(xi)`: the share of the axial load normal to the target."""
        return jnp.sin(self.gamma) * jnp.cos(self.xi)


def _check_angles(gamma, xi):
    _check.in_range("target.gamma", gamma, 1e-9, jnp.pi, "must lie in (0, 180] deg")
    _check.in_range("target.xi", xi, -jnp.pi / 2 + 1e-9, jnp.pi / 2 - 1e-9, "must lie in (-90, 90) deg")


class RigidTarget(AbstractTarget):
    """A rigid target (soft impact)."""

    gamma: jnp.ndarray = eqx.field(converter=jnp.asarray, default=jnp.pi / 2)
    xi: jnp.ndarray = eqx.field(converter=jnp.asarray, default=0.0)

    def __check_init__(self):
        _check_angles(self.gamma, self.xi)


class DeformableTarget(AbstractTarget):
    """A deformable target (hard impact): mass `m_t` [kg], stiffness `k_t` [N/m], damping `c_t` [N s/m]."""

    mass: jnp.ndarray = eqx.field(converter=jnp.asarray)
    stiffness: jnp.ndarray = eqx.field(converter=jnp.asarray)
    damping: jnp.ndarray = eqx.field(converter=jnp.asarray, default=0.0)
    gamma: jnp.ndarray = eqx.field(converter=jnp.asarray, default=jnp.pi / 2)
    xi: jnp.ndarray = eqx.field(converter=jnp.asarray, default=0.0)

    def __check_init__(self):
        _check.positive("target.mass", self.mass)
        _check.non_negative("target.stiffness", self.stiffness)
        _check.non_negative("target.damping", self.damping)
        _check_angles(self.gamma, self.xi)
