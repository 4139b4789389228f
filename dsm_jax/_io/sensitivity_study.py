"""Sensitivity study files (TOML) for `dsm-jax sensitivity`: parsing, checks and the report.

```toml
[sensitivity]
config = "substitute_k6.toml"       # or preset = "NAME"
output = "sensitivity.json"         # tornado plot beside it: sensitivity_tornado.png
inputs = ["velocity", "k_e", "t_f", "x_plas", "burst_scale"]
velocity = "107.4 m/s"              # nominal case (default: the scenario's)
velocities = { start = "85 m/s", stop = "150 m/s", num = 14 }   # optional sweep
threshold = "20 kN"                 # optional: adds time_above_threshold_s

[sensitivity.global]                # optional: Sobol indices
samples = 1024                      # base sample N (a power of 2): N (d + 2) solves
k_e = { low = "8000 kN/m", high = "16000 kN/m" }
t_f = { distribution = "normal", mean = "0.107 ms", std = "0.01 ms" }

[model]                             # optional: model options (a preset's too), e.g. max_steps
max_steps = 8192
```

Everything is checked here, in plain Python, before any solve: unknown keys or inputs,
empty or inverted ranges, a non-positive sample count, a unit of the wrong kind all raise
`ConfigError` naming the key, the value and the rule.
"""

import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np

from .._analysis import inputs as _inputs
from .._analysis.global_sensitivity import Normal, Uniform
from .._errors import ConfigError
from .._solver.simulate import Scenario
from .toml import check_keys, read_toml
from .units import to_si

_KEYS = {"config", "preset", "output", "inputs", "velocity", "velocities", "threshold", "global"}
_GLOBAL_SETTINGS = {"samples", "seed", "bootstrap", "level"}
_DISTRIBUTION_KEYS = {"distribution", "low", "high", "mean", "std"}


@dataclasses.dataclass(frozen=True)
class GlobalSpec:
    """`[sensitivity.global]`: distributions (SI) by input name and the sample settings."""

    distributions: dict
    samples: int
    seed: int = 0
    bootstrap: int = 1000
    level: float = 0.95


@dataclasses.dataclass(frozen=True)
class SensitivityStudy:
    """A parsed sensitivity study (paths absolute, values SI)."""

    scenario: Scenario
    output: Path | None
    inputs: tuple[str, ...]
    velocity: float
    velocities: np.ndarray | None
    threshold: float | None
    global_: GlobalSpec | None
    source: Path | None


