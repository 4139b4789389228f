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
# # 7. Sensitivity and design
#
# Because the DSM is differentiable, derivatives of its outputs with respect to every
# continuous input come from automatic differentiation through the solver, not from finite
# differences. This notebook uses them three ways on the substitute structure (test K6):
#
# - **local elasticities** $e_{kj} = \dfrac{p_j}{y_k}\dfrac{\partial y_k}{\partial p_j}$, the
#   % change of an output $y_k$ (peak force, impulse, each motor's pulse peak) per % change
#   of an input $p_j$, at the nominal case and along a velocity sweep;
# - **Sobol indices** (global): which uncertain inputs explain how much of the output's
#   variance, interactions included;
# - **design**: the motor layout and shell strength that minimise the peak force at the
#   same total mass, the use the paper suggests for the model (section 6).

# %%
import warnings

import equinox as eqx
import jax.numpy as jnp
import matplotlib.pyplot as plt
import numpy as np

import dsm_jax  # noqa: E402

plt.rcParams.update(
    {"figure.figsize": (7.0, 3.2), "figure.dpi": 80, "savefig.dpi": 80, "axes.grid": True, "grid.alpha": 0.3}
)
scenario = dsm_jax.preset("substitute_rigid_k6")
v_i = scenario.velocity
INPUTS = ["velocity", "k_e", "t_f", "x_plas", "burst_scale", "mass[motor 1]", "position[motor 2]"]

# %% [markdown]
# ## Local elasticities at the nominal case
#
# `local_sensitivity` differentiates every summary output with forward-mode AD (one
# Jacobian, all inputs at once). The peak and its time are found on the solution's
# interpolant, so their derivatives are those of the true peak, not of a grid sample.
# Elasticities of an output that is 0 (no deflection on a rigid wall) are undefined: those
# entries are `n/a`, with a note.

# %%
local = dsm_jax.local_sensitivity(scenario, INPUTS)
print(local.table())
for key, note in local.notes.items():
    print(f"note: {key}: {note}")

# %% [markdown]
# Checks against the physics: each pulse peaks at $V_i\sqrt{k_e m_i}$, so its elasticity to
# $k_e$ is exactly 1/2 and to its own mass about 1/2 (the mass also changes how fast the rear
# part slows, a small correction); to $v_i$ it is close to 1. The contact duration $t_f$ does
# not change a peak but scales the pulse impulse $\propto t_f$. $x_{plas}$ and the position
# of motor 2 act on motor 2's contact time and velocity only. A finite-difference check of one
# entry:

# %%
k = local.outputs.index("peak_force_N")
j = local.inputs.index("k_e")
k_e = float(scenario.model.projectile.components.stiffness[0])
ts = dsm_jax.time_grid(scenario)


def peak_at(kk):
    model = eqx.tree_at(lambda m: m.projectile.components.stiffness, scenario.model, jnp.full(2, kk))
    return float(dsm_jax.simulate(scenario.replace(model=model), ts=ts).peak_force)


h = 1e-4 * k_e
fd = (peak_at(k_e + h) - peak_at(k_e - h)) / (2 * h)
print(f"d peak / d k_e: AD {local.derivatives[k, j]:.6e}, central difference {fd:.6e} N/(N/m)")

