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
# # 9. Beyond the half-sine: the elastic–plastic contact law and geometric stacking
#
# The paper's DSM gives every motor a half-sine pulse with two calibrated numbers, a
# substitute stiffness $k_e$ and a duration $t_f$, and moves the second motor of a stack
# earlier by a plastic offset $x_{plas}$. The paper names what this misses (MODEL.md
# section 9): a motor's pulse is elastic–plastic (a near-linear rise while the casing
# flattens, then a short elastic drop), and the second motor meets the *flattened first
# motor*, not the wall. This notebook compares three models against the project's
# synthetic virtual tests (`reference_curves/`, an independent 1-D multi-body model, not the
# paper's FE):
#
# 1. the paper's half-sine with its $(k_e, t_f)$ fitted to the single-motor curves;
# 2. the elastic–plastic law (`contact = "elastic-plastic"`: $k_{el}$, $F_y$, $k_p$, $n$);
# 3. for the two-motor substitute structure, the law with geometric stacking
#    (`stacking = "geometric"`: motor 2 is a free body that meets motor 1's rear face).
#
# The fitted values come from the calibration studies in `calibration/` (its README lists
# them; `dsm-jax calibrate calibration/motor_elastic_plastic.toml` reruns one).

# %%
import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import dsm_jax
from dsm_jax._physics import contact

plt.rcParams.update(
    {"figure.figsize": (7.0, 3.2), "figure.dpi": 80, "savefig.dpi": 80, "axes.grid": True, "grid.alpha": 0.3}
)
ROOT = Path("..").resolve()
REF = ROOT / "reference_curves"
RESULTS = ROOT / "calibration" / "results"


def fitted(study):
    """The fitted (and fixed) parameter values [SI] of a calibration study's report."""
    report = json.loads((RESULTS / study / "report.json").read_text())
    return {name: p["value"] for name, p in report["parameters"].items()}


half_sine = fitted("motor_ke_tf")
law = fitted("motor_elastic_plastic")
stack = fitted("substitute_ep_joint")
print("half-sine:", {k: f"{v:.4g}" for k, v in half_sine.items()})
print("elastic-plastic:", {k: f"{v:.4g}" for k, v in law.items()})
print("stacked pair:", {k: f"{v:.4g}" for k, v in stack.items()})

# %% [markdown]
# ## One motor on the rigid wall
#
# On a rigid target the law has a closed form (MODEL.md 9.1): an elastic rise up to the yield
# force $F_y$, a plastic rise to the peak $F_m = \sqrt{F_y^2 + k_p m V_1^2}$ ($n = 1$), and an
# elastic drop with the unloading stiffness for a quarter period. The restitution is
# $e = F_m/(V\sqrt{k_u m})$ and the impulse $m V (1 + e)$. The half-sine rises and falls
# symmetrically, so it either gets the peak or its timing and the rebound, not both.

# %%
MOTOR = 0.0423  # kg
motor_half = dsm_jax.load_config(REF / "motor.toml")
motor_law = dsm_jax.load_config(ROOT / "calibration" / "models" / "motor_elastic_plastic.toml")


def with_values(scenario, values):
    from dsm_jax._analysis import inputs as named

    names = [n for n in values if n != "time_shift"]
    resolved = [named.resolve(n, scenario.model) for n in names]
    model, _ = named.apply(scenario.model, scenario.velocity, resolved, [values[n] for n in names])
    return scenario.replace(model=model)


motor_half = with_values(motor_half, half_sine)
motor_law = with_values(motor_law, law)
fig, axes = plt.subplots(1, 3, figsize=(10.0, 3.0), sharey=True)
for ax, v in zip(axes, (80, 100, 120), strict=True):
    curve = dsm_jax.read_curve(REF / f"motor_rigid_v{v}.csv")
    for scenario, label in ((motor_half, "half-sine"), (motor_law, "elastic-plastic")):
        pred = dsm_jax.simulate(scenario, float(v), curve.t, warn=False)
        r2 = dsm_jax.r_squared(pred.force, curve.force)
        ax.plot(curve.t * 1e3, pred.force / 1e3, label=f"{label}, R² {r2:.3f}")
    ax.plot(curve.t * 1e3, curve.force / 1e3, "k:", label="virtual test")
    ax.set(title=f"{v} m/s", xlabel="t [ms]")
    ax.legend(fontsize=7)
axes[0].set_ylabel("force [kN]")
fig.tight_layout()

