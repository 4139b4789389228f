"""Preparing reference curves for a comparison: align, de-offset, resample, filter, check.

Every function takes a [`ReferenceCurve`][] and returns a new one (the input is never
changed) whose `meta` records what was done, so that a curve carries its own processing
history:

- [`align_at_contact`][]: `meta["time_shift_s"]` (total shift, `t_new = t_file -
  time_shift_s`) and `meta["alignment"]`.
- [`remove_baseline`][]: `meta["baseline_N"]` (total subtracted) and
  `meta["baseline_window"]`.
- [`resample`][]: `meta["resampled"]`.
- [`filter_curve`][]: `meta["filter"]` (a short spec such as `"cfc1000"`) and
  `meta["filter_info"]` (coefficients, padding: see `_filters.py`).

[`check_curve`][] only warns.
"""

from __future__ import annotations

import math
import numbers
import warnings

import numpy as np

from .._errors import ConfigError, CurveWarning
from .curve import ReferenceCurve
from .filters import (
    CFC_MIN_RATE_RATIO,
    DEFAULT_PAD_TIME,
    butterworth_filter,
    butterworth_filter_info,
    cfc_filter,
    cfc_filter_info,
    parse_filter,
)

#: Values of `meta["filter"]` that mean "not filtered".
UNFILTERED = (None, "", "none", "raw", "unfiltered", False)

#: Largest relative deviation of a sampling step from the median step that still counts as
#: uniform sampling (times printed with 6 significant digits jitter by up to ~1 % of dt).
UNIFORM_RTOL = 1e-2


def _name(curve: ReferenceCurve) -> str:
    return str(curve.meta.get("source", "curve"))


def _is_filtered(meta: dict) -> bool:
    value = meta.get("filter")
    if isinstance(value, str):
        return value.strip().lower() not in UNFILTERED
    return value not in UNFILTERED


def _crossing(curve: ReferenceCurve, threshold, relative: bool, func: str) -> tuple[int, float, float]:
    """First sample at or above the contact level, the interpolated crossing time and the level."""
    if isinstance(threshold, bool) or not isinstance(threshold, numbers.Real) or not math.isfinite(threshold):
        raise ConfigError(f"{func}: threshold = {threshold!r} must be a number")
    f, t = curve.force, curve.t
    peak = float(np.max(f))
    if relative:
        if not 0.0 < threshold < 1.0:
            raise ConfigError(
                f"{func}: threshold = {threshold!r} must lie in (0, 1) with relative=True (a fraction of the "
                "peak force)"
            )
        if peak <= 0.0:
            raise ConfigError(
                f"{func}: {_name(curve)} has no positive force (peak {peak:.4g} N); a threshold relative to "
                "the peak needs a positive peak (check the sign convention)"
            )
        level = threshold * peak
    else:
        if threshold <= 0.0:
            raise ConfigError(f"{func}: threshold = {threshold!r} N must be > 0 with relative=False")
        if threshold > peak:
            raise ConfigError(
                f"{func}: threshold = {threshold!r} N is never reached by {_name(curve)} (peak {peak:.4g} N)"
            )
        level = float(threshold)
    i = int(np.argmax(f >= level))
    if i == 0:
        return 0, float(t[0]), level
    f0, f1 = f[i - 1], f[i]
    crossing = t[i - 1] + (level - f0) / (f1 - f0) * (t[i] - t[i - 1])
    return i, float(crossing), level


