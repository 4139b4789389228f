"""Input files (TOML, quantities as strings with units) to [`Scenario`][] objects.

All validation of a file happens here, in plain Python, before any JAX runs: every error
names the key, the value and the rule. Unknown keys are errors.
"""

import math

from .._errors import ConfigError
from .._physics.classify import ClassificationInputs
from .._physics.model import DroneStrikeModel
from .._physics.projectile import CONTACT_LAWS, PHI_BURST, Component, Distribution, Segment, make_projectile
from .._physics.target import DeformableTarget, RigidTarget
from .._solver.simulate import Scenario
from .presets import preset_data, preset_names  # noqa: F401  (preset_names: public, from here)
from .toml import check_keys, read_toml
from .units import to_si

_SCHEMA = {
    "impact": {"velocity", "duration", "samples"},
    "projectile": {"name", "length", "segment", "component", "distribution"},
    "segment": {"start", "end", "mass", "burst_load", "yield_strength", "wall_area", "phi"},
    "component": {
        "name",
        "start",
        "end",
        "mass",
        "stiffness",
        "contact_duration",
        "stacks_on",
        "plastic_offset",
        "contact",
        "yield_force",
        "hardening",
        "unloading_stiffness",
        "hardening_exponent",
    },
    "distribution": {
        "s",
        "s_unit",
        "mass_per_length",
        "mass_per_length_unit",
        "burst_load",
        "burst_load_unit",
    },
    "model": {
        "x_plas",
        "stacking",
        "stack_hardening",
        "adjoint",
        "solver",
        "relative_velocity",
        "target_load",
        "smoothing",
        "burst_scale",
        "mass_scale",
        "rtol",
        "atol",
        "pcoeff",
        "icoeff",
        "contact_weight",
        "max_steps",
    },
    "target": {"type", "gamma", "xi", "mass", "stiffness", "damping"},
    "classification": {"sigma_C", "sigma_tC", "rho", "C_s", "L_u", "h", "beta"},
    "about": {"description", "source", "assumed"},
}
_TOP = {"impact", "projectile", "model", "target", "classification", "about"}


def _need(table: dict, key: str, where: str):
    if key not in table:
        raise ConfigError(f"{where}.{key}: missing (required)")
    return table[key]


def _q(table, key, where, kind, default=None, required=False):
    if key not in table:
        if required:
            raise ConfigError(f"{where}.{key}: missing (required)")
        return default
    return to_si(f"{where}.{key}", table[key], kind)


def _string(table, key, where, default=None, choices=None):
    value = table.get(key, default)
    if value is not None and not isinstance(value, str):
        raise ConfigError(f"{where}.{key} = {value!r}: must be a string")
    if choices is not None and value not in choices:
        raise ConfigError(f"{where}.{key} = {value!r}: must be one of {list(choices)}")
    return value


def _segment(raw: dict, where: str) -> Segment:
    check_keys(raw, _SCHEMA["segment"], where)
    start = _q(raw, "start", where, "length", required=True)
    end = _q(raw, "end", where, "length", required=True)
    mass = _q(raw, "mass", where, "mass", required=True)
    if "burst_load" in raw:
        if "yield_strength" in raw or "wall_area" in raw:
            raise ConfigError(f"{where}: give either burst_load or yield_strength with wall_area")
        burst = _q(raw, "burst_load", where, "force")
    else:
        sigma = _q(raw, "yield_strength", where, "stress")
        area_text = raw.get("wall_area")
        if sigma is None or area_text is None:
            raise ConfigError(f"{where}.burst_load: missing (or give yield_strength and wall_area)")
        area = _area(area_text, where)
        phi = _q(raw, "phi", where, "dimensionless", default=PHI_BURST)
        burst = phi * sigma * area
    return Segment(start, end, mass, burst)


