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
# # 2. Soft impact: the substitute structure on the rigid target (paper section 4.1)
#
# The substitute structure is a 3-D printed PLA shell carrying two motors one behind the
# other. On the rigid target (test K6) the impact is *soft*: only the projectile deforms,
# and the DSM reduces to (Eqs. 5, 11, 12)
#
# $$\frac{\mathrm{d}s}{\mathrm{d}t} = v,\qquad \frac{\mathrm{d}v}{\mathrm{d}t} = -\frac{P_c(s)}{m(s)},\qquad
#   P(t) = P_c(s) + \mu(s)\,v^2 + \sum_i P_{FM,i}(t),$$
#
# with the uncrushed ("rigid") mass $m(s)=\int_s^L\mu + \sum_{i\ \text{not yet hit}} m_i$.
# Motor $i$ starts its pulse $P_{FM,i}=V_i\sqrt{k_e m_i}\sin(\pi(t-t_{0,i})/t_f)$ when the
# crush front reaches $s = a_i - \delta_{plas,i}$. The second motor does not reach the
# target: it lands on the first, already flattened motor. The paper accounts for this with
# a plastic offset $x_{plas}$ (the flattening of motor 1) that moves motor 2's contact
# forward; with it, the paper's $R^2$ against FE rose from 0.06 to 0.84 (section 4.1).
#
# **Reference curve.** The paper's FE curves are not public. We compare with
# `reference_curves/ss_rigid_v107.csv`, a *synthetic* virtual test from an independent 1-D
# multi-body model (elastic–plastic motor contacts, crushable shell links; see
# `reference_curves/README.md`). Agreement with it says how well the DSM reproduces that
# model, not the paper's FE.

# %%
import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import matplotlib.pyplot as plt
import numpy as np

import dsm_jax  # noqa: E402

plt.rcParams.update(
    {"figure.figsize": (7.0, 3.2), "figure.dpi": 80, "savefig.dpi": 80, "axes.grid": True, "grid.alpha": 0.3}
)

scenario = dsm_jax.preset("substitute_rigid_k6")
model = scenario.model
proj, comp = model.projectile, model.projectile.components
curve = dsm_jax.read_curve("../reference_curves/ss_rigid_v107.csv")
print(
    f"v_i = {scenario.velocity} m/s; reference: {curve.t.size} samples, dt = {curve.dt * 1e6:.1f} us, "
    f"{curve.t[-1] * 1e3:.1f} ms"
)

# %% [markdown]
# ## Mass and burst-load distributions
#
# The paper's Fig. 18 distributions are not printed; the preset uses a uniform shell whose
# burst load is chosen so that $v_{ls}=\sqrt{2E_g/m_{pf}}$, $E_g=\int_0^L P_c\,\mathrm{d}s$,
# matches the paper's printed value (see the preset's `about.assumed`). The motors are
# point-like windows $[a_i, b_i]$ on top of the shell.

# %%
s = np.linspace(0.0, float(proj.length), 4001)
mu = np.asarray(jax.vmap(proj.structure.mass_per_length)(jnp.asarray(s)))
pc = np.asarray(jax.vmap(proj.structure.burst_load)(jnp.asarray(s)))
E_g = np.trapezoid(pc, s)
m_pf = float(proj.fragmenting_mass)
print(
    f"E_g = {E_g:.2f} J, m_pf = {m_pf * 1e3:.1f} g, v_ls = sqrt(2 E_g / m_pf) = {np.sqrt(2 * E_g / m_pf):.2f} m/s "
    f"(library: {float(proj.lower_limit_velocity):.2f} m/s; paper: 82.5 m/s)"
)
fig, ax = plt.subplots(figsize=(7.0, 2.6))
ax.plot(s * 1e3, mu * 1e3, label=r"$\mu(s)$ [g/m]")
ax.plot(s * 1e3, pc, label=r"$P_c(s)$ [N]")
for i, name in enumerate(comp.names):
    ax.axvspan(float(comp.start[i]) * 1e3, float(comp.end[i]) * 1e3, color=f"C{i + 2}", alpha=0.2, label=name)
ax.set(xlabel="s from the nose [mm]", ylim=(0, None))
ax.legend(fontsize=8, ncol=4)
plt.show()

# %% [markdown]
# ## With and without $x_{plas}$
#
# We solve on the reference curve's own time grid, once with the preset's $x_{plas}$ and
# once with $x_{plas}=0$ (bare geometry), and compare with `compare_curves`: $R^2$ on the
# data grid, the load peaks (matched by time) and the impulse.

# %%
x_plas = float(model.x_plas)
cases = {"x_plas = 0": dataclasses.replace(model, x_plas=0.0), f"x_plas = {x_plas * 1e3:.0f} mm": model}
preds, metrics = {}, {}
for label, m in cases.items():
    preds[label] = dsm_jax.simulate(scenario.replace(model=m), ts=curve.t)
    metrics[label] = dsm_jax.compare_curves(curve.t, preds[label].force, curve)

print(f"{'case':<14}{'R2':>7}{'impulse err':>13}   peaks: model/data kN (error, time shift)")
for label, met in metrics.items():
    peaks = "; ".join(
        f"{p['model_N'] / 1e3:.1f}/{p['data_N'] / 1e3:.1f} ({100 * p['force_error']:+.1f} %, "
        f"{p['time_error_s'] * 1e3:+.3f} ms)"
        for p in met["peaks"]
    )
    print(f"{label:<14}{met['r2']:7.3f}{100 * met['impulse_error']:12.1f}%   {peaks}")
