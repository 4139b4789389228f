"""Zero-phase low-pass filters for force-time curves (MODEL.md section 5).

Two families, each in a NumPy version (for reference data) and a pure JAX version (for
the model's prediction inside a calibration loss, so that both sides of a comparison see
the very same filter):

- [`cfc_filter`][] / [`cfc_filter_jax`][]: the channel frequency class (CFC) filter of
  SAE J211-1 (Appendix C) and ISO 6487, the one crash codes' post-processors apply
  (CFC 1000 is the usual one for contact forces).
- [`butterworth_filter`][] / [`butterworth_filter_jax`][]: a Butterworth low-pass of any
  order run forward and backward, the paper's "4th order, 1000 Hz" filter.

Both run a cascade of second-order recursive sections once forward and once backward
over the signal, after extending it at both ends (see *Padding* below). Running the
recursion backward cancels the phase of the forward run: the result has no delay and
its magnitude response is the square of the one-pass response, so attenuations in dB
double (a one-pass -3 dB point becomes -6 dB, a -40 dB/decade roll-off becomes
-80 dB/decade).

**Padding.** A recursive filter needs a history before the first sample and, on the
backward run, a future after the last. Both filters here extend the signal at each end
by `pad_time` (default 10 ms, the length J211-1 suggests; at most `n - 1` samples) and
drop the extension afterwards. The default extension is the *odd* one (a point
reflection about the end sample, `2 x[0] - x[k]`), which continues the value and the
slope of the signal; `"even"` mirrors the samples (value continuous, slope reversed),
`"constant"` repeats the end value and `"none"` adds nothing. Each recursion starts in
the steady state of its first input value (as if that value had been applied forever),
so a constant signal comes out unchanged whatever the padding. Post-processors differ in
both choices -- some mirror the first and last ~10 ms of data, some pad with the first
value, some with zeros, some start the recursion from rest -- and the first and last
few milliseconds of a filtered curve differ between tools accordingly. The padding used
is part of the record returned by [`cfc_filter_info`][] / [`butterworth_filter_info`][].

All times are in seconds and frequencies in Hz; `dt` is the (uniform) sampling interval.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import re

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import ConfigError

#: SAE J211-1's design constant: the one-pass design frequency is `2.0775 x CFC`, which puts
#: the -3 dB point of the forward-backward (4-pole) response at about 5/3 x CFC.
CFC_DESIGN_CONSTANT = 2.0775

#: Default rule for the CFC filter: the sampling rate must be at least this many times the
#: class (J211-1 recommends sampling well above the class; 10 x CFC is the usual reading).
CFC_MIN_RATE_RATIO = 10.0

#: Default length of the end extensions [s] (J211-1 suggests at least 10 ms of padding).
DEFAULT_PAD_TIME = 0.010

PADDINGS = ("odd", "even", "constant", "none")
CUTOFF_CONVENTIONS = ("one_pass", "combined")


def _combined_ratio(order: int) -> float:
    """(-3 dB frequency of the forward-backward result) / (-3 dB frequency of one pass) of a
    Butterworth filter of one-pass order N, on the pre-warped axis: (sqrt(2) - 1)^(1 / (2 N))."""
    return (math.sqrt(2.0) - 1.0) ** (1.0 / (2.0 * order))


# --- argument checks -------------------------------------------------------------------------


def _positive_float(func: str, name: str, value) -> float:
    """A finite positive Python float, or a ConfigError naming the argument."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real | np.ndarray | jax.Array):
        raise ConfigError(f"{func}: {name} = {value!r} must be a positive number")
    try:
        number = float(value)
    except (TypeError, jax.errors.ConcretizationTypeError) as error:
        raise ConfigError(
            f"{func}: {name} = {value!r} must be a concrete Python float (it is static: the filter "
            "coefficients are computed from it in Python)"
        ) from error
    if not math.isfinite(number) or number <= 0.0:
        raise ConfigError(f"{func}: {name} = {value!r} must be a finite positive number")
    return number


