"""Soft/hard classification and the validity range of the DSM (MODEL.md section 3).

- Koechlin-Potapov (Eq. 9): soft if `sigma_C/sigma_tC + rho v_i^2/sigma_tC < 1`.
- FAA penetration equation (Eq. 10): no perforation if
  `0.5 m_p (v_i cos beta)^2 <= C_s L_u h^2`; ballistic limit `v_50`.
- Lower limit velocity (Eqs. 18, 19): `v_ls = sqrt(2 E_g / m_pf)`.
- Validity: the soft model for `v_i >= v_ls`, the hard model for `v_ls <= v_i <= v_50`.
- Scope: the model is stated for 20-150 m/s (MODEL.md, introduction) and a half-sine pulse
  for a coefficient of restitution `0 <= e <= 1` (`e = 2 t_f sqrt(k_e/m)/pi - 1`); outside,
  the impact is flagged as not valid too.
"""

import math
import warnings
from dataclasses import dataclass

import equinox as eqx
import numpy as np

from .. import _check
from .._errors import ValidityWarning

#: Impact velocities [m/s] the model is stated for (MODEL.md, introduction).
VELOCITY_RANGE = (20.0, 150.0)


@dataclass(frozen=True)
class ClassificationInputs:
    """Material and geometry for the classification (SI units; `None` where unknown).

    - `sigma_C` [Pa]: projectile crush strength; `sigma_tC` [Pa]: target compressive strength;
      `rho` [kg/m^3]: projectile density.
    - `C_s` [Pa]: shear strength; `L_u` [m]: projected projectile perimeter;
      `h` [m]: target thickness; `beta` [rad]: impact angle about the transverse axis.
    """

    sigma_C: float | None = None
    sigma_tC: float | None = None
    rho: float | None = None
    C_s: float | None = None
    L_u: float | None = None
    h: float | None = None
    beta: float = 0.0

    def __post_init__(self):
        for key in ("sigma_C", "sigma_tC", "rho", "C_s", "L_u", "h"):
            value = getattr(self, key)
            if value is not None:
                _check.positive(f"classification.{key}", value)
        _check.in_range(
            "classification.beta",
            self.beta,
            -math.pi / 2 + 1e-9,
            math.pi / 2 - 1e-9,
            "must lie in (-90, 90) deg",
        )

    @property
    def has_koechlin_potapov(self) -> bool:
        return None not in (self.sigma_C, self.sigma_tC, self.rho)

    @property
    def has_perforation(self) -> bool:
        return None not in (self.C_s, self.L_u, self.h)


def koechlin_potapov(sigma_C, sigma_tC, rho, velocity):
    """The Koechlin-Potapov number `sigma_C/sigma_tC + rho v^2/sigma_tC` (< 1: soft; arrays allowed)."""
    return sigma_C / sigma_tC + rho * velocity**2 / sigma_tC


def ballistic_limit(mass, C_s, L_u, h, beta=0.0):
    """`v_50 = sqrt(2 C_s L_u h^2 / m_p) / cos(beta)` [m/s] from the FAA penetration equation.

    `mass` [kg] may be an array (one limit per value); `beta` [rad] is a scalar.
    """
    return np.sqrt(2.0 * C_s * L_u * h**2 / mass) / math.cos(beta)


@dataclass(frozen=True)
class _Rules:
    """The criteria and validity flags of one or many impacts (scalars or arrays of one shape)."""

    koechlin_potapov: np.ndarray | None
    perforates: np.ndarray | None
    v50: np.ndarray | None
    votes: int  # number of criteria evaluated (0: the class follows the target type)
    soft: np.ndarray
    below_v_ls: np.ndarray
    above_v50: np.ndarray
    hard_on_rigid: np.ndarray
    outside_range: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        return ~(self.below_v_ls | self.above_v50 | self.hard_on_rigid | self.outside_range)


def _rules(inputs: ClassificationInputs, hard: bool, velocity, mass, v_ls) -> _Rules:
    """Evaluate the classification rules (NumPy, vectorised over `velocity`, `mass`, `v_ls`).

    `hard`: whether the model in use is the hard (deformable-target) one.
    """
    velocity = np.asarray(velocity, dtype=float)
    soft = np.ones(np.broadcast(velocity, mass, v_ls).shape, bool)
    kp = perforates = v50 = None
    votes = 0
    if inputs.has_koechlin_potapov:
        kp = koechlin_potapov(inputs.sigma_C, inputs.sigma_tC, inputs.rho, velocity)
        soft = soft & (kp < 1.0)
        votes += 1
    if inputs.has_perforation:
        v50 = ballistic_limit(mass, inputs.C_s, inputs.L_u, inputs.h, inputs.beta)
        energy = 0.5 * mass * (velocity * math.cos(inputs.beta)) ** 2
        perforates = energy > inputs.C_s * inputs.L_u * inputs.h**2
        soft = soft & ~perforates
        votes += 1
    if not votes:
        soft = np.full(soft.shape, not hard)
    above = np.zeros(soft.shape, bool) if not hard or v50 is None else velocity > v50
    return _Rules(
        koechlin_potapov=kp,
        perforates=perforates,
        v50=v50,
        votes=votes,
        soft=soft,
        below_v_ls=velocity < v_ls,
        above_v50=above,
        hard_on_rigid=np.zeros(soft.shape, bool) if hard else ~soft,
        outside_range=(velocity < VELOCITY_RANGE[0]) | (velocity > VELOCITY_RANGE[1]),
    )


