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
# # 3. Hard impact: the substitute structure on the Al2024-T3 plate (paper section 4.2)
#
# On a thin, clamped plate (test K10, 385 x 290 x 2.54 mm) the target deflects while the
# projectile crushes: a *hard* impact. The plate is a spring–mass–damper
# $(m_t, k_t, c_t)$ with displacement $y$ and velocity $w$; the uncrushed rear part moves
# at the absolute velocity $u$ and crushes at the relative velocity $v = u - w$
# (Eqs. 6, 7, 13, 14, rewritten):
#
# $$m(s)\,\dot u = -P_c(s),\qquad m_t\,\dot w = P_{axial} - c_t w - k_t y,\qquad
#   P_{axial} = P_c(s) + \mu(s)\,v^2 + \sum_i P_{FM,i}(t).$$
#
# Each pulse now starts with the *relative* velocity at contact, $V_i = v(t_{0,i})$
# (Eq. 14): a plate moving away lowers it.
#
# **Which load drives the plate?** Printed Eq. 7 drives the target with the AIM terms only.
# By Newton's third law the target carries the whole contact force, pulses included: that
# is the library's default `target_load = "full"`; `"aim_only"` reproduces the printed form.
#
# **Reference curve.** `reference_curves/ss_plate_v104.csv` is a *synthetic* virtual test
# (an independent 1-D multi-body model with the same spring–mass–damper target; see
# `reference_curves/README.md`), not the paper's FE or test data.

# %%
import dataclasses
import json

import jax
import jax.numpy as jnp
import matplotlib.pyplot as plt
import numpy as np

import dsm_jax  # noqa: E402

plt.rcParams.update(
    {"figure.figsize": (7.0, 3.2), "figure.dpi": 80, "savefig.dpi": 80, "axes.grid": True, "grid.alpha": 0.3}
)

scenario = dsm_jax.preset("substitute_plate_k10")
model = scenario.model
tgt = model.target
m_t, k_t, c_t = float(tgt.mass), float(tgt.stiffness), float(tgt.damping)
period = 2 * np.pi * np.sqrt(m_t / k_t)
zeta = c_t / (2 * np.sqrt(k_t * m_t))
print(
    f"v_i = {scenario.velocity} m/s; target m_t = {m_t:.3f} kg, k_t = {k_t / 1e3:.0f} kN/m, "
    f"c_t = {c_t:.0f} N s/m -> natural period {period * 1e3:.2f} ms, damping ratio {100 * zeta:.1f} %"
)
print(f"motor pulse duration t_f = {float(model.projectile.components.duration[0]) * 1e3:.3f} ms")

# %% [markdown]
# ## Force and target displacement
#
# The same projectile at the same velocity on the rigid wall (soft model) shows what the
# plate's compliance changes.

# %%
curve = dsm_jax.read_curve("../reference_curves/ss_plate_v104.csv")
ts = curve.t
plate = dsm_jax.simulate(scenario, ts=ts)
rigid_sc = dsm_jax.preset("substitute_rigid_k6")
rigid = dsm_jax.simulate(rigid_sc, velocity=scenario.velocity, ts=ts)

fig, (a, b) = plt.subplots(2, 1, figsize=(7.0, 4.6), sharex=True)
a.plot(ts * 1e3, rigid.force / 1e3, lw=1.2, label="rigid target (soft model)")
a.plot(ts * 1e3, plate.force / 1e3, lw=1.2, label="plate (hard model)")
a.set(ylabel="P [kN]")
a.legend(fontsize=8)
b.plot(ts * 1e3, plate.target_displacement * 1e3, color="C1", label="plate displacement y")
b.set(xlabel="time [ms]", ylabel="y [mm]")
b2 = b.twinx()
b2.plot(ts * 1e3, plate.relative_velocity, color="C2", ls="--", label="relative velocity v")
b2.set_ylabel("v [m/s]", color="C2")
b2.grid(False)
fig.tight_layout()
plt.show()

for label, p in (("rigid", rigid), ("plate", plate)):
    d = p.diagnostics()[0]
    comps = ", ".join(
        f"{c['name']}: t0 {c['t0_s'] * 1e3:.3f} ms, V {c['V_m_s']:.1f} m/s" for c in d["components"]
    )
    print(
        f"{label:<6} peak {d['peak_force_N'] / 1e3:.1f} kN, impulse {d['impulse_Ns']:.2f} N s, "
        f"max y {d['max_deflection_m'] * 1e3:.2f} mm; {comps}"
    )

# %% [markdown]
# The plate moves away from the projectile during the first motor's pulse, so the relative
# velocity drops faster than on the rigid wall: motor 2 arrives later and with a lower
# $V_2$, and its pulse $V_2\sqrt{k_e m}$ is smaller (the printed numbers above).
#
# ## `target_load`: the full contact force or the AIM terms only

# %%
variants = {tl: dataclasses.replace(model, target_load=tl) for tl in ("full", "aim_only")}
preds = {tl: dsm_jax.simulate(scenario.replace(model=m), ts=ts) for tl, m in variants.items()}
with open("../reference_curves/ss_plate_v104.json") as fh:
    reference_y = json.load(fh)["checks"]["max_target_displacement_m"]

fig, (a, b) = plt.subplots(1, 2, figsize=(9.5, 3.2))
a.plot(ts * 1e3, curve.force / 1e3, color="k", lw=0.8, label="virtual test (synthetic)")
print(f"{'target_load':<12}{'R2':>7}{'max y [mm]':>12}   peaks: model/data kN (time model/data ms)")
for tl, p in preds.items():
    met = dsm_jax.compare_curves(ts, p.force, curve)
    peaks = "; ".join(
        f"{q['model_N'] / 1e3:.1f}/{q['data_N'] / 1e3:.1f} ({q['time_model_s'] * 1e3:.3f}/"
        f"{q['time_data_s'] * 1e3:.3f})"
        for q in met["peaks"]
    )
    print(f"{tl:<12}{met['r2']:7.3f}{float(p.max_deflection) * 1e3:12.2f}   {peaks}")
    a.plot(ts * 1e3, p.force / 1e3, lw=1.2, label=f"DSM {tl}")
    b.plot(ts * 1e3, p.target_displacement * 1e3, lw=1.2, label=f"DSM {tl}")
