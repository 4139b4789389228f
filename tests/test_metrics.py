"""Agreement metrics (R^2, peaks, impulse) against closed forms, and the curve preprocessing
(alignment at contact, baseline, resampling, end checks)."""

import math
import warnings

import numpy as np
import pytest

from dsm_jax._curves.curve import ReferenceCurve
from dsm_jax._curves.metrics import (
    compare_curves,
    find_peaks,
    impulse,
    impulse_error,
    interpolate_to,
    match_peaks,
    r_squared,
)
from dsm_jax._curves.preprocess import align_at_contact, check_curve, remove_baseline, resample
from dsm_jax._errors import ConfigError, CurveWarning


def half_sine(t, start, duration, amplitude):
    phase = np.clip((t - start) / duration, 0.0, 1.0)
    return amplitude * np.sin(np.pi * phase)


def two_pulses(t, t1=0.2e-3, t2=0.6e-3, a1=8e3, a2=5e3, d1=0.2e-3, d2=0.3e-3):
    """Two half-sine load peaks, at t1 + d1/2 and t2 + d2/2."""
    return half_sine(t, t1, d1, a1) + half_sine(t, t2, d2, a2)


# --- R^2 -------------------------------------------------------------------------------------


def test_r_squared_identical_is_one():
    t = np.linspace(0, 1e-3, 501)
    f = two_pulses(t)
    assert r_squared(f, f) == 1.0


@pytest.mark.parametrize("c", [0.05, 0.3, 1.0])
def test_r_squared_of_an_offset_sine(c):
    """data = sin over whole periods (mean 0, mean square 1/2), model = data + c:
    SS_res = N c^2, SS_tot = N / 2, so R^2 = 1 - 2 c^2 (negative for c > 1/sqrt(2))."""
    n = 1000
    data = np.sin(2.0 * np.pi * 3.0 * np.arange(n) / n)
    assert r_squared(data + c, data) == pytest.approx(1.0 - 2.0 * c**2, rel=1e-12)


def test_r_squared_of_a_scaled_curve():
    """model = k x data for data of zero mean: R^2 = 1 - (1 - k)^2 sum d^2 / sum d^2."""
    data = np.cos(np.linspace(0, 4 * np.pi, 801)[:-1])
    assert r_squared(0.8 * data, data) == pytest.approx(1.0 - 0.2**2, rel=1e-12)


def test_r_squared_errors():
    with pytest.raises(ConfigError, match="same grid"):
        r_squared(np.ones(3), np.ones(4))
    with pytest.raises(ConfigError, match="constant"):
        r_squared(np.arange(3.0), np.ones(3))


# --- interpolation, impulse ----------------------------------------------------------------


def test_interpolate_to_is_zero_outside():
    t_src = np.array([1.0, 2.0, 3.0])
    f_src = np.array([10.0, 20.0, 40.0])
    out = interpolate_to(t_src, f_src, np.array([0.0, 1.0, 1.5, 2.5, 3.0, 3.5]))
    np.testing.assert_allclose(out, [0.0, 10.0, 15.0, 30.0, 40.0, 0.0])
    with pytest.raises(ConfigError, match="strictly increasing"):
        interpolate_to(np.array([0.0, 0.0, 1.0]), np.zeros(3), t_src)


def test_impulse_of_a_half_sine():
    amplitude, duration = 6e3, 0.25e-3
    t = np.linspace(0.0, duration, 2001)
    expected = 2.0 * amplitude * duration / math.pi
    assert impulse(t, half_sine(t, 0.0, duration, amplitude)) == pytest.approx(expected, rel=1e-6)
    # embedded in a longer record, on a non-uniform grid
    t = np.sort(np.r_[np.linspace(0, 1e-3, 3001), 0.37e-3 + 1e-9])
    assert impulse(t, half_sine(t, 0.3e-3, duration, amplitude)) == pytest.approx(expected, rel=1e-5)