def model_figures(model):
    """What the classification reads from a model (traceable, `vmap`-able): `v_ls` [m/s],
    the projectile mass `m_p` [kg], the implied restitution `e` of each component and the
    mask of half-sine pulses whose `e` lies outside `[0, 1]` (elastic-plastic components,
    whose restitution the solve computes, are never flagged)."""
    proj = model.projectile
    comp = proj.components
    e = comp.restitution()
    return proj.lower_limit_velocity, proj.total_mass, e, comp.half_sine & ((e < 0.0) | (e > 1.0))


#: [`model_figures`][] compiled: one call instead of a dozen small array operations.
_figures = eqx.filter_jit(model_figures)


@dataclass(frozen=True)
class Classification:
    """Result of [`classify`][]: the impact class, the validity range and why."""

    velocity: float
    impact: str
    basis: str
    koechlin_potapov: float | None
    perforates: bool | None
    v_ls: float
    v50: float | None
    model: str
    valid: bool
    reasons: tuple[str, ...]
    in_velocity_range: bool = True
    unphysical_restitution: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        return {
            "velocity_m_s": self.velocity,
            "impact": self.impact,
            "basis": self.basis,
            "koechlin_potapov": self.koechlin_potapov,
            "perforates": self.perforates,
            "v_ls_m_s": self.v_ls,
            "v50_m_s": self.v50,
            "model": self.model,
            "valid": self.valid,
            "in_velocity_range": self.in_velocity_range,
            "unphysical_restitution": list(self.unphysical_restitution),
            "reasons": list(self.reasons),
        }


def classify(model, inputs: ClassificationInputs | None, velocity: float) -> Classification:
    """Classify one impact and check it against the validity range.

    **Arguments:**

    - `model`: the [`DroneStrikeModel`][] (its projectile gives `m_p`, `E_g`, `m_pf`; its
      target type says which model, soft or hard, is being used).
    - `inputs`: [`ClassificationInputs`][], or `None`.
    - `velocity`: impact velocity `v_i` [m/s].

    Without Koechlin-Potapov or perforation inputs those criteria are not evaluated; with
    neither, the class follows the target type (rigid: soft, deformable: hard). A velocity
    outside [`VELOCITY_RANGE`][] (`in_velocity_range`) and half-sine components whose
    implied restitution lies outside `[0, 1]` (`unphysical_restitution`, their names) make
    the impact not valid, with the reason.
    """
    return classify_velocities(model, inputs, [velocity])[0]


def classify_velocities(
    model, inputs: ClassificationInputs | None, velocities, figures=None
) -> tuple[Classification, ...]:
    """[`classify`][] at each of `velocities` [m/s]: what depends only on the model is
    evaluated once, the rules on all velocities at once. `figures`: the model's
    [`model_figures`][], where a compiled solve has already returned them."""
    inputs = inputs or ClassificationInputs()
    velocities = np.atleast_1d(np.asarray(velocities, dtype=float))
    v_ls, m_p, e, bad_e = (np.asarray(x) for x in (_figures(model) if figures is None else figures))
    v_ls = float(v_ls)
    rules = _rules(inputs, model.hard, velocities, float(m_p), v_ls)
    basis = {0: "target type", 1: "partial criteria", 2: "criteria"}[rules.votes]
    used = "hard" if model.hard else "soft"
    v50 = None if rules.v50 is None else float(rules.v50)
    comp = model.projectile.components
    bad_names = tuple(n for n, bad in zip(comp.names, bad_e, strict=True) if bad)
    restitution_reason = []
    if bad_names:
        shown = ", ".join(f"{n!r} e = {e[comp.names.index(n)]:.4g}" for n in bad_names)
        restitution_reason.append(
            f"unphysical restitution of the half-sine pulse ({shown}; e = 2 t_f sqrt(k_e/m)/pi - 1 "
            "must lie in [0, 1]): check contact_duration, stiffness and mass"
        )

    def each(values):
        """`values` broadcast over the velocities, as a list (`None` stays `None` for each)."""
        if values is None:
            return [None] * velocities.size
        return np.broadcast_to(values, velocities.shape).tolist()

    lo, hi = VELOCITY_RANGE
    rows = zip(
        velocities.tolist(),
        *(each(x) for x in (rules.below_v_ls, rules.above_v50, rules.hard_on_rigid, rules.outside_range)),
        *(each(x) for x in (rules.soft, rules.koechlin_potapov, rules.perforates)),
        strict=True,
    )
    out = []
    for velocity, below, above, hard_on_rigid, outside, soft, kp, perforates in rows:
        reasons = []
        if below:
            reasons.append(
                f"v_i = {velocity:.4g} m/s is below the lower limit velocity v_ls = {v_ls:.4g} m/s"
            )
        if above:
            reasons.append(f"v_i = {velocity:.4g} m/s is above the ballistic limit v_50 = {v50:.4g} m/s")
        if hard_on_rigid:
            reasons.append("the criteria classify the impact as hard, but the target is rigid (soft model)")
        if outside:
            reasons.append(f"v_i = {velocity:.4g} m/s is outside the model's stated range {lo:g}-{hi:g} m/s")
        reasons += restitution_reason
        out.append(
            Classification(
                velocity=velocity,
                impact="soft" if soft else "hard",
                basis=basis,
                koechlin_potapov=None if kp is None else float(kp),
                perforates=None if perforates is None else bool(perforates),
                v_ls=v_ls,
                v50=v50,
                model=used,
                valid=not reasons,
                reasons=tuple(reasons),
                in_velocity_range=not outside,
                unphysical_restitution=bad_names,
            )
        )
    return tuple(out)


def warn_if_invalid(classification: Classification, stacklevel: int = 3) -> None:
    """Emit a [`ValidityWarning`][] for each reason the impact is outside the validity range."""
    for reason in classification.reasons:
        warnings.warn(f"outside the validity range: {reason}", ValidityWarning, stacklevel=stacklevel)