print(
    "paper (DSM vs FE): R2 0.06 -> 0.84 with x_plas; peak errors 0.8 % and 6.1 %; "
    "without x_plas the second peak came 0.24 ms late"
)

# %%
fig, ax = plt.subplots()
ax.plot(curve.t * 1e3, curve.force / 1e3, color="k", lw=1, label="virtual test (synthetic)")
for label, p in preds.items():
    ax.plot(p.ts * 1e3, p.force / 1e3, lw=1.4, label=f"DSM, {label} (R$^2$ {metrics[label]['r2']:.2f})")
ax.set(
    xlabel="time [ms]", ylabel="P [kN]", xlim=(0, 1.6), title="substitute structure, rigid target, 107.4 m/s"
)
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# The first motor's peak agrees closely with the reference in both cases. The bare geometry
# lets motor 2 start its pulse only when the crush front reaches its window, too late; the
# offset moves it forward onto the reference's second peak. The reference's second impact
# is a double hit (motor 2 on motor 1, then motor 1 driven back onto the target), which a
# single half-sine cannot follow in shape: that caps $R^2$.
#
# ## The impact sequence
#
# The paper describes the K6 sequence: motor 1 touches after about 0.2 ms, motor 2 hits
# motor 1 after about 0.4 ms, and the impact is over by 1.4 ms (section 4.1). The DSM's
# contact times and crush end:

# %%
for label, p in preds.items():
    d = p.diagnostics()[0]
    times = ", ".join(
        f"{c['name']} t0 = {c['t0_s'] * 1e3:.3f} ms (V = {c['V_m_s']:.1f} m/s)" for c in d["components"]
    )
    print(f"{label:<14} {times}; crush ends at {d['crush_end_s'] * 1e3:.3f} ms")

# %% [markdown]
# ## What makes up the force
#
# In a soft impact the pulses do not act on the motion, so the curve splits exactly into the
# AIM part $P_c + \mu v^2$ and the half-sine pulses, each a closed-form function of
# $(t_{0,i}, V_i)$.

# %%
p = preds[f"x_plas = {x_plas * 1e3:.0f} mm"]
t = p.ts
pulse = np.zeros((comp.count, t.size))
for i in range(comp.count):
    phase = np.clip((t - p.contact_time[i]) / float(comp.duration[i]), 0.0, 1.0)
    pulse[i] = (
        p.contact_velocity[i] * np.sqrt(float(comp.stiffness[i] * comp.mass[i])) * np.sin(np.pi * phase)
    )
aim = p.force - pulse.sum(axis=0)
fig, ax = plt.subplots()
ax.stackplot(t * 1e3, aim / 1e3, *(pulse / 1e3), labels=["AIM: $P_c + \\mu v^2$", *comp.names], alpha=0.7)
ax.plot(t * 1e3, p.force / 1e3, color="k", lw=0.8, label="total")
ax.set(xlabel="time [ms]", ylabel="P [kN]", xlim=(0, 1.6))
ax.legend(fontsize=8)
plt.show()
print(
    f"impulse of the AIM part {np.trapezoid(aim, t):.2f} N s, of the pulses "
    f"{np.trapezoid(pulse, t, axis=1).round(2)} N s; max AIM force {aim.max():.0f} N"
)

# %% [markdown]
# ## Scanning $x_{plas}$
#
# `x_plas` is a model field, so a `vmap` over it solves a whole scan in one compiled call.
# The $R^2$ of the preset's value against the best value on the grid shows how sharply the
# second contact time is determined by the reference.

# %%
grid = np.linspace(0.0, 0.03, 61)
jts = jnp.asarray(curve.t)


def force_for(xp):
    m = eqx.tree_at(lambda m: m.x_plas, model, xp)
    return dsm_jax.solve(m, scenario.velocity, jts, uniform=True).force


forces = np.asarray(jax.jit(jax.vmap(force_for))(jnp.asarray(grid)))
r2 = np.array([dsm_jax.r_squared(f, curve.force) for f in forces])
best = int(np.argmax(r2))
print(
    f"best x_plas on the grid {grid[best] * 1e3:.1f} mm (R2 {r2[best]:.3f}); "
    f"preset {x_plas * 1e3:.0f} mm (R2 {np.interp(x_plas, grid, r2):.3f}); x_plas = 0: R2 {r2[0]:.3f}"
)
fig, ax = plt.subplots(figsize=(6.0, 2.8))
ax.plot(grid * 1e3, r2)
ax.axvline(x_plas * 1e3, color="C1", ls="--", label="preset")
ax.set(xlabel="$x_{plas}$ [mm]", ylabel="$R^2$ vs virtual test")
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# ## Filtered comparison
#
# The paper filters FE curves before comparing (4th-order Butterworth; crash codes use the
# SAE J211 / ISO 6487 CFC filters). Filtering both curves alike with CFC 1000 (zero-phase)
# removes the reference's folding ripple and the fine structure of its double hit:

# %%
print(f"{'case':<14}{'R2 raw':>8}{'R2 CFC1000':>12}")
for label, pr in preds.items():
    fm = dsm_jax.cfc_filter(pr.force, curve.dt, 1000)
    fd = dsm_jax.cfc_filter(curve.force, curve.dt, 1000)
    print(f"{label:<14}{metrics[label]['r2']:8.3f}{dsm_jax.r_squared(fm, fd):12.3f}")