def _area(text, where) -> float:
    from .units import registry

    field = f"{where}.wall_area"
    if not isinstance(text, str):
        raise ConfigError(f'{field} = {text!r}: give an area with a unit, e.g. "12 mm^2"')
    try:
        return float(registry().Quantity(text).to("m^2").magnitude)
    except Exception:  # noqa: BLE001 - pint raises several kinds
        raise ConfigError(f"{field} = {text!r}: must be an area (convertible to m^2)") from None


def _distribution(raw: dict, where: str) -> Distribution:
    check_keys(raw, _SCHEMA["distribution"], where)
    columns = {}
    for key, kind in (
        ("s", "length"),
        ("mass_per_length", "mass_per_length"),
        ("burst_load", "force"),
    ):
        values = _need(raw, key, where)
        unit = raw.get(f"{key}_unit")
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}.{key} = {values!r}: must be a non-empty list of numbers")
        if unit is None:
            raise ConfigError(f"{where}.{key}_unit: missing (the unit of {where}.{key})")
        converted = []
        for i, value in enumerate(values):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(f"{where}.{key}[{i}] = {value!r}: must be a number")
            if not math.isfinite(value):
                raise ConfigError(f"{where}.{key}[{i}] = {value!r}: must be finite")
            converted.append(to_si(f"{where}.{key}[{i}]", value, kind, unit=unit))
        columns[key] = converted
    return Distribution(columns["s"], columns["mass_per_length"], columns["burst_load"])


def _component(raw: dict, where: str) -> Component:
    check_keys(raw, _SCHEMA["component"], where)
    name = _string(raw, "name", where)
    if name is None:
        raise ConfigError(f"{where}.name: missing (required)")
    law = _string(raw, "contact", where, default="half-sine", choices=CONTACT_LAWS)
    return Component(
        name=name,
        start=_q(raw, "start", where, "length", required=True),
        end=_q(raw, "end", where, "length", required=True),
        mass=_q(raw, "mass", where, "mass", required=True),
        stiffness=_q(raw, "stiffness", where, "stiffness", required=True),
        contact_duration=_q(raw, "contact_duration", where, "time", required=law == "half-sine"),
        stacks_on=_string(raw, "stacks_on", where),
        plastic_offset=_q(raw, "plastic_offset", where, "length"),
        contact=law,
        yield_force=_q(raw, "yield_force", where, "force"),
        hardening=_q(raw, "hardening", where, "stiffness"),
        unloading_stiffness=_q(raw, "unloading_stiffness", where, "stiffness"),
        hardening_exponent=_q(raw, "hardening_exponent", where, "dimensionless"),
    )


def _list_of_tables(raw, key, where):
    value = raw.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ConfigError(f"{where}.{key}: must be an array of tables ([[{where}.{key}]])")
    return value


def _target(raw: dict):
    where = "target"
    check_keys(raw, _SCHEMA["target"], where)
    kind = _string(raw, "type", where, default="rigid", choices=("rigid", "deformable"))
    angles = {
        "gamma": _q(raw, "gamma", where, "angle", default=math.pi / 2),
        "xi": _q(raw, "xi", where, "angle", default=0.0),
    }
    if kind == "rigid":
        extra = sorted({"mass", "stiffness", "damping"} & set(raw))
        if extra:
            raise ConfigError(f"target.{extra[0]}: only a deformable target has {extra[0]} (type = 'rigid')")
        return RigidTarget(**angles)
    return DeformableTarget(
        mass=_q(raw, "mass", where, "mass", required=True),
        stiffness=_q(raw, "stiffness", where, "stiffness", required=True),
        damping=_q(raw, "damping", where, "damping", default=0.0),
        **angles,
    )