# %%
out_rows = ["peak_force_N", "impulse_Ns"]
fig, axes = plt.subplots(1, 2, figsize=(10.0, 3.0), sharey=True)
for ax, out in zip(axes, out_rows, strict=True):
    e = local.elasticities[local.outputs.index(out)]
    order = np.argsort(np.abs(np.nan_to_num(e)))
    ax.barh(np.array(local.inputs)[order], np.nan_to_num(e[order]), color=np.where(e[order] >= 0, "C0", "C3"))
    ax.set(title=f"elasticity of {out}", xlabel="% change per % change of the input")
    ax.tick_params(labelsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# ## Along a velocity sweep
#
# `velocity_sensitivity` `vmap`s the Jacobian over velocities. The peak force is the larger
# of the two pulse peaks (printed below the figure), so its sensitivities are those of the
# pulse that sets it.

# %%
velocities = np.linspace(85.0, 150.0, 14)
sweep = dsm_jax.velocity_sensitivity(
    scenario, ["velocity", "k_e", "t_f", "x_plas", "burst_scale"], velocities
)
k_peak = sweep.outputs.index("peak_force_N")
fig, ax = plt.subplots()
for j, name in enumerate(sweep.inputs):
    ax.plot(velocities, sweep.elasticities[:, k_peak, j], marker=".", label=name)
ax.set(xlabel="$v_i$ [m/s]", ylabel="elasticity of the peak force")
ax.legend(fontsize=8, ncol=3)
plt.show()
p1 = sweep.values[:, sweep.outputs.index("peak_motor_1_N")]
p2 = sweep.values[:, sweep.outputs.index("peak_motor_2_N")]
print(
    "pulse peaks motor 1 / motor 2 [kN]:",
    ", ".join(
        f"{v:.0f} m/s: {a / 1e3:.1f}/{b / 1e3:.1f}"
        for v, a, b in zip(velocities[::4], p1[::4], p2[::4], strict=True)
    ),
)

# %% [markdown]
# ## Sobol indices: which uncertainty matters
#
# Take the calibration-type inputs as uncertain: $k_e$ and $x_{plas}$ uniform over plausible
# ranges, $t_f$ normal about the paper's value, and the impact velocity uniform over a test
# range. `global_sensitivity` draws a Saltelli sample (scrambled Sobol sequence,
# $N(d+2)$ solves, all in the batched path) and estimates the first-order indices $S_1$
# (share of the variance an input explains alone) and total indices $S_T$ (with
# interactions), with bootstrap confidence intervals.

# %%
distributions = {
    "k_e": dsm_jax.Uniform(8.0e6, 16.0e6),  # N/m
    "t_f": dsm_jax.Normal(0.107e-3, 0.01e-3),  # s
    "x_plas": dsm_jax.Uniform(0.0, 0.012),  # m
    "velocity": dsm_jax.Uniform(90.0, 130.0),  # m/s
}
samples = 1024
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always", dsm_jax.SampleSizeWarning)
    sobol = dsm_jax.global_sensitivity(scenario, distributions, samples, seed=0)
print(f"{samples * (len(distributions) + 2)} solves")
for w in caught:
    print("warning:", w.message)
names = list(distributions)
print(f"{'output':<16}" + "".join(f"{n:>20}" for n in names) + "   sum S1")
for out in ("peak_force_N", "impulse_Ns", "peak_motor_2_N"):
    ix = sobol.indices[out]
    tidy = [np.where(np.abs(a) < 5e-4, 0.0, a) for a in (ix.S1, ix.ST, ix.ST_conf)]  # no "-0.000"
    cells = "".join(f"{a:>9.3f}/{b:.3f} +-{c:.2f}" for a, b, c in zip(*tidy, strict=True))
    print(f"{out:<16}{cells}   {np.sum(ix.S1):.3f}")
print("(cells: S1 / ST +- half-width of ST's 95 % interval)")

# %%
fig, axes = plt.subplots(1, 2, figsize=(10.0, 3.0), sharey=True)
x = np.arange(len(names))
for ax, out in zip(axes, ("peak_force_N", "impulse_Ns"), strict=True):
    ix = sobol.indices[out]
    ax.bar(x - 0.2, ix.S1, 0.4, yerr=ix.S1_conf, capsize=3, label="$S_1$")
    ax.bar(x + 0.2, ix.ST, 0.4, yerr=ix.ST_conf, capsize=3, label="$S_T$")
    ax.set_xticks(x, names)
    ax.set_title(out)
axes[0].set_ylabel("Sobol index")
axes[0].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# The peak force is governed by $k_e$ and the velocity, since each pulse peaks at
# $V\sqrt{k_e m}$; $t_f$ and $x_{plas}$ hardly matter for it, but $t_f$ does for the impulse.
# $S_1 \approx S_T$ and $\sum S_1$ close to 1 say that the inputs act nearly additively here.
# For calibration this means: the peak constrains $k_e$, the impulse (pulse length) $t_f$,
# and only the timing of the second pulse $x_{plas}$.
#
# ## Design: the lowest peak force at the same mass
#
# `minimise_peak_force` changes the motor positions and masses and the shell's burst-load
# scale to minimise the peak force at $v_i$, holding the total mass $M$ by projection after
# every Adam step. The objective is a smooth maximum of the force curve (log-sum-exp); the
# reported peaks are true grid maxima. The bounds keep the 24 mm motor windows apart and
# inside the shell.

# %%
bounds = {
    "position[motor 1]": (0.005, 0.030),  # m, window start
    "position[motor 2]": (0.054, 0.096),
    "mass[motor 1]": (0.020, 0.065),  # kg
    "mass[motor 2]": (0.020, 0.065),
    "burst_scale": (0.5, 2.0),
}
with warnings.catch_warnings(record=True) as design_warnings:  # printed below, not as stderr
    warnings.simplefilter("always", dsm_jax.ValidityWarning)
    design = dsm_jax.minimise_peak_force(scenario, v_i, list(bounds), bounds, steps=60, learning_rate=0.05)
for w in design_warnings:
    print(f"{w.category.__name__}: {w.message}")


def show(result):
    for name, values in result.as_dict()["inputs"].items():
        print(f"  {name:>18} {values['initial']:10.4g} -> {values['design']:10.4g} {values['unit']}")
    print(
        f"  peak force {result.initial_peak_N / 1e3:.2f} kN -> {result.peak_N / 1e3:.2f} kN "
        f"({100 * (result.peak_N / result.initial_peak_N - 1):+.1f} %), total mass "
        f"{result.initial_mass_kg * 1e3:.2f} g -> {result.total_mass_kg * 1e3:.2f} g"
    )
    c = dsm_jax.classify(result.model, scenario.classification, v_i)
    print(
        f"  validity at {v_i} m/s: v_ls = {c.v_ls:.1f} m/s -> {'valid' if c.valid else 'OUTSIDE: ' + '; '.join(c.reasons)}"
    )
    return c


check = show(design)

# %% [markdown]
# The optimiser moves the motors back (the crush front reaches them later, at a lower
# relative velocity), shifts mass from the front motor to the rear one, and strengthens
# the shell, which slows the rear part faster. But a stronger shell raises the lower limit
# velocity $v_{ls} = \sqrt{2E_g/m_{pf}}$ with $E_g \propto$ the burst-load scale: the check
# printed above tells whether the design is still inside the model's validity range. If not,
# the design exploits the model where it does not hold. Bound the burst-load scale so that
# $v_{ls} \le v_i$, i.e. scale $\le (v_i/v_{ls})^2$, and design again:

# %%
v_ls0 = float(scenario.model.projectile.lower_limit_velocity)
scale_max = 0.99 * (v_i / v_ls0) ** 2
bounded = dict(bounds, burst_scale=(0.5, scale_max))
print(f"burst_scale <= {scale_max:.3f} keeps v_ls below {v_i} m/s")
design2 = dsm_jax.minimise_peak_force(scenario, v_i, list(bounded), bounded, steps=60, learning_rate=0.05)
check2 = show(design2)

# %%
ts = dsm_jax.time_grid(scenario)
fig, (a, b) = plt.subplots(1, 2, figsize=(10.0, 3.2))
curves = {"initial (preset)": scenario.model, "design, burst_scale bounded by v_ls": design2.model}
for label, model in curves.items():
    p = dsm_jax.simulate(scenario.replace(model=model), ts=ts, warn=False)
    a.plot(ts * 1e3, p.force / 1e3, lw=1.2, label=f"{label}: {float(p.peak_force) / 1e3:.1f} kN")
    comp = model.projectile.components
    pulses = p.contact_velocity * np.sqrt(np.asarray(comp.stiffness * comp.mass))
    print(
        f"{label}: pulse peaks "
        + ", ".join(f"{n} {x / 1e3:.1f} kN" for n, x in zip(comp.names, pulses, strict=True))
    )
a.set(xlabel="time [ms]", ylabel="P [kN]", xlim=(0, 1.4))
a.legend(fontsize=8)
for res, label in ((design, "burst_scale up to 2"), (design2, "bounded by v_ls")):
    b.plot(np.asarray(res.history["peak_N"]) / 1e3, label=label)
b.set(xlabel="Adam step", ylabel="peak force [kN]")
b.legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# ## Is the design balanced?
#
# With the motors at their rearmost positions the peak force is the larger of the two
# pulses (each on top of the small AIM load). A min–max optimum would balance them: moving
# mass from the higher pulse's motor to the other lowers the maximum until both are equal.
# A line search along that mass transfer, around the design, with true grid peaks (the
# transfer keeps the total mass):

# %%
import jax  # noqa: E402

from dsm_jax._analysis import inputs as _inputs  # noqa: E402

names = list(bounded)
resolved = [_inputs.resolve(n, scenario.model) for n in names]
i1, i2 = names.index("mass[motor 1]"), names.index("mass[motor 2]")
jts = jnp.asarray(ts)


def peak_after_transfer(dm):
    x = jnp.asarray(design2.design).at[i1].add(-dm).at[i2].add(dm)
    model, v = _inputs.apply(scenario.model, v_i, resolved, x)
    return jnp.max(dsm_jax.solve(model, v, jts, uniform=True).force)


shifts = np.linspace(-3e-3, 3e-3, 61)
peaks = np.asarray(jax.jit(jax.vmap(peak_after_transfer))(jnp.asarray(shifts)))
best = int(np.argmin(peaks))
print(
    f"design: {design2.peak_N / 1e3:.2f} kN; best on the line: {peaks[best] / 1e3:.2f} kN after moving "
    f"{shifts[best] * 1e3:+.2f} g from motor 1 to motor 2 ({100 * (peaks[best] / design2.peak_N - 1):+.2f} %)"
)
fig, ax = plt.subplots(figsize=(6.0, 2.8))
ax.plot(shifts * 1e3, peaks / 1e3)
ax.axvline(0.0, color="0.5", ls=":", label="design")
ax.set(xlabel="mass moved from motor 1 to motor 2 [g]", ylabel="peak force [kN]")
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# The V-shaped line is the min–max structure: left of its minimum motor 1 sets the peak,
# right of it motor 2. If the minimum lies off the design (printed above), the projected
# Adam iteration stopped short of the balance point, and the line search's point is the
# better design. The paper positions the model for a preliminary design with a minimised
# contact force, not a detailed impact-optimised one (section 6); the validity check above
# is what keeps such a design honest.
