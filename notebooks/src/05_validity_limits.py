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
# # 5. Validity limits (paper section 6)
#
# The DSM holds in a velocity window. Its lower end is the **lower limit velocity**: the
# kinetic energy of the fragmenting mass must at least pay for crushing it,
#
# $$E_g = \int_0^L P_c(s)\,\mathrm{d}s,\qquad \tfrac12 m_{pf} v_{ls}^2 = E_g
#   \;\Rightarrow\; v_{ls} = \sqrt{2E_g/m_{pf}}\qquad\text{(Eqs. 18, 19)}.$$
#
# Below it the shell is not destroyed progressively as the AIM assumes. The upper end (for
# a hard impact) is the **ballistic limit** of the FAA penetration equation,
# $\tfrac12 m_p (v_i\cos\beta)^2 \le C_s L_u h^2$, i.e. $v_{50} = \sqrt{2C_sL_uh^2/m_p}/\cos\beta$
# (Eq. 10): above it the projectile can perforate the target, which the DSM does not model.
# Whether an impact is soft or hard is decided by that perforation condition together with
# the Koechlin–Potapov criterion $\sigma_C/\sigma_{tC} + \rho v_i^2/\sigma_{tC} < 1$ (Eq. 9).

# %%
import dataclasses
import warnings

import matplotlib.pyplot as plt
import numpy as np

import dsm_jax  # noqa: E402

plt.rcParams.update(
    {"figure.figsize": (7.0, 3.2), "figure.dpi": 80, "savefig.dpi": 80, "axes.grid": True, "grid.alpha": 0.3}
)
rigid = dsm_jax.preset("substitute_rigid_k6")
plate = dsm_jax.preset("substitute_plate_k10")
proj = rigid.model.projectile
E_g, m_pf = float(proj.crush_energy), float(proj.fragmenting_mass)
v_ls = float(np.sqrt(2 * E_g / m_pf))
print(
    f"substitute structure: E_g = {E_g:.2f} J, m_pf = {m_pf * 1e3:.1f} g -> v_ls = {v_ls:.2f} m/s "
    f"(library {float(proj.lower_limit_velocity):.2f} m/s; paper 82.5 m/s)"
)

# %% [markdown]
# ## How far the crush gets
#
# For a uniform shell alone (constant $P_c$ and $\mu$, no motors) the soft model has a
# closed form: $v^2 = v_i^2 - (2P_c/\mu)\ln\!\big(L/(L-s)\big)$, so the crush stops at
# $s^* = L\,(1 - e^{-\mu v_i^2/(2P_c)})$. At $v_i = v_{ls}$ the exponent is exactly 1: the
# crush energy balance is met while a part of the shell is still intact, since the
# uncrushed part keeps its kinetic energy until the end. The motors, riding on the rear
# part, add momentum and push the crush front much further.

# %%
velocities = np.linspace(20.0, 150.0, 131)
ts = np.linspace(0.0, 8.0e-3, 4001)
with warnings.catch_warnings():
    warnings.simplefilter("ignore", dsm_jax.ValidityWarning)  # below v_ls on purpose
    sweep = dsm_jax.simulate(rigid, velocity=velocities, ts=ts)
L = float(proj.length)
s_max = sweep.crushed_length.max(axis=1) / L
mu, P_c = m_pf / L, E_g / L
closed = 1 - np.exp(-mu * velocities**2 / (2 * P_c))
reached = sweep.reached  # (velocities, components)

fig, ax = plt.subplots()
ax.plot(velocities, s_max, label="substitute structure (shell + 2 motors), DSM")
ax.plot(velocities, closed, ls="--", label=r"shell alone, closed form $s^*/L$")
ax.axvline(v_ls, color="k", ls=":", label="$v_{ls}$")
ax.set(xlabel="$v_i$ [m/s]", ylabel="max crushed length / L", ylim=(0, 1.05))
ax.legend(fontsize=8)
plt.show()
for i, name in enumerate(proj.components.names):
    hit = reached[:, i]
    if hit.all():
        when = f"at every v_i of the sweep (from {velocities[0]:.0f} m/s)"
    elif hit.any():
        when = f"from v_i = {velocities[np.argmax(hit)]:.0f} m/s on"
    else:
        when = "never"
    print(
        f"{name} reached by the crush front {when} (window start "
        f"{float(proj.components.start[i]) * 1e3:.0f} mm, contact at s = "
        f"{float(proj.components.start[i] - proj.components.offsets(rigid.model.x_plas)[i]) * 1e3:.0f} mm)"
    )
print(f"shell alone at v_ls: s*/L = {1 - np.exp(-mu * v_ls**2 / (2 * P_c)):.4f} (= 1 - 1/e)")

# %% [markdown]
# ## The agreement window
#
# The paper varied $v_i$ for the substitute structure on the Al2024-T3 plate and found DSM
# and FE in good agreement between 88 and 104.2 m/s (its Fig. 30). We repeat the study
# against the *synthetic* virtual-test model of `dsm_reference/virtual_test.py` (not the
# paper's FE): one virtual test per velocity on the K10 plate, about two seconds each, and
# the DSM for all velocities in one batched call on the same grid. Both curves are CFC 1000
# filtered before $R^2$, as one would filter FE output. The virtual test has no damage or
# perforation model, so above $v_{50}$ it cannot show what perforation does to the FE curves.

