"""Agreement between a predicted and a reference force-time curve (MODEL.md section 5).

The paper judges a prediction by the coefficient of determination `R^2` on a common time
grid, the relative error of each load peak and of its time, and the impulse. Here
[`compare_curves`][] computes all of them on the reference curve's own grid, with the
model interpolated onto it. Plain NumPy (the calibration losses live elsewhere); JAX
arrays are accepted and converted.

Conventions: errors are model minus data (relative errors divided by the data value);
times in s, forces in N, impulses in N s.
"""

from __future__ import annotations

import numbers

import numpy as np

from .._errors import ConfigError
from .curve import ReferenceCurve


def _vector(func: str, name: str, value) -> np.ndarray:
    x = np.asarray(value, dtype=np.float64)
    if x.ndim != 1 or x.size < 2:
        raise ConfigError(f"{func}: {name} must be 1-D with at least 2 samples (got shape {x.shape})")
    if not np.all(np.isfinite(x)):
        raise ConfigError(f"{func}: {name} has {int((~np.isfinite(x)).sum())} non-finite value(s)")
    return x


def _curve_pair(func: str, t, f, t_name: str = "t", f_name: str = "force") -> tuple[np.ndarray, np.ndarray]:
    t, f = _vector(func, t_name, t), _vector(func, f_name, f)
    if t.shape != f.shape:
        raise ConfigError(f"{func}: {t_name} and {f_name} differ in length ({t.size} and {f.size})")
    if np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0))
        raise ConfigError(
            f"{func}: {t_name} must be strictly increasing; sample {i + 1} ({t[i + 1]:.6g} s) follows "
            f"{t[i]:.6g} s"
        )
    return t, f


def r_squared(model, data) -> float:
    r"""Coefficient of determination of `model` on `data` (same grid, same length).

    $R^2 = 1 - \sum (d - m)^2 / \sum (d - \bar d)^2$: 1 for a perfect prediction, 0 for one
    no better than the data's mean, negative for a worse one (the paper reports -2.7).

    **Raises:** `ConfigError` for arrays of different shape, or constant data (the
    denominator is 0 and `R^2` undefined).
    """
    m, d = _vector("r_squared", "model", model), _vector("r_squared", "data", data)
    if m.shape != d.shape:
        raise ConfigError(
            f"r_squared: model and data must be on the same grid (lengths {m.size} and {d.size}); "
            "use interpolate_to first"
        )
    total = float(np.sum((d - np.mean(d)) ** 2))
    if total == 0.0:
        raise ConfigError("r_squared: data is constant, so R^2 is undefined (zero total sum of squares)")
    return 1.0 - float(np.sum((d - m) ** 2)) / total


def interpolate_to(t_src, f_src, t_dst) -> np.ndarray:
    """Linear interpolation of `(t_src, f_src)` onto `t_dst`, zero outside `[t_src[0], t_src[-1]]`.

    Zero outside suits contact forces: before the contact and after the separation there is
    no force. A prediction that stops before the data does is thereby taken as over, so
    simulate long enough.
    """
    t, f = _curve_pair("interpolate_to", t_src, f_src, "t_src", "f_src")
    dst = np.asarray(t_dst, dtype=np.float64)
    if dst.ndim != 1 or not np.all(np.isfinite(dst)):
        raise ConfigError(f"interpolate_to: t_dst must be 1-D and finite (got shape {dst.shape})")
    return np.interp(dst, t, f, left=0.0, right=0.0)


