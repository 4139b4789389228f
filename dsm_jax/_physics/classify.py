"""Soft/hard classification and the validity range of the DSM (MODEL.md section 3).

- Koechlin-Potapov (Eq. 9): soft if `sigma_C/sigma_tC + rho v_i^2/sigma_tC < 1`.
- FAA penetration equation (Eq. 10): no perforation if
  `0.5 m_p (v_i cos beta)^2 <= C_s L_u h^2`; ballistic limit `v_50`.
- Lower limit velocity (Eqs. 18, 19): `v_ls = sqrt(2 E_g / m_pf)`.
- Validity: the soft model for `v_i >= v_ls`, the hard model for `v_ls <= v_i <= v_50`.
"""

import math
import warnings
from dataclasses import dataclass

from .. import _check
from .._errors import ValidityWarning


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
    """The Koechlin-Potapov number `sigma_C/sigma_tC + rho v^2/sigma_tC` (< 1: soft)."""
    return sigma_C / sigma_tC + rho * velocity**2 / sigma_tC


def ballistic_limit(mass, C_s, L_u, h, beta=0.0):
    """`v_50 = sqrt(2 C_s L_u h^2 / m_p) / cos(beta)` [m/s] from the FAA penetration equation."""
    return math.sqrt(2.0 * C_s * L_u * h**2 / mass) / math.cos(beta)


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
    neither, the class follows the target type (rigid: soft, deformable: hard).
    """
    inputs = inputs or ClassificationInputs()
    velocity = float(velocity)
    proj = model.projectile
    v_ls = float(proj.lower_limit_velocity)
    kp = perforates = v50 = None
    soft_votes = []
    if inputs.has_koechlin_potapov:
        kp = float(koechlin_potapov(inputs.sigma_C, inputs.sigma_tC, inputs.rho, velocity))
        soft_votes.append(kp < 1.0)
    if inputs.has_perforation:
        m_p = float(proj.total_mass)
        v50 = ballistic_limit(m_p, inputs.C_s, inputs.L_u, inputs.h, inputs.beta)
        energy = 0.5 * m_p * (velocity * math.cos(inputs.beta)) ** 2
        perforates = energy > inputs.C_s * inputs.L_u * inputs.h**2
        soft_votes.append(not perforates)
    if soft_votes:
        impact = "soft" if all(soft_votes) else "hard"
        basis = "criteria" if len(soft_votes) == 2 else "partial criteria"
    else:
        impact = "hard" if model.hard else "soft"
        basis = "target type"
    used = "hard" if model.hard else "soft"
    reasons = []
    if velocity < v_ls:
        reasons.append(f"v_i = {velocity:.4g} m/s is below the lower limit velocity v_ls = {v_ls:.4g} m/s")
    if used == "hard" and v50 is not None and velocity > v50:
        reasons.append(f"v_i = {velocity:.4g} m/s is above the ballistic limit v_50 = {v50:.4g} m/s")
    if used == "soft" and impact == "hard":
        reasons.append("the criteria classify the impact as hard, but the target is rigid (soft model)")
    return Classification(
        velocity=velocity,
        impact=impact,
        basis=basis,
        koechlin_potapov=kp,
        perforates=perforates,
        v_ls=v_ls,
        v50=v50,
        model=used,
        valid=not reasons,
        reasons=tuple(reasons),
    )


def warn_if_invalid(classification: Classification, stacklevel: int = 3) -> None:
    """Emit a [`ValidityWarning`][] for each reason the impact is outside the validity range."""
    for reason in classification.reasons:
        warnings.warn(f"outside the validity range: {reason}", ValidityWarning, stacklevel=stacklevel)
