"""Sobol estimators against functions with known indices (no model solves here).

Ishigami, f = sin x1 + a sin^2 x2 + b x3^4 sin x1 with x_i ~ U(-pi, pi), a = 7, b = 0.1
(Ishigami & Homma 1990). Its variance splits into (E x^4 = pi^4/5, E x^8 = pi^8/9 on U(-pi, pi)):

    V1 = (1 + b pi^4/5)^2 / 2,   V2 = a^2/8,   V3 = 0,   V13 = b^2 pi^8 (1/18 - 1/50),
    V = V1 + V2 + V13 = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2,

so S = (0.3139, 0.4424, 0) and ST = ((V1 + V13)/V, V2/V, V13/V) = (0.5576, 0.4424, 0.2437).
With N = 4096 scrambled Sobol points the bootstrap 95 % half-widths are 0.013-0.044; the
measured errors over seeds 0-2 are below 0.003 (quasi-random points converge faster than
the bootstrap, which assumes independent rows, says). Checked: every index within its
half-width, and within 0.01 (a quarter of the widest half-width).

Linear model with normal inputs, f = sum c_i x_i, x_i ~ N(mu_i, sigma_i): S_i = ST_i =
c_i^2 sigma_i^2 / sum_k c_k^2 sigma_k^2 (no interactions), which checks the inverse-CDF path.
"""

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import dsm_jax
from dsm_jax import ConfigError, Normal, SampleSizeWarning, Uniform, saltelli_sample, sobol_indices

A, B = 7.0, 0.1


def ishigami(x):
    return np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2 + B * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices():
    pi = math.pi
    v1 = 0.5 * (1 + B * pi**4 / 5) ** 2
    v2 = A**2 / 8
    v13 = B**2 * pi**8 * (1 / 18 - 1 / 50)
    v = A**2 / 8 + B * pi**4 / 5 + B**2 * pi**8 / 18 + 0.5
    assert v == pytest.approx(v1 + v2 + v13, rel=1e-14)
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def test_ishigami_closed_form_matches_published_values():
    s1, st = ishigami_indices()
    np.testing.assert_allclose(s1, [0.3139, 0.4424, 0.0], atol=5e-5)
    np.testing.assert_allclose(st, [0.5576, 0.4424, 0.2437], atol=5e-5)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ishigami_indices(seed):
    s1, st = ishigami_indices()
    x = saltelli_sample([Uniform(-math.pi, math.pi)] * 3, 4096, seed=seed)
    ix = sobol_indices(ishigami(x), 3, seed=seed)
    assert np.all(np.abs(ix.S1 - s1) <= ix.S1_conf), (ix.S1, ix.S1_conf)
    assert np.all(np.abs(ix.ST - st) <= ix.ST_conf), (ix.ST, ix.ST_conf)
    np.testing.assert_allclose(ix.S1, s1, atol=0.01)
    np.testing.assert_allclose(ix.ST, st, atol=0.01)
    assert np.all(ix.S1_conf < 0.05) and np.all(ix.ST_conf < 0.05)


def test_confidence_shrinks_as_one_over_root_n():
    """The bootstrap half-width of a mean over N rows goes as N^(-1/2): x4 samples, /2 width."""
    dist = [Uniform(-math.pi, math.pi)] * 3
    small = sobol_indices(ishigami(saltelli_sample(dist, 1024, seed=3)), 3, seed=3)
    large = sobol_indices(ishigami(saltelli_sample(dist, 4096, seed=3)), 3, seed=3)
    ratio = np.concatenate([small.S1_conf / large.S1_conf, small.ST_conf / large.ST_conf])
    assert np.all((ratio > 1.6) & (ratio < 2.5)), ratio


def test_linear_model_with_normal_inputs():
    c = np.array([1.0, -2.0, 0.5])
    dists = [Normal(10.0, 1.0), Normal(-3.0, 0.5), Normal(0.0, 4.0)]
    x = saltelli_sample(dists, 2048, seed=0)
    np.testing.assert_allclose(x[:2048].mean(axis=0), [10.0, -3.0, 0.0], atol=0.01)
    np.testing.assert_allclose(x[:2048].std(axis=0), [1.0, 0.5, 4.0], rtol=0.01)
    ix = sobol_indices(x @ c, 3)
    share = (c * np.array([1.0, 0.5, 4.0])) ** 2
    share /= share.sum()
    np.testing.assert_allclose(ix.S1, share, atol=0.01)
    np.testing.assert_allclose(ix.ST, share, atol=0.01)


def test_sample_layout():
    """[A; B; AB_1; ...; AB_d]: AB_j is A with column j from B."""
    n, d = 16, 3
    with pytest.warns(SampleSizeWarning, match="below 64"):
        x = saltelli_sample([Uniform(0.0, 1.0), Uniform(5.0, 6.0), Normal(0.0, 1.0)], n, seed=0)
    assert x.shape == (n * (d + 2), d)
    a, b = x[:n], x[n : 2 * n]
    for j in range(d):
        ab = x[(2 + j) * n : (3 + j) * n]
        np.testing.assert_array_equal(ab[:, j], b[:, j])
        np.testing.assert_array_equal(np.delete(ab, j, axis=1), np.delete(a, j, axis=1))
    assert np.all((x[:, 1] >= 5.0) & (x[:, 1] <= 6.0))


def test_constant_output_has_no_indices():
    ix = sobol_indices(np.ones(64 * 4), 2)
    assert ix.variance == 0 and np.all(np.isnan(ix.S1)) and np.all(np.isnan(ix.ST))


@pytest.mark.parametrize("n, match", [(96, "not a power of 2"), (16, "below 64")])
def test_small_or_unbalanced_sample_warns(n, match):
    with pytest.warns(SampleSizeWarning, match=match):
        saltelli_sample([Uniform(0.0, 1.0)], n)


def test_no_warning_for_a_good_sample():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        saltelli_sample([Uniform(0.0, 1.0)], 256)


def test_wide_intervals_warn():
    """The global path warns when a half-width exceeds 0.1 (here: N = 8 on Ishigami)."""
    from dsm_jax._analysis.global_sensitivity import _warn_wide

    dist = [Uniform(-math.pi, math.pi)] * 3
    with pytest.warns(SampleSizeWarning):
        ix = sobol_indices(ishigami(saltelli_sample(dist, 8)), 3)
    with pytest.warns(SampleSizeWarning, match="confidence half-width"):
        _warn_wide({"y": ix})


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Uniform(2.0, 1.0), "high must be > low"),
        (lambda: Uniform(1.0, 1.0), "high must be > low"),
        (lambda: Uniform(0.0, math.inf), "finite"),
        (lambda: Normal(1.0, 0.0), "std = 0.0: must be > 0"),
        (lambda: Normal(1.0, -1.0), "must be > 0"),
        (lambda: saltelli_sample([Uniform(0.0, 1.0)], -8), "samples = -8: must be an integer >= 2"),
        (lambda: saltelli_sample([], 8), "at least one input"),
        (lambda: sobol_indices(np.zeros(11), 3), "not N \\(d \\+ 2\\)"),
    ],
)
def test_bad_arguments(make, match):
    with pytest.raises(ConfigError, match=match):
        make()


def test_sampled_values_are_checked_before_solving():
    """A normal k_e that reaches below 0 is refused with the input named, before any solve."""
    sc = dsm_jax.load_config(Path(__file__).resolve().parents[1] / "examples" / "substitute_k6.toml")
    with pytest.raises(ConfigError, match="(?s)k_e .*must be > 0"):
        dsm_jax.global_sensitivity(sc, {"k_e": Normal(1e6, 1e6)}, 64)