# %%
from dsm_reference import virtual_test as vt  # noqa: E402

window_v = np.array([60.0, 70.0, 80.0, 88.0, 96.0, 104.2, 115.0, 130.0, 150.0])
base = dataclasses.replace(vt.case_by_name("ss_plate_v104"), duration=5.0e-3, sample_interval=2.0e-6)
tests = [vt.run(dataclasses.replace(base, velocity=float(v))) for v in window_v]
grid = tests[0].t
with warnings.catch_warnings():
    warnings.simplefilter("ignore", dsm_jax.ValidityWarning)
    dsm = dsm_jax.simulate(plate, velocity=window_v, ts=grid)
dt = grid[1] - grid[0]
r2_raw, r2_cfc = [], []
for j, r in enumerate(tests):
    r2_raw.append(dsm_jax.r_squared(dsm.force[j], r.force))
    r2_cfc.append(
        dsm_jax.r_squared(dsm_jax.cfc_filter(dsm.force[j], dt, 1000), dsm_jax.cfc_filter(r.force, dt, 1000))
    )
v50 = dsm.classification[0].v50
print(f"v_ls = {v_ls:.1f} m/s, v_50 = {v50:.1f} m/s (K10 preset's classification inputs)")
print(" v_i [m/s] " + "".join(f"{v:7.1f}" for v in window_v))
print(" R2 raw    " + "".join(f"{x:7.2f}" for x in r2_raw))
print(" R2 CFC1000" + "".join(f"{x:7.2f}" for x in r2_cfc))
print(" valid     " + "".join(f"{str(c.valid):>7}" for c in dsm.classification))

# %%
fig, (a, b) = plt.subplots(1, 2, figsize=(10.0, 3.2))
a.plot(window_v, r2_cfc, "o-", label="CFC 1000 filtered")
a.plot(window_v, r2_raw, "s--", label="raw")
a.axvspan(v_ls, v50, color="C2", alpha=0.15, label="$v_{ls} \\leq v_i \\leq v_{50}$")
a.set(xlabel="$v_i$ [m/s]", ylabel="$R^2$, DSM vs virtual test")
a.legend(fontsize=8)
for j in (0, 5, 8):
    (line,) = b.plot(grid * 1e3, tests[j].force / 1e3, lw=0.7, alpha=0.7)
    b.plot(grid * 1e3, dsm.force[j] / 1e3, color=line.get_color(), lw=1.3, label=f"{window_v[j]:.0f} m/s")
b.set(xlabel="time [ms]", ylabel="P [kN]", xlim=(0, 2.0), title="thin: virtual test, thick: DSM")
b.legend(fontsize=8)
fig.tight_layout()
plt.show()
best = int(np.argmax(r2_cfc))
print(
    f"best agreement at {window_v[best]:.1f} m/s (R2 {r2_cfc[best]:.2f}); "
    f"at {window_v[0]:.0f} m/s R2 {r2_cfc[0]:.2f}, at {window_v[-1]:.0f} m/s R2 {r2_cfc[-1]:.2f}"
)

# %% [markdown]
# The filtered agreement is best inside the window and drops quickly below $v_{ls}$, where
# the DSM's rear part slows too much and motor 2 arrives late (right, the lowest velocity).
# Above the window it declines only slowly: the virtual test's motors hit harder with
# velocity than the fixed $k_e$, $t_f$ pulse (see `reference_curves/README.md`), but it has
# no perforation, the cause of the paper's loss of agreement at high velocity. The raw $R^2$
# is dominated by the timing of the sharp pulses and says little on its own.
#
# ## Soft or hard: a map over velocity and target thickness
#
# Both criteria need material data: the K10 preset carries them for the PLA substitute on
# Al2024-T3, the plate presets of the quadcopter for its PC shell. The Koechlin–Potapov
# number depends on $v_i$ only; the perforation condition on $v_i$ and the thickness $h$
# ($v_{50}\propto h$). The hard model is valid between $v_{ls}$ and $v_{50}(h)$.