def test_impulse_error_is_relative_on_the_data_grid():
    t = np.linspace(0, 1e-3, 2001)
    data = half_sine(t, 0.1e-3, 0.4e-3, 1e3)
    t_model = np.linspace(0, 0.8e-3, 777)
    model = half_sine(t_model, 0.1e-3, 0.4e-3, 1.1e3)
    assert impulse_error(t_model, model, t, data) == pytest.approx(0.1, abs=1e-5)
    with pytest.raises(ConfigError, match="impulse is 0"):
        impulse_error(t, data, t, np.zeros_like(t))


# --- peaks ---------------------------------------------------------------------------------


def test_find_peaks_two_pulses_and_prominence():
    t = np.linspace(0, 1e-3, 2001)
    f = two_pulses(t)
    peaks = find_peaks(t, f)
    assert [p["time_s"] for p in peaks] == pytest.approx([0.3e-3, 0.75e-3], abs=1e-9)
    assert [p["force_N"] for p in peaks] == pytest.approx([8e3, 5e3], rel=1e-9)
    assert peaks[0]["prominence_N"] == pytest.approx(8e3, rel=1e-9)
    # a small ripple on the first pulse is no load peak, unless the prominence allows it
    ripple = f + 300.0 * np.exp(-(((t - 0.25e-3) / 2e-6) ** 2))
    assert len(find_peaks(t, ripple)) == 2
    assert len(find_peaks(t, ripple, prominence=0.001)) == 3
    # the second pulse is 5/8 of the first: a relative prominence of 0.7 drops it
    assert len(find_peaks(t, f, prominence=0.7)) == 1


def test_find_peaks_flat_top_ends_and_no_force():
    t = np.arange(9.0)
    f = np.array([0.0, 1.0, 3.0, 3.0, 3.0, 1.0, 0.0, 2.0, 5.0])
    peaks = find_peaks(t, f)
    assert [p["index"] for p in peaks] == [3]  # flat top once, at its middle; the end is no peak
    assert peaks[0]["prominence_N"] == 3.0
    assert find_peaks(t, -np.abs(f)) == []
    with pytest.raises(ConfigError, match="prominence"):
        find_peaks(t, f, prominence=0.0)


def test_known_time_shift_gives_known_peak_time_error():
    dt = 1e-6
    t = np.arange(1201) * dt
    shift = 37 * dt
    data = two_pulses(t)
    model = two_pulses(t, t1=0.2e-3 + shift, t2=0.6e-3 + shift, a1=8.4e3, a2=4.5e3)
    pairs = match_peaks(t, model, t, data)
    assert len(pairs) == 2
    for pair, (model_n, data_n) in zip(pairs, [(8.4e3, 8e3), (4.5e3, 5e3)], strict=True):
        assert pair["time_error_s"] == pytest.approx(shift, abs=1e-12)
        assert pair["time_model_s"] - pair["time_data_s"] == pair["time_error_s"]
        assert pair["model_N"] == pytest.approx(model_n, rel=1e-9)
        assert pair["data_N"] == pytest.approx(data_n, rel=1e-9)
        assert pair["force_error"] == pytest.approx((model_n - data_n) / data_n, rel=1e-8)
    assert set(pairs[0]) == {
        "model_N",
        "data_N",
        "force_error",
        "time_model_s",
        "time_data_s",
        "time_error_s",
    }


def test_two_peak_curves_pair_with_the_nearest_in_time():
    """The model's peaks are in the other order of height and on another grid: pairing goes by
    time, not by height."""
    t_data = np.linspace(0, 1.2e-3, 1201)
    data = two_pulses(t_data, a1=8e3, a2=5e3)  # peaks at 0.30 and 0.75 ms
    t_model = np.linspace(0, 1.2e-3, 4801)
    model = two_pulses(t_model, t1=0.19e-3, t2=0.55e-3, a1=4e3, a2=9e3)  # peaks at 0.29 and 0.70 ms
    pairs = match_peaks(t_model, model, t_data, data)
    assert [p["time_data_s"] for p in pairs] == pytest.approx([0.3e-3, 0.75e-3], abs=1e-9)
    assert [p["time_error_s"] for p in pairs] == pytest.approx([-0.01e-3, -0.05e-3], abs=1e-9)
    assert [p["force_error"] for p in pairs] == pytest.approx([4 / 8 - 1, 9 / 5 - 1], rel=1e-6)
    # one model peak between two data peaks pairs with the nearer one
    single = half_sine(t_model, 0.5e-3, 0.2e-3, 6e3)  # peak at 0.6 ms
    (pair,) = match_peaks(t_model, single, t_data, data)
    assert pair["time_data_s"] == pytest.approx(0.75e-3, abs=1e-9)
    assert match_peaks(t_model, np.zeros_like(t_model), t_data, data) == []


