# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 8. How far to trust a calibration: the Bayesian posterior
#
# A least-squares fit gives one value per parameter, and Gauss–Newton standard errors that
# assume the model is exact and every sample of the curve an independent measurement. For
# a force curve that the model follows only approximately, both assumptions fail: the
# errors come out far too small. `[fit] method = "nuts"` samples the posterior of the free
# parameters with numpyro's No-U-Turn sampler on the model's exact (reverse-mode) gradients,
# warm-started at the optimiser's optimum, with a noise model for the curve error:
# `"gaussian"` (white) or `"ar1"` (errors correlated from one sample to the next, as
# model-form errors are).
#
# This notebook samples the posterior of the half-sine parameters $k_e$, $t_f$ and of the
# elastic–plastic contact law (`stiffness`, `yield_force`, `hardening`) from the single-motor
# virtual test at 100 m/s (`reference_curves/`, a *synthetic* 1-D multi-body model, not FE),
# and reads what the bands say about the peak force used for sizing. The chains are short
# (2 x 300 draws) to keep the notebook fast; use the defaults (4 x 1000) for a real study.

# %%
import tempfile
import time
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import dsm_jax

plt.rcParams.update({"figure.dpi": 80, "axes.grid": True, "grid.alpha": 0.3})
REF = Path("../reference_curves").resolve()
MODELS = Path("../calibration/models").resolve()
WORK = Path(tempfile.mkdtemp(prefix="dsm-posterior-"))
SAMPLER = """
[fit]
method = "nuts"
starts = 2
max_steps = 300
chains = 2
draws = 300
warmup = 300
noise = "{noise}"
predict_velocities = ["80 m/s", "120 m/s", "150 m/s"]
"""
CURVE = f'\n[[study.curve]]\nfile = "{REF / "motor_rigid_v100.csv"}"\nvelocity = "100 m/s"\n'


def run(name, config, parameters, noise):
    path = WORK / f"{name}.toml"
    path.write_text(f'[study]\nconfig = "{config}"\n' + CURVE + parameters + SAMPLER.format(noise=noise))
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = dsm_jax.calibrate(path, output=WORK / name)
    print(f"{name}: {time.perf_counter() - t0:.0f} s (compiles included)")
    for w in caught:
        if issubclass(w.category, UserWarning):
            print("  warning:", w.message)
    return result


def table(result):
    print(
        f"{'parameter':>12} {'optimum':>11} {'GN stderr':>10} {'post. mean':>11} {'5 %':>11} {'95 %':>11} R-hat  ESS"
    )
    for name, p in result.posterior["parameters"].items():
        se = result.parameters[name]["stderr"]
        lo, hi = p["interval_90"]
        print(f"{name:>12} {p['optimum']:11.4g} {se if se is None else f'{se:10.3g}'!s:>10} {p['mean']:11.4g} "
              f"{lo:11.4g} {hi:11.4g} {p['r_hat']:.3f} {min(p['ess_bulk'], p['ess_tail']):4.0f}")  # fmt: skip


# %% [markdown]
# ## 1. Half-sine: $k_e$, $t_f$, with white and with AR(1) noise
#
# The same fit, two error models. With white noise the 401 samples count as 401 independent
# measurements; with AR(1) the fitted lag-one correlation $\rho$ says how many of them are
# effectively independent.

# %%
HALF_SINE = """
[parameters.k_e]
initial = "10000 kN/m"
bounds = ["2000 kN/m", "50000 kN/m"]
[parameters.t_f]
initial = "0.1 ms"
bounds = ["0.03 ms", "0.3 ms"]
"""
white = run("half_sine_white", REF / "motor.toml", HALF_SINE, "gaussian")
table(white)
ar1 = run("half_sine_ar1", REF / "motor.toml", HALF_SINE, "ar1")
table(ar1)
print(f"AR(1) rho = {ar1.posterior['noise']['rho']['median']:.3f}")
for name in ("k_e", "t_f"):
    w = np.diff(white.posterior["parameters"][name]["interval_90"])[0]
    a = np.diff(ar1.posterior["parameters"][name]["interval_90"])[0]
    print(f"{name}: the AR(1) 90 % interval is {a / w:.1f} x the white-noise one")

