"""Calibration posterior (NUTS) and the honest reports of every method, on the closed-form
half-sine pulse of one motor at the nose (MODEL.md 2.3): F = V sqrt(k_e m) sin(pi t / t_f)."""

import json
from pathlib import Path

import numpy as np
import pytest

import dsm_jax
from dsm_jax import ConfigError

pytest.importorskip("numpyro")
pytest.importorskip("arviz")

ROOT = Path(__file__).parents[1]
MOTOR = ROOT / "reference_curves" / "motor.toml"
K_E, T_F, MASS, V = 12701.2e3, 0.107e-3, 0.0423, 100.0

STUDY = """
[study]
config = "{config}"

[[study.curve]]
file = "curve.csv"
velocity = "100 m/s"

[parameters.k_e]
initial = "10000 kN/m"
bounds = ["2000 kN/m", "50000 kN/m"]
[parameters.t_f]
initial = "0.1 ms"
bounds = ["0.03 ms", "0.3 ms"]
{extra}
[fit]
{fit}
"""


def half_sine(t, k=K_E, tf=T_F):
    return V * np.sqrt(k * MASS) * np.sin(np.pi * np.clip(t / tf, 0, 1))


def write(folder, f, t, extra="", fit='method = "adam"\nstarts = 2\nmax_steps = 300'):
    np.savetxt(folder / "curve.csv", np.c_[t, f], delimiter=",", header="time_s,force_N", comments="")
    path = folder / "study.toml"
    path.write_text(STUDY.format(config=MOTOR.as_posix(), extra=extra, fit=fit))
    return path


NUTS = 'method = "nuts"\nstarts = 2\nmax_steps = 300\nchains = 2\ndraws = 250\nwarmup = 250\nseed = 3\n'
NUTS += 'predict_velocities = ["80 m/s", "150 m/s"]'


@pytest.fixture(scope="module")
def noisy_posterior(tmp_path_factory):
    """k_e, t_f and x_plas (which a single motor never uses) from one curve with 2 % Gaussian noise."""
    folder = tmp_path_factory.mktemp("posterior")
    t = np.linspace(0, 0.25e-3, 101)
    clean = half_sine(t)
    noise = 0.02 * clean.max() * np.random.default_rng(7).standard_normal(t.size)
    f = clean + noise
    extra = '[parameters.x_plas]\ninitial = "5 mm"\nbounds = ["0 mm", "20 mm"]\n'
    path = write(folder, f, t, extra=extra, fit=NUTS)
    with pytest.warns(UserWarning):
        result = dsm_jax.calibrate(path, output=folder / "out")
    return result, folder / "out", float(np.sqrt(np.mean(noise**2)) / np.max(f))


@pytest.mark.slow
def test_posterior_reports_diagnostics_and_brackets_the_optimum(noisy_posterior):
    result, _, rms_noise = noisy_posterior
    post = result.posterior
    assert post["chains"] == 2 and post["draws"] == 250
    for name in ("k_e", "t_f"):
        p = post["parameters"][name]
        lo, hi = p["interval_90"]
        assert lo <= p["optimum"] <= hi
        assert lo <= p["mean"] <= hi
        assert p["r_hat"] < 1.05
        assert p["ess_bulk"] > 50 and p["ess_tail"] > 50
        assert "identifiability" not in p
    # the noise scale (a share of the data's peak) brackets the rms of the noise that was added
    lo, hi = post["noise"]["sigma_over_peak"]["curve.csv"]["interval_90"]
    assert lo <= rms_noise <= hi


@pytest.mark.slow
def test_unidentifiable_parameter_is_reported(noisy_posterior):
    result, _, _ = noisy_posterior
    p = result.posterior["parameters"]["x_plas"]
    assert p["identifiability"].startswith("not identifiable")
    assert p["prior"]["span_of_prior"] > 0.7
    assert any(w.startswith("x_plas") and "not identifiable" in w for w in result.warnings)


@pytest.mark.slow
def test_peak_prediction_at_other_velocities(noisy_posterior):
    """The pulse's peak is V sqrt(k_e m): at the optimum's k_e, and linear in V across the bands."""
    result, _, _ = noisy_posterior
    k_opt = result.posterior["parameters"]["k_e"]["optimum"]
    at = {round(c["velocity_m_s"]): c for c in result.posterior["peak_force_at"]}
    for v in (80, 150):
        lo, hi = at[v]["interval_90_N"]
        assert lo <= at[v]["median_N"] <= hi
        assert at[v]["optimum_N"] == pytest.approx(v * np.sqrt(k_opt * MASS), rel=1e-3)
    assert at[80]["median_N"] / at[150]["median_N"] == pytest.approx(80 / 150, rel=1e-3)