def test_compare_curves_on_the_data_grid():
    t = np.arange(1001) * 1e-6
    data = two_pulses(t)
    curve = ReferenceCurve(t, data, {"source": "fe.csv"})
    same = compare_curves(t, data, curve)
    assert set(same) == {"r2", "impulse_error", "impulse_model_Ns", "impulse_data_Ns", "peaks"}
    assert same["r2"] == 1.0 and same["impulse_error"] == 0.0
    assert [p["force_error"] for p in same["peaks"]] == [0.0, 0.0]
    expected_impulse = 2 * (8e3 * 0.2e-3 + 5e3 * 0.3e-3) / math.pi
    assert same["impulse_data_Ns"] == pytest.approx(expected_impulse, rel=5e-5)  # trapezoid, dt = 1 us
    # a model on a finer grid that stops early: interpolated onto the data, zero after its end
    t_model = np.linspace(0, 0.7e-3, 7001)
    result = compare_curves(t_model, 1.1 * two_pulses(t_model), curve)
    model_on_data = interpolate_to(t_model, 1.1 * two_pulses(t_model), t)
    assert result["r2"] == pytest.approx(r_squared(model_on_data, data), rel=1e-12)
    assert result["impulse_model_Ns"] == pytest.approx(impulse(t, model_on_data), rel=1e-12)
    assert result["impulse_error"] == pytest.approx(
        result["impulse_model_Ns"] / expected_impulse - 1, rel=1e-4
    )
    assert result["peaks"][0]["force_error"] == pytest.approx(0.1, rel=1e-9)


# --- preprocessing -------------------------------------------------------------------------


def offset_curve(start=0.37e-3, duration=0.3e-3, amplitude=4e3, dt=1e-6, n=1500, offset=0.0):
    t = np.arange(n) * dt
    return ReferenceCurve(t, half_sine(t, start, duration, amplitude) + offset, {"source": "test.csv"})


def test_align_at_contact_recovers_a_known_start():
    start, duration = 0.37e-3 + 0.4e-6, 0.3e-3  # off the sampling grid
    curve = offset_curve(start=start, duration=duration)
    aligned = align_at_contact(curve, threshold=0.02)
    # the 2 % crossing of a half sine lies asin(0.02) / pi of its duration after the start
    crossing = start + duration * math.asin(0.02) / math.pi
    assert aligned.meta["time_shift_s"] == pytest.approx(crossing, abs=1e-9)  # linear interpolation
    assert aligned.meta["alignment"]["level_N"] == pytest.approx(0.02 * curve.peak)
    assert 0.0 <= aligned.t[0] < curve.dt
    np.testing.assert_allclose(
        aligned.t + aligned.meta["time_shift_s"], curve.t[-aligned.t.size :], atol=1e-15
    )
    assert "time_shift_s" not in curve.meta and curve.t[0] == 0.0  # not mutated
    # an absolute threshold, keeping some pre-contact samples; the shifts add up
    again = align_at_contact(curve, threshold=80.0, relative=False, keep_before=0.1e-3)
    assert again.meta["alignment"]["level_N"] == 80.0
    assert again.t[0] == pytest.approx(-0.1e-3, abs=curve.dt)
    twice = align_at_contact(again, threshold=80.0, relative=False)
    assert twice.meta["time_shift_s"] == pytest.approx(again.meta["time_shift_s"], abs=1e-12)


def test_align_at_contact_errors_and_warning():
    curve = offset_curve()
    with pytest.raises(ConfigError, match="threshold = 1.5"):
        align_at_contact(curve, threshold=1.5)
    with pytest.raises(ConfigError, match="never reached"):
        align_at_contact(curve, threshold=5e3, relative=False)
    started = ReferenceCurve(curve.t, curve.force + 500.0, {})
    with pytest.warns(CurveWarning, match="already at the contact level"):
        align_at_contact(started, threshold=100.0, relative=False)


