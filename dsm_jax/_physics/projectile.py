"""The projectile: fragmenting structure (mu, P_c along the axis) and non-fragmenting components.

The axial coordinate `s` [m] runs from the nose (first point to touch the target) to the
tail at `s = L`. The fragmenting structure (shell, battery, arms) is described by its mass
per unit length `mu(s)` [kg/m] and burst (crush) load `P_c(s)` [N]; the non-fragmenting
components (motors, camera) sit in axial windows `[a_i, b_i]` and hit the target as 1-DoF
spring-mass systems (MODEL.md section 1).
"""

from collections.abc import Sequence
from dataclasses import dataclass

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .. import _check
from .._errors import ConfigError

#: Buckling/folding reduction of the burst load, `P_c = phi * sigma_y * A` (MODEL.md section 1).
PHI_BURST = 0.25


def burst_load_from_yield(yield_strength, wall_area, phi=PHI_BURST):
    """Burst load `P_c = phi * sigma_y * A` [N].

    **Arguments:**

    - `yield_strength`: `sigma_y` [Pa] of the wall material.
    - `wall_area`: `A` [m^2], the load-carrying wall cross-section (not the frontal area).
    - `phi`: buckling/folding reduction, 1/4 by default (the paper's section 5).
    """
    return phi * jnp.asarray(yield_strength) * jnp.asarray(wall_area)


@dataclass(frozen=True)
class Segment:
    """A piece of fragmenting structure, uniform inside `[start, end]` (SI units).

    `mass` [kg] is spread evenly over the length; `burst_load` [N] is `P_c` inside.
    """

    start: float
    end: float
    mass: float
    burst_load: float


@dataclass(frozen=True)
class Distribution:
    """Tabulated `mu(s)` [kg/m] and `P_c(s)` [N], piecewise linear on strictly increasing `s` [m]."""

    s: Sequence[float]
    mass_per_length: Sequence[float]
    burst_load: Sequence[float]


@dataclass(frozen=True)
class Component:
    """A non-fragmenting component (motor, camera) in the window `[start, end]` [m].

    - `mass`: `m_i` [kg]; `stiffness`: substitute stiffness `k_e,i` [N/m];
      `contact_duration`: `t_f,i` [s].
    - `stacks_on`: name of the component this one lands on once that is flattened; only
      such components get the plastic offset `x_plas`.
    - `plastic_offset`: per-component override of that offset [m] (`None`: use `x_plas`).
    """

    name: str
    start: float
    end: float
    mass: float
    stiffness: float
    contact_duration: float
    stacks_on: str | None = None
    plastic_offset: float | None = None


class FragmentingStructure(eqx.Module):
    """`mu(s)` and `P_c(s)` as a sum of linear pieces `[lo_k, hi_k)`.

    Segments are pieces with equal end values; a tabulated distribution contributes one
    piece per grid interval. `burst_scale` and `mass_scale` multiply `P_c` and `mu` (the
    calibration's scalings). All methods are pure and differentiable in every field.
    """

    lo: jnp.ndarray
    hi: jnp.ndarray
    mu_lo: jnp.ndarray
    mu_hi: jnp.ndarray
    pc_lo: jnp.ndarray
    pc_hi: jnp.ndarray
    burst_scale: jnp.ndarray = eqx.field(converter=jnp.asarray, default=1.0)
    mass_scale: jnp.ndarray = eqx.field(converter=jnp.asarray, default=1.0)

    def _linear(self, s, lo_value, hi_value):
        s = jnp.asarray(s)[..., None]
        inside = (s >= self.lo) & (s < self.hi)
        frac = (s - self.lo) / (self.hi - self.lo)
        return jnp.sum(jnp.where(inside, lo_value + (hi_value - lo_value) * frac, 0.0), axis=-1)

    def mass_per_length(self, s):
        """`mu(s)` [kg/m]."""
        return self.mass_scale * self._linear(s, self.mu_lo, self.mu_hi)

    def burst_load(self, s):
        """`P_c(s)` [N]."""
        return self.burst_scale * self._linear(s, self.pc_lo, self.pc_hi)

    def mass_ahead(self, s):
        """Fragmenting mass between the nose and `s`, `integral_0^s mu` [kg]."""
        s = jnp.asarray(s)[..., None]
        width = self.hi - self.lo
        d = jnp.clip(s - self.lo, 0.0, width)
        slope = (self.mu_hi - self.mu_lo) / width
        return self.mass_scale * jnp.sum(self.mu_lo * d + 0.5 * slope * d**2, axis=-1)

    @property
    def mass(self):
        """Fragmenting mass `m_pf` [kg]."""
        return self.mass_scale * jnp.sum(0.5 * (self.mu_lo + self.mu_hi) * (self.hi - self.lo))

    @property
    def crush_energy(self):
        """Energy to crush the whole structure, `E_g = integral_0^L P_c ds` [J] (Eq. 18)."""
        return self.burst_scale * jnp.sum(0.5 * (self.pc_lo + self.pc_hi) * (self.hi - self.lo))