# %%
quad = dsm_jax.preset("quadcopter_0deg_plate")
v_grid = np.linspace(10.0, 200.0, 191)
h_grid = np.linspace(0.5e-3, 5.0e-3, 91)
fig, axes = plt.subplots(1, 2, figsize=(10.0, 3.4), sharey=True)
for ax, sc, title in (
    (axes[0], plate, "substitute structure (PLA)"),
    (axes[1], quad, "quadcopter 0deg (PC)"),
):
    ci = sc.classification
    m_p = float(sc.model.projectile.total_mass)
    kp = dsm_jax.koechlin_potapov(ci.sigma_C, ci.sigma_tC, ci.rho, v_grid)
    v50_h = np.array([dsm_jax.ballistic_limit(m_p, ci.C_s, ci.L_u, h, ci.beta) for h in h_grid])
    soft = (kp[None, :] < 1.0) & (v_grid[None, :] <= v50_h[:, None])
    ax.contourf(
        v_grid, h_grid * 1e3, soft.astype(float), levels=[-0.5, 0.5, 1.5], colors=["#f4c7a1", "#b7d7e8"]
    )
    ax.plot(v50_h, h_grid * 1e3, color="k", lw=1.2, label="$v_{50}(h)$")
    vls = float(sc.model.projectile.lower_limit_velocity)
    ax.axvline(vls, color="C3", ls="--", label="$v_{ls}$")
    ax.axhline(ci.h * 1e3, color="0.3", ls=":", lw=1, label=f"preset h = {ci.h * 1e3:.2f} mm")
    ax.set(title=title, xlabel="$v_i$ [m/s]", xlim=(v_grid[0], v_grid[-1]))
    kp_limit = np.sqrt((1 - ci.sigma_C / ci.sigma_tC) * ci.sigma_tC / ci.rho)
    print(
        f"{title}: m_p = {m_p * 1e3:.0f} g, v_ls = {vls:.1f} m/s, v_50 at the preset h = "
        f"{dsm_jax.ballistic_limit(m_p, ci.C_s, ci.L_u, ci.h, ci.beta):.1f} m/s, Koechlin-Potapov = 1 at "
        f"v_i = {kp_limit:.0f} m/s"
    )
axes[0].set_ylabel("target thickness h [mm]")
axes[0].legend(fontsize=7, loc="upper right")
axes[0].text(30, 4.3, "soft", fontsize=10)
axes[0].text(150, 0.9, "hard", fontsize=10)
fig.tight_layout()
plt.show()

# %% [markdown]
# Blue: soft (no perforation and Koechlin–Potapov number below 1); orange: hard. For these
# thin aluminium targets the Koechlin–Potapov criterion never decides inside the drone
# velocity range (its limit velocity, printed above, lies far beyond it): perforation does.
# A cross-check of the map against `classify` at a few points:

# %%
for sc in (plate, quad):
    for v, h in ((60.0, 2.54e-3), (120.0, 2.54e-3), (120.0, 4.5e-3)):
        ci = dataclasses.replace(sc.classification, h=h)
        c = dsm_jax.classify(sc.model, ci, v)
        print(
            f"{sc.model.projectile.name[:30]:<31} v_i {v:5.0f} m/s, h {h * 1e3:4.2f} mm: {c.impact:<4} "
            f"(perforates: {c.perforates}, K-P {c.koechlin_potapov:.3f}, v_50 {c.v50:.1f} m/s)"
        )

# %% [markdown]
# ## Constant versus variable relative velocity (Fig. 31)
#
# A drone hit by a much heavier, faster aircraft barely slows the aircraft down. The paper
# therefore tries a *constant* relative velocity: $\mathrm{d}v/\mathrm{d}t = 0$, every pulse
# starts with $V_i = v_i$ (soft impact only). The validated *variable* model lets the rear
# part slow down, which lowers later peaks; the constant model gives equal peaks and, in
# the paper, better timing at low velocities (50 and 22 m/s), where the variable model is
# below $v_{ls}$.

# %%
constant = rigid.replace(model=dataclasses.replace(rigid.model, relative_velocity="constant"))
fig, axes = plt.subplots(1, 3, figsize=(11.0, 3.0))
print(f"{'v_i':>6} {'model':<9} {'t0 motor 1, 2 [ms]':<20} {'pulse peaks [kN]':<18} ratio 2/1")
for ax, v in zip(axes, (107.4, 50.0, 22.0), strict=True):
    tv = np.linspace(0.0, 1.6 * L / v + 0.3e-3, 2001)
    for sc, label in ((rigid, "variable"), (constant, "constant")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", dsm_jax.ValidityWarning)
            p = dsm_jax.simulate(sc, velocity=v, ts=tv)
        ax.plot(tv * 1e3, p.force / 1e3, lw=1.2, label=label)
        comp = sc.model.projectile.components
        amp = np.nan_to_num(p.contact_velocity) * np.sqrt(np.asarray(comp.stiffness * comp.mass))
        t0 = ", ".join("-" if np.isnan(x) else f"{x * 1e3:.3f}" for x in p.contact_time)
        print(
            f"{v:6.1f} {label:<9} {t0:<20} {amp[0] / 1e3:6.1f}, {amp[1] / 1e3:6.1f}     {amp[1] / amp[0]:.3f}"
        )
    ax.set(title=f"$v_i$ = {v} m/s", xlabel="time [ms]")
axes[0].set_ylabel("P [kN]")
axes[0].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# With the variable model, the second pulse shrinks as the rear part slows, and at the
# lowest velocity the crush front stops before it reaches motor 2 (no contact time, zero
# pulse). With the constant model both pulses are equal, $v_i\sqrt{k_e m}$, and arrive at
# $t_{0,i} = (a_i - \delta_{plas,i})/v_i$.
