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
# # 1. Quick start: predict a drone strike
#
# The drone strike model (DSM) gives the contact force–time curve $P(t)$ of a small drone
# hitting an aircraft structure. The drone is a 1-D line of length $L$; the crushed length
# $s(t)$ grows from the nose. Its fragmenting parts (shell, arms, battery) follow the
# Riera aircraft impact model with burst load $P_c(s)$ and mass per length $\mu(s)$; every
# non-fragmenting part $i$ (a motor) adds a 1-DoF spring–mass half-sine pulse once the
# crush front reaches it at $t_{0,i}$:
#
# $$P(t) = f\Big[P_c(s) + \mu(s)\,v^2 + \sum_i V_i\sqrt{k_{e,i}\,m_i}\,
#   \sin\big(\pi (t-t_{0,i})/t_{f,i}\big)\Big],\qquad f = \sin\gamma\cos\xi ,$$
#
# with $v = \mathrm{d}s/\mathrm{d}t$ the velocity of the uncrushed rear part,
# $\mathrm{d}v/\mathrm{d}t = -P_c(s)/m(s)$, $V_i = v(t_{0,i})$ and $k_e$, $t_f$ the
# substitute stiffness and contact duration of the component (paper Eqs. 5, 11, 12).
#
# This notebook loads a shipped case, predicts its curve, classifies the impact, and
# solves many velocities at once.

# %%
import dataclasses
import time
import warnings

import equinox as eqx
import jax
import matplotlib.pyplot as plt
import numpy as np

import dsm_jax  # noqa: E402

plt.rcParams.update(
    {"figure.figsize": (7.0, 3.2), "figure.dpi": 80, "savefig.dpi": 80, "axes.grid": True, "grid.alpha": 0.3}
)
print("dsm_jax", dsm_jax.__version__, "| jax", jax.__version__)

# %% [markdown]
# ## A preset
#
# The paper's cases ship as TOML presets; every value the paper does not print is marked as
# assumed in the file and listed in `about`.

# %%
print(dsm_jax.preset_names())
scenario = dsm_jax.preset("substitute_rigid_k6")
print(scenario.about["description"])
proj = scenario.model.projectile
comp = proj.components
print(
    f"v_i = {scenario.velocity} m/s, L = {float(proj.length) * 1e3:.0f} mm, "
    f"total mass M = {float(proj.total_mass) * 1e3:.1f} g "
    f"(fragmenting m_pf = {float(proj.fragmenting_mass) * 1e3:.1f} g)"
)
for i, name in enumerate(comp.names):
    print(
        f"  {name}: window {float(comp.start[i]) * 1e3:.0f}-{float(comp.end[i]) * 1e3:.0f} mm, "
        f"m = {float(comp.mass[i]) * 1e3:.1f} g, k_e = {float(comp.stiffness[i]) / 1e3:.1f} kN/m, "
        f"t_f = {float(comp.duration[i]) * 1e3:.3f} ms, stacks on: {comp.stacks_on[i]}"
    )
print(f"x_plas = {float(scenario.model.x_plas) * 1e3:.1f} mm")

# %% [markdown]
# ## Predict and plot
#
# `simulate` checks the inputs, solves the ODE (diffrax Dopri5) and returns a `Prediction`
# with the curve on a uniform time grid and a diagnostics table.

# %%
pred = dsm_jax.simulate(scenario)
diag = pred.diagnostics()[0]
print(
    f"peak {diag['peak_force_N'] / 1e3:.1f} kN at {diag['t_peak_s'] * 1e3:.3f} ms, "
    f"impulse {diag['impulse_Ns']:.2f} N s, crush ends at {diag['crush_end_s'] * 1e3:.3f} ms"
)
for c in diag["components"]:
    print(
        f"  {c['name']}: t0 = {c['t0_s'] * 1e3:.3f} ms, V = {c['V_m_s']:.1f} m/s, "
        f"implied restitution e = {c['restitution']:.3f}"
    )

