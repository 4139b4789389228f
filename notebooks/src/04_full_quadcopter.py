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
# # 4. The full quadcopter: rigid wall, plate and wing leading edge (paper section 5)
#
# The paper applies the DSM to a 1380 g quadcopter FE model (four motors, battery, top and
# bottom shell, landing gear) at 20, 80, 100 and 150 m/s, in two flight orientations
# $\alpha$: at 0° one motor flies in front (the two side motors arrive together at the
# centre station, the rear motor last); at 45° two motors hit side by side, then the other
# two. Three application levels: the rigid wall (soft impact), the Al2024-T3 plate
# 500 x 500 x 2.54 mm (hard impact) and a generic wing leading edge (WLE), hit on a rib or
# between two ribs.
#
# The burst load follows the paper's rule $P_c = \varphi\,\sigma_y A(s)$ with the
# buckling/folding reduction $\varphi = 1/4$ and $A$ the load-carrying wall section. The
# paper does not print the distributions or the layout; the presets assume a Phantom-class
# geometry (see each preset's `about.assumed`). Two motors side by side are two components
# with equal window start, since the pulse amplitude goes as $\sqrt{k_e m}$.

# %%
import warnings

import jax
import jax.numpy as jnp
import matplotlib.pyplot as plt
import numpy as np

import dsm_jax  # noqa: E402

plt.rcParams.update(
    {"figure.figsize": (7.0, 3.2), "figure.dpi": 80, "savefig.dpi": 80, "axes.grid": True, "grid.alpha": 0.3}
)
VELOCITIES = np.array([20.0, 80.0, 100.0, 150.0])
ANGLES = ("0deg", "45deg")
scenarios = {(a, t): dsm_jax.preset(f"quadcopter_{a}_{t}") for a in ANGLES for t in ("rigid", "plate")}

# %% [markdown]
# ## Mass and burst-load distributions (cf. the paper's Fig. 23)

# %%
fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.0), sharey=True)
for ax, a in zip(axes, ANGLES, strict=True):
    proj = scenarios[(a, "rigid")].model.projectile
    comp = proj.components
    s = np.linspace(0.0, float(proj.length), 2001)
    mu = np.asarray(jax.vmap(proj.structure.mass_per_length)(jnp.asarray(s)))
    pc = np.asarray(jax.vmap(proj.structure.burst_load)(jnp.asarray(s)))
    ax.plot(s * 1e3, mu, label=r"$\mu$ [kg/m]")
    ax.plot(s * 1e3, pc / 1e3, label=r"$P_c$ [kN]")
    for i in range(comp.count):
        ax.axvspan(float(comp.start[i]) * 1e3, float(comp.end[i]) * 1e3, color="C3", alpha=0.15)
    ax.set(title=f"quadcopter, {a}", xlabel="s from the nose [mm]")
    print(
        f"{a}: L = {float(proj.length) * 1e3:.0f} mm, M = {float(proj.total_mass) * 1e3:.0f} g "
        f"(fragmenting {float(proj.fragmenting_mass) * 1e3:.0f} g), E_g = {float(proj.crush_energy):.1f} J, "
        f"v_ls = {float(proj.lower_limit_velocity):.1f} m/s; motors (window start mm): "
        + ", ".join(f"{n} {float(x) * 1e3:.0f}" for n, x in zip(comp.names, comp.start, strict=True))
    )
axes[0].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# The shaded bands are the motor windows. The heavy middle section is the hull with the
# battery; its burst load is what the rear part has to push through after the front
# motor(s).
#
# ## Four velocities, two orientations, two targets
#
# Each preset solves all four velocities in one batched call. `classify` gives the impact
# class and the validity range for each: the soft model holds for $v_i \ge v_{ls}$, the hard
# model for $v_{ls} \le v_i \le v_{50}$.

# %%
with warnings.catch_warnings():
    warnings.simplefilter("ignore", dsm_jax.ValidityWarning)  # the flags are printed below
    preds = {key: dsm_jax.simulate(sc, velocity=VELOCITIES) for key, sc in scenarios.items()}