def _check_order(func: str, order) -> int:
    if isinstance(order, bool) or not isinstance(order, numbers.Integral) or order < 1:
        raise ConfigError(f"{func}: order = {order!r} must be a positive integer (one-pass design order)")
    return int(order)


def _check_padding(func: str, padding, pad_time) -> tuple[str, float]:
    if padding not in PADDINGS:
        raise ConfigError(f"{func}: padding = {padding!r} must be one of {', '.join(PADDINGS)}")
    if isinstance(pad_time, bool) or not isinstance(pad_time, numbers.Real) or not pad_time >= 0.0:
        raise ConfigError(f"{func}: pad_time = {pad_time!r} must be a number of seconds >= 0")
    return padding, float(pad_time)


def _pad_samples(n: int, dt: float, padding: str, pad_time: float) -> int:
    """Samples added at each end: `pad_time / dt` rounded up, at most `n - 1`."""
    if padding == "none" or n < 2:
        return 0
    return int(min(n - 1, math.ceil(pad_time / dt - 1e-9)))


def _check_signal(func: str, force, backend: str):
    """The signal as a 1-D float array of the backend (NumPy: finite float64; JAX: any float)."""
    if backend == "numpy":
        x = np.asarray(force, dtype=np.float64)
        hint = ""
    else:
        x = jnp.asarray(force)
        if not jnp.issubdtype(x.dtype, jnp.floating):
            x = x.astype(float)
        hint = "; use jax.vmap for a batch"
    if x.ndim != 1 or x.shape[0] < 2:
        raise ConfigError(f"{func}: force must be 1-D with at least 2 samples (got shape {x.shape}){hint}")
    if backend == "numpy" and not np.all(np.isfinite(x)):
        raise ConfigError(
            f"{func}: force has {int((~np.isfinite(x)).sum())} non-finite value(s); a recursive filter "
            "spreads them over the whole curve"
        )
    return x


# --- design ----------------------------------------------------------------------------------


def _cfc_design(func: str, dt, cfc, min_rate_ratio) -> dict:
    """Check the arguments of a CFC filter and compute the J211-1 coefficients."""
    dt = _positive_float(func, "dt", dt)
    cfc = _positive_float(func, "cfc", cfc)
    ratio = _positive_float(func, "min_rate_ratio", min_rate_ratio)
    floor = 2.0 * CFC_DESIGN_CONSTANT
    if ratio <= floor:
        raise ConfigError(
            f"{func}: min_rate_ratio = {ratio!r} must exceed {floor:g} (= 2 x {CFC_DESIGN_CONSTANT}: below "
            "it the design frequency lies above the Nyquist frequency and the filter is undefined)"
        )
    rate = 1.0 / dt
    if rate < ratio * cfc * (1.0 - 1e-12):
        raise ConfigError(
            f"{func}: dt = {dt:g} s (sampling rate {rate:g} Hz) is too coarse for CFC {cfc:g}: the rule "
            f"is a sampling rate of at least {ratio:g} x CFC = {ratio * cfc:g} Hz (SAE J211-1 asks for "
            "sampling well above the class); use finer data, a lower class, or relax min_rate_ratio "
            f"(down to just above {floor:g})"
        )
    omega_d = 2.0 * math.pi * cfc * CFC_DESIGN_CONSTANT  # rad/s
    omega_a = math.sin(omega_d * dt / 2.0) / math.cos(omega_d * dt / 2.0)  # pre-warped, tan(wd T/2)
    root2 = math.sqrt(2.0)
    denominator = 1.0 + root2 * omega_a + omega_a**2
    a0 = omega_a**2 / denominator
    a1 = 2.0 * a0
    a2 = a0
    b1 = -2.0 * (omega_a**2 - 1.0) / denominator
    b2 = (-1.0 + root2 * omega_a - omega_a**2) / denominator
    # Half-power (-3.01 dB) frequency of the forward-backward response of this digital filter.
    minus3 = math.atan(omega_a * _combined_ratio(2)) / (math.pi * dt)
    return dict(
        dt=dt,
        cfc=cfc,
        min_rate_ratio=ratio,
        omega_d=omega_d,
        omega_a=omega_a,
        j211=dict(a0=a0, a1=a1, a2=a2, b1=b1, b2=b2),
        # the same section as (b0, b1, b2, a1, a2) of y = b.x - a1 y[-1] - a2 y[-2]
        sos=((a0, a1, a2, -b1, -b2),),
        minus3db_hz=minus3,
    )


