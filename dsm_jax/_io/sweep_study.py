"""Sweep study files (TOML): the case list, shards, and the tidy output table (CSV or `.npz`).

```toml
[sweep]
config = "case.toml"          # or preset = "NAME", or configs = [...] / presets = [...]
output = "sweep.csv"          # .csv (one row per case) or .npz (compressed, with the curves)
threshold = "20 kN"           # optional: time above this load per case
[sweep.grid]                  # full factorial over the listed inputs
velocity = { start = "80 m/s", stop = "150 m/s", num = 1000 }
gamma = { values = ["60 deg", "90 deg"] }
[sweep.sample]                # or (also: crossed with the grid) a sample of input ranges
method = "sobol"              # "sobol", "lhs" or "random"
samples = 256
"k_e[motor 1]" = { low = "5000 kN/m", high = "20000 kN/m" }

[model]                       # optional: model options for every case (presets too)
max_steps = 8192
rtol = 1e-7
```

Everything is checked in plain Python before any solve; errors name the key, the value and
the rule. Paths are relative to the study file. With several configs or presets (one per
orientation or target), every case of the grid/sample is run on each, and the `case` column
says which.
"""

import csv
import dataclasses
import itertools
import re
from pathlib import Path

import numpy as np

from .._analysis import inputs as _inputs
from .._analysis.sweep import study_grid
from .._errors import ConfigError
from .._solver.simulate import Scenario, check_memory, spaced_grid
from .._solver.summary import OUTPUTS
from .outputs import check_file, write_with
from .toml import check_keys, read_toml
from .units import to_si

_SWEEP_KEYS = {
    "config", "preset", "configs", "presets", "output", "threshold", "curves", "chunk", "duration",
    "time_points", "grid", "sample",
}  # fmt: skip
_SAMPLE_KEYS = {"method", "samples", "seed"}
_METHODS = ("sobol", "lhs", "random")
_SHARD = re.compile(r"^\s*(\d+)\s*/\s*(\d+)\s*$")


@dataclasses.dataclass(frozen=True)
class SweepStudy:
    """A parsed sweep study: every scenario is run on every row of `values`.

    - `scenarios`: `(label, Scenario)` pairs (the `case` column holds the label).
    - `names`: input names; `values`: `(n, len(names))` [SI], the grid crossed with the sample.
    - `output`: CSV or `.npz` path (or `None`); `curves`: store the force curves (`None`:
      when the output is an `.npz`).
    - `threshold` [N]; `chunk`: cases per compiled call; `duration` [s], `time_points`:
      the time grid (default: [`study_grid`][] over all cases).
    """

    scenarios: tuple[tuple[str, Scenario], ...]
    names: tuple[str, ...]
    values: np.ndarray
    output: Path | None = None
    curves: bool | None = None
    threshold: float | None = None
    chunk: int = 1024
    duration: float | None = None
    time_points: int | None = None
    source: Path | None = None

    @property
    def n_cases(self) -> int:
        """Number of cases: scenarios x rows of `values`."""
        return len(self.scenarios) * self.values.shape[0]


def _int(raw, key, where, minimum):
    value = raw[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{where}.{key} = {value!r}: must be an integer >= {minimum}")
    return value


def _scenarios(raw, base: Path):
    from .config import load_config, preset

    given = [k for k in ("config", "preset", "configs", "presets") if k in raw]
    if len(given) != 1:
        raise ConfigError(
            f"sweep: give exactly one of config, preset, configs, presets (given: {given or 'none'})"
        )
    key = given[0]
    entries = raw[key] if key.endswith("s") else [raw[key]]
    if not isinstance(entries, list) or not entries or not all(isinstance(e, str) for e in entries):
        raise ConfigError(f"sweep.{key} = {raw[key]!r}: must be a non-empty list of strings")
    scenarios = []
    for entry in entries:
        if key.startswith("preset"):
            scenarios.append((entry, preset(entry)))
        else:
            path = (base / entry).resolve()
            if not path.is_file():
                raise ConfigError(f"sweep.{key} = {entry!r}: no such file ({path})")
            scenarios.append((Path(entry).stem, load_config(path)))
    labels = [label for label, _ in scenarios]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"sweep.{key} = {entries!r}: the cases must have different names")
    return tuple(scenarios)