class Components(eqx.Module):
    """The non-fragmenting components as arrays of shape `(n,)`, ordered by `start`.

    `stacks` marks components that land on a flattened one (they get `x_plas`);
    `override` marks those whose `plastic_offset` replaces `x_plas`.
    """

    start: jnp.ndarray
    end: jnp.ndarray
    mass: jnp.ndarray
    stiffness: jnp.ndarray
    duration: jnp.ndarray
    plastic_offset: jnp.ndarray
    names: tuple[str, ...] = eqx.field(static=True)
    stacks_on: tuple[str | None, ...] = eqx.field(static=True)
    override: tuple[bool, ...] = eqx.field(static=True)

    @property
    def count(self) -> int:
        return len(self.names)

    def offsets(self, x_plas):
        """Plastic offset `dplas_i` [m] of each component."""
        stacks = jnp.asarray([s is not None for s in self.stacks_on], dtype=bool)
        default = jnp.where(stacks, x_plas, 0.0)
        return jnp.where(jnp.asarray(self.override, dtype=bool), self.plastic_offset, default)

    def restitution(self):
        """Implied coefficient of restitution `e = 2 t_f sqrt(k_e/m)/pi - 1` of each pulse."""
        return 2.0 * self.duration * jnp.sqrt(self.stiffness / self.mass) / jnp.pi - 1.0


class Projectile(eqx.Module):
    """A drone (for one flight orientation): length, fragmenting structure, components."""

    length: jnp.ndarray
    structure: FragmentingStructure
    components: Components
    name: str = eqx.field(static=True, default="projectile")

    @property
    def fragmenting_mass(self):
        """`m_pf` [kg]."""
        return self.structure.mass

    @property
    def total_mass(self):
        """`M = m_pf + sum m_i` [kg]."""
        return self.structure.mass + jnp.sum(self.components.mass)

    @property
    def crush_energy(self):
        """`E_g` [J] (Eq. 18)."""
        return self.structure.crush_energy

    @property
    def lower_limit_velocity(self):
        """`v_ls = sqrt(2 E_g / m_pf)` [m/s] (Eq. 19); 0 without fragmenting mass."""
        m_pf = self.fragmenting_mass
        safe = jnp.where(m_pf > 0, m_pf, 1.0)
        return jnp.where(m_pf > 0, jnp.sqrt(2.0 * self.crush_energy / safe), 0.0)


def _pieces(length, segments: Sequence[Segment], distribution: Distribution | None):
    rows = []
    for i, seg in enumerate(segments):
        f = f"projectile.segment[{i}]"
        for key in ("start", "end", "mass", "burst_load"):
            _check.finite(f"{f}.{key}", getattr(seg, key))
        _check.require(seg.start >= 0, f"{f}.start", seg.start, "must be >= 0 (the nose)")
        _check.require(seg.end > seg.start, f"{f}.end", seg.end, f"must be > start = {seg.start:.6g} m")
        _check.require(
            seg.end <= length * (1 + 1e-12),
            f"{f}.end",
            seg.end,
            f"must be <= the projectile length {length:.6g} m",
        )
        _check.non_negative(f"{f}.mass", seg.mass)
        _check.non_negative(f"{f}.burst_load", seg.burst_load)
        mu = seg.mass / (seg.end - seg.start)
        rows.append((seg.start, seg.end, mu, mu, seg.burst_load, seg.burst_load))
    if distribution is not None:
        f = "projectile.distribution"
        s = np.asarray(distribution.s, dtype=float)
        mu = np.asarray(distribution.mass_per_length, dtype=float)
        pc = np.asarray(distribution.burst_load, dtype=float)
        _check.strictly_increasing(f"{f}.s", s)
        _check.require(s.size >= 2, f"{f}.s", s, "needs at least 2 points")
        for key, arr in (("mass_per_length", mu), ("burst_load", pc)):
            _check.require(
                arr.shape == s.shape, f"{f}.{key}", arr, f"must have as many values as s ({s.size})"
            )
            _check.non_negative(f"{f}.{key}", arr)
        _check.require(_check.close(s[0], 0.0), f"{f}.s", s, "must start at 0 (the nose)")
        _check.require(
            _check.close(s[-1], length),
            f"{f}.s",
            s,
            f"must end at the projectile length {length:.6g} m",
        )
        for k in range(s.size - 1):
            rows.append((s[k], s[k + 1], mu[k], mu[k + 1], pc[k], pc[k + 1]))
    if not rows:
        rows.append((0.0, length, 0.0, 0.0, 0.0, 0.0))
    arr = np.asarray(rows, dtype=float).T
    return arr