print(f"virtual test: max target displacement {reference_y * 1e3:.2f} mm")
b.axhline(reference_y * 1e3, color="k", ls=":", lw=1, label="virtual test max")
a.set(xlabel="time [ms]", ylabel="P [kN]", xlim=(0, 1.6))
b.set(xlabel="time [ms]", ylabel="y [mm]")
a.legend(fontsize=7)
b.legend(fontsize=7)
fig.tight_layout()
plt.show()

# %% [markdown]
# The two readings differ mostly in how far the plate moves: the motor pulses carry most of
# the impulse (notebook 2 splits the curve into its parts), so leaving them out of the target
# load (`aim_only`) leaves the plate almost still and the curve close to the rigid-wall one. The full load moves the plate about
# as far as the virtual test's face moves (printed above), which is what momentum
# conservation asks for. Where the curve $R^2$ favours `aim_only` against this reference
# (the table), that is a timing effect: in the virtual test motor 2 hits the *moving*
# motor 1, so its contact does not wait for the crush front to catch up with a retreating
# plate, and the DSM with the rigid-target $x_{plas}$ places it late. For comparison, the paper's DSM against FE for K10:
# first peak 0.5 % above FE, second peak 12.3 % below (section 4.2).
#
# ## Momentum bookkeeping on the moving target
#
# With the full load, the target's momentum at the end plus the impulse its spring and
# damper took, $\int (k_t y + c_t w)\,\mathrm{d}t$, equals the contact impulse. We rebuild
# $w$ from $y$ by differences on the output grid.

# %%
p = preds["full"]
y = p.target_displacement
w = np.gradient(y, ts)
contact = np.trapezoid(p.force, ts)
support = np.trapezoid(k_t * y + c_t * w, ts)
print(
    f"contact impulse {contact:.3f} N s = target momentum at the end {m_t * w[-1]:.3f} "
    f"+ support impulse {support:.3f} -> sum {m_t * w[-1] + support:.3f} N s"
)

# %% [markdown]
# ## Stiffer or softer plates
#
# The target stiffness is a model leaf: a `vmap` over $k_t$ runs from a soft plate to a
# near-rigid one. A stiff target makes the ODE stiff (its period shrinks towards the solver's
# step), so the scan raises `max_steps` and checks every solve's result code (`solve` reports
# failures in `result` and does not raise; `simulate` raises).

# %%
import diffrax  # noqa: E402
import equinox as eqx  # noqa: E402

k_grid = np.geomspace(2e5, 2e9, 41)
jts = jnp.asarray(ts)
scan_model = dataclasses.replace(model, max_steps=8192)


def peaks_for(k):
    m = eqx.tree_at(lambda m: m.target.stiffness, scan_model, k)
    sol = dsm_jax.solve(m, scenario.velocity, jts, uniform=True)
    split = jnp.asarray(ts) < 0.5 * (sol.contact_time[0] + sol.contact_time[1])
    first = jnp.max(jnp.where(split, sol.force, 0.0))
    second = jnp.max(jnp.where(split, 0.0, sol.force))
    return first, second, sol.max_deflection, sol.result == diffrax.RESULTS.successful


first, second, ymax, ok = map(np.asarray, jax.jit(jax.vmap(peaks_for))(jnp.asarray(k_grid)))
print(f"{ok.sum()} of {ok.size} solves succeeded")
assert ok.all()
split = ts < 0.5 * (rigid.contact_time[0] + rigid.contact_time[1])
rigid_peaks = rigid.force[split].max(), rigid.force[~split].max()
fig, ax = plt.subplots()
ax.semilogx(k_grid / 1e3, first / 1e3, label="peak of motor 1")
ax.semilogx(k_grid / 1e3, second / 1e3, label="peak of motor 2")
ax.axvline(k_t / 1e3, color="0.5", ls=":", label="K10 preset $k_t$")
ax.set(xlabel="$k_t$ [kN/m]", ylabel="peak P [kN]")
ax2 = ax.twinx()
ax2.loglog(k_grid / 1e3, ymax * 1e3, color="C3", ls="--")
ax2.set_ylabel("max y [mm]", color="C3")
ax2.grid(False)
ax.legend(fontsize=8, loc="center right")
ax.axhline(rigid_peaks[0] / 1e3, color="C0", lw=0.8, ls="-.")
ax.axhline(rigid_peaks[1] / 1e3, color="C1", lw=0.8, ls="-.")
print(
    f"k_t = {k_grid[-1] / 1e3:.0f} kN/m: peaks {first[-1] / 1e3:.1f} / {second[-1] / 1e3:.1f} kN, "
    f"max y {ymax[-1] * 1e3:.3f} mm; rigid wall (dash-dotted): {rigid_peaks[0] / 1e3:.1f} / {rigid_peaks[1] / 1e3:.1f} kN"
)
plt.show()

# %% [markdown]
# Motor 1's peak barely depends on $k_t$: it arrives before the plate has moved much. Motor
# 2's peak does not approach the rigid value monotonically: it depends on where the plate
# is in its oscillation when motor 2 arrives (moving away lowers $V_2$, swinging back raises
# it). The paper names this target oscillation as one reason why its DSM's second K10 peak
# came out below the FE value (section 4.2).