def _local_maxima(f: np.ndarray) -> np.ndarray:
    """Indices of the interior local maxima; a flat top counts once, at its middle sample."""
    n = f.size
    change = np.flatnonzero(np.diff(f) != 0.0) + 1  # first index of each run of equal values
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change - 1, [n - 1]])
    s, e = starts[1:-1], ends[1:-1]  # interior runs only: the end samples are never peaks
    is_peak = (f[s - 1] < f[s]) & (f[e + 1] < f[e])
    return ((s + e) // 2)[is_peak].astype(int)


def _prominences(f: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """Topographic prominence of each peak.

    From a peak, walk left until a strictly higher sample (or the start) and take the
    lowest sample on the way; the same to the right; the prominence is the peak's height
    above the higher of those two minima.
    """
    values = f.tolist()  # plain floats: the stack walks below are scalar Python
    n = len(values)
    left_higher = [-1] * n
    right_higher = [n] * n
    stack: list[int] = []
    for i, v in enumerate(values):  # nearest strictly higher sample to the left
        while stack and values[stack[-1]] <= v:
            stack.pop()
        left_higher[i] = stack[-1] if stack else -1
        stack.append(i)
    stack = []
    for i in range(n - 1, -1, -1):  # ... and to the right
        v = values[i]
        while stack and values[stack[-1]] <= v:
            stack.pop()
        right_higher[i] = stack[-1] if stack else n
        stack.append(i)
    result = np.empty(peaks.size)
    for j, p in enumerate(peaks):
        left_base = np.min(f[left_higher[p] + 1 : p + 1])
        right_base = np.min(f[p : right_higher[p]])
        result[j] = f[p] - max(left_base, right_base)
    return result


def find_peaks(t, force, prominence: float = 0.1) -> list[dict]:
    """Load peaks: interior local maxima whose prominence is at least `prominence x` the peak force.

    The prominence of a maximum is how far it rises above the higher of the two lowest
    points separating it from higher ground on either side (or from the ends), so a small
    ripple on a large pulse has a small prominence however high it sits. With the default
    0.1, a maximum counts as a load peak when it stands at least 10 % of the largest force
    above its surroundings. The end samples are never peaks (a curve truncated while
    rising has no peak there); a flat top counts once, at its middle sample.

    **Returns:** the peaks in time order, each a dict `{"index", "time_s", "force_N",
    "prominence_N"}`; empty when the force is nowhere positive.

    **Raises:** `ConfigError` for a `prominence` outside (0, 1] or bad arrays.
    """
    t, f = _curve_pair("find_peaks", t, force)
    if (
        isinstance(prominence, bool)
        or not isinstance(prominence, numbers.Real)
        or not 0.0 < prominence <= 1.0
    ):
        raise ConfigError(
            f"find_peaks: prominence = {prominence!r} must lie in (0, 1] (a fraction of the peak force)"
        )
    top = float(np.max(f))
    if top <= 0.0:
        return []
    candidates = _local_maxima(f)
    if candidates.size == 0:
        return []
    prom = _prominences(f, candidates)
    keep = prom >= prominence * top * (1.0 - 1e-12)
    return [
        {"index": int(i), "time_s": float(t[i]), "force_N": float(f[i]), "prominence_N": float(p)}
        for i, p in zip(candidates[keep], prom[keep], strict=True)
    ]


def match_peaks(t_model, f_model, t_data, f_data, prominence: float = 0.1) -> list[dict]:
    """Pair each load peak of the model with the data peak nearest to it in time.

    Peaks are found by [`find_peaks`][] with the same relative `prominence` on both curves.
    Several model peaks may pair with the same data peak (when the model has more peaks);
    data peaks without a model peak are not listed.

    **Returns:** one dict per model peak, in time order: `"model_N"`, `"data_N"` (peak
    forces), `"force_error"` (relative, `(model - data) / data`), `"time_model_s"`,
    `"time_data_s"`, `"time_error_s"` (`model - data`). Empty when either curve has no
    peak.
    """
    model = find_peaks(t_model, f_model, prominence)
    data = find_peaks(t_data, f_data, prominence)
    if not model or not data:
        return []
    data_times = np.array([p["time_s"] for p in data])
    pairs = []
    for peak in model:
        partner = data[int(np.argmin(np.abs(data_times - peak["time_s"])))]
        pairs.append(
            {
                "model_N": peak["force_N"],
                "data_N": partner["force_N"],
                "force_error": (peak["force_N"] - partner["force_N"]) / partner["force_N"],
                "time_model_s": peak["time_s"],
                "time_data_s": partner["time_s"],
                "time_error_s": peak["time_s"] - partner["time_s"],
            }
        )
    return pairs


def impulse(t, f) -> float:
    """Impulse `integral f dt` [N s] by the trapezoidal rule."""
    t, f = _curve_pair("impulse", t, f, "t", "f")
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))


def impulse_error(t_model, f_model, t_data, f_data) -> float:
    """Relative impulse error `(I_model - I_data) / I_data` on the data's grid.

    The model is interpolated onto `t_data` (zero outside its own time range, see
    [`interpolate_to`][]) before integrating, as in [`compare_curves`][], so that both
    impulses cover the same time span.

    **Raises:** `ConfigError` when the data's impulse is 0.
    """
    t_data, f_data = _curve_pair("impulse_error", t_data, f_data, "t_data", "f_data")
    on_data = interpolate_to(t_model, f_model, t_data)
    data_impulse = impulse(t_data, f_data)
    if data_impulse == 0.0:
        raise ConfigError("impulse_error: the data's impulse is 0, so a relative error is undefined")
    return (impulse(t_data, on_data) - data_impulse) / data_impulse


def compare_curves(t_model, f_model, curve: ReferenceCurve, prominence: float = 0.1) -> dict:
    """All the paper's agreement metrics of a prediction against a reference curve.

    The prediction `(t_model [s], f_model [N])` is interpolated linearly onto the
    reference's own time grid (zero outside the prediction's time range); every metric is
    then computed on that grid. Filter both curves alike beforehand if the reference is
    filtered (`_filters.cfc_filter_jax` etc. act on the prediction).

    **Returns:** a dict with `"r2"` ([`r_squared`][] of the model on the data),
    `"impulse_error"` (relative), `"impulse_model_Ns"`, `"impulse_data_Ns"` and `"peaks"`
    ([`match_peaks`][] with `prominence`).
    """
    if not isinstance(curve, ReferenceCurve):
        raise ConfigError(f"compare_curves: curve must be a ReferenceCurve (got {type(curve).__name__})")
    t, data = curve.t, curve.force
    model = interpolate_to(t_model, f_model, t)
    data_impulse = impulse(t, data)
    model_impulse = impulse(t, model)
    if data_impulse == 0.0:
        raise ConfigError(
            f"compare_curves: the impulse of {curve.meta.get('source', 'the curve')} is 0, so the relative "
            "impulse error is undefined"
        )
    return {
        "r2": r_squared(model, data),
        "impulse_error": (model_impulse - data_impulse) / data_impulse,
        "impulse_model_Ns": model_impulse,
        "impulse_data_Ns": data_impulse,
        "peaks": match_peaks(t, model, t, data, prominence),
    }