def _grid_axis(name, spec, where, inp) -> np.ndarray:
    if not isinstance(spec, dict):
        raise ConfigError(
            f'{where} = {spec!r}: must be a table, e.g. {{ start = "80 m/s", stop = ..., num = 10 }}'
        )
    if "values" in spec:
        check_keys(spec, {"values"}, where)
        items = spec["values"]
        if not isinstance(items, list) or not items:
            raise ConfigError(f"{where}.values = {items!r}: empty range; give a non-empty list of values")
        return np.asarray([to_si(f"{where}.values[{i}]", x, inp.kind) for i, x in enumerate(items)])
    check_keys(spec, {"start", "stop", "num", "scale"}, where)
    for key in ("start", "stop", "num"):
        if key not in spec:
            raise ConfigError(f"{where}.{key}: missing (give start, stop and num, or values = [...])")
    num = _int(spec, "num", where, 1)
    start = to_si(f"{where}.start", spec["start"], inp.kind)
    stop = to_si(f"{where}.stop", spec["stop"], inp.kind)
    if num > 1 and start == stop:
        raise ConfigError(f"{where}: empty range (start = stop = {spec['start']!r} with num = {num})")
    if num == 1 and start != stop:
        raise ConfigError(f"{where}: num = 1 but start != stop; use values = [...] for a single value")
    scale = spec.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise ConfigError(f"{where}.scale = {scale!r}: must be 'linear' or 'log'")
    if scale == "log":
        if not (start > 0 and stop > 0):
            raise ConfigError(f"{where}: scale = 'log' needs start > 0 and stop > 0")
        return np.geomspace(start, stop, num)
    return np.linspace(start, stop, num)


def _sample(raw, inputs_of, where="sweep.sample"):
    """`(names, values)` of a sampled design over `{low, high}` ranges (scipy.stats.qmc)."""
    from scipy.stats import qmc

    if not isinstance(raw, dict):
        raise ConfigError(f"{where} = {raw!r}: must be a table")
    method = raw.get("method", "sobol")
    if method not in _METHODS:
        raise ConfigError(f"{where}.method = {method!r}: must be one of {list(_METHODS)}")
    if "samples" not in raw:
        raise ConfigError(f"{where}.samples: missing (required: the number of cases to sample)")
    n = _int(raw, "samples", where, 1)
    seed = _int(raw, "seed", where, 0) if "seed" in raw else 0
    names = [k for k in raw if k not in _SAMPLE_KEYS]
    if not names:
        raise ConfigError(
            f'{where}: no input ranges; add e.g. velocity = {{ low = "80 m/s", high = "150 m/s" }}'
        )
    lows, highs, logs = [], [], []
    for name in names:
        inp, spec, w = inputs_of(name, where), raw[name], f"{where}.{name}"
        check_keys(spec, {"low", "high", "scale"}, w)
        for key in ("low", "high"):
            if key not in spec:
                raise ConfigError(f"{w}.{key}: missing (a range needs low and high)")
        low, high = to_si(f"{w}.low", spec["low"], inp.kind), to_si(f"{w}.high", spec["high"], inp.kind)
        if not high > low:
            raise ConfigError(f"{w}: empty range (high = {spec['high']!r} must be > low = {spec['low']!r})")
        scale = spec.get("scale", "linear")
        if scale not in ("linear", "log") or (scale == "log" and not low > 0):
            raise ConfigError(f"{w}.scale = {scale!r}: must be 'linear' or 'log' (log needs low > 0)")
        lows.append(low)
        highs.append(high)
        logs.append(scale == "log")
    d = len(names)
    if method == "sobol":
        unit = qmc.Sobol(d, scramble=True, seed=seed).random(n)
    elif method == "lhs":
        unit = qmc.LatinHypercube(d, seed=seed).random(n)
    else:
        unit = np.random.default_rng(seed).random((n, d))
    lo, hi, log = np.asarray(lows), np.asarray(highs), np.asarray(logs)
    linear = lo + unit * (hi - lo)
    safe = np.where(log, lo, 1.0)
    logged = np.exp(np.log(safe) + unit * np.log(np.where(log, hi / safe, 1.0)))
    return names, np.where(log, logged, linear)


def model_overrides(scenarios, raw, where: str = "model"):
    """The scenarios with the study's `[model]` options (as in an input file's `[model]`) applied.

    Every key of an input file's `[model]` table but `burst_scale` and `mass_scale` (vary
    those as inputs); checked by the model, naming `where`.
    """
    from .config import _model_options

    if raw is None:
        return scenarios
    if not isinstance(raw, dict):
        raise ConfigError(f"{where} = {raw!r}: must be a table of model options, e.g. max_steps = 8192")
    scales = sorted({"burst_scale", "mass_scale"} & set(raw))
    if scales:
        raise ConfigError(
            f"{where}.{scales[0]}: not an option of a study's [model]; vary it as an input (grid or sample)"
        )
    try:
        options = _model_options(raw)
    except ConfigError as err:
        raise ConfigError(str(err).replace("model.", f"{where}.", 1)) from None
    if not options:
        return scenarios
    out = []
    for label, sc in scenarios:
        try:
            model = dataclasses.replace(sc.model, **options)
        except (ConfigError, ValueError, TypeError) as err:
            raise ConfigError(f"{where} ({label}): {err}") from None
        out.append((label, sc.replace(model=model)))
    return tuple(out)


