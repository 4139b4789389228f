"""The one registry of quantities: the SI unit of each kind, and the named continuous inputs
(kind, column, rule, contact law).

Sweeps, sensitivities, the design study and calibration address model inputs by these names
(`dsm_jax._analysis.inputs` resolves and applies them); the calibration study file takes the
same names as `[parameters.NAME]`.
"""

from typing import NamedTuple

import numpy as np

#: Physical kinds of quantity: the SI unit every value of the kind is converted to.
SI_UNITS = {
    "length": "m",
    "time": "s",
    "mass": "kg",
    "velocity": "m/s",
    "force": "N",
    "stiffness": "N/m",
    "damping": "N*s/m",
    "mass_per_length": "kg/m",
    "angle": "rad",
    "stress": "Pa",
    "density": "kg/m^3",
    "energy": "J",
    "impulse": "N*s",
    "dimensionless": "1",
}
#: deg per rad: angles are columns in deg.
DEG = 180.0 / np.pi


class Quantity(NamedTuple):
    """A named input: its pint `kind`, table column suffix, factor from SI to the column's
    unit, and the rule its values obey (`dsm_jax._analysis.inputs.check_values`)."""

    kind: str
    column_suffix: str
    column_factor: float
    rule: str

    @property
    def unit(self) -> str:
        """The SI unit of its values."""
        return SI_UNITS[self.kind]


#: Input name -> its quantity.
QUANTITIES = {
    "velocity": Quantity("velocity", "m_s", 1.0, "positive"),
    "gamma": Quantity("angle", "deg", DEG, "gamma"),
    "xi": Quantity("angle", "deg", DEG, "xi"),
    "m_t": Quantity("mass", "kg", 1.0, "positive"),
    "k_t": Quantity("stiffness", "N_m", 1.0, "non_negative"),
    "c_t": Quantity("damping", "Ns_m", 1.0, "non_negative"),
    "k_e": Quantity("stiffness", "N_m", 1.0, "positive"),
    "stiffness": Quantity("stiffness", "N_m", 1.0, "positive"),
    "t_f": Quantity("time", "s", 1.0, "positive"),
    "yield_force": Quantity("force", "N", 1.0, "positive"),
    "hardening": Quantity("stiffness", "N_m", 1.0, "non_negative"),
    "unloading_stiffness": Quantity("stiffness", "N_m", 1.0, "positive"),
    "hardening_exponent": Quantity("dimensionless", "", 1.0, "exponent"),
    "stack_hardening": Quantity("dimensionless", "", 1.0, "positive"),
    "mass": Quantity("mass", "kg", 1.0, "positive"),
    "position": Quantity("length", "m", 1.0, "position"),
    "x_plas": Quantity("length", "m", 1.0, "non_negative"),
    "burst_scale": Quantity("dimensionless", "", 1.0, "non_negative"),
    "mass_scale": Quantity("dimensionless", "", 1.0, "positive"),
}


def _column_units() -> dict[str, str]:
    """Column suffix -> unit of the column's values, longest suffix first: the inputs' (angles
    in deg) and the summary outputs' (`impulse_Ns`)."""
    units = {
        q.column_suffix: q.unit if q.column_factor == 1.0 else q.column_suffix for q in QUANTITIES.values()
    }
    units["Ns"] = SI_UNITS["impulse"]
    return dict(sorted(((k, v) for k, v in units.items() if k), key=lambda kv: -len(kv[0])))


#: Column suffix -> unit (SI but for angles): `velocity_m_s` is in m/s, `peak_force_N` in N.
COLUMN_UNITS = _column_units()


def column_unit(column: str) -> str | None:
    """Unit of a table column read from its name (`peak_force_N` -> `N`, `gamma_deg` -> `deg`,
    `impulse_Ns` -> `N*s`); None for a column without a unit suffix."""
    for suffix, unit in COLUMN_UNITS.items():
        if column.endswith("_" + suffix):
            return unit
    return None


#: Inputs that belong to a component: all of them, or one by name (`k_e[motor 1]`).
PER_COMPONENT = (
    "k_e",
    "stiffness",
    "t_f",
    "yield_force",
    "hardening",
    "unloading_stiffness",
    "hardening_exponent",
    "mass",
    "position",
)
#: Inputs that only components of one contact law have.
CONTACT_LAW_OF = {
    "t_f": "half-sine",
    "yield_force": "elastic-plastic",
    "hardening": "elastic-plastic",
    "unloading_stiffness": "elastic-plastic",
    "hardening_exponent": "elastic-plastic",
}

#: Inputs a calibration can fit, and whether on a log scale by default (positive values
#: spanning decades); `time_shift` (per curve) is the calibration's own.
CALIBRATED = {
    "k_e": True,
    "stiffness": True,
    "t_f": True,
    "yield_force": True,
    "hardening": True,
    "unloading_stiffness": True,
    "hardening_exponent": False,
    "stack_hardening": True,
    "x_plas": False,
    "burst_scale": True,
    "mass_scale": True,
    "k_t": True,
    "c_t": False,
    "m_t": True,
}