def align_at_contact(
    curve: ReferenceCurve,
    threshold: float = 0.02,
    relative: bool = True,
    *,
    keep_before: float = 0.0,
) -> ReferenceCurve:
    """Shift the time axis so that t = 0 where the force first reaches the contact level.

    The contact level is `threshold x peak force` (`relative=True`, default 2 %) or
    `threshold` newtons (`relative=False`). The crossing time is interpolated linearly
    between the two samples around it, so the shift is not limited to the sampling grid;
    the samples keep their spacing. Samples earlier than `-keep_before` [s] are dropped
    (by default all pre-contact samples: the first sample is then at `0 <= t < dt`); keep
    some (e.g. `keep_before=0.5e-3`) to estimate a baseline afterwards.

    Note that a threshold crossing lies a little after the true first contact (the force
    rises from 0 N over a few samples): compare with a model whose t = 0 is the
    contact by aligning the model prediction the same way, or choose a small threshold.

    **Returns:** a new curve with `meta["time_shift_s"]` increased by the shift (so that
    `t_new = t_original - time_shift_s` over any number of alignments) and
    `meta["alignment"]` = `{"threshold", "relative", "level_N", "crossing_time_s",
    "keep_before_s"}` (the crossing time on the input's axis).

    **Raises:** `ConfigError` for a threshold outside (0, 1) (relative) or above the peak
    (absolute), a curve without positive force, or fewer than 2 samples left. Warns
    (`CurveWarning`) when the first sample is already at the contact level (contact before
    the record starts: the curve is aligned at its first sample).
    """
    if isinstance(keep_before, bool) or not isinstance(keep_before, numbers.Real) or not keep_before >= 0.0:
        raise ConfigError(f"align_at_contact: keep_before = {keep_before!r} must be a number of seconds >= 0")
    index, crossing, level = _crossing(curve, threshold, relative, "align_at_contact")
    if index == 0:
        warnings.warn(
            f"align_at_contact: {_name(curve)} starts at {curve.force[0]:.4g} N, already at the contact "
            f"level {level:.4g} N: contact before the record starts? Aligned at the first sample",
            CurveWarning,
            stacklevel=2,
        )
    t = curve.t - crossing
    keep = t >= -float(keep_before) - 1e-9 * curve.dt
    if int(keep.sum()) < 2:
        raise ConfigError(
            f"align_at_contact: fewer than 2 samples of {_name(curve)} remain after the crossing"
        )
    record = {
        "threshold": float(threshold),
        "relative": bool(relative),
        "level_N": level,
        "crossing_time_s": crossing,
        "keep_before_s": float(keep_before),
    }
    shift = float(curve.meta.get("time_shift_s", 0.0)) + crossing
    return curve.replace(
        t=t[keep], force=curve.force[keep], meta={"time_shift_s": shift, "alignment": record}
    )


def remove_baseline(
    curve: ReferenceCurve, window="pre-contact", *, threshold: float = 0.02
) -> ReferenceCurve:
    """Subtract a constant offset estimated from the samples before the contact.

    **Arguments:**

    - `window`: `"pre-contact"` (default): the mean of the samples before the force first
      reaches `threshold x peak` (the last few of them lie on the rising front, which
      biases the estimate by at most `threshold x peak`, usually far less); or an integer
      `n`: the mean of the first `n` samples.
    - `threshold`: the relative contact level of `"pre-contact"` (as
      [`align_at_contact`][]).

    **Returns:** a new curve, `force - baseline`, with `meta["baseline_N"]` increased by
    the subtracted value and `meta["baseline_window"]` describing the samples used.

    **Raises:** `ConfigError` for an unknown window, `n` outside `1..len(curve)`, or no
    pre-contact samples (the curve starts in contact: give `n`, or keep pre-contact data).
    """
    n_total = curve.t.size
    if isinstance(window, str) and window == "pre-contact":
        index, _, level = _crossing(curve, threshold, True, "remove_baseline")
        if index == 0:
            raise ConfigError(
                f"remove_baseline: {_name(curve)} has no pre-contact samples (the first sample is already at "
                f"{threshold:g} x peak = {level:.4g} N); pass window=n (first n samples) instead"
            )
        count, description = index, f"pre-contact: {index} sample(s) before {threshold:g} x peak"
    elif isinstance(window, numbers.Integral) and not isinstance(window, bool):
        if not 1 <= window <= n_total:
            raise ConfigError(f"remove_baseline: window = {window!r} samples must lie in 1..{n_total}")
        count, description = int(window), f"first {int(window)} sample(s)"
    else:
        raise ConfigError(
            f"remove_baseline: window = {window!r} must be 'pre-contact' or a number of samples (int)"
        )
    baseline = float(np.mean(curve.force[:count]))
    total = float(curve.meta.get("baseline_N", 0.0)) + baseline
    return curve.replace(
        force=curve.force - baseline, meta={"baseline_N": total, "baseline_window": description}
    )