fig, ax = plt.subplots()
ax.plot(pred.ts * 1e3, pred.force / 1e3, lw=1.5)
for c in diag["components"]:
    ax.axvline(c["t0_s"] * 1e3, color="0.5", ls=":", lw=1)
    ax.text(c["t0_s"] * 1e3, 0.95 * pred.force.max() / 1e3, " " + c["name"], fontsize=8, va="top")
ax.set(xlabel="time [ms]", ylabel="contact force P [kN]", title=scenario.name or "substitute_rigid_k6")
plt.show()

# %% [markdown]
# Momentum check: the AIM part of the force stops the fragmenting mass and slows the motors
# riding on the rear part from $v_i$ to $V_i$; each half-sine pulse carries
# $V_i\sqrt{k_e m_i}\,2t_f/\pi = (1+e_i)\,m_i V_i$, i.e. the motor stops and bounces back
# with the implied restitution $e_i = 2t_f\sqrt{k_e/m_i}/\pi - 1$. So the impulse
# $\int P\,\mathrm{d}t$ should be $M v_i + \sum_i e_i m_i V_i$.

# %%
m = np.asarray(comp.mass)
V = np.array([c["V_m_s"] for c in diag["components"]])
e = np.array([c["restitution"] for c in diag["components"]])
k, tf = np.asarray(comp.stiffness), np.asarray(comp.duration)
pulses = np.sum(V * np.sqrt(k * m) * 2 * tf / np.pi)
print(f"sum of pulse impulses {pulses:.3f} N s = sum (1+e) m V = {np.sum((1 + e) * m * V):.3f} N s")
expected = float(proj.total_mass) * scenario.velocity + np.sum(e * m * V)
print(
    f"impulse of the curve {diag['impulse_Ns']:.3f} N s; M v_i + sum e m V = {expected:.3f} N s "
    f"(relative difference {diag['impulse_Ns'] / expected - 1:+.1e})"
)

# %% [markdown]
# ## Soft or hard, and the validity range
#
# `classify` applies the Koechlin–Potapov criterion (Eq. 9) and the FAA penetration equation
# (Eq. 10) where the scenario gives their inputs, and checks the lower limit velocity
# $v_{ls}=\sqrt{2E_g/m_{pf}}$ (Eq. 19) and, for a hard impact, the ballistic limit $v_{50}$.
# The K6 preset is a rigid wall without material data, so its class follows the target
# type; the K10 preset (the same projectile on an Al2024-T3 plate) has the data.

# %%
for name in ("substitute_rigid_k6", "substitute_plate_k10"):
    sc = dsm_jax.preset(name)
    c = dsm_jax.classify(sc.model, sc.classification, sc.velocity)
    print(name, {k: (round(v, 3) if isinstance(v, float) else v) for k, v in c.as_dict().items()})

# %% [markdown]
# The K10 line shows that the criteria alone would call that impact soft (Koechlin–Potapov
# number below 1 and no perforation below $v_{50}$); its target is a thin plate that
# deflects, so the preset uses the hard-impact (deformable target) model, valid for
# $v_{ls} \le v_i \le v_{50}$.
#
# Outside the validity range the library still computes, but warns (`ValidityWarning`) and
# flags the prediction (`pred.valid`):

# %%
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    slow = dsm_jax.simulate(scenario, velocity=60.0, ts=pred.ts)
print("valid:", slow.valid, "|", *[str(w.message) for w in caught if w.category is dsm_jax.ValidityWarning])

# %% [markdown]
# ## Many velocities at once
#
# An array of velocities is solved in one `vmap`ped, compiled program. The first call
# compiles; later calls with the same shapes reuse the program.

# %%
velocities = np.linspace(85.0, 150.0, 200)
ts = np.linspace(0.0, 2.0e-3, 2001)
start = time.perf_counter()
batch = dsm_jax.simulate(scenario, velocity=velocities, ts=ts)
first = time.perf_counter() - start
start = time.perf_counter()
batch = dsm_jax.simulate(scenario, velocity=velocities, ts=ts)
again = time.perf_counter() - start
print(
    f"force array {batch.force.shape}; first call {first:.1f} s (with compilation), "
    f"second call {again:.2f} s = {again / velocities.size * 1e3:.1f} ms per curve "
    "(the paper's Python script: 20 s per curve)"
)