def test_remove_baseline():
    curve = offset_curve(offset=12.5)
    clean = remove_baseline(curve)
    # the samples before the 2 % crossing, the last two of them on the rising front
    before = curve.force[curve.t < 0.37e-3 + 2e-6]
    assert clean.meta["baseline_N"] == np.mean(before)
    assert clean.meta["baseline_N"] == pytest.approx(12.5, abs=0.2)
    np.testing.assert_allclose(clean.force, curve.force - np.mean(before), atol=1e-12)
    assert "pre-contact" in clean.meta["baseline_window"]
    first = remove_baseline(curve, window=100)
    assert first.meta["baseline_N"] == pytest.approx(12.5, abs=1e-12)
    assert first.meta["baseline_window"] == "first 100 sample(s)"
    assert remove_baseline(first, window=100).meta["baseline_N"] == pytest.approx(12.5, abs=1e-12)  # adds up
    with pytest.raises(ConfigError, match="window = 0"):
        remove_baseline(curve, window=0)
    with pytest.raises(ConfigError, match="window = 'mean'"):
        remove_baseline(curve, window="mean")
    with pytest.raises(ConfigError, match="no pre-contact samples"):
        remove_baseline(align_at_contact(curve))


def test_resample():
    t = np.sort(np.r_[0.0, np.random.default_rng(0).uniform(0, 1e-3, 300), 1e-3])
    curve = ReferenceCurve(t, 3.0 + 2e3 * t, {"filter": "cfc1000"})  # a line survives linear interpolation
    by_n = resample(curve, n=101)
    np.testing.assert_allclose(by_n.t, np.linspace(0, 1e-3, 101), atol=1e-18)
    np.testing.assert_allclose(by_n.force, 3.0 + 2e3 * by_n.t, rtol=1e-12)
    by_dt = resample(curve, dt=3e-6)
    assert by_dt.t[-1] <= 1e-3 and by_dt.t.size == 334
    assert by_dt.meta["resampled"]["method"] == "linear" and by_dt.meta["filter"] == "cfc1000"
    with pytest.raises(ConfigError, match="exactly one of dt and n"):
        resample(curve)
    with pytest.raises(ConfigError, match="exactly one of dt and n"):
        resample(curve, dt=1e-6, n=10)
    raw = ReferenceCurve(np.arange(100) * 1e-6, np.zeros(100), {"source": "raw.csv"})
    with pytest.warns(CurveWarning, match="without a low-pass filter"):
        resample(raw, dt=5e-6)


def test_check_curve():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_curve(offset_curve()) == []
    truncated = ReferenceCurve(np.arange(100) * 1e-6, np.linspace(0, 1e3, 100), {"source": "k10.csv"})
    with pytest.warns(CurveWarning, match="k10.csv: ends at 1000 N, 100% of the peak"):
        messages = check_curve(truncated)
    assert len(messages) == 1
    offset = offset_curve(offset=400.0)
    with pytest.warns(CurveWarning) as record:
        assert len(check_curve(offset)) == 2
    assert len(record) == 2
    with pytest.warns(CurveWarning, match="no positive force"):
        check_curve(ReferenceCurve(offset.t, -offset.force, {}))


def test_find_peaks_agrees_with_scipy():
    signal = pytest.importorskip("scipy.signal")
    rng = np.random.default_rng(7)
    t = np.arange(3000) * 1e-6
    f = two_pulses(t * 0.4) + 150.0 * rng.normal(size=t.size)
    f[1000:1004] = f[1000:1004].max() + 10.0 * np.r_[0, 1, 1, 0]  # a flat top
    for prominence in (0.002, 0.02, 0.1, 0.5):
        ours = find_peaks(t, f, prominence)
        theirs, props = signal.find_peaks(f, prominence=prominence * f.max() * (1 - 1e-12))
        assert [p["index"] for p in ours] == theirs.tolist()
        np.testing.assert_allclose([p["prominence_N"] for p in ours], props["prominences"], rtol=1e-12)