print(
    f"{'case':<14}{'v_i':>6}{'class':>7}{'peak kN':>9}{'t_peak ms':>10}{'max y mm':>9}{'motors hit':>11}  validity"
)
for (a, t), p in preds.items():
    for j, v in enumerate(VELOCITIES):
        c = p.classification[j]
        note = "valid" if c.valid else "; ".join(c.reasons)
        print(
            f"{a + ' ' + t:<14}{v:6.0f}{c.impact:>7}{p.peak_force[j] / 1e3:9.1f}{p.peak_time[j] * 1e3:10.3f}"
            f"{p.max_deflection[j] * 1e3:9.2f}{f'{int(p.reached[j].sum())} of {p.reached.shape[1]}':>11}  {note}"
        )

# %% [markdown]
# All plate cases are flagged: 20 m/s lies below $v_{ls}$ everywhere, and the preset's FAA
# penetration inputs put the plate's ballistic limit $v_{50}$ below 80 m/s (printed above),
# so the faster plate impacts count as perforating, outside the hard model's range. The
# paper's FE shows perforation of the plate at 150 m/s and large deviations of the DSM from
# FE on the plate (section 5.2).
#
# ## Against the virtual tests on the rigid wall
#
# `reference_curves/` holds *synthetic* virtual-test curves of the same quadcopter layout on
# the rigid wall at 80, 100 and 150 m/s (an independent 1-D multi-body model, not the
# paper's FE). We solve with each curve's own sampling; `compare_curves` evaluates every
# metric on the data's grid.

# %%
refs, ref_metrics = {}, {}
for a, tag in (("0deg", "quad0"), ("45deg", "quad45")):
    for v in (80, 100, 150):
        curve = dsm_jax.read_curve(f"../reference_curves/{tag}_rigid_v{v}.csv")
        sc = scenarios[(a, "rigid")]
        # The data's sampling, as long as the record or the DSM's own impact if that is longer.
        t_end = max(curve.t[-1], dsm_jax.estimate_duration(sc.model, float(v)))
        p = dsm_jax.simulate(sc, velocity=float(v), ts=np.arange(0.0, t_end + 0.5 * curve.dt, curve.dt))
        met = dsm_jax.compare_curves(p.ts, p.force, curve)
        refs[(a, v)] = (curve, p)
        ref_metrics[(a, v)] = met
        peak_err = (float(p.peak_force) - curve.force.max()) / curve.force.max()
        print(
            f"{a:<6}{v:5d} m/s  R2 {met['r2']:6.3f}  max force {float(p.peak_force) / 1e3:6.1f} kN vs "
            f"{curve.force.max() / 1e3:6.1f} kN ({100 * peak_err:+.1f} %)  impulse error "
            f"{100 * met['impulse_error']:+.1f} %"
        )
print(
    "paper (DSM vs FE, rigid wall): R2 rises with velocity, up to 0.91 at 0 deg and 0.57 at 45 deg; "
    "load-maximum deviation 26.7 % at 20 m/s, 7.4 % at 150 m/s (0 deg)"
)

# %%
fig, axes = plt.subplots(2, 4, figsize=(10.5, 4.6), dpi=72)
for row, a in enumerate(ANGLES):
    for col, v in enumerate(VELOCITIES):
        ax = axes[row, col]
        for t, color in (("rigid", "C0"), ("plate", "C1")):
            p = preds[(a, t)]
            ax.plot(p.ts * 1e3, p.force[col] / 1e3, color=color, lw=1, label=f"DSM {t}")
        if (a, int(v)) in refs:
            curve, _ = refs[(a, int(v))]
            ax.plot(
                curve.t * 1e3, curve.force / 1e3, color="k", lw=0.6, alpha=0.8, label="virtual test, rigid"
            )
        end = np.nanmax(preds[(a, "rigid")].crush_end_time[col]) * 1e3
        ax.set_xlim(0, 1.15 * end)
        ax.set_title(f"{a}, {v:.0f} m/s", fontsize=9)
        ax.tick_params(labelsize=8)
        if row == 1:
            ax.set_xlabel("time [ms]", fontsize=8)
        if col == 0:
            ax.set_ylabel("P [kN]", fontsize=8)