def sweep_from_dict(data: dict, base: Path = Path("."), source: Path | None = None) -> SweepStudy:
    """Build a [`SweepStudy`][] from a parsed study file (`base`: folder of relative paths)."""
    check_keys(data, {"sweep", "model"}, "study")
    if "sweep" not in data:
        raise ConfigError("study: missing [sweep] table")
    raw = data["sweep"]
    check_keys(raw, _SWEEP_KEYS, "sweep")
    scenarios = model_overrides(_scenarios(raw, base), data.get("model"))

    def inputs_of(name, where):
        resolved = [_inputs.resolve(name, sc.model, field=f"{where}.{name}") for _, sc in scenarios]
        return resolved[0]

    if "grid" not in raw and "sample" not in raw:
        raise ConfigError("sweep: give [sweep.grid] and/or [sweep.sample] (the inputs to vary)")
    names, columns = [], []
    if "grid" in raw:
        grid = raw["grid"]
        if not isinstance(grid, dict) or not grid:
            raise ConfigError(f"sweep.grid = {grid!r}: must list at least one input")
        axes = [_grid_axis(k, v, f"sweep.grid.{k}", inputs_of(k, "sweep.grid")) for k, v in grid.items()]
        names += list(grid)
        columns.append(np.asarray(list(itertools.product(*axes)), dtype=float).reshape(-1, len(axes)))
    if "sample" in raw:
        sample_names, sampled = _sample(raw["sample"], inputs_of)
        twice = set(names) & set(sample_names)
        if twice:
            raise ConfigError(f"sweep.sample: {sorted(twice)} also in sweep.grid; vary an input in one table")
        names += sample_names
        columns.append(sampled)
    values = columns[0]
    if len(columns) == 2:  # the grid crossed with the sample
        g, s = columns
        values = np.concatenate([np.repeat(g, len(s), axis=0), np.tile(s, (len(g), 1))], axis=1)
    grid_names = set(raw.get("grid", {}))
    for j, name in enumerate(names):
        where = f"sweep.{'grid' if name in grid_names else 'sample'}.{name}"
        for _, sc in scenarios:
            _inputs.check_values(_inputs.resolve(name, sc.model), values[:, j], sc.model, field=where)

    output = None
    if "output" in raw:
        if not isinstance(raw["output"], str):
            raise ConfigError(f"sweep.output = {raw['output']!r}: must be a path string")
        output = (base / raw["output"]).resolve()
        if output.suffix not in (".csv", ".npz"):
            raise ConfigError(f"sweep.output = {raw['output']!r}: must end in .csv or .npz")
    curves = raw.get("curves")
    if curves is not None and not isinstance(curves, bool):
        raise ConfigError(f"sweep.curves = {curves!r}: must be true or false")
    threshold = None
    if "threshold" in raw:
        threshold = to_si("sweep.threshold", raw["threshold"], "force")
        if not threshold >= 0:
            raise ConfigError(f"sweep.threshold = {raw['threshold']!r}: must be >= 0 N")
    duration = to_si("sweep.duration", raw["duration"], "time") if "duration" in raw else None
    if duration is not None and not duration > 0:
        raise ConfigError(f"sweep.duration = {raw['duration']!r}: must be > 0 s")
    time_points = _int(raw, "time_points", "sweep", 2) if "time_points" in raw else None
    if time_points is not None and duration is None:
        raise ConfigError("sweep.time_points: needs sweep.duration (the grid is [0, duration])")
    return SweepStudy(
        scenarios=scenarios,
        names=tuple(names),
        values=values,
        output=output,
        curves=curves,
        threshold=threshold,
        chunk=_int(raw, "chunk", "sweep", 1) if "chunk" in raw else 1024,
        duration=duration,
        time_points=time_points,
        source=source,
    )


def load_sweep(path) -> SweepStudy:
    """Read a sweep study file (TOML); paths in it are relative to the file."""
    path = Path(path).resolve()
    return sweep_from_dict(read_toml(path, "study"), base=path.parent, source=path)


