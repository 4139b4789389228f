"""Batched predictions: the model over many cases (input values) in one compiled program.

[`evaluate_cases`][] checks every value first, picks one time grid for the whole study,
then solves the cases `vmap`ped in chunks of a fixed size (the last one padded), so that one
program serves any number of cases and memory stays bounded by the chunk. With several
local devices each chunk is sharded over them along the case axis (`jax.sharding`). The
cases whose solve ran out of steps are solved again with [`RETRY_STEPS`][] times the limit.
"""

import functools
import math
import warnings

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm  # the plain bar: tqdm.auto warns in kernels without ipywidgets

from .._errors import ConfigError, DurationWarning, SolveError, ValidityWarning
from .._physics.classify import VELOCITY_RANGE, ClassificationInputs, _rules, model_figures
from .._solver.batch import in_chunks
from .._solver.compile import filter_jit
from .._solver.simulate import (
    Scenario,
    _check_times,
    check_memory,
    estimate_duration,
    failure_reasons,
    solved_again,
    spaced_grid,
    step_advice,
    time_grid,
)
from .._solver.solve import is_uniform, solve, still_running
from .._solver.summary import summarize
from . import inputs as _inputs


def _resolved(scenario: Scenario, inputs) -> list:
    """Inputs given by name or as resolved [`Input`][]s."""
    return [_inputs.resolve(i, scenario.model) if isinstance(i, str) else i for i in inputs]


def _column(inputs, values, quantity: str, default):
    """Values [SI] of the cases for a scalar quantity (its column if swept, else `default`)."""
    out = np.full(values.shape[0], float(default))
    for j, inp in enumerate(inputs):
        if inp.quantity == quantity:
            out = values[:, j]
    return out


def _extreme_model(scenario: Scenario, inputs, values, pick: dict):
    """The model with each input in `pick` (quantity -> np.min or np.max) at its extreme."""
    chosen = [(inp, pick[inp.quantity](values[:, j])) for j, inp in enumerate(inputs) if inp.quantity in pick]
    model, _ = _inputs.apply(
        scenario.model, scenario.velocity, [c[0] for c in chosen], [c[1] for c in chosen]
    )
    return model


def study_grid(scenario: Scenario, inputs, values) -> np.ndarray:
    """One output grid [s] for all the cases, long enough for the slowest.

    The duration is [`estimate_duration`][] with the smallest velocity, the longest `t_f`,
    the heaviest and the softest target of the study (an upper bound of every case's
    estimate), and at least the scenario's own `duration`. The spacing is the scenario's
    (when it gives `duration` and `samples`) or that of [`time_grid`][] for the shortest `t_f`.
    `inputs`: names (or resolved inputs); `values`: `(n, len(inputs))` [SI].
    """
    inputs = _resolved(scenario, inputs)
    v_min = float(np.min(_column(inputs, values, "velocity", scenario.velocity)))
    longest = _extreme_model(scenario, inputs, values, {"t_f": np.max, "m_t": np.max, "k_t": np.min})
    duration = max(estimate_duration(longest, v_min), scenario.duration or 0.0)
    if scenario.duration and scenario.samples:
        return spaced_grid(duration, scenario.duration / (scenario.samples - 1))
    finest = _extreme_model(scenario, inputs, values, {"t_f": np.min})
    return time_grid(scenario.replace(model=finest, duration=duration), v_min)


def _one_case(model, inputs, x, ts, threshold, uniform: bool, curves: bool):
    """Summary of one case: `x` [SI] holds the values of `inputs`, then the velocity (traceable)."""
    model, velocity = _inputs.apply(model, x[-1], inputs, x[:-1])
    sol = solve(model, velocity, ts, uniform=uniform)
    out = summarize(model, sol, threshold)
    out["_running"] = still_running(model, sol)
    out["_result"] = sol.result
    out["_finite"] = jnp.all(jnp.isfinite(sol.force))
    if curves:
        out["force"] = sol.force
    return out