axes[0, 1].legend(fontsize=7)
fig.tight_layout()
plt.show()

# %% [markdown]
# At 0° the front motor's pulse comes first, the two side motors together with the hull and
# battery, the rear motor last; at 45° two motors share the first pulse. The plate, which
# deflects, lowers and stretches every pulse. At 20 m/s the drone is below $v_{ls}$: the
# rear part stops before the crush front reaches the later motors, which then give no pulse
# (the "motors hit" column of the table above).
#
# ## The wing leading edge: on a rib or between ribs
#
# The WLE is a heavy target (17.64 kg, paper section 5.3). The paper sets the substitute
# stiffness equal to the target stiffness, $k_e = k_t$, from single-motor simulations: a rib
# is much stiffer than the skin between ribs. The presets use the 0° drone.

# %%
wle = {name: dsm_jax.preset(name) for name in ("wle_rib", "wle_between_ribs")}
with warnings.catch_warnings():
    warnings.simplefilter("ignore", dsm_jax.ValidityWarning)
    wle_preds = {name: dsm_jax.simulate(sc, velocity=VELOCITIES) for name, sc in wle.items()}
for name, sc in wle.items():
    tg = sc.model.target
    p = wle_preds[name]
    print(
        f"{name:<17} m_t {float(tg.mass):.2f} kg, k_t = k_e = {float(tg.stiffness) / 1e3:.1f} kN/m, "
        f"t_f {float(sc.model.projectile.components.duration[0]) * 1e3:.3f} ms; peaks "
        + ", ".join(f"{v:.0f} m/s: {f / 1e3:.1f} kN" for v, f in zip(VELOCITIES, p.peak_force, strict=True))
        + "; max y "
        + ", ".join(f"{y * 1e3:.1f}" for y in p.max_deflection)
        + " mm"
    )

heavy = dsm_jax.read_curve("../reference_curves/quad0_heavy_v100.csv")
on_rib = dsm_jax.simulate(wle["wle_rib"], velocity=100.0, ts=heavy.t)
heavy_met = dsm_jax.compare_curves(heavy.t, on_rib.force, heavy)
print(
    f"wle_rib vs the synthetic heavy-target virtual test at 100 m/s (same m_t, k_t, c_t; the virtual "
    f"test's motors keep their own contact law): R2 {heavy_met['r2']:.3f}, max force "
    f"{float(on_rib.peak_force) / 1e3:.1f} kN vs {heavy.force.max() / 1e3:.1f} kN"
)

fig, axes = plt.subplots(1, 4, figsize=(11.0, 2.8))
for col, v in enumerate(VELOCITIES):
    ax = axes[col]
    for name, p in wle_preds.items():
        ax.plot(p.ts * 1e3, p.force[col] / 1e3, lw=1, label=name)
    if v == 100.0:
        ax.plot(heavy.t * 1e3, heavy.force / 1e3, color="k", lw=0.6, alpha=0.7, label="virtual test, heavy")
    end = np.nanmax([p.crush_end_time[col] for p in wle_preds.values()]) * 1e3
    ax.set_xlim(0, 1.15 * end)
    ax.set_title(f"WLE, 0deg, {v:.0f} m/s", fontsize=9)
    ax.set_xlabel("time [ms]", fontsize=8)
    ax.tick_params(labelsize=8)
axes[0].set_ylabel("P [kN]", fontsize=8)
axes[2].legend(fontsize=7)
fig.tight_layout()
plt.show()

# %% [markdown]
# Between the ribs the soft skin ($k_e = k_t$ small) spreads each motor's impulse over a much
# longer, lower pulse; on the rib the pulses are short and high. The paper finds the DSM
# conservative against its WLE FE model and fails where the leading edge is perforated
# (150 m/s), which the DSM, with no damage model, cannot represent (section 5.3).