# %% [markdown]
# The elastic–plastic fit reproduces the virtual tests to R² = 1.000 at all three velocities:
# the generator's motor contact is such a law (with its load cell in series, which is why
# $k_{el}$ comes out at 384 MN/m rather than the generator's 400 MN/m). The half-sine's best
# joint fit stays near R² = 0.90 and under-predicts the peaks. With a linear hardening
# ($n = 1$) the pulse has the closed form of MODEL.md 9.1; the solver, which integrates the
# body's overlap as states, gives the same pulse (here a law with $k_{el}$ = 100 MN/m,
# $F_y$ = 5 kN, $k_p$ = 12 MN/m):

# %%
V = 100.0
linear = {"stiffness": 1.0e8, "yield_force": 5.0e3, "hardening": 1.2e7, "hardening_exponent": 1.0}
motor_linear = with_values(motor_law, linear)
pred = dsm_jax.simulate(motor_linear, V, warn=False)
closed = np.asarray(
    contact.pulse(pred.ts, V, MOTOR, linear["stiffness"], linear["yield_force"], linear["hardening"], 1.0e8)
)
e = float(contact.pulse_restitution(V, MOTOR, 1.0e8, linear["yield_force"], linear["hardening"], 1.0e8))
print(f"closed form: peak {closed.max() / 1e3:.2f} kN, restitution {e:.4f}")
print(f"solver:      peak {pred.peak_force / 1e3:.2f} kN, restitution {pred.restitution[0]:.4f}")
print(f"largest difference: {np.max(np.abs(pred.force - closed)) / closed.max():.1e} of the peak")

# %% [markdown]
# ## The substitute structure: two motors in line
#
# The second motor hits the first after the first has flattened against the wall. With the
# half-sine the only handle is $x_{plas}$, one length that cannot time that second contact at
# several velocities at once; a joint fit over 90, 100 and 107.4 m/s reaches R² 0.69–0.78.
# With geometric stacking the second contact follows from the first motor's own flattening,
# and motor 2 meets a law of two motors in series; the motor law stays the single-motor fit
# and only the factor on the motor-on-motor hardening is fitted.

# %%
substitute_law = with_values(
    dsm_jax.load_config(ROOT / "calibration" / "models" / "substitute_elastic_plastic.toml"), stack
)
substitute_half = dsm_jax.load_config(REF / "substitute.toml")
substitute_half = with_values(substitute_half, {**fitted("substitute_joint")})
fig, axes = plt.subplots(1, 3, figsize=(10.0, 3.0), sharey=True)
for ax, (v, name) in zip(axes, ((90.0, "v90"), (100.0, "v100"), (107.4, "v107")), strict=True):
    curve = dsm_jax.read_curve(REF / f"ss_rigid_{name}.csv")
    for scenario, label in ((substitute_half, "half-sine, x_plas"), (substitute_law, "law, geometric")):
        pred = dsm_jax.simulate(scenario, v, curve.t, warn=False)
        r2 = dsm_jax.r_squared(pred.force, curve.force)
        ax.plot(curve.t * 1e3, pred.force / 1e3, label=f"{label}, R² {r2:.3f}")
    ax.plot(curve.t * 1e3, curve.force / 1e3, "k:", label="virtual test")
    ax.set(title=f"{v:g} m/s", xlabel="t [ms]", xlim=(0.0, 1.2))
    ax.legend(fontsize=7)
axes[0].set_ylabel("force [kN]")
fig.tight_layout()

# %% [markdown]
# The per-component diagnostics say what happened: when each motor made contact (motor 2
# on motor 1), its peak force, its restitution and the flattening it kept.

# %%
pred = dsm_jax.simulate(substitute_law, 107.4, warn=False)
for row in pred.diagnostics()[0]["components"]:
    print(
        f"{row['name']}: t0 = {row['t0_s'] * 1e3:.3f} ms, V = {row['V_m_s']:.1f} m/s, "
        f"peak {row['peak_force_N'] / 1e3:.1f} kN, e = {row['restitution']:.3f}, "
        f"flattening {row['flattening_m'] * 1e3:.2f} mm"
    )

# %% [markdown]
# **Why the extension fits and the half-sine does not.** The virtual tests were generated
# with an elastic–plastic motor contact and a second motor on the first (see
# `reference_curves/README.md`), so fitting them well is necessary, not sufficient: what
# makes the implementation right is that it matches the closed forms, the independent
# sharp event-based reference and the momentum balance (tests/test_contact_law.py). The
# half-sine is the elastic limit of the law ($F_y \geq V\sqrt{k_{el} m}$) and the paper's
# $(k_e, t_f)$ pulse is the elastic law of an equivalent contact mass, so the extension
# contains the paper's model; the price is about four times as many solver steps per curve.