def parse_shard(text: str) -> tuple[int, int]:
    """`"i/N"` -> `(i, N)`, shard `i` (from 0) of `N`."""
    match = _SHARD.match(str(text))
    if not match or not int(match.group(1)) < int(match.group(2)):
        raise ConfigError(f"--shard = {text!r}: must be I/N with 0 <= I < N, e.g. 0/8")
    return int(match.group(1)), int(match.group(2))


def shard_cases(n_cases: int, shard: tuple[int, int] | None) -> np.ndarray:
    """Case indices of a shard: the `i`-th of `N` contiguous, near-equal blocks of `0..n-1`."""
    if shard is None:
        return np.arange(n_cases)
    i, count = shard
    part = np.array_split(np.arange(n_cases), count)[i]
    if part.size == 0:
        raise ConfigError(f"--shard = {i}/{count}: no cases in this shard (the study has {n_cases})")
    return part


def shard_path(output: Path, shard: tuple[int, int]) -> Path:
    """Default output of a shard: `sweep.csv` -> `sweep.shard-3-of-8.csv`."""
    return output.with_name(f"{output.stem}.shard-{shard[0]}-of-{shard[1]}{output.suffix}")


def study_times(study: SweepStudy) -> np.ndarray:
    """The study's one time grid [s]: the longest duration and finest spacing over its scenarios."""
    if study.duration is not None:
        return np.linspace(0.0, study.duration, study.time_points or 2001)
    grids = [study_grid(sc, study.names, study.values) for _, sc in study.scenarios]
    return spaced_grid(max(g[-1] for g in grids), min(g[1] - g[0] for g in grids))


def run_sweep(
    study: SweepStudy,
    shard=None,
    *,
    progress: bool = False,
    backend: str = "local",
    address: str | None = None,
    max_memory=None,
    **ray_options,
) -> dict[str, np.ndarray]:
    """Evaluate a study (or one shard of it) into a table of columns (numpy arrays).

    Columns: `case_index`, `case`, the inputs with units in their names (`velocity_m_s`
    always), the summary outputs, `impact`, `valid`, `in_velocity_range`,
    `restitution_physical`, `status` and `error`; with `curves`, also `ts` and `force`.
    A case whose solve fails is kept as a row with NaN outputs, `status = "failed"` and the
    solver's message in `error` (both backends; a Ray task lost after its retries raises a
    `SolveError`).
    `max_memory`: the memory guard's limit (see `evaluate_cases`), checked before any solve.
    `backend = "ray"` runs the chunks as tasks on a Ray cluster (`address`: see
    `dsm_jax._analysis.distributed.connect`; default a local instance on 127.0.0.1), with the
    same table as the local run; `ray_options` go to `evaluate_cases_ray` (`chunks_per_task`,
    `max_retries`, `cache_dir`).
    """
    from .._analysis import distributed

    distributed.check_backend(backend)
    if ray_options and backend != "ray":
        raise ConfigError(f"{sorted(ray_options)}: options of backend = 'ray' only")
    if backend == "ray":
        with distributed.connect(address, cache_dir=ray_options.get("cache_dir")):
            return _run_sweep(study, shard, progress, backend, address, ray_options, max_memory)
    return _run_sweep(study, shard, progress, backend, address, ray_options, max_memory)


def _run_sweep(study, shard, progress, backend, address, ray_options, max_memory) -> dict[str, np.ndarray]:
    from .._analysis import distributed

    curves = (
        study.curves if study.curves is not None else bool(study.output and study.output.suffix == ".npz")
    )
    rows = study.values.shape[0]
    cases = shard_cases(study.n_cases, shard)
    if study.duration is not None:  # the grid's size is known: the guard before building it
        points = study.time_points or 2001
        for _, sc in study.scenarios:
            check_memory(
                sc.model,
                cases.size,
                points,
                chunk=study.chunk,
                kept=1 if curves else 0,
                max_memory=max_memory,
                where=f"sweep.time_points = {points}: ",
                output_bytes=8.0 * cases.size * points if curves else None,
            )
    ts = study_times(study)
    first = [_inputs.resolve(n, study.scenarios[0][1].model) for n in study.names]
    parts = []
    for k, (label, sc) in enumerate(study.scenarios):
        mine = cases[(cases >= k * rows) & (cases < (k + 1) * rows)]
        if mine.size == 0:
            continue
        values = study.values[mine - k * rows]
        out = distributed.evaluate(
            backend,
            sc.replace(name=label),
            study.names,
            values,
            ts=ts,
            threshold=study.threshold,
            chunk=study.chunk,
            curves=curves,
            progress=progress,
            index=mine,
            failures="keep",
            max_memory=max_memory,
            **({"address": address, **ray_options} if backend == "ray" else {}),
        )
        table = {"case_index": mine, "case": np.full(mine.size, label)}
        for j, inp in enumerate(first):
            column = values[:, j] * inp.column_factor
            # deg from rad: 12 significant digits, so that 60 deg reads 60.0, not 59.99999999999999
            table[inp.column] = (
                column if inp.column_factor == 1.0 else np.asarray([float(f"{x:.12g}") for x in column])
            )
        if "velocity" not in study.names:
            table["velocity_m_s"] = np.full(mine.size, sc.velocity)
        table.update({k: v for k, v in out.items() if k != "ts"})
        parts.append(table)
    table = concat(parts)
    if curves:
        table["ts"] = ts
    return table