def resample(curve: ReferenceCurve, dt: float | None = None, n: int | None = None) -> ReferenceCurve:
    """Linear interpolation onto a uniform grid from the first to (at most) the last time.

    Give exactly one of `dt` [s] (grid `t0, t0 + dt, ...`, not beyond the last time) or
    `n` (that many points, both ends included).

    Resampling to a coarser grid does not low-pass filter; it warns (`CurveWarning`) when
    the curve is not yet filtered (`meta["filter"]`), since the dropped content aliases.

    **Returns:** a new curve with `meta["resampled"]` = `{"dt_s", "n", "method", "dt_before_s"}`.

    **Raises:** `ConfigError` when neither or both are given, or for a grid of fewer than
    2 points.
    """
    t0, t1 = float(curve.t[0]), float(curve.t[-1])
    if (dt is None) == (n is None):
        raise ConfigError(f"resample: give exactly one of dt and n (got dt = {dt!r}, n = {n!r})")
    if n is not None:
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 2:
            raise ConfigError(f"resample: n = {n!r} must be an integer >= 2")
        grid = np.linspace(t0, t1, int(n))
        new_dt = (t1 - t0) / (int(n) - 1)
    else:
        if isinstance(dt, bool) or not isinstance(dt, numbers.Real) or not (math.isfinite(dt) and dt > 0):
            raise ConfigError(f"resample: dt = {dt!r} must be a positive number of seconds")
        count = int(math.floor((t1 - t0) / dt * (1.0 + 1e-12))) + 1
        if count < 2:
            raise ConfigError(
                f"resample: dt = {dt!r} s leaves fewer than 2 points on {_name(curve)} ({t1 - t0:.4g} s long)"
            )
        grid = t0 + float(dt) * np.arange(count)
        new_dt = float(dt)
    if new_dt > curve.dt * (1.0 + 1e-6) and not _is_filtered(curve.meta):
        warnings.warn(
            f"resample: {_name(curve)} goes from dt = {curve.dt:.4g} s to {new_dt:.4g} s without a low-pass "
            "filter first; content above the new Nyquist frequency aliases (filter_curve before resample)",
            CurveWarning,
            stacklevel=2,
        )
    record = {"dt_s": new_dt, "n": int(grid.size), "method": "linear", "dt_before_s": curve.dt}
    return curve.replace(t=grid, force=np.interp(grid, curve.t, curve.force), meta={"resampled": record})


def _uniform_dt(curve: ReferenceCurve, func: str) -> float:
    steps = np.diff(curve.t)
    dt = float(np.median(steps))
    worst = float(np.max(np.abs(steps - dt))) / dt
    if worst > UNIFORM_RTOL:
        raise ConfigError(
            f"{func}: {_name(curve)} is not uniformly sampled (a step deviates {worst:.1%} from the median "
            f"{dt:.4g} s; the rule is {UNIFORM_RTOL:.0%}); resample(curve, dt=...) first"
        )
    return dt