# %% [markdown]
# The residual of the half-sine against this curve is smooth (the model form, not noise):
# $\rho$ comes out close to 1, and the AR(1) intervals are several times wider than the
# white-noise ones, which are as over-confident as the Gauss–Newton errors. The AR(1)
# intervals are the ones to quote. The warnings printed above are the honest part of the
# report: they flag a poor $R^2$ or an under-predicted peak for every method.

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
for ax, (label, res) in zip(axes, [("white noise", white), ("AR(1)", ar1)], strict=True):
    c = res.posterior_plot_data[0]
    t = np.asarray(c["t"]) * 1e3
    ax.fill_between(t, c["predictive"][0] / 1e3, c["predictive"][2] / 1e3, alpha=0.2, label="90 % predictive")
    ax.fill_between(t, c["model"][0] / 1e3, c["model"][2] / 1e3, alpha=0.5, label="90 % model band")
    ax.plot(t, c["data"] / 1e3, "k", lw=0.8, label="virtual test")
    ax.set(title=f"half-sine, {label}", xlabel="time [ms]", ylabel="force [kN]", xlim=(0, 0.25))
axes[0].legend(fontsize=8)
plt.show()

# %% [markdown]
# ## 2. The elastic–plastic contact law: `stiffness`, `yield_force`, `hardening`

# %%
CONTACT_LAW = """
[parameters.stiffness]
initial = "100000 kN/m"
bounds = ["20000 kN/m", "2000000 kN/m"]
[parameters.yield_force]
initial = "5 kN"
bounds = ["0.1 kN", "20 kN"]
[parameters.hardening]
initial = "3000 kN/m"
bounds = ["100 kN/m", "100000 kN/m"]
"""
law = run("elastic_plastic_ar1", MODELS / "motor_elastic_plastic.toml", CONTACT_LAW, "ar1")
table(law)
corr = np.asarray(law.posterior["correlation"]["matrix"])
print("posterior correlations:", law.posterior["correlation"]["labels"])
print(np.round(corr, 2))

# %% [markdown]
# ## 3. What the bands say about sizing
#
# The quantity a structure is sized for is the peak force. Its posterior band at the
# calibration velocity and at other velocities (`predict_velocities`) is the prediction with
# its parameter uncertainty; the data's own peak beside it shows whether the model form
# under- or over-predicts.

# %%
for label, res in [("half-sine (AR(1))", ar1), ("elastic-plastic (AR(1))", law)]:
    c = res.posterior["curves"][0]
    lo, hi = c["model_peak_N"]["interval_90"]
    print(
        f"{label}: data peak {c['data_peak_N'] / 1e3:.2f} kN, model peak 90 % band {lo / 1e3:.2f}-{hi / 1e3:.2f} kN"
    )
    for p in res.posterior["peak_force_at"]:
        lo, hi = p["interval_90_N"]
        print(
            f"   {p['velocity_m_s']:5.0f} m/s: {p['median_N'] / 1e3:7.2f} kN (90 %: {lo / 1e3:.2f}-{hi / 1e3:.2f})"
        )

# %% [markdown]
# - When the data's peak lies above the model's peak band, no parameter value within the
#   posterior reaches it: the model form under-predicts the peak, and the report warns that
#   the prediction is non-conservative. A sizing load should then carry that shortfall as
#   a factor, not rely on the parameter band.
# - When the model follows the curve, the band is the parameter uncertainty of the peak:
#   its upper end, at the design velocity, is the defensible value, and it widens away from
#   the calibration velocity. The elastic–plastic run above is *not* such a case: with a
#   linear hardening (n fixed at 1) on one curve its chains did not converge (R-hat far
#   above 1.01, divergences, `yield_force` at its lower bound), and the report's warnings say
#   so; its bands are not to be used. `calibration/motor_elastic_plastic.toml` frees the
#   hardening exponent and fits all three motor curves (R² 1.000).
# - The draws are in `posterior.nc` (arviz InferenceData) in each output folder, with
#   `corner.png`, `trace.png` and `posterior_band.png`.

# %%
print(sorted(p.name for p in (WORK / "elastic_plastic_ar1").iterdir()))
