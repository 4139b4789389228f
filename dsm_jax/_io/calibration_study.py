"""Calibration study files (TOML): model, reference curves, free parameters, fit settings.

Everything is checked here, in plain Python, before any fit: unknown keys or parameters,
bounds below zero or not enclosing the initial value, missing curve files, curves with NaNs
or non-increasing time all raise `ConfigError` naming the key, the value and the rule.
"""

import dataclasses
import difflib
import math
from pathlib import Path

from .._errors import ConfigError
from .._quantities import CALIBRATED, PER_COMPONENT, QUANTITIES
from .toml import check_keys, read_toml
from .units import to_si

#: Free parameters -> (pint kind, SI unit, log scale by default), from the one registry.
PARAMETERS = {
    **{name: (QUANTITIES[name].kind, QUANTITIES[name].unit, log) for name, log in CALIBRATED.items()},
    "time_shift": ("time", "s", False),
}
_TARGET_PARAMETERS = ("k_t", "c_t", "m_t")
_COMPONENT_PARAMETERS = tuple(n for n in PER_COMPONENT if n in PARAMETERS)
_FILTERS_HELP = "'none', 'cfc60', 'cfc180', 'cfc600', 'cfc1000', 'cfc<N>' or 'butterworth:<Hz>'"


@dataclasses.dataclass(frozen=True)
class CurveSpec:
    """One reference curve of a study (paths absolute, values SI)."""

    file: Path
    velocity: float
    time_unit: str | None = None
    force_unit: str | None = None
    time_shift: float = 0.0
    filter: str = "none"
    data_filtered: bool = False
    config: Path | None = None
    preset: str | None = None
    read_options: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class ParameterSpec:
    """A free parameter: initial value and bounds in SI units.

    `component` restricts `k_e`/`t_f` to one component; `per_component` gives each
    component its own value; `curve` restricts `time_shift` to one curve (index).
    `fixed`: the parameter is set to `initial` (a `value = ...` key) and not fitted, e.g. a
    `k_e` calibrated in an earlier study.
    """

    name: str
    initial: float
    lower: float
    upper: float
    log: bool
    component: str | None = None
    per_component: bool = False
    curve: int | None = None
    fixed: bool = False
    prior: str = "uniform"
    prior_median: float | None = None
    prior_sigma: float | None = None


@dataclasses.dataclass(frozen=True)
class FitSettings:
    """Fit settings (`[fit]`).

    - `method`: `"adam"` (optax Adam with an exponentially decaying learning rate, then the
      polish) or `"levenberg-marquardt"` (the polish's iterations alone, up to `max_steps`).
    - `starts`: starting points (the initial values plus a Latin hypercube or Sobol sample
      inside the bounds), optimised at once with `vmap`.
    - `max_steps`; `tolerance`, `patience`: an Adam start stops when its loss has not
      improved by a relative `tolerance` for `patience` steps (the polish then converges it);
      `lm_tolerance`: Levenberg-Marquardt (method and polish) stops a start when a step
      changes no logit-scaled parameter by more than it, or the loss by less than its square
      (relative).
    - `learning_rate`: Adam's initial step in the transformed (logit) coordinates.
    - `polish`: after Adam, a few Levenberg-Marquardt steps from each start's best point.
    - `peak_weight`: extra weight `1 + peak_weight (F/F_peak)^2` on the samples near peaks.
    - `method = "nuts"`: the posterior by numpyro NUTS after the `optimiser` (`"adam"` or
      `"levenberg-marquardt"`): `chains` x `draws` after `warmup` steps each, `noise`
      (`"gaussian"` or `"ar1"`), `target_accept`; `predict_velocities` [m/s]: the peak force
      band at these velocities.
    """

    method: str = "adam"
    starts: int = 8
    max_steps: int = 2000
    learning_rate: float = 0.1
    tolerance: float = 1e-4
    patience: int = 20
    lm_tolerance: float = 1e-6
    polish: bool = True
    peak_weight: float = 0.0
    sampling: str = "lhs"
    seed: int = 0
    optimiser: str = "adam"
    chains: int = 4
    draws: int = 1000
    warmup: int = 1000
    noise: str = "gaussian"
    target_accept: float = 0.8
    predict_velocities: tuple = ()


