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
# # 6. Calibration: $k_e$, $t_f$ and $x_{plas}$ from reference curves
#
# The DSM's component parameters are not material constants: the substitute stiffness
# $k_e$ and contact duration $t_f$ lump contact, plastic flattening and friction into one
# half-sine, and the plastic offset $x_{plas}$ stands for the flattening of the motor that
# the next one lands on. The paper determines them from tests and simulations (section
# 4.1): $k_e$, $t_f$ from single-motor impacts, $x_{plas}$ from the two-motor substitute
# structure. This notebook repeats the three steps with `dsm_jax.calibrate`:
#
# 1. $k_e$, $t_f$ from single-motor curves at three velocities (jointly);
# 2. $x_{plas}$ from the substitute structure at 107.4 m/s, with step 1's $k_e$, $t_f$ fixed;
# 3. all three jointly from the substitute structure at three velocities, with standard
#    errors and correlations.
#
# A study is a small TOML file: the model, the reference curves, the free parameters with
# bounds, the fit settings. The loss is the squared curve error on each curve's own grid,
# normalised by its peak; parameters are fitted through bounded (logistic, log-scaled)
# transforms with Levenberg–Marquardt. The curves are the *synthetic* virtual
# tests of `reference_curves/` (an independent 1-D multi-body model, not the paper's FE):
# the fitted values say how the DSM best imitates that model.

# %%
import tempfile
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import matplotlib.pyplot as plt
import numpy as np

import dsm_jax  # noqa: E402

plt.rcParams.update(
    {"figure.figsize": (7.0, 3.2), "figure.dpi": 80, "savefig.dpi": 80, "axes.grid": True, "grid.alpha": 0.3}
)
REF = Path("../reference_curves").resolve()
WORK = Path(tempfile.mkdtemp(prefix="dsm-calibration-"))
MOTOR_MASS = 0.0423  # kg, the paper's FE motor (also in the virtual tests)
PAPER = {"k_e": 12701.2e3, "t_f": 0.107e-3}  # N/m, s (paper section 4.1)
FIT = """
[fit]
method = "levenberg-marquardt"
starts = 2
max_steps = 40
lm_tolerance = 1e-4
"""


def write_study(name, text):
    path = WORK / f"{name}.toml"
    path.write_text(text + FIT)
    return path


def curves_block(files_and_velocities):
    return "".join(
        f'\n[[study.curve]]\nfile = "{REF / f}"\nvelocity = "{v} m/s"\n' for f, v in files_and_velocities
    )


def report(result, seconds):
    print(f"{result.method}, {seconds:.0f} s (with compilation), loss {result.loss:.3e}")
    for label, p in result.parameters.items():
        scale, unit = {"k_e": (1e-3, "kN/m"), "t_f": (1e3, "ms"), "x_plas": (1e3, "mm")}[label.split("[")[0]]
        if p.get("fixed"):
            print(f"  {label:<8} {p['value'] * scale:10.4g} {unit:<5} (fixed)")
        else:
            err = (
                f" +- {p['stderr'] * scale:.2g}"
                if p.get("stderr") is not None
                else f" ({p.get('identifiability')})"
            )
            print(
                f"  {label:<8} {p['value'] * scale:10.4g}{err} {unit}"
                f"{'  AT A BOUND' if p['at_bound'] else ''}"
            )
    for c in result.curves:
        peaks = ", ".join(f"{100 * q['force_error']:+.1f} %" for q in c["peaks"])
        print(
            f"  {Path(c['file']).name:<22} R2 {c['r2']:.3f}, impulse {100 * c['impulse_error']:+.1f} %, "
            f"peak errors {peaks}"
        )
    print(
        "  implied restitution:",
        {k: round(v, 3) for k, v in result.restitution.items()},
        "| warnings:",
        result.warnings or "none",
    )