@pytest.mark.slow
def test_posterior_outputs_written(noisy_posterior):
    import arviz as az

    result, out, _ = noisy_posterior
    for name in ("report.json", "fit.png", "posterior.nc", "posterior_band.png", "corner.png", "trace.png"):
        assert (out / name).is_file(), name
    idata = az.from_netcdf(out / "posterior.nc")
    assert idata.posterior["k_e"].shape == (2, 250)
    report = json.loads((out / "report.json").read_text())
    assert "posterior" in report and report["posterior"]["parameters"]["k_e"]["unit"] == "N/m"
    assert report["dsm_jax_version"] == dsm_jax.__version__
    assert report["units"][0]["force_unit"] == "N"
    assert "[parameters.x_plas]" in report["study"]["text"]


@pytest.mark.slow
def test_warnings_silent_on_a_good_fit(tmp_path):
    t = np.linspace(0, 0.25e-3, 251)
    result = dsm_jax.calibrate(write(tmp_path, half_sine(t), t))
    assert result.warnings == []
    assert any("model-form error" in n for n in result.notes)


@pytest.mark.slow  # a calibration of its own (10 s)
def test_warnings_fire_on_a_poor_fit(tmp_path):
    """Two equal pulses: one half-sine cannot follow them (R^2 about 0.5, the second peak missed)."""
    t = np.linspace(0, 0.4e-3, 401)
    f = half_sine(t) + half_sine(t - 0.2e-3) * (t > 0.2e-3)
    with pytest.warns(UserWarning, match="R\\^2"):
        result = dsm_jax.calibrate(write(tmp_path, f, t))
    assert any("R^2" in w and "< 0.9" in w for w in result.warnings)
    assert any("under-predicts the peak at" in w and "non-conservative" in w for w in result.warnings)


@pytest.mark.parametrize(
    ("fit", "extra", "words"),
    [
        ('method = "nuts"\nnoise = "red"', "", ["fit.noise", "ar1"]),
        ('method = "nuts"\nchains = 1', "", ["fit.chains", ">= 2"]),
        ('method = "nuts"\ntarget_accept = 1.5', "", ["fit.target_accept", "(0, 1)"]),
        ('method = "nuts"\npredict_velocities = ["-3 m/s"]', "", ["predict_velocities[0]", "> 0"]),
        ('method = "nuts"\npredict_velocities = "80 m/s"', "", ["predict_velocities", "list"]),
        ('method = "nuts"\noptimiser = "bfgs"', "", ["fit.optimiser", "adam"]),
        ("", '[parameters.burst_scale]\ninitial = 1.0\nbounds = [0.5, 2]\nprior = "normal"', ["prior", "lognormal"]),
        ("", '[parameters.burst_scale]\ninitial = 1.0\nbounds = [0.5, 2]\nprior = "lognormal"\nsigma = 0.3',
         ["burst_scale.median", "missing"]),
        ("", '[parameters.burst_scale]\ninitial = 1.0\nbounds = [0.5, 2]\nprior = "lognormal"\nmedian = 1\n'
         "sigma = -1", ["burst_scale.sigma", "> 0"]),
        ("", '[parameters.burst_scale]\ninitial = 1.0\nbounds = [0.5, 2]\nmedian = 1', ["median", "only for"]),
    ],
)  # fmt: skip
def test_bad_posterior_settings_fail_before_fit(tmp_path, fit, extra, words):
    t = np.linspace(0, 0.25e-3, 51)
    path = write(tmp_path, half_sine(t), t, extra=extra, fit=fit)
    with pytest.raises(ConfigError) as info:
        dsm_jax.calibrate(path)
    for w in words:
        assert w in str(info.value)


def test_missing_extra_is_named(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "numpyro", None)
    t = np.linspace(0, 0.25e-3, 51)
    with pytest.raises(ConfigError, match=r"dsm-jax\[posterior\]"):
        dsm_jax.calibrate(write(tmp_path, half_sine(t), t, fit='method = "nuts"'))