@dataclasses.dataclass(frozen=True)
class Study:
    """A parsed calibration study."""

    config: Path | None
    preset: str | None
    output: Path | None
    curves: tuple[CurveSpec, ...]
    parameters: tuple[ParameterSpec, ...]
    fit: FitSettings
    source: Path | None = None


def check_filter(name: str, where: str) -> str:
    """The normalised filter name (`"none"`, `"cfc1000"`, `"butterworth:1000"`): the one grammar
    of [`parse_filter`][dsm_jax._curves.filters.parse_filter]."""
    from .._curves.filters import parse_filter

    return parse_filter(name, where).text


def _curve(raw, where, base: Path) -> CurveSpec:
    allowed = {
        "file", "velocity", "time_unit", "force_unit", "time_shift", "filter", "data_filtered",
        "config", "preset", "unit_system", "format", "time_column", "force_column", "column",
        "interface", "side", "component", "curve",
    }  # fmt: skip
    check_keys(raw, allowed, where)
    if "file" not in raw:
        raise ConfigError(f"{where}.file: missing (required)")
    path = (base / raw["file"]).resolve()
    if not path.is_file():
        raise ConfigError(f"{where}.file = {raw['file']!r}: no such file ({path})")
    if "velocity" not in raw:
        raise ConfigError(f'{where}.velocity: missing (required, e.g. "107.4 m/s")')
    velocity = to_si(f"{where}.velocity", raw["velocity"], "velocity")
    if not velocity > 0:
        raise ConfigError(f"{where}.velocity = {raw['velocity']!r}: must be > 0 m/s")
    if "config" in raw and "preset" in raw:
        raise ConfigError(f"{where}: give either config or preset, not both")
    config = None
    if "config" in raw:
        config = (base / raw["config"]).resolve()
        if not config.is_file():
            raise ConfigError(f"{where}.config = {raw['config']!r}: no such file ({config})")
    read_options = {
        k: raw[k]
        for k in ("unit_system", "format", "time_column", "force_column", "column", "interface", "side",
                  "component", "curve")
        if k in raw
    }  # fmt: skip
    data_filtered = raw.get("data_filtered", False)
    if not isinstance(data_filtered, bool):
        raise ConfigError(f"{where}.data_filtered = {data_filtered!r}: must be true or false")
    return CurveSpec(
        file=path,
        velocity=velocity,
        time_unit=raw.get("time_unit"),
        force_unit=raw.get("force_unit"),
        time_shift=to_si(f"{where}.time_shift", raw["time_shift"], "time") if "time_shift" in raw else 0.0,
        filter=check_filter(raw.get("filter", "none"), f"{where}.filter"),
        data_filtered=data_filtered,
        config=config,
        preset=raw.get("preset"),
        read_options=read_options,
    )