@functools.cache
def _program(inputs: tuple, uniform: bool, curves: bool):
    """The compiled batch program of a study (cached: one per input set and output kind)."""

    def batch(model, xs, ts, threshold):
        return jax.vmap(lambda x: _one_case(model, inputs, x, ts, threshold, uniform, curves))(xs)

    return filter_jit(batch, kept=f"sweep/inputs={inputs}/uniform={uniform}/curves={curves}")


def _sharding(devices, chunk: int):
    """A sharding of the case axis over `devices` (None for one device) and the rounded chunk."""
    devices = list(jax.local_devices() if devices is None else devices)
    if len(devices) <= 1:
        return None, chunk
    mesh = jax.sharding.Mesh(np.asarray(devices), ("case",))
    chunk = len(devices) * math.ceil(chunk / len(devices))
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("case")), chunk


def _shown(inp, value: float) -> str:
    """A value for a message, in the unit of the input's column (angles in deg)."""
    if inp.column_factor != 1.0:
        return f"{value * inp.column_factor:.6g} {inp.column.rsplit('_', 1)[-1]}"
    return f"{value:.6g} {inp.unit}"


def describe_cases(inputs, values, rows, index, most: int = 5) -> str:
    """`case N (name = value unit, ...)` for the first `most` of `rows` (a mask or row numbers),
    for messages."""
    rows = np.asarray(rows)
    idx = np.flatnonzero(rows) if rows.dtype == bool else rows
    shown = []
    for i in idx[:most]:
        parts = [f"{inp.name} = {_shown(inp, values[i, j])}" for j, inp in enumerate(inputs)]
        shown.append(f"case {index[i]} ({', '.join(parts) or 'nominal'})")
    more = f" and {idx.size - most} more" if idx.size > most else ""
    return "; ".join(shown) + more


def check_cases(scenario: Scenario, names, values, chunk) -> tuple[tuple, np.ndarray]:
    """The inputs `names` resolved and the `(n, len(names))` case values [SI] checked, before
    any solve: `(inputs, values)`. Raises `ConfigError` naming the argument and the rule."""
    if isinstance(names, str):
        raise ConfigError(f"names = {names!r}: must be a list of input names, not one string")
    inputs = tuple(_inputs.resolve(name, scenario.model, field="names") for name in names)
    if len({inp.name for inp in inputs}) != len(inputs):
        raise ConfigError(f"names = {list(names)!r}: an input is named twice")
    values = np.asarray(values, dtype=float)
    if values.ndim != 2 or values.shape[1] != len(inputs):
        raise ConfigError(
            f"values: shape {values.shape}, expected (n, {len(inputs)}) for names {list(names)}"
        )
    if values.shape[0] == 0:
        raise ConfigError("values: no cases (shape (0, ...)); give at least one row")
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise ConfigError(f"chunk = {chunk!r}: must be an integer >= 1")
    for j, inp in enumerate(inputs):
        _inputs.check_values(inp, values[:, j], scenario.model, field=f"names[{j}] = {inp.name!r}")
    return inputs, values


def classify_cases(scenario: Scenario, inputs, values) -> tuple[np.ndarray, np.ndarray]:
    """Soft/hard class and validity flag of every case (MODEL.md section 3), vectorised.

    The same rules as [`classify`][] (velocities outside 20-150 m/s and half-sine
    restitutions outside `[0, 1]` are not valid): the projectile quantities (`v_ls`, `m_p`, `e`) are computed
    (`vmap`ped) once per distinct value of the inputs that change them, the criteria as arrays.
    `inputs`: names (or resolved inputs); `values`: `(n, len(inputs))` [SI]. Returns
    `(impact, valid)`, arrays of shape `(n,)`.
    """
    impact, valid, _ = _classified(scenario, _resolved(scenario, inputs), values)
    return impact, valid