def _model_options(raw: dict) -> dict:
    where = "model"
    check_keys(raw, _SCHEMA["model"], where)
    options = {}
    for key, kind in (
        ("x_plas", "length"),
        ("smoothing", "dimensionless"),
        ("stack_hardening", "dimensionless"),
    ):
        if key in raw:
            options[key] = to_si(f"{where}.{key}", raw[key], kind)
    for key in ("relative_velocity", "target_load", "adjoint", "stacking", "solver"):
        if key in raw:
            options[key] = _string(raw, key, where)
    for key in ("rtol", "atol", "pcoeff", "icoeff", "contact_weight"):
        if key in raw:
            options[key] = to_si(f"{where}.{key}", raw[key], "dimensionless")
    if "max_steps" in raw:
        value = raw["max_steps"]
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"model.max_steps = {value!r}: must be an integer")
        options["max_steps"] = value
    return options


def scenario_from_dict(data: dict, source: str = "") -> Scenario:
    """Build a [`Scenario`][] from the parsed contents of an input file."""
    check_keys(data, _TOP, "file")
    impact = data.get("impact", {})
    check_keys(impact, _SCHEMA["impact"], "impact")
    velocity = _q(impact, "velocity", "impact", "velocity", required=True)
    if not velocity > 0:
        raise ConfigError(f"impact.velocity = {impact['velocity']!r}: must be > 0 m/s")
    duration = _q(impact, "duration", "impact", "time")
    if duration is not None and not duration > 0:
        raise ConfigError(f"impact.duration = {impact['duration']!r}: must be > 0 s")
    samples = impact.get("samples")
    if samples is not None and (isinstance(samples, bool) or not isinstance(samples, int) or samples < 2):
        raise ConfigError(f"impact.samples = {samples!r}: must be an integer >= 2")

    proj = _need(data, "projectile", "file")
    check_keys(proj, _SCHEMA["projectile"], "projectile")
    length = _q(proj, "length", "projectile", "length", required=True)
    segments = [
        _segment(s, f"projectile.segment[{i}]")
        for i, s in enumerate(_list_of_tables(proj, "segment", "projectile"))
    ]
    components = [
        _component(c, f"projectile.component[{i}]")
        for i, c in enumerate(_list_of_tables(proj, "component", "projectile"))
    ]
    distribution = None
    if "distribution" in proj:
        distribution = _distribution(proj["distribution"], "projectile.distribution")
    if not segments and distribution is None and not components:
        raise ConfigError("projectile: needs [[projectile.segment]], [projectile.distribution] or components")

    options = _model_options(data.get("model", {}))
    raw_model = data.get("model", {})
    scales = {
        key: to_si(f"model.{key}", raw_model[key], "dimensionless")
        for key in ("burst_scale", "mass_scale")
        if key in raw_model
    }
    projectile = make_projectile(
        length,
        segments,
        distribution,
        components,
        name=_string(proj, "name", "projectile", "projectile"),
        **scales,
    )
    model = DroneStrikeModel(projectile, _target(data.get("target", {})), **options)

    classification = None
    if "classification" in data:
        raw = data["classification"]
        where = "classification"
        check_keys(raw, _SCHEMA["classification"], where)
        kinds = {
            "sigma_C": "stress",
            "sigma_tC": "stress",
            "rho": "density",
            "C_s": "stress",
            "L_u": "length",
            "h": "length",
            "beta": "angle",
        }
        values = {k: to_si(f"{where}.{k}", raw[k], kinds[k]) for k in raw}
        classification = ClassificationInputs(**values)

    about = data.get("about", {})
    check_keys(about, _SCHEMA["about"], "about")
    return Scenario(
        model=model,
        velocity=velocity,
        duration=duration,
        samples=samples,
        classification=classification,
        name=projectile.name,
        source=source,
        about=dict(about),
    )


def load_config(path) -> Scenario:
    """Read an input file (TOML with units) into a [`Scenario`][].

    **Raises:** `ConfigError` naming the key, the value and the rule (or the TOML syntax error).
    """
    data = read_toml(path, "config")
    return scenario_from_dict(data, source=str(path))


def preset(name: str) -> Scenario:
    """A shipped preset by name (see [`preset_names`][dsm_jax.preset_names] or `dsm-jax presets`)."""
    return scenario_from_dict(preset_data(name), source=f"preset:{name}")
