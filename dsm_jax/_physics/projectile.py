"""The projectile: fragmenting structure (mu, P_c along the axis) and non-fragmenting components.

The axial coordinate `s` [m] runs from the nose (first point to touch the target) to the
tail at `s = L`. The fragmenting structure (shell, battery, arms) is described by its mass
per unit length `mu(s)` [kg/m] and burst (crush) load `P_c(s)` [N]; the non-fragmenting
components (motors, camera) sit in axial windows `[a_i, b_i]` and hit the target as 1-DoF
spring-mass systems (MODEL.md section 1).
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .. import _check
from .._errors import ConfigError
from . import contact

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

    - `mass`: `m_i` [kg].
    - `contact`: its contact law. `"half-sine"` (the paper, Eq. 12): `stiffness` is the
      substitute stiffness `k_e,i` [N/m] and `contact_duration` the pulse length `t_f,i` [s].
      `"elastic-plastic"` (MODEL.md 9.1): `stiffness` is the elastic stiffness `k_el` [N/m],
      `yield_force` `F_y` [N], `hardening` `k_p` [N/m] (0: perfectly plastic),
      `unloading_stiffness` `k_u` [N/m] (`None`: `k_el`), `hardening_exponent` `n`
      (`None`: 1); no `contact_duration`.
    - `stacks_on`: name of the component this one lands on once that is flattened. With
      the model's `stacking = "offset"` such components get the plastic offset `x_plas`;
      with `"geometric"` this one meets the other's rear face (MODEL.md 9.2).
    - `plastic_offset`: per-component override of that offset [m] (`None`: use `x_plas`).
    """

    name: str
    start: float
    end: float
    mass: float
    stiffness: float
    contact_duration: float | None = None
    stacks_on: str | None = None
    plastic_offset: float | None = None
    contact: str = "half-sine"
    yield_force: float | None = None
    hardening: float | None = None
    unloading_stiffness: float | None = None
    hardening_exponent: float | None = None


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
        frac = (s - self.lo) * (1.0 / (self.hi - self.lo))  # a reciprocal: computed once in a solve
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

    `duration` is `t_f` of a half-sine component and the elastic half-period
    `pi sqrt(m / k_el)` of an elastic-plastic one (the shortest its pulse can be). The
    elastic-plastic parameters (`yield_force`, `hardening`, `unloading`, `exponent`) hold
    neutral values for half-sine components, which do not use them. `stacks` marks components
    that land on a flattened one; `override` marks those whose `plastic_offset` replaces
    `x_plas`; `base` is the index of the component each one `stacks_on` (-1: none);
    `unloading_follows` marks those without an `unloading_stiffness` of their own, whose
    `k_u` is their (possibly calibrated) `stiffness`.
    """

    start: jnp.ndarray
    end: jnp.ndarray
    mass: jnp.ndarray
    stiffness: jnp.ndarray
    duration: jnp.ndarray
    plastic_offset: jnp.ndarray
    yield_force: jnp.ndarray
    hardening: jnp.ndarray
    unloading: jnp.ndarray
    exponent: jnp.ndarray
    names: tuple[str, ...] = eqx.field(static=True)
    stacks_on: tuple[str | None, ...] = eqx.field(static=True)
    override: tuple[bool, ...] = eqx.field(static=True)
    contact: tuple[str, ...] = eqx.field(static=True, default=())
    unloading_follows: tuple[bool, ...] = eqx.field(static=True, default=())

    @property
    def count(self) -> int:
        return len(self.names)

    @property
    def base(self) -> tuple[int, ...]:
        return tuple(-1 if s is None else self.names.index(s) for s in self.stacks_on)

    @property
    def elastic_plastic(self) -> tuple[int, ...]:
        """Indices of the components with the elastic-plastic contact law."""
        return tuple(i for i, c in enumerate(self.contact) if c == "elastic-plastic")

    @property
    def unloading_stiffness(self) -> jnp.ndarray:
        """`k_u` [N/m] of each component: its own, or its `stiffness` where it has none."""
        follows = jnp.asarray(self.unloading_follows, dtype=bool).reshape(self.count)
        return jnp.where(follows, self.stiffness, self.unloading)

    @property
    def half_sine(self) -> jnp.ndarray:
        """Boolean mask of the half-sine components."""
        return jnp.asarray([c == "half-sine" for c in self.contact], dtype=bool).reshape(self.count)

    def offsets(self, x_plas):
        """Plastic offset `dplas_i` [m] of each component."""
        stacks = jnp.asarray([s is not None for s in self.stacks_on], dtype=bool)
        default = jnp.where(stacks, x_plas, 0.0)
        return jnp.where(jnp.asarray(self.override, dtype=bool), self.plastic_offset, default)

    def restitution(self):
        """Implied coefficient of restitution `e = 2 t_f sqrt(k_e/m)/pi - 1` of each half-sine pulse."""
        return 2.0 * self.duration * jnp.sqrt(self.stiffness / self.mass) / jnp.pi - 1.0

    def pulse_length(self, velocity):
        """Length of each pulse [s] at contact velocity `velocity` [m/s] on a rigid target.

        `t_f` for a half-sine; for an elastic-plastic component the closed form of MODEL.md
        9.1 (for `n != 1`, that of the linear hardening `k_p`: an estimate).
        """
        phases = contact.pulse_phases(
            velocity, self.mass, self.stiffness, self.yield_force, self.hardening, self.unloading_stiffness
        )
        return jnp.where(self.half_sine, self.duration, phases[2])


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


def _check_window(f: str, part, length, keys) -> None:
    """`part.start`, `part.end` [m] a window inside the projectile, `keys` finite; `f` names it."""
    for key in ("start", "end", *keys):
        _check.finite(f"{f}.{key}", getattr(part, key))
    _check.require(part.start >= 0, f"{f}.start", part.start, "must be >= 0 (the nose)")
    _check.require(part.end > part.start, f"{f}.end", part.end, f"must be > start = {part.start:.6g} m")
    _check.require(
        part.end <= length * (1 + GEOMETRY_TOL),
        f"{f}.end",
        part.end,
        f"must be <= the projectile length {length:.6g} m (the window lies inside the projectile)",
    )


def _pieces(length, segments: Sequence[Segment], distribution: Distribution | None):
    rows = []
    for i, seg in enumerate(segments):
        f = f"projectile.segment[{i}]"
        _check_window(f, seg, length, ("mass", "burst_load"))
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
        _check.require(abs(s[0]) <= GEOMETRY_TOL * length, f"{f}.s", s, "must start at 0 (the nose)")
        _check.require(
            abs(s[-1] - length) <= GEOMETRY_TOL * length,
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


CONTACT_LAWS = ("half-sine", "elastic-plastic")
#: Geometric comparisons (windows, segment and table ends against L) hold to this share of
#: the projectile length L: positions from mixed units ("1.1 cm", "11 mm") differ by rounding.
GEOMETRY_TOL = 1e-9
_PLASTIC_KEYS = ("yield_force", "hardening", "unloading_stiffness", "hardening_exponent")


def _contact_law(c: Component, f: str) -> None:
    """Check the contact-law keys of one component (`f` names it in messages)."""
    if c.contact not in CONTACT_LAWS:
        raise ConfigError(f"{f}.contact = {c.contact!r}: must be one of {list(CONTACT_LAWS)}")
    if c.contact == "half-sine":
        given = [k for k in _PLASTIC_KEYS if getattr(c, k) is not None]
        if given:
            raise ConfigError(
                f"{f}.{given[0]}: only an elastic-plastic component has it (contact = 'half-sine'; "
                "set contact = 'elastic-plastic' or drop the key)"
            )
        if c.contact_duration is None:
            raise ConfigError(f"{f}.contact_duration: missing (required with contact = 'half-sine')")
        _check.finite(f"{f}.contact_duration", c.contact_duration)
        _check.positive(f"{f}.contact_duration", c.contact_duration)
        return
    if c.contact_duration is not None:
        raise ConfigError(
            f"{f}.contact_duration = {c.contact_duration:.6g} s: not used with contact = "
            "'elastic-plastic' (its pulse follows from stiffness, yield_force and hardening); drop it"
        )
    for key in ("yield_force", "hardening"):
        if getattr(c, key) is None:
            raise ConfigError(f"{f}.{key}: missing (required with contact = 'elastic-plastic')")
    for key in _PLASTIC_KEYS:
        if getattr(c, key) is not None:
            _check.finite(f"{f}.{key}", getattr(c, key))
    _check.positive(f"{f}.yield_force", c.yield_force)
    _check.non_negative(f"{f}.hardening", c.hardening)
    if c.unloading_stiffness is not None:
        _check.positive(f"{f}.unloading_stiffness", c.unloading_stiffness)
    if c.hardening_exponent is not None:
        _check.in_range(f"{f}.hardening_exponent", c.hardening_exponent, 0.1, 10.0, "must lie in [0.1, 10]")


def _law_values(c: Component) -> tuple[float, float, float, float, float]:
    """`(duration, F_y, k_p, k_u, n)` of a component, neutral values where its law has none."""
    if c.contact == "half-sine":
        return (c.contact_duration, 1.0, 0.0, c.stiffness, 1.0)
    k_u = c.stiffness if c.unloading_stiffness is None else c.unloading_stiffness
    n = 1.0 if c.hardening_exponent is None else c.hardening_exponent
    return (math.pi * math.sqrt(c.mass / c.stiffness), c.yield_force, c.hardening, k_u, n)


def _components(length, components: Sequence[Component]) -> Components:
    names = [c.name for c in components]
    for i, c in enumerate(components):
        f = f"projectile.component[{i}] ({c.name!r})"
        if names.count(c.name) != 1:
            raise ConfigError(f"{f}.name = {c.name!r}: component names must be unique")
        _check_window(f, c, length, ("mass", "stiffness"))
        _check.positive(f"{f}.mass", c.mass)
        _check.positive(f"{f}.stiffness", c.stiffness)
        _contact_law(c, f)
        if c.plastic_offset is not None:
            _check.non_negative(f"{f}.plastic_offset", c.plastic_offset)
        if i > 0:
            prev = components[i - 1]
            tol = GEOMETRY_TOL * length  # windows from mixed units ("1.1 cm", "11 mm") meet to rounding
            _check.require(
                c.start >= prev.start - tol,
                f"{f}.start",
                c.start,
                f"components must be ordered from the nose (previous starts at {prev.start:.6g} m)",
            )
            _check.require(
                abs(c.start - prev.start) <= tol or c.start >= prev.end - tol,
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
    laws = [_law_values(c) for c in components]
    law = lambda k: jnp.asarray([row[k] for row in laws], dtype=float)  # noqa: E731
    return Components(
        start=as_array("start"),
        end=as_array("end"),
        mass=as_array("mass"),
        stiffness=as_array("stiffness"),
        duration=law(0),
        yield_force=law(1),
        hardening=law(2),
        unloading=law(3),
        exponent=law(4),
        plastic_offset=jnp.asarray(
            [0.0 if c.plastic_offset is None else c.plastic_offset for c in components], dtype=float
        ),
        names=tuple(names),
        stacks_on=tuple(c.stacks_on for c in components),
        override=tuple(c.plastic_offset is not None for c in components),
        contact=tuple(c.contact for c in components),
        unloading_follows=tuple(c.unloading_stiffness is None for c in components),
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
