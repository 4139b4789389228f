"""Scenarios (model + impact conditions) and the checked entry point [`simulate`][]."""

import dataclasses
import functools
import math
import os
import re
import warnings
from collections.abc import Callable

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _check
from .._errors import ConfigError, DurationWarning, SolveError
from .._physics.classify import ClassificationInputs, classify_velocities, model_figures, warn_if_invalid
from .._physics.model import DroneStrikeModel
from .batch import curve_chunk, in_chunks, replace_rows
from .compile import filter_jit
from .solve import ImpactSolution, is_uniform, solve, still_running
from .summary import OUTPUT_FIELDS

#: Arrays on the output grid kept per case in a [`Prediction`][]: force, s, v, y.
KEPT_ARRAYS = 4
#: The curves of an [`ImpactSolution`][] besides the force: `s(t)` [m], `v(t)` [m/s], `y(t)` [m].
CURVES = ("crushed_length", "relative_velocity", "target_displacement")
#: Float64 words of working memory per output time and case while solving: the
#: interpolation of the steps onto the grid and its temporaries (the issue-15 measurement,
#: 20.9 GB for one case of 10^8 samples, is about 26 words per sample).
WORK_WORDS = 26
#: Factor on `model.max_steps` of the second try of the cases whose solve ran out of steps.
#: The steps a solve needs follow from the problem: a stacked pair of elastic-plastic bodies
#: ringing through a long plastic crush needs ~40 steps per period of the pair for as long as
#: the crush lasts (issue 15: 581-797 accepted steps where 1,024 with the rejected ones ran
#: out); the second try costs only the cases that need it.
RETRY_STEPS = 8
#: Environment variable giving the memory limit [bytes] of the guard (suffixes k, M, G, T).
MEMORY_ENV = "DSM_JAX_MAX_MEMORY"
_BYTES = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:e[+-]?[0-9]+)?)\s*([kmgt]?)i?b?\s*$", re.IGNORECASE)


def memory_limit(max_memory=None, *, field: str = "max_memory") -> int:
    """The memory limit [bytes] of the guard: `max_memory`, else `$DSM_JAX_MAX_MEMORY`, else
    half the machine's physical memory (`os.sysconf`; 8 GiB where that is unknown).

    A number of bytes, or a text with a suffix (`"8 GB"`, `"512M"`).
    """
    raw, where = max_memory, field
    if raw is None and os.environ.get(MEMORY_ENV):
        raw, where = os.environ[MEMORY_ENV], MEMORY_ENV
    if raw is None:
        try:
            return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")) // 2
        except (ValueError, OSError, AttributeError):
            return 8 * 2**30
    if isinstance(raw, bool):
        raise ConfigError(f"{where} = {raw!r}: must be a number of bytes or a text like '8 GB'")
    if isinstance(raw, int | float):
        value = float(raw)
    else:
        match = _BYTES.match(str(raw))
        if not match:
            raise ConfigError(f"{where} = {raw!r}: must be a number of bytes or a text like '8 GB'")
        value = float(match.group(1)) * 1024 ** "_kmgt".index(match.group(2).lower() or "_")
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{where} = {raw!r}: must be > 0 bytes")
    return int(value)


def _state_words(model: DroneStrikeModel) -> int:
    """Float64 words saved per solver step: the state (s, v, y, w, three per body, the impulse) and its rates."""
    return 2 * (4 + 3 * model.projectile.components.count + 2)


def memory_estimate(model: DroneStrikeModel, cases: int, samples: int, *, chunk: int, kept: int) -> int:
    """Estimated peak memory [bytes] of solving `cases` cases on `samples` output times.

    `kept` arrays on the grid per case stay in the result (`cases x samples x 8 bytes x kept`);
    each of the `chunk` cases solved at once adds its working arrays on the grid
    ([`WORK_WORDS`][] per sample) and the solver's saved steps (`max_steps + 1` states).
    """
    at_once = min(int(cases), int(chunk))
    work = WORK_WORDS * samples + (model.max_steps + 1) * _state_words(model)
    return 8 * (int(cases) * int(samples) * kept + at_once * work)