def filter_curve(
    curve: ReferenceCurve,
    spec: str,
    order: int = 4,
    *,
    force: bool = False,
    cutoff_at: str = "one_pass",
    padding: str = "odd",
    pad_time: float = DEFAULT_PAD_TIME,
    min_rate_ratio: float = CFC_MIN_RATE_RATIO,
) -> ReferenceCurve:
    """Low-pass filter a curve, zero phase, and record the filter in its meta.

    **Arguments:**

    - `spec`: a filter name in the grammar of `dsm_jax._curves.filters.parse_filter` (the same in study files and
      `dsm-jax compare --filter`): `"cfc<class>"` (SAE J211-1 / ISO 6487, e.g. `"cfc1000"`,
      `"CFC 600"`, `"cfc_1000"`, `"cfc:1000"`), `"butterworth:<cutoff Hz>"` (e.g.
      `"butterworth:1000"`, `"butterworth 1000"`, the paper's filter with `order=4`), or `"none"` (no change beyond recording `meta["filter"] = "none"` on an
      unfiltered curve).
    - `order`: one-pass Butterworth order (ignored by CFC filters).
    - `force`: filter even though `meta["filter"]` says the curve was filtered already.
    - `cutoff_at`, `padding`, `pad_time`, `min_rate_ratio`: passed to the filters (see
      [`butterworth_filter`][] and [`cfc_filter`][]).

    The sampling interval is the median step; the curve must be uniformly sampled (steps
    within 1 % of it).

    **Returns:** a new curve with the filtered force, `meta["filter"]` = the normalised spec
    (`"cfc1000"`, `"butterworth:1000"`; the order and cutoff convention are in `filter_info`;
    appended as `"<old> + <new>"` when forced over an earlier filter) and
    `meta["filter_info"]` = the filter's record ([`cfc_filter_info`][] /
    [`butterworth_filter_info`][], padding samples included).

    **Raises:** `ConfigError` for an unknown spec, an already filtered curve (without
    `force=True`), non-uniform sampling, or what the filter refuses (e.g. a sampling rate
    below 10 x CFC).
    """
    parsed = parse_filter(spec, "filter_curve: spec")
    previous = curve.meta.get("filter")
    if parsed.kind == "none":
        return curve.replace(meta={"filter": previous if _is_filtered(curve.meta) else "none"})
    if _is_filtered(curve.meta) and not force:
        raise ConfigError(
            f"filter_curve: {_name(curve)} is already filtered (meta['filter'] = {previous!r}); filtering "
            "again attenuates twice. Pass force=True to filter anyway"
        )
    dt = _uniform_dt(curve, "filter_curve")
    n = curve.t.size
    name = parsed.text
    if parsed.kind == "cfc":
        cfc = parsed.value
        options = dict(padding=padding, pad_time=pad_time, min_rate_ratio=min_rate_ratio)
        filtered = cfc_filter(curve.force, dt, cfc, **options)
        info = cfc_filter_info(cfc, dt, n, **options)
    else:
        cutoff = parsed.value
        options = dict(cutoff_at=cutoff_at, padding=padding, pad_time=pad_time)
        filtered = butterworth_filter(curve.force, dt, cutoff, order, **options)
        info = butterworth_filter_info(dt, cutoff, order, n, **options)
    label = f"{previous} + {name}" if _is_filtered(curve.meta) else name
    return curve.replace(force=filtered, meta={"filter": label, "filter_info": info})


def check_curve(curve: ReferenceCurve, tolerance: float = 0.05) -> list[str]:
    """Warn (`CurveWarning`) when a curve does not look like a contact force pulse.

    Checks that the force has a positive peak (else the sign convention is suspect) and
    that the curve starts and ends near 0 N, within `tolerance x peak` (else it is
    truncated, offset, or -- for force from high-speed video at high velocity -- likely
    implausible, MODEL.md section 5).

    **Returns:** the warning messages (empty when the curve passes), each also issued as a
    `CurveWarning`.
    """
    if isinstance(tolerance, bool) or not isinstance(tolerance, numbers.Real) or not tolerance > 0.0:
        raise ConfigError(f"check_curve: tolerance = {tolerance!r} must be a positive fraction of the peak")
    name, f = _name(curve), curve.force
    peak = float(np.max(f))
    messages = []
    if peak <= 0.0:
        messages.append(
            f"{name}: no positive force (peak {peak:.4g} N, minimum {float(np.min(f)):.4g} N): check the sign"
        )
    else:
        for where, value in (("starts", f[0]), ("ends", f[-1])):
            if abs(value) > tolerance * peak:
                messages.append(
                    f"{name}: {where} at {value:.4g} N, {abs(value) / peak:.0%} of the peak {peak:.4g} N "
                    f"(expected within {tolerance:.0%} of 0 N: truncated or offset curve?)"
                )
    for message in messages:
        warnings.warn(message, CurveWarning, stacklevel=2)
    return messages