def _velocities(raw, where: str) -> np.ndarray:
    if isinstance(raw, list):
        if not raw:
            raise ConfigError(f"{where} = []: give at least one velocity")
        values = np.asarray([to_si(f"{where}[{i}]", v, "velocity") for i, v in enumerate(raw)])
    elif isinstance(raw, dict):
        check_keys(raw, {"start", "stop", "num"}, where)
        for key in ("start", "stop", "num"):
            if key not in raw:
                raise ConfigError(f"{where}.{key}: missing (required)")
        num = raw["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 2:
            raise ConfigError(f"{where}.num = {num!r}: must be an integer >= 2")
        start = to_si(f"{where}.start", raw["start"], "velocity")
        stop = to_si(f"{where}.stop", raw["stop"], "velocity")
        if not stop > start:
            raise ConfigError(f"{where} = {raw!r}: stop must be > start (empty or inverted range)")
        values = np.linspace(start, stop, num)
    else:
        raise ConfigError(f"{where} = {raw!r}: must be a list of velocities or {{ start, stop, num }}")
    if not np.all(values > 0):
        raise ConfigError(f"{where} = {raw!r}: every velocity must be > 0 m/s")
    return values


def _distribution(raw, inp: _inputs.Input, where: str, model):
    check_keys(raw, _DISTRIBUTION_KEYS, where)
    kind = raw.get("distribution", "uniform")
    if kind not in ("uniform", "normal"):
        raise ConfigError(f"{where}.distribution = {kind!r}: must be 'uniform' or 'normal'")
    needed, other = (
        (("low", "high"), ("mean", "std")) if kind == "uniform" else (("mean", "std"), ("low", "high"))
    )
    for key in needed:
        if key not in raw:
            raise ConfigError(f"{where}.{key}: missing (a {kind} distribution needs {' and '.join(needed)})")
    for key in other:
        if key in raw:
            raise ConfigError(
                f"{where}.{key}: not a parameter of a {kind} distribution (use {', '.join(needed)})"
            )
    a, b = (to_si(f"{where}.{key}", raw[key], inp.kind) for key in needed)
    try:
        dist = Uniform(a, b) if kind == "uniform" else Normal(a, b)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None
    if kind == "uniform":
        _inputs.check_values(inp, [a, b], model, field=f"{where} (low, high)")
    else:
        _inputs.check_values(inp, [a], model, field=f"{where}.mean")
    return dist


def _integer(raw, key, where, lowest, default):
    value = raw.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < lowest:
        raise ConfigError(f"{where}.{key} = {value!r}: must be an integer >= {lowest}")
    return value


def _global(raw, model) -> GlobalSpec:
    where = "sensitivity.global"
    if not isinstance(raw, dict):
        raise ConfigError(f"{where} = {raw!r}: must be a table")
    if "samples" not in raw:
        raise ConfigError(f"{where}.samples: missing (base sample size N, e.g. 1024)")
    samples = raw["samples"]
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        raise ConfigError(f"{where}.samples = {samples!r}: must be an integer >= 2 (N (d + 2) solves)")
    level = raw.get("level", 0.95)
    if isinstance(level, bool) or not isinstance(level, int | float) or not 0 < level < 1:
        raise ConfigError(f"{where}.level = {level!r}: must be a number in (0, 1)")
    distributions = {}
    for name, table in raw.items():
        if name in _GLOBAL_SETTINGS:
            continue
        inp = _inputs.resolve(name, model, f"{where} input")
        if not isinstance(table, dict):
            raise ConfigError(
                f'{where}.{name} = {table!r}: must be a table, e.g. {{ low = "...", high = "..." }} '
                'or { distribution = "normal", mean = "...", std = "..." }'
            )
        distributions[name] = _distribution(table, inp, f"{where}.{name}", model)
    if not distributions:
        raise ConfigError(
            f'{where}: give at least one input range, e.g. k_e = {{ low = "8000 kN/m", high = "16000 kN/m" }}'
        )
    return GlobalSpec(
        distributions=distributions,
        samples=samples,
        seed=_integer(raw, "seed", where, 0, 0),
        bootstrap=_integer(raw, "bootstrap", where, 2, 1000),
        level=float(level),
    )


def study_from_dict(data: dict, base: Path, source: Path | None = None) -> SensitivityStudy:
    """Build a [`SensitivityStudy`][] from parsed TOML; relative paths are taken from `base`."""
    from .config import load_config, preset
    from .sweep_study import model_overrides

    check_keys(data, {"sensitivity", "model"}, "file")
    if "sensitivity" not in data:
        raise ConfigError("sensitivity: missing table [sensitivity]")
    raw = data["sensitivity"]
    check_keys(raw, _KEYS, "sensitivity")
    if ("config" in raw) == ("preset" in raw):
        raise ConfigError('sensitivity: give exactly one of config = "FILE.toml" or preset = "NAME"')
    if "config" in raw:
        path = (base / raw["config"]).resolve()
        if not path.is_file():
            raise ConfigError(f"sensitivity.config = {raw['config']!r}: no such file ({path})")
        scenario = load_config(path)
    else:
        scenario = preset(raw["preset"])
    # [model]: model options (as in an input file) for a preset or over the config's
    ((_, scenario),) = model_overrides((("study", scenario),), data.get("model"))
    model = scenario.model
    names = raw.get("inputs")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ConfigError(
            f'sensitivity.inputs = {names!r}: must be a non-empty list of input names, e.g. ["k_e", "t_f"]'
        )
    if len(set(names)) != len(names):
        raise ConfigError(f"sensitivity.inputs = {names!r}: an input is named twice")
    inputs = [_inputs.resolve(n, model, f"sensitivity.inputs[{i}]") for i, n in enumerate(names)]
    velocity = scenario.velocity
    if "velocity" in raw:
        velocity = to_si("sensitivity.velocity", raw["velocity"], "velocity")
        if not velocity > 0:
            raise ConfigError(f"sensitivity.velocity = {raw['velocity']!r}: must be > 0 m/s")
    velocities = _velocities(raw["velocities"], "sensitivity.velocities") if "velocities" in raw else None
    every = [velocity, *(() if velocities is None else velocities)]
    for i, inp in enumerate(inputs):
        # nominal refuses k_e or t_f without a component when the components differ
        values = [_inputs.nominal(model, v, inp) for v in every]
        _inputs.check_values(inp, values, model, f"sensitivity.inputs[{i}] = {inp.name!r} (nominal)")
    threshold = None
    if "threshold" in raw:
        threshold = to_si("sensitivity.threshold", raw["threshold"], "force")
        if not threshold >= 0:
            raise ConfigError(f"sensitivity.threshold = {raw['threshold']!r}: must be >= 0 N")
    output = (base / raw["output"]).resolve() if "output" in raw else None
    spec = _global(raw["global"], model) if "global" in raw else None
    return SensitivityStudy(scenario, output, tuple(names), velocity, velocities, threshold, spec, source)


def load_sensitivity_study(path) -> SensitivityStudy:
    """Read a sensitivity study file; paths in it are relative to the file."""
    path = Path(path)
    data = read_toml(path, "study")
    return study_from_dict(data, path.resolve().parent, source=path.resolve())


def output_paths(output: Path, study: SensitivityStudy) -> dict:
    """The files a study writes: `json`, `tornado` and (with a sweep) `velocity` plots."""
    paths = {"json": output, "tornado": output.with_name(output.stem + "_tornado.png")}
    if study.velocities is not None:
        paths["velocity"] = output.with_name(output.stem + "_velocity.png")
    return paths


def check_outputs(output: Path, study: SensitivityStudy, force: bool, where: str, *, flag="--force") -> dict:
    """[`output_paths`][], each refused if it exists (unless `force`); `where` names `output`
    (`"--output"`, `"sensitivity.output"`), the plots are named after it."""
    from .outputs import check_file, check_plot

    paths = output_paths(Path(output), study)
    for key, path in paths.items():
        name = where if key == "json" else f"{where} ({key} plot)"
        (check_file if key == "json" else check_plot)(path, force, name, flag=flag)
    return paths


def run_sensitivity_study(study: SensitivityStudy, output=None, *, force: bool = False) -> dict:
    """Run a study and write its JSON report and plots; returns the report.

    **Raises:** `ConfigError` if no output is given or a file exists without `force`
    (before any solve).
    """
    from .._analysis.global_sensitivity import global_sensitivity
    from .._analysis.sensitivity import local_sensitivity, nominal_and_sweep
    from .._plot.sensitivity import plot_tornado, plot_velocity_sensitivity
    from .outputs import write_text

    where = "output" if output is not None else "sensitivity.output"
    output = Path(output) if output is not None else study.output
    if output is None:
        raise ConfigError("sensitivity.output: missing; give it in [sensitivity] or pass --output FILE")
    paths = check_outputs(output, study, force, where, flag="force=True")
    sc = study.scenario
    if study.velocities is None:
        local = local_sensitivity(sc, study.inputs, study.velocity, threshold=study.threshold)
    else:
        local, sweep = nominal_and_sweep(
            sc, study.inputs, study.velocity, study.velocities, threshold=study.threshold
        )
    report = {"study": str(study.source) if study.source else None, "scenario": sc.name, **local.as_dict()}
    if study.velocities is not None:
        report["velocity_sweep"] = {
            k: v
            for k, v in sweep.as_dict().items()
            if k in ("velocity_m_s", "values", "elasticities", "derivatives", "notes")
        }
    if study.global_ is not None:
        g = study.global_
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = global_sensitivity(
                sc,
                g.distributions,
                g.samples,
                seed=g.seed,
                bootstrap=g.bootstrap,
                level=g.level,
                threshold=study.threshold,
            )
        for w in caught:
            warnings.warn(w.message, w.category, stacklevel=2)
        report["sobol"] = result.as_dict()
        report["sobol_settings"] = result.settings()
        report["sobol_settings"]["warnings"] = sorted({str(w.message) for w in caught})
    report["plots"] = {k: p.name for k, p in paths.items() if k != "json"}
    plot_tornado(local, paths["tornado"], title=f"{sc.name}: local sensitivities at {study.velocity:.4g} m/s")
    if study.velocities is not None:
        plot_velocity_sensitivity(
            sweep, paths["velocity"], title=f"{sc.name}: elasticities along the velocity sweep"
        )
    write_text(output, json.dumps(report, indent=2, allow_nan=False))
    return report