def _size(n: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} B"


def check_memory(
    model: DroneStrikeModel,
    cases: int,
    samples: int,
    *,
    chunk: int,
    kept: int,
    max_memory=None,
    where: str = "",
    output_bytes: float | None = None,
) -> int:
    """Refuse (`ConfigError`, before any solve) a run whose [`memory_estimate`][] exceeds
    [`memory_limit`][]; returns the estimate [bytes]. `output_bytes`: the size of the files it
    would write, named in the message.
    """
    need = memory_estimate(model, cases, samples, chunk=chunk, kept=kept)
    limit = memory_limit(max_memory)
    if need > limit:
        out = f", output about {_size(output_bytes)}" if output_bytes else ""
        raise ConfigError(
            f"{where}{cases} case(s) x {samples} time samples: estimated memory {_size(need)}{out}, "
            f"above the limit of {_size(limit)} (max_memory or ${MEMORY_ENV}; default half the "
            "machine's memory): lower the samples (impact.samples, sweep.time_points), the duration, "
            "the number of cases or the chunk, or raise the limit"
        )
    return need


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A model with its impact conditions: what an input file or a preset describes.

    - `model`: the [`DroneStrikeModel`][].
    - `velocity`: default impact velocity `v_i` [m/s].
    - `duration` [s], `samples`: output grid (`None`: estimated, see [`time_grid`][]).
    - `classification`: inputs of the soft/hard classification, or `None`.
    - `name`, `source`: description and the file it came from.
    """

    model: DroneStrikeModel
    velocity: float
    duration: float | None = None
    samples: int | None = None
    classification: ClassificationInputs | None = None
    name: str = ""
    source: str = ""
    about: dict = dataclasses.field(default_factory=dict)

    def replace(self, **changes) -> "Scenario":
        """A copy with some fields changed (the scenario itself is never modified)."""
        return dataclasses.replace(self, **changes)


def estimate_duration(model: DroneStrikeModel, velocity: float) -> float:
    """Simulated time [s] long enough for the crush, every pulse and (hard) half a target period."""
    comp = model.projectile.components
    pulse = float(jnp.max(comp.pulse_length(velocity))) if comp.count else 0.0
    duration = 1.5 * float(model.projectile.length) / velocity + 1.5 * pulse
    if model.hard:
        tgt = model.target
        if float(tgt.stiffness) > 0:
            duration += math.pi * math.sqrt(float(tgt.mass) / float(tgt.stiffness))
    return duration


def time_grid(scenario: Scenario, velocity: float | None = None) -> np.ndarray:
    """The scenario's output grid [s]: `samples` points on `[0, duration]`.

    Defaults: `duration` from [`estimate_duration`][] at the (smallest) velocity; `samples`
    giving at least 50 points per shortest pulse, rounded up to a multiple of 500 plus 1
    (so that neighbouring velocities share one compiled program).
    """
    duration, samples = grid_size(scenario, velocity)
    return np.linspace(0.0, duration, samples)


def spaced_grid(duration: float, spacing: float) -> np.ndarray:
    """The uniform grid [s] on `[0, duration]` with the fewest points spaced at most `spacing` [s]."""
    return np.linspace(0.0, duration, math.ceil(duration / spacing - 1e-9) + 1)


def grid_size(scenario: Scenario, velocity: float | None = None) -> tuple[float, int]:
    """`(duration [s], samples)` of [`time_grid`][], without building the grid."""
    velocity = scenario.velocity if velocity is None else velocity
    duration = scenario.duration or estimate_duration(scenario.model, velocity)
    samples = scenario.samples
    if samples is None:
        comp = scenario.model.projectile.components
        dt = float(jnp.min(comp.duration)) / 50 if comp.count else duration / 1000
        samples = 500 * math.ceil(max(duration / dt, 1000) / 500) + 1
        samples = min(samples, 20001)
    return duration, int(samples)


@dataclasses.dataclass(frozen=True)
class Prediction:
    """What [`simulate`][] returns: curves and diagnostics as numpy arrays (SI units).

    For several velocities every array has a leading axis of length `n`; `ts` is shared.
    `solution` holds the raw [`ImpactSolution`][], `classification` one entry per velocity.

    The curves `crushed_length`, `relative_velocity` and `target_displacement` are solved
    for on first access (the same solve again, returning them), unless
    `simulate(..., curves=True)` returned them at once; until then `solution` holds `None`
    for them.
    """

    velocity: np.ndarray
    ts: np.ndarray
    force: np.ndarray
    solution: ImpactSolution
    classification: tuple
    component_names: tuple[str, ...]
    _curves: Callable[[], dict] | None = dataclasses.field(default=None, repr=False, compare=False)
    _solved_curves: dict = dataclasses.field(default_factory=dict, repr=False, compare=False)

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        if name in CURVES and self._curves is not None:
            if not self._solved_curves:
                self._solved_curves.update(self._curves())
            return self._solved_curves[name]
        try:
            return np.asarray(getattr(self.solution, name))
        except AttributeError:
            raise AttributeError(f"Prediction has no attribute {name!r}") from None

    @property
    def valid(self) -> np.ndarray:
        return np.asarray([c.valid for c in self.classification])

    def diagnostics(self) -> list[dict]:
        """One dict per velocity: scalar diagnostics with units in the keys.

        Besides the outputs: `impact`, `valid`, `in_velocity_range` (20-150 m/s) and the
        `reasons` of an invalid impact; per component `restitution_physical` (a half-sine
        `e` in `[0, 1]`) and a `note` saying why `t0_s` (the component not reached) or the
        `restitution` (still in contact, or no approach) is NaN.
        """
        sol = jax.tree.map(np.asarray, self.solution)
        batched = self.velocity.ndim == 1
        rows = []
        for j, v in enumerate(np.atleast_1d(self.velocity)):

            def pick(a, j=j):
                return a[j] if batched else a

            c = self.classification[j]

            row = {
                "velocity_m_s": float(v),
                **{name: float(pick(getattr(sol, field))) for name, field in OUTPUT_FIELDS.items()},
                "crush_end_s": float(pick(sol.crush_end_time)),
                "num_steps": int(pick(sol.num_steps)),
                "components": [
                    {
                        "name": name,
                        "t0_s": float(pick(sol.contact_time)[i]),
                        "V_m_s": float(pick(sol.contact_velocity)[i]),
                        "restitution": float(pick(sol.restitution)[i]),
                        "restitution_physical": name not in c.unphysical_restitution,
                        "peak_force_N": float(pick(sol.component_peak)[i]),
                        "flattening_m": float(pick(sol.flattening)[i]),
                        "note": _contact_note(
                            bool(pick(sol.reached)[i]),
                            float(pick(sol.crush_end_time)),
                            self.ts[-1],
                            float(pick(sol.restitution)[i]),
                            bool(pick(sol.in_contact)[i]),
                        ),
                    }
                    for i, name in enumerate(self.component_names)
                ],
                "impact": c.impact,
                "valid": c.valid,
                "in_velocity_range": c.in_velocity_range,
                "reasons": list(c.reasons),
            }
            rows.append(row)
        return rows


def _contact_note(reached: bool, crush_end: float, t_end: float, restitution: float, in_contact: bool) -> str:
    """Why a component has no contact time `t0` or no restitution (NaN); "" when it has both."""
    if reached and in_contact:
        return f"restitution: still in contact at the end of the simulated time ({t_end * 1e3:.4g} ms)"
    if reached and math.isnan(restitution):
        return "restitution: none, it met the other body without approach (touching it from the start)"
    if reached:
        return ""
    if math.isfinite(crush_end):
        return (
            f"not reached: the rear part stopped (or was used up) at {crush_end * 1e3:.4g} ms, "
            "before the crush front got to it"
        )
    return f"not reached within the simulated time ({t_end * 1e3:.4g} ms): lengthen impact.duration"


class _Checks(eqx.Module):
    """What `simulate` reads of each solve besides the solution, computed in its program."""

    running: jnp.ndarray  # the impact is still going on at ts[-1]
    succeeded: jnp.ndarray  # diffrax's result is a success and the force finite
    out_of_steps: jnp.ndarray  # the solve stopped at max_steps


def _solve_and_check(model, velocity, ts, uniform: bool, batched: bool, curves: bool):
    """The solution, its [`_Checks`][] and the model's [`model_figures`][] (one program).

    Without `curves` the solution's [`CURVES`][] are `None`: written out on every output time
    they cost a fifth of a batch's solve. In a batch (`batched`) the solution comes without
    its grid `ts` and without the figures: neither depends on the velocity, and repeated per
    curve they cost a tenth of the solve. The caller puts `ts` back and the classification
    computes the figures once.
    """
    sol = solve(model, velocity, ts, uniform=uniform)
    checks = _Checks(
        running=still_running(model, sol),
        succeeded=diffrax.is_successful(sol.result) & jnp.all(jnp.isfinite(sol.force)),
        out_of_steps=sol.result == diffrax.RESULTS.max_steps_reached,
    )
    if not curves:
        sol = dataclasses.replace(sol, **dict.fromkeys(CURVES))
    if batched:
        return dataclasses.replace(sol, ts=None), checks
    return sol, checks, model_figures(model)


@functools.cache
def _compiled(batched: bool, uniform: bool, curves: bool):
    one = functools.partial(_solve_and_check, uniform=uniform, batched=batched, curves=curves)
    name = f"simulate/batched={batched}/uniform={uniform}/curves={curves}"
    if batched:
        return filter_jit(eqx.filter_vmap(one, in_axes=(None, 0, None)), kept=name)
    return filter_jit(one, kept=name)


def _check_times(ts) -> np.ndarray:
    arr = np.asarray(ts, dtype=float)
    _check.require(arr.ndim == 1 and arr.size >= 2, "ts", arr, "must be a 1-D grid of >= 2 times")
    _check.finite("ts", arr)
    _check.strictly_increasing("ts", arr)
    _check.require(arr[0] >= 0, "ts", arr, "must start at t >= 0 (t = 0 is first contact)")
    return arr


def _check_velocities(velocity) -> np.ndarray:
    arr = np.asarray(velocity, dtype=float)
    _check.require(arr.ndim <= 1 and arr.size >= 1, "velocity", arr, "must be a scalar or a 1-D array")
    _check.finite("velocity", arr)
    _check.require(bool(np.all(arr > 0)), "velocity", arr, "must be > 0 m/s")
    return arr


def _velocities(v: np.ndarray) -> str:
    """The velocities named in a message: all of them when few, else count and range."""
    if v.size <= 8:
        return "v_i = " + ", ".join(f"{x:.6g}" for x in v) + " m/s"
    return f"{v.size} velocities between {v.min():.6g} and {v.max():.6g} m/s"


def failure_reasons(result: diffrax.RESULTS, failed) -> list[str]:
    """The distinct diffrax messages (sorted) of the cases in `failed` (a mask over `result`'s batch).

    Read through the public API only: [`diffrax.is_successful`][] and the message of each
    result (`diffrax.RESULTS[item]`); successful cases add no message.
    """
    ok = np.asarray(diffrax.is_successful(result))
    batched = ok.ndim > 0
    reasons = set()
    for i in np.flatnonzero(np.atleast_1d(failed) & ~np.atleast_1d(ok)):
        item = jax.tree.map(lambda x, i=i: np.asarray(x[i]), result) if batched else result
        reasons.add(diffrax.RESULTS[item])
    return sorted(reasons)


def with_more_steps(model: DroneStrikeModel) -> DroneStrikeModel:
    """The model of the second try: [`RETRY_STEPS`][] times its `max_steps`."""
    return dataclasses.replace(model, max_steps=RETRY_STEPS * model.max_steps)


def solved_again(model: DroneStrikeModel, result, out_of_steps, solve_again):
    """`result` after the second try of its cases whose solve ran out of steps.

    `out_of_steps`: the mask of those cases (a batch's), or one bool (one case);
    `solve_again(more, rows)` solves the cases of the mask `rows` on `more`, the model with
    [`RETRY_STEPS`][] times its `max_steps` (and runs the memory guard for them first).
    Their results replace those rows of `result` (all of it for one case); without such
    cases `result` is returned.
    """
    out_of_steps = np.asarray(out_of_steps)
    rows = np.atleast_1d(out_of_steps)
    if not np.any(rows):
        return result
    again = solve_again(with_more_steps(model), rows)
    return replace_rows(result, rows, again) if out_of_steps.ndim else again


def step_advice(model: DroneStrikeModel) -> str:
    """The remedy a solve failure names: the step limits tried and the tolerance."""
    return (
        f"Raise model.max_steps (tried {model.max_steps} and {RETRY_STEPS * model.max_steps}) "
        "or loosen model.rtol if the step limit was hit"
    )


def _raise_failures(
    sol: ImpactSolution, succeeded, velocities: np.ndarray, name: str, model: DroneStrikeModel
) -> None:
    bad = ~np.atleast_1d(np.asarray(succeeded))
    if not np.any(bad):
        return
    finite = np.atleast_1d(np.all(np.isfinite(np.asarray(sol.force)), axis=-1))
    v = _velocities(np.atleast_1d(velocities)[bad])
    reason = "; ".join(failure_reasons(sol.result, bad))
    if not np.all(np.atleast_1d(finite)[bad]) and not reason:
        reason = "non-finite force (check the inputs)"
    raise SolveError(
        f"{name or 'scenario'}: the solve failed at {v}: "
        f"{reason or 'non-finite force'}. {step_advice(model)}."
    )


def _warn_truncated(running, velocities, ts) -> None:
    running = np.atleast_1d(np.asarray(running))
    if np.any(running):
        v = np.atleast_1d(velocities)[running]
        warnings.warn(
            f"at {_velocities(v)} the impact is still going on at the end "
            f"of the simulated time ({ts[-1] * 1e3:.4g} ms): lengthen impact.duration or ts",
            DurationWarning,
            stacklevel=3,
        )


def _solve_checked(model, v, ts, *, uniform, curves, chunk, samples, where, max_memory):
    """`(solution, checks, *figures)` of [`_solve_and_check`][] for the velocities `v` (NumPy,
    a scalar or `(n,)`, in chunks of `chunk`) on the grid `ts` (NumPy, the model's dtype),
    after the second try of the cases that ran out of steps (the memory guard run first)."""

    def solved(model, v):
        run = _compiled(v.ndim == 1, uniform, curves)
        v = np.asarray(v, dtype=ts.dtype)  # numpy in: jit's own transfer, no eager jnp.asarray
        if v.ndim == 1:  # joined on the host: the NumPy arrays the Prediction holds anyway
            return in_chunks(lambda x: run(model, x, ts), v, chunk, host=True)
        return run(model, v, ts)

    def solve_again(more, rows):
        check_memory(
            more, int(rows.sum()), samples, chunk=chunk, kept=KEPT_ARRAYS, max_memory=max_memory, where=where
        )
        return solved(more, v[rows] if v.ndim else v)

    first = solved(model, v)
    return solved_again(model, first, first[1].out_of_steps, solve_again)


def _curves(model, v, ts, **options) -> dict:
    """The [`CURVES`][] (NumPy) of [`_solve_checked`][]: the same solve, returning them."""
    sol = _solve_checked(model, v, ts, curves=True, **options)[0]
    return {name: np.asarray(getattr(sol, name)) for name in CURVES}


def simulate(
    scenario: Scenario, velocity=None, ts=None, *, warn: bool = True, max_memory=None, curves: bool = False
) -> Prediction:
    """Predict the contact force-time curve(s) of a scenario.

    **Arguments:**

    - `scenario`: a [`Scenario`][] (from [`load_config`][] or [`preset`][]).
    - `velocity`: impact velocity [m/s], a scalar or an array of shape `(n,)`
      (default: the scenario's). An array is solved in one `vmap`ped program.
    - `ts`: output times [s] (default: [`time_grid`][] at the smallest velocity).
    - `warn`: emit a [`ValidityWarning`][] for velocities outside the validity range (or
      the model's stated 20-150 m/s, or a half-sine restitution outside `[0, 1]`).
    - `max_memory`: memory limit [bytes, or a text like `"8 GB"`] of the guard run before
      any solve (default `$DSM_JAX_MAX_MEMORY`, else half the machine's memory).
    - `curves`: return `s(t)`, `v(t)`, `y(t)` from the same solve. By default they are
      solved for when first read from the prediction: most uses need the force and the
      diagnostics only, and the curves add a fifth to a batch's solve.

    **Returns:** a [`Prediction`][] with `ts`, `force` (N, shape `(len(ts),)` or
    `(n, len(ts))`) and the diagnostics.

    **Raises:** `ConfigError` on bad input or an estimated memory above the limit (before
    any solve); `SolveError` naming the velocities whose solve failed.
    """
    v = _check_velocities(scenario.velocity if velocity is None else velocity)
    model = scenario.model
    if ts is None:
        duration, samples = grid_size(scenario, float(np.min(v)))
        where = f"impact.samples = {samples}: " if scenario.samples else "the time grid: "
    else:
        samples, where = int(np.size(ts)), f"ts ({np.size(ts)} times): "
    chunk = curve_chunk(model)  # velocities per compiled call: bounds memory, one program for any n
    check_memory(model, v.size, samples, chunk=chunk, kept=KEPT_ARRAYS, max_memory=max_memory, where=where)
    ts = np.linspace(0.0, duration, samples) if ts is None else _check_times(ts)
    ts_in = np.asarray(ts, dtype=np.dtype(model.projectile.length.dtype))
    options = dict(uniform=is_uniform(ts), chunk=chunk, samples=samples, where=where, max_memory=max_memory)
    sol, checks, *figures = _solve_checked(model, v, ts_in, curves=curves, **options)
    if v.ndim:
        sol, figures = dataclasses.replace(sol, ts=np.asarray(ts)), None
    else:
        figures = figures[0]
    _raise_failures(sol, checks.succeeded, v, scenario.name, model)
    classes = classify_velocities(model, scenario.classification, v, figures)
    if warn:
        for c in classes:
            warn_if_invalid(c)
        _warn_truncated(checks.running, v, ts)
    return Prediction(
        velocity=v,
        ts=np.asarray(ts),
        force=np.asarray(sol.force),
        solution=sol,
        classification=classes,
        component_names=model.projectile.components.names,
        _curves=None if curves else functools.partial(_curves, model, v, ts_in, **options),
    )


def astype(model: DroneStrikeModel, dtype, rtol: float | None = None, atol: float | None = None):
    """The model with every floating-point array cast to `dtype` (the float32 path).

    `rtol`, `atol` replace the solver tolerances; with `jnp.float32` use e.g.
    `rtol=1e-5, atol=1e-7` (the float64 defaults are below float32 resolution).
    """
    if jnp.dtype(dtype) == jnp.float64 and not jax.config.jax_enable_x64:
        raise ConfigError("dtype = float64: enable it with jax.config.update('jax_enable_x64', True)")
    cast = jax.tree.map(lambda x: x.astype(dtype) if eqx.is_inexact_array(x) else x, model)
    changes = {k: v for k, v in (("rtol", rtol), ("atol", atol)) if v is not None}
    return dataclasses.replace(cast, **changes) if changes else cast