def _order(keys) -> list[str]:
    """Columns in a fixed order: index, case, inputs, outputs, components, threshold, class."""
    tail = [
        "time_above_threshold_s", "impact", "valid", "in_velocity_range", "restitution_physical", "status",
        "error", "force",
    ]  # fmt: skip
    outputs = [k for k in OUTPUTS if k in keys]
    comps = sorted(k for k in keys if k.startswith("peak_") and k not in outputs)
    inputs = [k for k in keys if k not in {"case_index", "case", *outputs, *comps, *tail, "ts"}]
    return ["case_index", "case", *inputs, *outputs, *comps, *[k for k in tail if k in keys]]


def concat(parts: list[dict]) -> dict[str, np.ndarray]:
    """Tables stacked row-wise; a column missing from a part (a component) is NaN there."""
    keys = _order(dict.fromkeys(k for p in parts for k in p if k != "ts"))
    out = {}
    for key in keys:
        pieces = []
        for p in parts:
            n = p["case_index"].shape[0]
            pieces.append(p[key] if key in p else np.full(n, np.nan))
        out[key] = np.concatenate(pieces)
    ts = [p["ts"] for p in parts if "ts" in p]
    if ts:
        out["ts"] = ts[0]
    return out


def check_output(path: Path, force: bool, where: str = "output") -> None:
    """Refuse an existing output (without `force`) or an unknown format, before any solve."""
    if path.suffix not in (".csv", ".npz"):
        raise ConfigError(f"{where} = {str(path)!r}: must end in .csv or .npz")
    check_file(path, force, where)


def write_table(table: dict, path: Path) -> None:
    """Write a table: `.csv` one row per case (no curves), `.npz` compressed with the curves."""
    path = Path(path)
    if path.suffix == ".npz":
        write_with(path, lambda tmp: np.savez_compressed(tmp, **table))
        return
    if "force" in table:
        raise ConfigError(f"output = {str(path)!r}: curves need an .npz output (or set curves = false)")
    keys = list(table)

    def write_csv(tmp: Path) -> None:
        with tmp.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(keys)
            for row in zip(*(table[k].tolist() for k in keys), strict=True):
                writer.writerow("" if isinstance(x, float) and np.isnan(x) else x for x in row)

    write_with(path, write_csv)


def read_table(path) -> dict[str, np.ndarray]:
    """Read a table written by [`write_table`][] (CSV or `.npz`)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"part = {str(path)!r}: no such file")
    if path.suffix == ".npz":
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    table = {}
    for j, key in enumerate(header):
        cells = [r[j] for r in body]
        if key == "case_index":
            table[key] = np.asarray(cells, dtype=int)
        elif key in ("case", "impact", "status", "error"):
            table[key] = np.asarray(cells, dtype=str)
        elif key in ("valid", "in_velocity_range", "restitution_physical"):
            table[key] = np.asarray([c == "True" for c in cells])
        else:
            table[key] = np.asarray([float(c) if c else np.nan for c in cells])
    return table


def merge_tables(study: SweepStudy, paths) -> dict[str, np.ndarray]:
    """The full table from the shard outputs `paths`: every case exactly once, in order."""
    parts = [read_table(p) for p in paths]
    if any("ts" in p and not np.array_equal(p["ts"], parts[0].get("ts")) for p in parts):
        raise ConfigError("parts: the shards have different time grids (ts); were they run from this study?")
    table = concat(parts)
    index = table["case_index"]
    seen, counts = np.unique(index, return_counts=True)
    if np.any(counts > 1):
        raise ConfigError(f"parts: cases {seen[counts > 1][:10].tolist()} appear more than once")
    missing = np.setdiff1d(np.arange(study.n_cases), seen)
    if missing.size or seen.size != study.n_cases:
        raise ConfigError(
            f"parts: {missing.size} of {study.n_cases} cases missing (first: {missing[:10].tolist()}); "
            "run the missing shards first"
        )
    order = np.argsort(index)
    return {k: (v if k == "ts" else v[order]) for k, v in table.items()}