def plot_fit(result, xlim=None):
    n = len(result.plot_data)
    fig, axes = plt.subplots(1, n, figsize=(3.4 * n, 2.8), squeeze=False)
    for ax, d in zip(axes[0], result.plot_data, strict=True):
        ax.plot(d["t"] * 1e3, d["data"] / 1e3, color="k", lw=0.8, label="virtual test")
        ax.plot(d["t"] * 1e3, d["model"] / 1e3, color="C3", lw=1.3, label="DSM fit")
        ax.set_title(d["label"], fontsize=8)
        ax.set_xlabel("time [ms]", fontsize=8)
        ax.tick_params(labelsize=8)
        if xlim:
            ax.set_xlim(*xlim)
    axes[0, 0].set_ylabel("P [kN]", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    plt.show()


# %% [markdown]
# ## Step 0: what a single pulse says by hand
#
# For one motor on a rigid wall the DSM force is $P = v_i\sqrt{k_e m}\,\sin(\pi t/t_f)$, so
# the peak gives $k_e = (P_{max}/v_i)^2/m$ and the pulse length gives $t_f$. Applied to each
# single-motor virtual test:

# %%
print(f"{'v_i':>5} {'P_max kN':>9} {'k_e from peak kN/m':>19} {'contact ms':>11}")
for v in (80, 100, 120):
    c = dsm_jax.read_curve(REF / f"motor_rigid_v{v}.csv")
    above = c.t[c.force > 0.01 * c.force.max()]
    k_peak = (c.force.max() / v) ** 2 / MOTOR_MASS
    print(f"{v:5d} {c.force.max() / 1e3:9.1f} {k_peak / 1e3:19.0f} {(above[-1] - above[0]) * 1e3:11.3f}")
print(f"paper: k_e = {PAPER['k_e'] / 1e3:.1f} kN/m, t_f = {PAPER['t_f'] * 1e3:.3f} ms")

# %% [markdown]
# The peak-based stiffness grows with velocity: the virtual test's elastic–plastic contact
# stiffens as it is pressed harder, which one linear $k_e$ cannot follow. Its pulse is also
# asymmetric (slow rise, fast elastic unloading), which a half-sine cannot follow either: a
# least-squares fit over the whole pulse weighs the shape, not just the peak.
#
# ## Step 1: $k_e$ and $t_f$ from the single-motor curves

# %%
motor = write_study(
    "motor",
    f'''
[study]
config = "{REF / "motor.toml"}"
{curves_block([("motor_rigid_v80.csv", 80), ("motor_rigid_v100.csv", 100), ("motor_rigid_v120.csv", 120)])}
[parameters.k_e]
initial = "10000 kN/m"
bounds = ["2000 kN/m", "50000 kN/m"]
[parameters.t_f]
initial = "0.1 ms"
bounds = ["0.03 ms", "0.3 ms"]
''',
)
start = time.perf_counter()
step1 = dsm_jax.calibrate(motor)
report(step1, time.perf_counter() - start)
plot_fit(step1, xlim=(0, 0.2))
k_e1, t_f1 = step1.parameters["k_e"]["value"], step1.parameters["t_f"]["value"]

# %% [markdown]
# The fit trades peak height for shape: compare its $k_e$ and $t_f$ with the peak-based
# values of step 0 and look at the peak and impulse errors printed above. The report also
# gives the implied restitution $e = 2t_f\sqrt{k_e/m}/\pi - 1$ and warns when it leaves
# $[0, 1]$ (an unphysical $k_e$, $t_f$ pair).
#
# ## Step 2: $x_{plas}$ from the substitute structure, $k_e$ and $t_f$ fixed
#
# A fixed parameter is written `value = ...`: the study chains onto step 1.

# %%
xplas = write_study(
    "x_plas",
    f'''
[study]
config = "{REF / "substitute.toml"}"
{curves_block([("ss_rigid_v107.csv", 107.4)])}
[parameters.k_e]
value = "{k_e1} N/m"
[parameters.t_f]
value = "{t_f1} s"
[parameters.x_plas]
initial = "5 mm"
bounds = ["0 mm", "30 mm"]
''',
)
start = time.perf_counter()
step2 = dsm_jax.calibrate(xplas)
report(step2, time.perf_counter() - start)
plot_fit(step2, xlim=(0, 1.4))

# %% [markdown]
# ## Step 3: joint fit over three velocities, with uncertainty
#
# Now $k_e$, $t_f$ and $x_{plas}$ are free together, fitted to the substitute structure at
# three velocities at once (one residual vector; the solves of the three curves are
# batched). The report carries Gauss–Newton standard errors
# ($\sigma^2 (J^\top J)^{-1}$ with $\sigma^2$ the residual variance) and the correlation
# matrix.

# %%
joint = write_study(
    "joint",
    f'''
[study]
config = "{REF / "substitute.toml"}"
{curves_block([("ss_rigid_v90.csv", 90), ("ss_rigid_v100.csv", 100), ("ss_rigid_v107.csv", 107.4)])}
[parameters.k_e]
initial = "{k_e1} N/m"
bounds = ["2000 kN/m", "50000 kN/m"]
[parameters.t_f]
initial = "{t_f1} s"
bounds = ["0.03 ms", "0.3 ms"]
[parameters.x_plas]
initial = "{step2.parameters["x_plas"]["value"]} m"
bounds = ["0 mm", "30 mm"]
''',
)
start = time.perf_counter()
step3 = dsm_jax.calibrate(joint)
report(step3, time.perf_counter() - start)
corr = step3.correlation
print("correlation:", corr["labels"])
print(np.array2string(np.asarray(corr["matrix"]), precision=2))
plot_fit(step3, xlim=(0, 1.4))

# %% [markdown]
# ## How far to trust the standard errors
#
# Gauss–Newton standard errors assume that the residuals are independent noise. Here they
# are model-form error: a half-sine does not have the reference pulse's shape, and the
# reference's double hit of motor 2 on motor 1 is not in the DSM at all. The honest measure
# of uncertainty is then how much the values move between fits that should agree, here
# steps 1–2 against step 3, counted in step 3's standard errors:

# %%
sequential = {"k_e": k_e1, "t_f": t_f1, "x_plas": step2.parameters["x_plas"]["value"]}
for name, value in sequential.items():
    p = step3.parameters[name]
    print(
        f"{name:<7} steps 1-2: {value:.4g}, step 3: {p['value']:.4g} +- {p['stderr']:.2g} "
        f"-> difference {(value - p['value']) / p['stderr']:+.0f} standard errors "
        f"({100 * (value / p['value'] - 1):+.1f} %)"
    )
print(f"paper: k_e {PAPER['k_e']:.4g} N/m, t_f {PAPER['t_f']:.4g} s")

# %% [markdown]
# ## Propagating the uncertainty to the peak force
#
# With the covariance $C$ of step 3 and the gradient $g$ of a prediction with respect to the
# fitted parameters, the linearised standard deviation of the prediction is
# $\sqrt{g^\top C g}$. The gradient comes from `jax.grad` through the solver. Here: the
# peak force at 120 m/s, a velocity outside the fitted curves.

# %%
fitted_model = next(iter(step3.scenarios.values()))  # the study's model with the fitted values
names = corr["labels"]
x0 = jnp.asarray([step3.parameters[n]["value"] for n in names])
sd = np.array([step3.parameters[n]["stderr"] for n in names])
cov = np.asarray(corr["matrix"]) * np.outer(sd, sd)
ts = jnp.linspace(0.0, 1.5e-3, 1501)
where = {
    "k_e": lambda m: m.projectile.components.stiffness,
    "t_f": lambda m: m.projectile.components.duration,
    "x_plas": lambda m: m.x_plas,
}


def peak_force(x):
    m = fitted_model
    for n, value in zip(names, x, strict=True):
        old = where[n](m)
        m = eqx.tree_at(where[n], m, jnp.broadcast_to(value, jnp.shape(old)))
    return dsm_jax.solve(m, 120.0, ts, uniform=True).peak_force


peak, grad = jax.value_and_grad(peak_force)(x0)
sigma = float(np.sqrt(grad @ cov @ grad))
print(
    f"peak force at 120 m/s: {float(peak) / 1e3:.2f} kN +- {sigma / 1e3:.2f} kN (1 sigma from the fit's covariance)"
)
print(
    "elasticities d ln P / d ln x:",
    {n: round(float(g * x / peak), 3) for n, g, x in zip(names, grad, x0, strict=True)},
)

# %%
import shutil  # noqa: E402

shutil.rmtree(WORK)  # the study files written above