def _parameter(name, raw, where, n_curves) -> ParameterSpec:
    if name not in PARAMETERS:
        close = difflib.get_close_matches(name, list(PARAMETERS), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ConfigError(
            f"{where}: unknown parameter {name!r} (free parameters: {', '.join(PARAMETERS)}){hint}"
        )
    kind, unit, log = PARAMETERS[name]
    if "value" in raw:
        return _fixed_parameter(name, raw, where, kind)
    check_keys(raw, {"initial", "bounds", "component", "per_component", "curve", "scale", "prior", "median",
                     "sigma"}, where)  # fmt: skip
    for key in ("initial", "bounds"):
        if key not in raw:
            raise ConfigError(f"{where}.{key}: missing (required)")
    bounds = raw["bounds"]
    if not isinstance(bounds, list) or len(bounds) != 2:
        raise ConfigError(f"{where}.bounds = {bounds!r}: must be [lower, upper]")
    initial = to_si(f"{where}.initial", raw["initial"], kind)
    lower = to_si(f"{where}.bounds[0]", bounds[0], kind)
    upper = to_si(f"{where}.bounds[1]", bounds[1], kind)
    if name != "time_shift" and lower < 0:
        raise ConfigError(f"{where}.bounds[0] = {bounds[0]!r}: must be >= 0 (a {kind} cannot be negative)")
    if not upper > lower:
        raise ConfigError(f"{where}.bounds = {bounds!r}: upper must be > lower")
    if not lower <= initial <= upper:
        raise ConfigError(f"{where}.initial = {raw['initial']!r}: must lie inside bounds {bounds!r}")
    scale = raw.get("scale", "log" if log and lower > 0 else "linear")
    if scale not in ("log", "linear"):
        raise ConfigError(f"{where}.scale = {scale!r}: must be 'log' or 'linear'")
    if scale == "log" and not lower > 0:
        raise ConfigError(f"{where}.scale = 'log': needs a lower bound > 0 (got {bounds[0]!r})")
    component = raw.get("component")
    per_component = raw.get("per_component", False)
    if (component is not None or per_component) and name not in PER_COMPONENT:
        raise ConfigError(
            f"{where}: component/per_component only apply to {', '.join(_COMPONENT_PARAMETERS)}"
        )
    if component is not None and per_component:
        raise ConfigError(f"{where}: give either component or per_component")
    curve = raw.get("curve")
    if curve is not None:
        if name != "time_shift":
            raise ConfigError(f"{where}.curve: only time_shift is per curve")
        if isinstance(curve, bool) or not isinstance(curve, int) or not 0 <= curve < n_curves:
            raise ConfigError(f"{where}.curve = {curve!r}: must be a curve index in [0, {n_curves - 1}]")
    prior, median, sigma = _prior(raw, where, kind, lower, upper)
    return ParameterSpec(
        name, initial, lower, upper, scale == "log", component, bool(per_component), curve,
        prior=prior, prior_median=median, prior_sigma=sigma,
    )  # fmt: skip


def _prior(raw, where, kind, lower, upper):
    """`prior` ("uniform" on the bounds, "log-uniform", "lognormal" with `median` and `sigma` of ln x)."""
    prior = raw.get("prior", "uniform")
    if prior not in ("uniform", "log-uniform", "lognormal"):
        raise ConfigError(f"{where}.prior = {prior!r}: must be 'uniform', 'log-uniform' or 'lognormal'")
    if prior in ("log-uniform", "lognormal") and not lower > 0:
        raise ConfigError(f"{where}.prior = {prior!r}: needs a lower bound > 0 (got {raw['bounds'][0]!r})")
    if prior != "lognormal":
        for key in ("median", "sigma"):
            if key in raw:
                raise ConfigError(f"{where}.{key}: only for prior = 'lognormal' (prior is {prior!r})")
        return prior, None, None
    for key in ("median", "sigma"):
        if key not in raw:
            raise ConfigError(f"{where}.{key}: missing (required by prior = 'lognormal')")
    median = to_si(f"{where}.median", raw["median"], kind)
    if not median > 0:
        raise ConfigError(f"{where}.median = {raw['median']!r}: must be > 0")
    sigma = raw["sigma"]
    if (
        isinstance(sigma, bool)
        or not isinstance(sigma, int | float)
        or not math.isfinite(sigma)
        or sigma <= 0
    ):
        raise ConfigError(f"{where}.sigma = {sigma!r}: must be a number > 0 (standard deviation of ln x)")
    return prior, median, float(sigma)


def _fixed_parameter(name, raw, where, kind) -> ParameterSpec:
    """`[parameters.NAME] value = ...`: set, not fitted."""
    check_keys(raw, {"value", "component"}, where)
    if name == "time_shift":
        raise ConfigError(f"{where}.value: a fixed time shift belongs in study.curve.time_shift")
    value = to_si(f"{where}.value", raw["value"], kind)
    if value < 0:
        raise ConfigError(f"{where}.value = {raw['value']!r}: must be >= 0 (a {kind} cannot be negative)")
    component = raw.get("component")
    if component is not None and name not in PER_COMPONENT:
        raise ConfigError(f"{where}: component only applies to {', '.join(_COMPONENT_PARAMETERS)}")
    return ParameterSpec(name, value, value, value, False, component, fixed=True)


def _fit(raw) -> FitSettings:
    where = "fit"
    fields = {f.name: f for f in dataclasses.fields(FitSettings)}
    check_keys(raw, set(fields), where)
    values = {}
    for key, value in raw.items():
        if key == "predict_velocities":
            values[key] = _velocities(value)
            continue
        default = fields[key].default
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(f"{where}.{key} = {value!r}: must be true or false")
        elif isinstance(default, str):
            if not isinstance(value, str):
                raise ConfigError(f"{where}.{key} = {value!r}: must be a string")
        elif isinstance(default, int):
            if isinstance(value, bool) or not isinstance(value, int) or value < (0 if key == "seed" else 1):
                raise ConfigError(f"{where}.{key} = {value!r}: must be a positive integer")
        elif isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise ConfigError(f"{where}.{key} = {value!r}: must be a finite number")
        elif value < 0 or (key != "peak_weight" and value == 0):
            raise ConfigError(f"{where}.{key} = {value!r}: must be > 0")
        values[key] = value
    fit = FitSettings(**values)
    if fit.method not in ("adam", "levenberg-marquardt", "nuts"):
        raise ConfigError(f"fit.method = {fit.method!r}: must be 'adam', 'levenberg-marquardt' or 'nuts'")
    if fit.optimiser not in ("adam", "levenberg-marquardt"):
        raise ConfigError(f"fit.optimiser = {fit.optimiser!r}: must be 'adam' or 'levenberg-marquardt'")
    if fit.noise not in ("gaussian", "ar1"):
        raise ConfigError(f"fit.noise = {fit.noise!r}: must be 'gaussian' or 'ar1'")
    if not 0 < fit.target_accept < 1:
        raise ConfigError(f"fit.target_accept = {fit.target_accept!r}: must lie in (0, 1)")
    if fit.chains < 2 and fit.method == "nuts":
        raise ConfigError(f"fit.chains = {fit.chains!r}: must be >= 2 (R-hat compares chains)")
    if fit.sampling not in ("lhs", "sobol"):
        raise ConfigError(f"fit.sampling = {fit.sampling!r}: must be 'lhs' or 'sobol'")
    return fit


def _velocities(value) -> tuple:
    if not isinstance(value, list) or not value:
        raise ConfigError(
            f'fit.predict_velocities = {value!r}: must be a list of velocities, e.g. ["80 m/s"]'
        )
    out = []
    for i, v in enumerate(value):
        si = to_si(f"fit.predict_velocities[{i}]", v, "velocity")
        if not si > 0:
            raise ConfigError(f"fit.predict_velocities[{i}] = {v!r}: must be > 0 m/s")
        out.append(si)
    return tuple(out)


def study_from_dict(data: dict, base: Path, source: Path | None = None) -> Study:
    """Build a [`Study`][] from parsed TOML; relative paths are taken from `base`."""
    check_keys(data, {"study", "parameters", "fit"}, "file")
    if "study" not in data:
        raise ConfigError("study: missing table [study]")
    raw = data["study"]
    check_keys(raw, {"config", "preset", "output", "curve"}, "study")
    if ("config" in raw) == ("preset" in raw):
        raise ConfigError('study: give exactly one of config = "FILE.toml" or preset = "NAME"')
    config = None
    if "config" in raw:
        config = (base / raw["config"]).resolve()
        if not config.is_file():
            raise ConfigError(f"study.config = {raw['config']!r}: no such file ({config})")
    curves_raw = raw.get("curve", [])
    if not isinstance(curves_raw, list) or not curves_raw:
        raise ConfigError("study.curve: needs at least one [[study.curve]]")
    curves = tuple(_curve(c, f"study.curve[{i}]", base) for i, c in enumerate(curves_raw))
    params_raw = data.get("parameters", {})
    if not isinstance(params_raw, dict):
        raise ConfigError("parameters: must be tables [parameters.k_e], ...")
    parameters = tuple(
        _parameter(name, p, f"parameters.{name}", len(curves)) for name, p in params_raw.items()
    )
    if all(p.fixed for p in parameters):
        raise ConfigError("parameters: needs at least one free parameter ([parameters.k_e], ...)")
    output = (base / raw["output"]).resolve() if "output" in raw else None
    return Study(config, raw.get("preset"), output, curves, parameters, _fit(data.get("fit", {})), source)


def load_study(path) -> Study:
    """Read a study file; paths in it are relative to the file."""
    path = Path(path)
    data = read_toml(path, "study")
    return study_from_dict(data, path.resolve().parent, source=path.resolve())