def _classified(scenario: Scenario, inputs, values):
    """`(impact, valid, restitution_physical)` of every case (see [`classify_cases`][])."""
    velocity = _column(inputs, values, "velocity", scenario.velocity)
    changes = ("mass", "burst_scale", "mass_scale", "k_e", "stiffness", "t_f")
    relevant = [j for j, inp in enumerate(inputs) if inp.quantity in changes]
    keys, group = np.unique(values[:, relevant], axis=0, return_inverse=True)

    def projectile(key):
        model, _ = _inputs.apply(scenario.model, 0.0, [inputs[j] for j in relevant], key)
        v_ls, m_p, _, bad = model_figures(model)
        return v_ls, m_p, jnp.any(bad)

    v_ls, m_p, bad_e = (np.asarray(a)[group.reshape(-1)] for a in jax.vmap(projectile)(jnp.asarray(keys)))
    c = scenario.classification or ClassificationInputs()
    rules = _rules(c, scenario.model.hard, velocity, m_p, v_ls)
    return np.where(rules.soft, "soft", "hard"), rules.valid & ~bad_e, ~bad_e


def evaluate_cases(
    scenario: Scenario,
    names,
    values,
    *,
    ts=None,
    threshold=None,
    chunk: int = 1024,
    curves: bool = False,
    progress: bool = False,
    devices=None,
    index=None,
    failures: str = "raise",
    max_memory=None,
) -> dict[str, np.ndarray]:
    """Evaluate a scenario over many cases in one compiled, chunked program.

    **Arguments:**

    - `scenario`: the [`Scenario`][] whose inputs are varied.
    - `names`: input names (see `dsm_jax._analysis.inputs`: `"velocity"`, `"gamma"`, `"k_e[motor 1]"`).
    - `values`: array of shape `(n, len(names))`, the inputs' values in SI units.
    - `ts`: output times [s] shared by all cases (default: [`study_grid`][]).
    - `threshold`: load threshold [N] for `time_above_threshold_s`.
    - `chunk`: cases per compiled call (bounds memory; rounded up to a multiple of the
      number of devices).
    - `curves`: also return `force` `(n, len(ts))` [N] and `ts` [s].
    - `progress`: show a progress bar with the remaining time (tqdm, on stderr).
    - `devices`: devices to shard the case axis over (default: all local devices).
    - `index`: case numbers used in messages (default `0..n-1`).
    - `failures`: `"raise"` (a `SolveError` naming the failed cases) or `"keep"` (the
      failed cases as rows with NaN outputs, `status = "failed"` and their `error`).
    - `max_memory`: memory limit [bytes, or a text like `"8 GB"`] of the guard run before
      any solve (default `$DSM_JAX_MAX_MEMORY`, else half the machine's memory).

    **Returns:** a dict of numpy arrays of shape `(n,)`: the outputs of `summarize`
    (`peak_force_N`, `t_peak_s`, `impulse_Ns`, `max_deflection_m`, `peak_<component>_N`,
    `time_above_threshold_s`), `impact` (`"soft"`/`"hard"`), `valid`, `in_velocity_range`
    (20-150 m/s), `restitution_physical` (every half-sine `e` in `[0, 1]`), `status`
    (`"ok"`/`"failed"`) and `error` (the solver's message, `""` where it succeeded).

    **Raises:** `ConfigError` for an unknown input, a bad value or an estimated memory
    above the limit (before any solve); `SolveError` naming the cases whose solve failed
    (with `failures = "raise"`). Warns `DurationWarning` for cases still running at the end
    of `ts` and `ValidityWarning` for cases outside the validity range.
    """
    model = scenario.model
    inputs, values = check_cases(scenario, names, values, chunk)
    if threshold is not None and not (np.isfinite(threshold) and threshold >= 0):
        raise ConfigError(f"threshold = {threshold!r}: must be a finite force >= 0 N")
    if failures not in ("raise", "keep"):
        raise ConfigError(f"failures = {failures!r}: must be 'raise' or 'keep'")
    ts = study_grid(scenario, inputs, values) if ts is None else _check_times(ts)
    velocity = _column(inputs, values, "velocity", scenario.velocity)
    n = values.shape[0]
    index = np.arange(n) if index is None else np.asarray(index)
    where = f"{scenario.name}: " if scenario.name else ""

    sharding, chunk = _sharding(devices, chunk)
    # Fewer cases than a chunk: pad to a power of two, so that few programs serve all small studies.
    n_dev = 1 if sharding is None else sharding.mesh.size
    chunk = min(chunk, n_dev * math.ceil(2 ** math.ceil(math.log2(n)) / n_dev))
    check_memory(
        model,
        n,
        ts.size,
        chunk=chunk,
        kept=1 if curves else 0,
        max_memory=max_memory,
        where=f"{where}the study's time grid: ",
    )
    dtype = model.projectile.length.dtype
    xs = np.concatenate([values, velocity[:, None]], axis=1).astype(dtype)
    program = _program(inputs, is_uniform(ts), bool(curves))
    ts_j = jnp.asarray(ts, dtype=dtype)
    threshold_j = None if threshold is None else jnp.asarray(threshold, dtype=dtype)

    def run(model, xs, chunk, bar):
        return in_chunks(
            lambda block: program(model, block, ts_j, threshold_j),
            xs,
            chunk,
            ragged=False,
            sharding=sharding,
            host=True,
            on_chunk=bar.update,
        )

    def solve_again(more, rows):
        m = int(rows.sum())
        small = min(chunk, n_dev * math.ceil(2 ** math.ceil(math.log2(m)) / n_dev))
        kept = 1 if curves else 0
        check_memory(
            more, m, ts.size, chunk=small, kept=kept, max_memory=max_memory, where=f"{where}the retry: "
        )
        with tqdm(total=m, disable=not progress, unit="case", desc="sweep (more steps)") as bar:
            return run(more, xs[rows], small, bar)

    with tqdm(total=n, disable=not progress, unit="case", desc="sweep", smoothing=0.1) as bar:
        result = run(model, xs, chunk, bar)
    result = solved_again(model, result, result["_result"] == diffrax.RESULTS.max_steps_reached, solve_again)

    outcome = result.pop("_result")
    finite = np.asarray(result.pop("_finite"))
    failed = ~np.asarray(diffrax.is_successful(outcome)) | ~finite
    running = result.pop("_running") & ~failed
    if np.any(failed) and failures == "raise":
        reasons = failure_reasons(outcome, failed)
        raise SolveError(
            f"{where}the solve failed for {int(failed.sum())} of {n} cases: "
            f"{describe_cases(inputs, values, failed, index)}: {'; '.join(reasons) or 'non-finite force'}. "
            f"{step_advice(model)}; else check the inputs."
        )
    error = np.full(n, "", dtype=object)
    for i in np.flatnonzero(failed):
        error[i] = "; ".join(failure_reasons(outcome, np.arange(n) == i)) or "non-finite force"
    for key, column in result.items():
        column = np.asarray(column)
        if column.dtype.kind == "f":
            mask = failed.reshape((n,) + (1,) * (column.ndim - 1))
            result[key] = np.where(mask, np.nan, column)
    if np.any(running):
        warnings.warn(
            f"{where}{int(running.sum())} of {n} cases are still going on at the end of the simulated time "
            f"({ts[-1] * 1e3:.4g} ms): {describe_cases(inputs, values, running, index)}; lengthen the time grid",
            DurationWarning,
            stacklevel=2,
        )
    impact, valid, physical_e = _classified(scenario, inputs, values)
    bad_e = ~physical_e
    in_range = (velocity >= VELOCITY_RANGE[0]) & (velocity <= VELOCITY_RANGE[1])
    if not np.all(valid):
        scope = [
            f"{int(k)} outside the stated {VELOCITY_RANGE[0]:g}-{VELOCITY_RANGE[1]:g} m/s"
            for k in [np.sum(~in_range)]
            if k
        ] + [f"{int(k)} with a half-sine restitution outside [0, 1]" for k in [np.sum(bad_e)] if k]
        warnings.warn(
            f"{where}{int((~valid).sum())} of {n} cases are outside the validity range (MODEL.md section 3"
            f"{'; ' + ', '.join(scope) if scope else ''}): "
            f"{describe_cases(inputs, values, ~valid, index)}; see dsm_jax.classify for the reasons",
            ValidityWarning,
            stacklevel=2,
        )
    result["impact"] = impact
    result["valid"] = valid
    result["in_velocity_range"] = in_range
    result["restitution_physical"] = ~bad_e
    result["status"] = np.where(failed, "failed", "ok")
    result["error"] = error.astype(str)
    if curves:
        result["ts"] = np.asarray(ts)
    return result
