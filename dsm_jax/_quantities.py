"""The one registry of the named continuous inputs: kind, SI unit, column, rule, contact law.

Sweeps, sensitivities, the design study and calibration address model inputs by these names
(`dsm_jax._analysis.inputs` resolves and applies them); the calibration study file takes the
same names as `[parameters.NAME]`.
"""

import numpy as np

#: Quantity -> (pint kind, SI unit, column suffix, factor SI -> column unit, rule).
QUANTITIES = {
    "velocity": ("velocity", "m/s", "m_s", 1.0, "positive"),
    "gamma": ("angle", "rad", "deg", 180.0 / np.pi, "gamma"),
    "xi": ("angle", "rad", "deg", 180.0 / np.pi, "xi"),
    "m_t": ("mass", "kg", "kg", 1.0, "positive"),
    "k_t": ("stiffness", "N/m", "N_m", 1.0, "non_negative"),
    "c_t": ("damping", "N*s/m", "Ns_m", 1.0, "non_negative"),
    "k_e": ("stiffness", "N/m", "N_m", 1.0, "positive"),
    "stiffness": ("stiffness", "N/m", "N_m", 1.0, "positive"),
    "t_f": ("time", "s", "s", 1.0, "positive"),
    "yield_force": ("force", "N", "N", 1.0, "positive"),
    "hardening": ("stiffness", "N/m", "N_m", 1.0, "non_negative"),
    "unloading_stiffness": ("stiffness", "N/m", "N_m", 1.0, "positive"),
    "hardening_exponent": ("dimensionless", "1", "", 1.0, "exponent"),
    "stack_hardening": ("dimensionless", "1", "", 1.0, "positive"),
    "mass": ("mass", "kg", "kg", 1.0, "positive"),
    "position": ("length", "m", "m", 1.0, "position"),
    "x_plas": ("length", "m", "m", 1.0, "non_negative"),
    "burst_scale": ("dimensionless", "1", "", 1.0, "non_negative"),
    "mass_scale": ("dimensionless", "1", "", 1.0, "positive"),
}


def _column_units() -> dict[str, str]:
    """Column suffix -> unit of the column's values, longest suffix first: the inputs' (angles
    in deg) and the summary outputs' (`impulse_Ns`)."""
    units = {suffix: unit if factor == 1.0 else suffix for _, unit, suffix, factor, _ in QUANTITIES.values()}
    units["Ns"] = "N*s"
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