def _components(length, components: Sequence[Component]) -> Components:
    names = [c.name for c in components]
    for i, c in enumerate(components):
        f = f"projectile.component[{i}] ({c.name!r})"
        if names.count(c.name) != 1:
            raise ConfigError(f"{f}.name = {c.name!r}: component names must be unique")
        for key in ("start", "end", "mass", "stiffness", "contact_duration"):
            _check.finite(f"{f}.{key}", getattr(c, key))
        _check.require(c.start >= 0, f"{f}.start", c.start, "must be >= 0 (the nose)")
        _check.require(c.end > c.start, f"{f}.end", c.end, f"must be > start = {c.start:.6g} m")
        _check.require(
            c.end <= length * (1 + 1e-12),
            f"{f}.end",
            c.end,
            f"the window must lie inside the projectile (length {length:.6g} m)",
        )
        _check.positive(f"{f}.mass", c.mass)
        _check.positive(f"{f}.stiffness", c.stiffness)
        _check.positive(f"{f}.contact_duration", c.contact_duration)
        if c.plastic_offset is not None:
            _check.non_negative(f"{f}.plastic_offset", c.plastic_offset)
        if i > 0:
            prev = components[i - 1]
            _check.require(
                c.start >= prev.start,
                f"{f}.start",
                c.start,
                f"components must be ordered from the nose (previous starts at {prev.start:.6g} m)",
            )
            _check.require(
                c.start == prev.start or c.start >= prev.end,
                f"{f}.start",
                c.start,
                f"overlaps the window of {prev.name!r} ending at {prev.end:.6g} m "
                "(only components at the same station may overlap)",
            )
        if c.stacks_on is not None:
            earlier = names[:i]
            if c.stacks_on not in earlier:
                raise ConfigError(
                    f"{f}.stacks_on = {c.stacks_on!r}: must name a component nearer the nose "
                    f"(one of {earlier})"
                )
    as_array = lambda key: jnp.asarray([getattr(c, key) for c in components], dtype=float)  # noqa: E731
    return Components(
        start=as_array("start"),
        end=as_array("end"),
        mass=as_array("mass"),
        stiffness=as_array("stiffness"),
        duration=as_array("contact_duration"),
        plastic_offset=jnp.asarray(
            [0.0 if c.plastic_offset is None else c.plastic_offset for c in components], dtype=float
        ),
        names=tuple(names),
        stacks_on=tuple(c.stacks_on for c in components),
        override=tuple(c.plastic_offset is not None for c in components),
    )


def make_projectile(
    length: float,
    segments: Sequence[Segment] = (),
    distribution: Distribution | None = None,
    components: Sequence[Component] = (),
    name: str = "projectile",
    burst_scale: float = 1.0,
    mass_scale: float = 1.0,
) -> Projectile:
    """Build and check a [`Projectile`][] from SI values.

    **Arguments:**

    - `length`: `L` [m].
    - `segments`: uniform pieces of fragmenting structure.
    - `distribution`: tabulated `mu(s)`, `P_c(s)`, added to the segments.
    - `components`: non-fragmenting components, ordered from the nose.
    - `burst_scale`, `mass_scale`: multiply `P_c` and `mu`.

    **Raises:** `ConfigError` naming the field, the value and the rule.
    """
    _check.positive("projectile.length", length)
    _check.positive("model.burst_scale", burst_scale)
    _check.positive("model.mass_scale", mass_scale)
    length = float(length)
    lo, hi, mu_lo, mu_hi, pc_lo, pc_hi = (jnp.asarray(r) for r in _pieces(length, segments, distribution))
    structure = FragmentingStructure(lo, hi, mu_lo, mu_hi, pc_lo, pc_hi, burst_scale, mass_scale)
    total = float(structure.mass) + sum(c.mass for c in components)
    _check.require(total > 0, "projectile", total, "total mass must be > 0 (no segments, no components)")
    return Projectile(
        length=jnp.asarray(length),
        structure=structure,
        components=_components(length, list(components)),
        name=name,
    )