def test_lognormal_prior_density_on_u():
    """The prior on u is the log-normal density of x times |dx/du| (checked by its quantiles:
    a prior narrow inside wide bounds keeps the log-normal's own 5 and 95 % points)."""
    from dsm_jax._analysis.calibration.posterior import Priors

    priors = Priors(
        lower=np.array([1.0]), upper=np.array([1000.0]), log=np.array([True]), kind=np.array([2.0]),
        log_median=np.array([np.log(30.0)]), sigma=np.array([0.2]),
    )  # fmt: skip
    q = priors.quantiles([0.05, 0.5, 0.95])[:, 0]
    np.testing.assert_allclose(q, 30.0 * np.exp(np.array([-1.6448536, 0.0, 1.6448536]) * 0.2), rtol=2e-3)
    uniform = Priors(
        lower=np.array([2.0]), upper=np.array([12.0]), log=np.array([True]), kind=np.array([0.0]),
        log_median=np.array([0.0]), sigma=np.array([1.0]),
    )  # fmt: skip
    np.testing.assert_allclose(uniform.quantiles([0.05, 0.5, 0.95])[:, 0], [2.5, 7.0, 11.5], rtol=2e-3)


@pytest.mark.parametrize("stuck", [["b"], ["a", "b", "c"]])
def test_plots_of_draws_without_spread(tmp_path, stuck):
    """A parameter whose draws are one value (a chain stuck at a bound, a short chain) has no
    density to estimate: the corner and trace plots leave it out and name it, and are written."""
    import arviz as az

    from dsm_jax._plot.posterior import plot_corner, plot_trace

    rng = np.random.default_rng(0)
    draws = {name: 1e3 * (1 + 0.1 * rng.standard_normal((2, 30))) for name in "abc"}
    for name in stuck:
        draws[name] = np.full((2, 30), 5e3)
    draws["c"][:, ::2] += 1e-10  # within round-off of one value
    idata = az.from_dict(posterior=draws)
    for plot in (plot_corner, plot_trace):
        path = tmp_path / f"{plot.__name__}.png"
        plot(idata, path)
        assert path.stat().st_size > 0


@pytest.mark.slow  # 20 NUTS runs on one compiled sampler: about 2 min on 2 cores
def test_interval_coverage_over_repeated_noisy_curves(tmp_path):
    """90 % intervals of k_e and t_f cover the truth in at least 16 of 20 curves with known noise."""
    import jax.numpy as jnp

    from dsm_jax._analysis.calibration import optimise
    from dsm_jax._analysis.calibration.fit import _build_problem, to_unconstrained
    from dsm_jax._analysis.calibration.posterior import Priors, Sampler
    from dsm_jax._io.calibration_study import load_study

    t = np.linspace(0, 0.25e-3, 101)
    clean = half_sine(t)
    fit = 'method = "nuts"\nchains = 2\ndraws = 300\nwarmup = 300'
    study = load_study(write(tmp_path, clean, t, fit=fit))
    problem, _, _ = _build_problem(study)
    sampler = Sampler(problem, Priors.from_slots(problem.slots, study.parameters), study.fit)
    lower, upper = np.array([2000e3, 0.03e-3]), np.array([50000e3, 0.3e-3])
    truth = np.array([K_E, T_F])
    start = to_unconstrained(truth * 0.95, lower, upper, np.array([True, True]))
    rng = np.random.default_rng(11)
    covered = np.zeros(2, dtype=int)
    for i in range(20):
        data = (jnp.asarray(clean + 0.02 * clean.max() * rng.standard_normal(t.size))[None, :],)
        _, u_opt, *_ = optimise.polish(sampler.problem_with(data), start[None, :], 1e-8, 50)
        draws = sampler.run(data, u_opt[0], seed=i)
        x = draws["x"].reshape(-1, 2)
        lo, hi = np.quantile(x, [0.05, 0.95], axis=0)
        covered += (lo <= truth) & (truth <= hi)
    assert np.all(covered >= 16), covered


@pytest.mark.slow
def test_cli_posterior_flag(tmp_path, capsys):
    from dsm_jax._cli.main import main

    t = np.linspace(0, 0.25e-3, 101)
    f = half_sine(t) + 0.02 * half_sine(t).max() * np.random.default_rng(1).standard_normal(t.size)
    path = write(
        tmp_path, f, t, fit='starts = 2\nmax_steps = 300\nchains = 2\ndraws = 50\nwarmup = 50\nnoise = "ar1"'
    )
    assert main(["calibrate", str(path), "--output", str(tmp_path / "out"), "--posterior"]) == 0
    out = capsys.readouterr().out
    assert "posterior: 2 chains x 50 draws" in out and "R-hat" in out
    assert (tmp_path / "out" / "posterior.nc").is_file()