# %%
peaks = batch.peak_force
t0 = batch.contact_time  # (n velocities, n components)
fig, (a, b) = plt.subplots(1, 2, figsize=(9.0, 3.2))
for v in (85.0, 107.4, 150.0):
    j = int(np.argmin(np.abs(velocities - v)))
    a.plot(ts * 1e3, batch.force[j] / 1e3, lw=1, label=f"{velocities[j]:.0f} m/s")
a.set(xlabel="time [ms]", ylabel="P [kN]", xlim=(0, 1.6))
a.legend(fontsize=8)
b.plot(velocities, peaks / 1e3, label="peak force")
b.set(xlabel="impact velocity $v_i$ [m/s]", ylabel="peak P [kN]")
b2 = b.twinx()
b2.plot(velocities, t0[:, 1] * 1e3, color="C1", ls="--", label="$t_0$ motor 2")
b2.set_ylabel("$t_0$ of motor 2 [ms]", color="C1")
b2.grid(False)
fig.tight_layout()
plt.show()
slope = np.polyfit(velocities, peaks, 1)[0]
print(
    f"peak force grows by {slope / 1e3:.2f} kN per m/s; motor 2 arrives "
    f"{t0[0, 1] * 1e3:.3f} ms after first contact at {velocities[0]:.0f} m/s and "
    f"{t0[-1, 1] * 1e3:.3f} ms at {velocities[-1]:.0f} m/s"
)

# %% [markdown]
# ## Changing the model
#
# Models are immutable equinox modules: change a field with `dataclasses.replace` (options
# such as `x_plas`, `relative_velocity`, `target_load`) or `eqx.tree_at` (any array inside),
# and build a new scenario with `Scenario.replace`. An input file works like a preset
# (`dsm_jax.load_config("../examples/substitute_k6.toml")`).

# %%
softer = eqx.tree_at(
    lambda m: m.projectile.components.stiffness,
    scenario.model,
    0.5 * scenario.model.projectile.components.stiffness,
)
variants = {
    "preset": scenario.model,
    "x_plas = 0": dataclasses.replace(scenario.model, x_plas=0.0),
    "k_e / 2": softer,
}
fig, ax = plt.subplots()
for label, model in variants.items():
    p = dsm_jax.simulate(scenario.replace(model=model), ts=ts)
    ax.plot(ts * 1e3, p.force / 1e3, lw=1.2, label=f"{label}: peak {float(p.peak_force) / 1e3:.1f} kN")
ax.set(xlabel="time [ms]", ylabel="P [kN]", xlim=(0, 1.6))
ax.legend(fontsize=8)
plt.show()
from_file = dsm_jax.load_config("../examples/substitute_k6.toml")
print("example file:", from_file.velocity, "m/s,", from_file.model.projectile.components.names)

# %% [markdown]
# ## Gradients
#
# `dsm_jax.solve(model, velocity, ts)` is the pure function under `simulate`: it works with
# `jax.grad`, `jax.jacfwd` and `vmap` over every continuous input. The switches (contact,
# crush end) are smoothed over a small width (`model.smoothing`), so the derivatives exist.
# Here: the derivative of the impulse with respect to $v_i$, against a central difference.

# %%
jts = jax.numpy.asarray(ts)


def impulse(model, v):
    return dsm_jax.solve(model, v, jts, uniform=True).impulse


grad_v = jax.grad(impulse, argnums=1)(scenario.model, 107.4)
h = 0.01
fd = (impulse(scenario.model, 107.4 + h) - impulse(scenario.model, 107.4 - h)) / (2 * h)
print(f"d impulse / d v_i = {float(grad_v):.5f} N s per m/s (autodiff), {float(fd):.5f} (finite difference)")