def _butterworth_sections(omega: float, order: int) -> tuple[tuple[float, ...], ...]:
    """Second-order sections of a digital Butterworth low-pass (bilinear transform).

    `omega = tan(pi f_c dt)` is the pre-warped cutoff. The analogue prototype's poles come
    in conjugate pairs `s^2 + 2 sin(phi_k) s + 1` with `phi_k = pi (2k + 1) / (2N)` (the
    poles sit at `phi_k` from the imaginary axis), plus `s + 1` when `N` is odd; each
    section is normalised to unit gain at 0 Hz.
    """
    sections = []
    w2 = omega * omega
    for k in range(order // 2):
        c = 2.0 * math.sin(math.pi * (2 * k + 1) / (2 * order))
        d = 1.0 + c * omega + w2
        g = w2 / d
        sections.append((g, 2.0 * g, g, 2.0 * (w2 - 1.0) / d, (1.0 - c * omega + w2) / d))
    if order % 2:
        d = 1.0 + omega
        sections.append((omega / d, omega / d, 0.0, (omega - 1.0) / d, 0.0))
    return tuple(sections)


def _butterworth_design(func: str, dt, cutoff_hz, order, cutoff_at) -> dict:
    dt = _positive_float(func, "dt", dt)
    cutoff = _positive_float(func, "cutoff_hz", cutoff_hz)
    order = _check_order(func, order)
    if cutoff_at not in CUTOFF_CONVENTIONS:
        raise ConfigError(
            f"{func}: cutoff_at = {cutoff_at!r} must be 'one_pass' (cutoff_hz is the -3 dB point of one "
            "pass, -6 dB of the result: the filtfilt custom) or 'combined' (cutoff_hz is the -3 dB "
            "point of the result)"
        )
    rate = 1.0 / dt
    ratio = _combined_ratio(order)
    if cutoff_at == "one_pass":
        omega = math.tan(math.pi * cutoff * dt) if cutoff < rate / 2.0 else math.inf
        design_hz = cutoff
    else:
        # raise the one-pass cutoff so that the squared response is at -3 dB at cutoff_hz
        omega = math.tan(math.pi * cutoff * dt) / ratio if cutoff < rate / 2.0 else math.inf
        design_hz = math.atan(omega) / (math.pi * dt)
    if not (math.isfinite(omega) and design_hz < rate / 2.0 * (1.0 - 1e-9)):
        raise ConfigError(
            f"{func}: cutoff_hz = {cutoff:g} Hz (cutoff_at = {cutoff_at!r}) needs a one-pass design "
            f"frequency below the Nyquist frequency {rate / 2.0:g} Hz of dt = {dt:g} s; use finer data "
            "or a lower cutoff"
        )
    minus3 = math.atan(omega * ratio) / (math.pi * dt)
    return dict(
        dt=dt,
        cutoff=cutoff,
        order=order,
        cutoff_at=cutoff_at,
        omega=omega,
        design_hz=design_hz,
        sos=_butterworth_sections(omega, order),
        minus3db_hz=minus3,
    )


def _padding_record(padding: str, pad_time: float, dt: float, n: int | None) -> dict:
    record = {
        "mode": padding,
        "pad_time_s": pad_time if padding != "none" else 0.0,
        "rule": "pad_time / dt samples at each end, at most n - 1, dropped after filtering"
        if padding != "none"
        else "no extension",
        "initial_state": "steady state of the first value each pass sees",
    }
    if n is not None:
        record["pad_samples"] = _pad_samples(int(n), dt, padding, pad_time)
    return record


def cfc_filter_info(
    cfc: float,
    dt: float,
    n: int | None = None,
    *,
    padding: str = "odd",
    pad_time: float = DEFAULT_PAD_TIME,
    min_rate_ratio: float = CFC_MIN_RATE_RATIO,
) -> dict:
    """The record of a CFC filter: design constant, coefficients, padding, -3 dB point.

    **Arguments:** as [`cfc_filter`][]; `n` (optional) is the number of samples of the
    signal, which fixes the number of padding samples.

    **Returns:** a dict of plain Python values (JSON-friendly): `"filter"`, `"standard"`,
    `"cfc"`, `"dt_s"`, `"sampling_rate_hz"`, `"design_constant"` (2.0775),
    `"design_frequency_hz"` (2.0775 x CFC), `"omega_d_rad_s"`, `"omega_a"` (`tan(wd T/2)`),
    `"coefficients"` (`a0, a1, a2, b1, b2` in J211-1's convention
    `Y[t] = a0 X[t] + a1 X[t-1] + a2 X[t-2] + b1 Y[t-1] + b2 Y[t-2]`), `"passes"`,
    `"minus3db_hz"` (half-power frequency of the forward-backward response at this `dt`),
    `"nominal_minus3db_hz"` (5/3 x CFC), `"min_rate_ratio"` and `"padding"` (mode, length,
    initial state).

    **Raises:** `ConfigError` as [`cfc_filter`][].
    """
    design = _cfc_design("cfc_filter_info", dt, cfc, min_rate_ratio)
    padding, pad_time = _check_padding("cfc_filter_info", padding, pad_time)
    return {
        "filter": "cfc",
        "standard": "SAE J211-1 Appendix C / ISO 6487",
        "cfc": design["cfc"],
        "dt_s": design["dt"],
        "sampling_rate_hz": 1.0 / design["dt"],
        "design_constant": CFC_DESIGN_CONSTANT,
        "design_frequency_hz": CFC_DESIGN_CONSTANT * design["cfc"],
        "omega_d_rad_s": design["omega_d"],
        "omega_a": design["omega_a"],
        "coefficients": dict(design["j211"]),
        "passes": "2-pole Butterworth forward, then backward (4-pole, zero phase)",
        "minus3db_hz": design["minus3db_hz"],
        "nominal_minus3db_hz": 5.0 / 3.0 * design["cfc"],
        "min_rate_ratio": design["min_rate_ratio"],
        "padding": _padding_record(padding, pad_time, design["dt"], n),
    }


def butterworth_filter_info(
    dt: float,
    cutoff_hz: float,
    order: int = 4,
    n: int | None = None,
    *,
    cutoff_at: str = "one_pass",
    padding: str = "odd",
    pad_time: float = DEFAULT_PAD_TIME,
) -> dict:
    """The record of a forward-backward Butterworth filter (see [`butterworth_filter`][]).

    **Returns:** a dict of plain Python values: `"filter"`, `"order"` (one-pass),
    `"combined_order"` (2 x order: the roll-off of the result), `"cutoff_hz"`, `"cutoff_at"`,
    `"design_frequency_hz"` (one-pass -3 dB point), `"minus3db_hz"` and `"minus6db_hz"` of the
    result (half-power and quarter-power frequencies at this `dt`), `"dt_s"`,
    `"sampling_rate_hz"`, `"sections"` (second-order sections `[b0, b1, b2, 1, a1, a2]`),
    `"passes"` and `"padding"`.
    """
    design = _butterworth_design("butterworth_filter_info", dt, cutoff_hz, order, cutoff_at)
    padding, pad_time = _check_padding("butterworth_filter_info", padding, pad_time)
    return {
        "filter": "butterworth",
        "order": design["order"],
        "combined_order": 2 * design["order"],
        "cutoff_hz": design["cutoff"],
        "cutoff_at": design["cutoff_at"],
        "design_frequency_hz": design["design_hz"],
        "minus3db_hz": design["minus3db_hz"],
        "minus6db_hz": design["design_hz"],
        "dt_s": design["dt"],
        "sampling_rate_hz": 1.0 / design["dt"],
        "sections": [[b0, b1, b2, 1.0, a1, a2] for b0, b1, b2, a1, a2 in design["sos"]],
        "passes": "forward, then backward (zero phase, squared magnitude)",
        "padding": _padding_record(padding, pad_time, design["dt"], n),
    }


# --- application: one implementation, NumPy or JAX arrays ----------------------------------


def _extend(x, npad: int, padding: str, xp):
    """The signal extended by `npad` samples at each end (`xp` is `numpy` or `jax.numpy`)."""
    if npad == 0:
        return x
    head, tail = x[npad:0:-1], x[-2 : -npad - 2 : -1]
    if padding == "odd":
        head, tail = 2.0 * x[0] - head, 2.0 * x[-1] - tail
    elif padding == "constant":
        head, tail = xp.full((npad,), x[0], x.dtype), xp.full((npad,), x[-1], x.dtype)
    return xp.concatenate([head, x, tail])


def _section_step(section, state, value):
    """One sample through one second-order section (transposed direct form II):
    `((z1, z2), out)` from the state `(z1, z2)` and the input `value`."""
    b0, b1, b2, a1, a2 = section
    z1, z2 = state
    out = b0 * value + z1
    return (b1 * value - a1 * out + z2, b2 * value - a2 * out), out


def _run_sections_np(sections, x: np.ndarray) -> np.ndarray:
    """Cascade of second-order sections over `x`, steady-state start, in Python floats.

    The recursion runs on the deviation from the first sample from a zero state, which is
    the same as starting in the steady state of that sample (each section has unit gain at
    0 Hz) but keeps a constant exact: near z = 1 the recursion amplifies rounding by about
    `1 / (1 + a1 + a2)`, and working on deviations removes the offset from what it amplifies.
    """
    first = float(x[0])
    y = (x - first).tolist()
    for section in sections:
        state = (0.0, 0.0)
        for i, v in enumerate(y):
            state, y[i] = _section_step(section, state, v)
    return np.asarray(y, dtype=np.float64) + first


def _run_sections_jax(sections, x: jax.Array) -> jax.Array:
    """The cascade of [`_run_sections_np`][] as one `lax.scan` (all sections per sample)."""
    first = x[0]
    zero = jnp.zeros((), x.dtype)

    def step(states, value):
        new_states = []
        for section, state in zip(sections, states, strict=True):
            state, value = _section_step(section, state, value)
            new_states.append(state)
        return tuple(new_states), value

    _, y = jax.lax.scan(step, tuple((zero, zero) for _ in sections), x - first)
    return y + first


def _zero_phase(sections, x, npad: int, padding: str, backend: str):
    """Extend, run forward, run backward (on the reversed signal), drop the extension."""
    xp, run = (np, _run_sections_np) if backend == "numpy" else (jnp, _run_sections_jax)
    sections = tuple(tuple(float(c) for c in s) for s in sections)
    ext = _extend(x, npad, padding, xp)
    forward = run(sections, ext)
    both = run(sections, forward[::-1])[::-1]
    out = both[npad : npad + x.shape[0]]
    return out.copy() if backend == "numpy" else out


def _apply(func: str, backend: str, force, design: dict, padding, pad_time):
    """Check the signal and the padding, then filter with the design's sections."""
    x = _check_signal(func, force, backend)
    padding, pad_time = _check_padding(func, padding, pad_time)
    npad = _pad_samples(int(x.shape[0]), design["dt"], padding, pad_time)
    return _zero_phase(design["sos"], x, npad, padding, backend)


def _cfc(func, backend, force, dt, cfc, padding, pad_time, min_rate_ratio):
    return _apply(func, backend, force, _cfc_design(func, dt, cfc, min_rate_ratio), padding, pad_time)


def _butterworth(func, backend, force, dt, cutoff_hz, order, cutoff_at, padding, pad_time):
    design = _butterworth_design(func, dt, cutoff_hz, order, cutoff_at)
    return _apply(func, backend, force, design, padding, pad_time)


# --- NumPy versions --------------------------------------------------------------------------


def cfc_filter(
    force,
    dt: float,
    cfc: float,
    *,
    padding: str = "odd",
    pad_time: float = DEFAULT_PAD_TIME,
    min_rate_ratio: float = CFC_MIN_RATE_RATIO,
) -> np.ndarray:
    r"""SAE J211-1 / ISO 6487 channel frequency class filter, zero phase.

    The J211-1 (Appendix C) recursion, a 2-pole Butterworth low-pass designed with the
    bilinear transform, is run forward and then backward over the (padded) signal:

    $\omega_d = 2\pi \cdot \mathrm{CFC} \cdot 2.0775$, $\omega_a = \tan(\omega_d T / 2)$,
    $a_0 = \omega_a^2 / (1 + \sqrt 2 \omega_a + \omega_a^2)$, $a_1 = 2 a_0$, $a_2 = a_0$,
    $b_1 = -2(\omega_a^2 - 1) / (1 + \sqrt 2 \omega_a + \omega_a^2)$,
    $b_2 = (-1 + \sqrt 2 \omega_a - \omega_a^2) / (1 + \sqrt 2 \omega_a + \omega_a^2)$,
    $Y_t = a_0 X_t + a_1 X_{t-1} + a_2 X_{t-2} + b_1 Y_{t-1} + b_2 Y_{t-2}$.

    The design constant 2.0775 puts the -3 dB point of one pass at 2.0775 x CFC and that
    of the forward-backward result (gain squared) at 5/3 x CFC (1667 Hz for CFC 1000),
    inside J211-1's corridor. Tools differ here too: many scripts use 1.25 x 5/3 = 2.0833
    (0.3 % higher in frequency, immaterial), and some solver-side filters use other
    constants altogether (1.25, which moves the -3 dB point to about 1 x CFC), so check what
    a reference curve was filtered with before comparing.

    **Arguments:**

    - `force`: 1-D samples [any unit, N here], uniformly spaced.
    - `dt`: sampling interval [s].
    - `cfc`: channel frequency class [Hz]: 60, 180, 600, 1000 or any positive class.
    - `padding`, `pad_time`: end extension (module docstring): `"odd"` (default),
      `"even"`, `"constant"` or `"none"`; `pad_time` [s] per end, default 10 ms, at most
      `n - 1` samples.
    - `min_rate_ratio`: the sampling-rate rule, `1/dt >= min_rate_ratio x CFC`; default 10
      (J211-1 recommends sampling far above the class). It may be relaxed, but not to 4.155
      or below (the design frequency would pass the Nyquist frequency).

    **Returns:** the filtered samples, a new float64 array of the same length.

    **Raises:** `ConfigError` for a non-positive `dt` or `cfc`, a sampling rate below the
    rule (instead of returning the input unfiltered), a bad padding option, or a signal
    that is not 1-D and finite.

    The record of what was done (coefficients, padding) is [`cfc_filter_info`][].
    """
    return _cfc("cfc_filter", "numpy", force, dt, cfc, padding, pad_time, min_rate_ratio)


def butterworth_filter(
    force,
    dt: float,
    cutoff_hz: float,
    order: int = 4,
    *,
    cutoff_at: str = "one_pass",
    padding: str = "odd",
    pad_time: float = DEFAULT_PAD_TIME,
) -> np.ndarray:
    r"""Zero-phase Butterworth low-pass: a one-pass design of `order`, run forward and backward.

    **Which order, which cutoff.** `order` is the order of the *one-pass* design -- the
    custom of MATLAB's and SciPy's `butter` + `filtfilt`, and the likeliest reading of the
    paper's "4th order Butterworth, 1000 Hz". Running it forward and backward squares the
    magnitude: the result falls off like a Butterworth of order `2 x order`
    (-`40 x order` dB/decade), and every attenuation in dB doubles. With the default
    `cutoff_at="one_pass"`, `cutoff_hz` is the -3 dB point of one pass, so the result is at
    **-6 dB at `cutoff_hz`** and at -3 dB at $(\sqrt 2 - 1)^{1/(2N)}$ x `cutoff_hz`
    (0.8956 x for N = 4, 0.8022 x for N = 2). With `cutoff_at="combined"` the one-pass
    design frequency is raised by the inverse of that factor, so that the result is at -3 dB
    at `cutoff_hz` (the convention of the CFC filter, whose 2.0775 x CFC design puts the
    result's -3 dB point at 5/3 x CFC). For a combined 4th-order response pass `order=2`.

    The digital design uses the bilinear transform pre-warped at the design frequency
    (`tan(pi f dt)`), as `scipy.signal.butter` does, in second-order sections.

    **Arguments:**

    - `force`: 1-D samples, uniformly spaced.
    - `dt`: sampling interval [s].
    - `cutoff_hz`: cutoff [Hz], meaning set by `cutoff_at` (`"one_pass"` or `"combined"`).
    - `order`: one-pass design order (positive integer, default 4).
    - `padding`, `pad_time`: end extension, as [`cfc_filter`][] (default odd, 10 ms).

    **Returns:** the filtered samples, a new float64 array of the same length.

    **Raises:** `ConfigError` for non-positive arguments, a bad option, or a one-pass design
    frequency at or above the Nyquist frequency `1 / (2 dt)`.

    The record of what was done is [`butterworth_filter_info`][].
    """
    return _butterworth(
        "butterworth_filter", "numpy", force, dt, cutoff_hz, order, cutoff_at, padding, pad_time
    )


# --- JAX versions (the same code on JAX arrays: traceable, differentiable) -----------------


def cfc_filter_jax(
    force,
    dt: float,
    cfc: float,
    *,
    padding: str = "odd",
    pad_time: float = DEFAULT_PAD_TIME,
    min_rate_ratio: float = CFC_MIN_RATE_RATIO,
) -> jax.Array:
    """[`cfc_filter`][] in pure JAX: same coefficients, padding and start, differentiable.

    `force` is a 1-D JAX array (traced or not; use `jax.vmap` for a batch); `dt`, `cfc`
    and the options are static Python values, checked when traced. The recursion is a
    `lax.scan`, so `jax.grad`, `jit` and `vmap` work through it; in float64 it agrees with
    the NumPy version to about 1e-13 of the signal's largest value.

    In float32 the recursion loses accuracy when the sampling rate is far above the class:
    its poles approach z = 1 and rounding is amplified by about `1 / (1 + a1 + a2)` (~6000
    for CFC 1000 at 1 MHz, giving errors of a few 1e-4 of the peak). Filter in float64, or
    resample to a coarser (still >= 10 x CFC) grid, where that matters.
    """
    return _cfc("cfc_filter_jax", "jax", force, dt, cfc, padding, pad_time, min_rate_ratio)


def butterworth_filter_jax(
    force,
    dt: float,
    cutoff_hz: float,
    order: int = 4,
    *,
    cutoff_at: str = "one_pass",
    padding: str = "odd",
    pad_time: float = DEFAULT_PAD_TIME,
) -> jax.Array:
    """[`butterworth_filter`][] in pure JAX (see [`cfc_filter_jax`][] for the conventions)."""
    return _butterworth(
        "butterworth_filter_jax", "jax", force, dt, cutoff_hz, order, cutoff_at, padding, pad_time
    )


# --- the one filter-name grammar (API, study files, CLI) -------------------------------------

#: The spellings the grammar accepts, as shown in messages and docs.
FILTER_SPELLINGS = (
    "'none'",
    "'cfc<class>' (e.g. 'cfc1000', 'CFC 600', 'cfc_1000', 'cfc:1000', 'cfc-180')",
    "'butterworth:<cutoff Hz>' (e.g. 'butterworth:1000', 'butterworth 1000', 'butterworth_1000', "
    "'butterworth:1000 Hz')",
)
_NUMBER = r"(\d+(?:\.\d*)?(?:e[+-]?\d+)?|\.\d+(?:e[+-]?\d+)?)"
_CFC_SPEC = re.compile(r"cfc[\s_:-]*" + _NUMBER)
_BUTTER_SPEC = re.compile(r"butterworth[\s_:-]*" + _NUMBER + r"(?:\s*hz)?")


def _number_text(value: float) -> str:
    short = f"{value:g}"
    return short if float(short) == value else repr(value)


@dataclasses.dataclass(frozen=True)
class FilterSpec:
    """A parsed filter name: `kind` (`"none"`, `"cfc"`, `"butterworth"`) and `value` (the
    class, or the cutoff in Hz; None for `"none"`). `text` is the normalised name
    (`"none"`, `"cfc1000"`, `"butterworth:1000"`) recorded in `meta["filter"]`."""

    kind: str
    value: float | None = None

    @property
    def text(self) -> str:
        if self.kind == "none":
            return "none"
        number = _number_text(float(self.value))
        return f"cfc{number}" if self.kind == "cfc" else f"butterworth:{number}"

    def function(self, dt: float, *, backend: str = "numpy", order: int = 4, **options):
        """`force -> filtered force` for samples `dt` apart: NumPy (`backend="numpy"`) or
        JAX (`"jax"`, differentiable); `order` and `options` as [`butterworth_filter`][] /
        [`cfc_filter`][] (`cutoff_at` is Butterworth-only, `min_rate_ratio` CFC-only)."""
        if self.kind == "none":
            return lambda force: force
        if backend not in ("numpy", "jax"):
            raise ConfigError(f"FilterSpec.function: backend = {backend!r} must be 'numpy' or 'jax'")
        if self.kind == "cfc":
            f = cfc_filter if backend == "numpy" else cfc_filter_jax
            return lambda force: f(force, dt, self.value, **options)
        f = butterworth_filter if backend == "numpy" else butterworth_filter_jax
        return lambda force: f(force, dt, self.value, order, **options)


def parse_filter(text, where: str = "filter") -> FilterSpec:
    """Parse a filter name: the one grammar of `filter_curve`, calibration studies and
    `dsm-jax compare --filter`.

    Accepted (case and surrounding blanks ignored): `"none"`; `"cfc"` followed by the class,
    directly or after blanks, `_`, `:` or `-` (`"cfc1000"`, `"CFC 600"`, `"cfc_1000"`,
    `"cfc:1000"`); `"butterworth"` followed the same way by the cutoff in Hz, optionally
    ending in `Hz` (`"butterworth:1000"`, `"butterworth 1000"`, `"butterworth_1000hz"`).

    **Raises:** `ConfigError` `"<where> = <text>: unknown filter ..."` listing the spellings,
    for anything else (a missing or non-positive number included).
    """
    spellings = ", ".join(FILTER_SPELLINGS)
    if not isinstance(text, str) or len(text) > 100:
        shown = repr(text) if len(repr(text)) <= 60 else repr(text)[:60] + "..."
        raise ConfigError(f"{where} = {shown}: unknown filter: a filter name is a string, one of {spellings}")
    spec = text.strip().lower()
    if spec == "none":
        return FilterSpec("none")
    for kind, pattern in (("cfc", _CFC_SPEC), ("butterworth", _BUTTER_SPEC)):
        m = pattern.fullmatch(spec)
        if m:
            value = float(m.group(1))
            if math.isfinite(value) and value > 0.0:
                return FilterSpec(kind, value)
    raise ConfigError(f"{where} = {text!r}: unknown filter: it is not one of {spellings}")
