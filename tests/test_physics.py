"""Physics of the smoothed DSM against MODEL.md: closed forms, conservation laws, the sharp reference.

Every expected value here comes from the specification (closed forms of sections 2.3, 4 and
8, momentum balances derived in the docstrings) or from the independent event-based scipy
model in `sharp_reference.py`; nothing is compared with earlier outputs of the library.
"""

import math
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, quad

import dsm_jax
from dsm_reference.sharp import _Structure, closed_form_uniform, crush_stop, sharp_simulate
from tests.helpers import (
    K6_VELOCITY,
    MOTOR_DURATION,
    MOTOR_MASS,
    MOTOR_STIFFNESS,
    SUB_BURST_LOAD,
    SUB_LENGTH,
    SUB_SHELL_MASS,
    X_PLAS,
    case_from_model,
    max_rel_error,
    plate_target,
    set_leaf,
    substitute_model,
    with_options,
)

TIGHT = dict(rtol=1e-10, atol=1e-12, max_steps=8192)
V_K6 = jnp.asarray(K6_VELOCITY)


def _np(sol):
    return {
        k: np.asarray(getattr(sol, k))
        for k in (
            "force",
            "crushed_length",
            "relative_velocity",
            "target_displacement",
            "contact_time",
            "contact_velocity",
            "reached",
        )
    }


def half_sine(ts, t0, V, k, m, tf):
    """MODEL.md 2.3: V sqrt(k m) sin(pi (t - t0)/t_f) on [t0, t0 + t_f], 0 elsewhere."""
    tau = np.asarray(ts) - t0
    return np.where((tau >= 0) & (tau <= tf), V * math.sqrt(k * m) * np.sin(np.pi * tau / tf), 0.0)


# --- the structure bridge: library mu, P_c, masses against the reference's own evaluation ----


def test_structure_matches_reference_evaluation():
    """Segments + a linear table, with scalings: the library's mu(s), P_c(s), uncrushed mass
    equal the sharp reference's for the case built by case_from_model (checks the bridge too)."""
    proj = dsm_jax.make_projectile(
        0.1,
        segments=[dsm_jax.Segment(0.01, 0.04, 0.01, 100.0)],
        distribution=dsm_jax.Distribution([0, 0.03, 0.07, 0.1], [0.2, 0.6, 0.1, 0.0], [400, 200, 250, 0]),
        burst_scale=1.3,
        mass_scale=0.9,
    )
    model = dsm_jax.DroneStrikeModel(proj, dsm_jax.RigidTarget())
    case = case_from_model(model)
    assert "table" in case
    ref = _Structure(case)
    s = np.concatenate([np.linspace(0, 0.1, 1001), [0.01, 0.03, 0.04, 0.07, 0.0999999]])
    mu, pc = ref.local(s)
    st = proj.structure
    np.testing.assert_allclose(np.asarray(st.mass_per_length(s)), mu, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.asarray(st.burst_load(s)), pc, rtol=1e-12, atol=1e-9)
    uncrushed = float(st.mass) - np.asarray(st.mass_ahead(s))
    np.testing.assert_allclose(uncrushed, ref.uncrushed_mass(s), rtol=1e-10, atol=1e-15)
    # Hand integrals: m_pf = 0.9 * (0.01 + trapezoids of the table), E_g = 1.3 * (...)
    m_pf = 0.9 * (0.01 + 0.5 * (0.2 + 0.6) * 0.03 + 0.5 * (0.6 + 0.1) * 0.04 + 0.5 * 0.1 * 0.03)
    e_g = 1.3 * (100.0 * 0.03 + 0.5 * 600 * 0.03 + 0.5 * 450 * 0.04 + 0.5 * 250 * 0.03)
    assert float(proj.fragmenting_mass) == pytest.approx(m_pf, rel=1e-12)
    assert float(proj.crush_energy) == pytest.approx(e_g, rel=1e-12)


def test_substitute_lower_limit_velocity_and_restitution(sub_rigid):
    """MODEL.md 3 and 7: v_ls = sqrt(2 E_g/m_pf) = 82.5 m/s; e = 2 t_f sqrt(k_e/m)/pi - 1 = 0.18."""
    proj = sub_rigid.projectile
    assert float(proj.lower_limit_velocity) == pytest.approx(
        math.sqrt(2 * SUB_BURST_LOAD * SUB_LENGTH / SUB_SHELL_MASS), rel=1e-12
    )
    assert float(proj.lower_limit_velocity) == pytest.approx(82.5, abs=0.05)
    e = 2 * MOTOR_DURATION * math.sqrt(MOTOR_STIFFNESS / MOTOR_MASS) / math.pi - 1
    np.testing.assert_allclose(np.asarray(proj.components.restitution()), [e, e], rtol=1e-12)
    assert e == pytest.approx(0.18, abs=0.005)
    assert float(proj.total_mass) == pytest.approx(SUB_SHELL_MASS + 2 * MOTOR_MASS, rel=1e-12)


# --- closed forms of MODEL.md section 8 ----------------------------------------------------

CF_L, CF_MASS, CF_PC, CF_V = 0.1, 0.05, 500.0, 60.0
CF_MU = CF_MASS / CF_L


def _uniform_model(burst_load, **options):
    proj = dsm_jax.make_projectile(CF_L, segments=[dsm_jax.Segment(0.0, CF_L, CF_MASS, burst_load)])
    return dsm_jax.DroneStrikeModel(proj, dsm_jax.RigidTarget(), **{**TIGHT, **options})


def _t_of_s(s):
    """dt/ds = 1/v(s) with the closed-form v (MODEL.md 8), by quadrature."""
    return quad(lambda x: 1.0 / closed_form_uniform(CF_MU, CF_PC, CF_L, CF_V, x), 0.0, s, limit=200)[0]


@pytest.fixture(scope="module")
def uniform_run(solve_jit):
    s_star = crush_stop(CF_MU, CF_PC, CF_L, CF_V)
    t_star = _t_of_s(s_star)
    ts = np.linspace(0.0, 1.25 * t_star, 2001)
    sol = _np(solve_jit(_uniform_model(CF_PC), jnp.asarray(CF_V), ts))
    return ts, sol, s_star, t_star


def test_uniform_closed_form_velocity_and_time(uniform_run):
    """v^2 = v_i^2 - (2 P_c/mu) ln(L/(L - s)) along the computed path, and t(s) = int ds/v."""
    ts, sol, s_star, t_star = uniform_run
    s, v = sol["crushed_length"], sol["relative_velocity"]
    before = ts < 0.98 * t_star
    assert before.sum() > 1000
    # rtol 1e-10; what remains is the cubic Hermite output interpolation (measured 5e-8)
    np.testing.assert_allclose(
        v[before], closed_form_uniform(CF_MU, CF_PC, CF_L, CF_V, s[before]), rtol=0, atol=1e-6 * CF_V
    )
    for k in np.flatnonzero(before)[::100][1:]:
        assert ts[k] == pytest.approx(_t_of_s(s[k]), rel=1e-6)
    # Force: P = P_c + mu v^2 while crushing (MODEL.md 2.1, f = 1).
    np.testing.assert_allclose(sol["force"][before], CF_PC + CF_MU * v[before] ** 2, rtol=1e-9)


def test_uniform_crush_stop(uniform_run):
    """The rear part stops at s* = L (1 - exp(-mu v_i^2/(2 P_c))); after the (smoothed) stop the
    force is exactly 0 (compact-support smoothing) and s stays at s*."""
    ts, sol, s_star, t_star = uniform_run
    after = ts > t_star * 1.01
    assert np.all(sol["force"][after] == 0.0)
    np.testing.assert_allclose(sol["crushed_length"][after], s_star, rtol=1e-6)
    assert np.all(np.abs(sol["relative_velocity"][after]) < 1e-3 * CF_V)


def test_uniform_impulse_is_momentum(uniform_run):
    """Momentum balance of the AIM: P_c + mu v^2 = -d(m v)/dt with m(s) = mu (L - s), so the
    impulse up to t is M v_i - m(s(t)) v(t) and the whole impulse is M v_i (the rear part stops).
    The trapezoid on ts errs by at most P_c dt / 2 at the final jump of the force."""
    ts, sol, s_star, t_star = uniform_run
    s, v, force = sol["crushed_length"], sol["relative_velocity"], sol["force"]
    momentum_lost = CF_MASS * CF_V - CF_MU * (CF_L - s) * v
    cum = cumulative_trapezoid(force, ts, initial=0.0)
    before = ts < 0.98 * t_star
    np.testing.assert_allclose(cum[before], momentum_lost[before], rtol=0, atol=1e-6 * CF_MASS * CF_V)
    dt = ts[1] - ts[0]
    assert abs(np.trapezoid(force, ts) - CF_MASS * CF_V) <= 0.5 * CF_PC * dt + 1e-6 * CF_MASS * CF_V


def test_zero_burst_load_gives_mu_v_squared(solve_jit):
    """P_c = 0: no deceleration, P = mu v_i^2 for t < L/v_i, then 0 (the rear part is used up);
    s = v_i t; impulse = m_pf v_i. Times within the smoothing band around L/v_i are skipped."""
    ts = np.linspace(0.0, 1.25 * CF_L / CF_V, 2001)
    model = _uniform_model(0.0)
    sol = _np(solve_jit(model, jnp.asarray(CF_V), ts))
    t_end = CF_L / CF_V
    band = 2 * float(model.smoothing) * t_end
    before, after = ts < t_end - band, ts > t_end + band
    np.testing.assert_allclose(sol["force"][before], CF_MU * CF_V**2, rtol=1e-9)
    assert np.all(sol["force"][after] == 0.0)
    np.testing.assert_allclose(sol["crushed_length"][before], CF_V * ts[before], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(sol["relative_velocity"][before], CF_V, rtol=1e-9)
    # Impulse: the smoothed end removes at most the force over the band (and dt/2 of a jump).
    dt = ts[1] - ts[0]
    bound = CF_MU * CF_V**2 * (0.5 * band + 0.5 * dt)
    assert abs(np.trapezoid(sol["force"], ts) - CF_MASS * CF_V) <= bound


# --- one component alone: the half-sine pulse of section 2.3 ------------------------------

ALONE_L = 0.05
ALONE_V = 100.0


def _alone_model(start, stiffness=MOTOR_STIFFNESS, duration=MOTOR_DURATION):
    comp = dsm_jax.Component("motor", start, start + 0.015, MOTOR_MASS, stiffness, duration)
    proj = dsm_jax.make_projectile(ALONE_L, components=[comp])
    return dsm_jax.DroneStrikeModel(proj, dsm_jax.RigidTarget(), **TIGHT)


@pytest.fixture(scope="module")
def ts_alone():
    return np.linspace(0.0, 3e-4, 3001)


def test_component_alone_half_sine(solve_jit, ts_alone):
    """No fragmenting structure, one component at a = 5 mm: nothing decelerates the projectile,
    so t0 = a/v_i and V = v_i exactly, and the force is the half sine
    V sqrt(k_e m) sin(pi (t - t0)/t_f) on [t0, t0 + t_f]; its impulse is (1 + e) m V."""
    a = 0.005
    sol = solve_jit(_alone_model(a), jnp.asarray(ALONE_V), ts_alone)
    t0 = a / ALONE_V
    assert bool(sol.reached[0])
    assert float(sol.contact_time[0]) == pytest.approx(t0, rel=1e-9)
    assert float(sol.contact_velocity[0]) == pytest.approx(ALONE_V, rel=1e-12)
    expected = half_sine(ts_alone, t0, ALONE_V, MOTOR_STIFFNESS, MOTOR_MASS, MOTOR_DURATION)
    assert max_rel_error(sol.force, expected) < 1e-7
    peak = ALONE_V * math.sqrt(MOTOR_STIFFNESS * MOTOR_MASS)
    assert float(sol.peak_force) == pytest.approx(peak, rel=1e-3)  # grid-sampled maximum
    e = 2 * MOTOR_DURATION * math.sqrt(MOTOR_STIFFNESS / MOTOR_MASS) / math.pi - 1
    dt = ts_alone[1] - ts_alone[0]
    quad_error = peak * MOTOR_DURATION * (np.pi * dt / MOTOR_DURATION) ** 2 / 12 * 2 / np.pi + peak * dt
    assert abs(float(sol.impulse) - (1 + e) * MOTOR_MASS * ALONE_V) <= quad_error


def test_component_at_nose_starts_at_once(solve_jit, ts_alone):
    """a_i - dplas_i <= 0: t0 = 0 and V = v_i (MODEL.md 2.3). The smoothed contact indicator
    is centred on the threshold, so t0 may lag by at most half the band, eps L / (2 v_i)."""
    model = _alone_model(0.0)
    sol = solve_jit(model, jnp.asarray(ALONE_V), ts_alone)
    half_band = 0.5 * float(model.smoothing) * ALONE_L / ALONE_V
    assert 0.0 <= float(sol.contact_time[0]) <= half_band
    assert float(sol.contact_velocity[0]) == pytest.approx(ALONE_V, rel=1e-12)
    expected = half_sine(ts_alone, 0.0, ALONE_V, MOTOR_STIFFNESS, MOTOR_MASS, MOTOR_DURATION)
    # a time shift of the half sine by <= half_band changes it by <= peak * pi * half_band / t_f
    assert max_rel_error(sol.force, expected) <= np.pi * half_band / MOTOR_DURATION + 1e-7


# --- the substitute structure: momentum, limits, options ----------------------------------


@pytest.fixture(scope="module")
def k6_tight(solve_jit, ts_sub, sub_rigid):
    model = with_options(sub_rigid, **TIGHT)
    return model, solve_jit(model, V_K6, ts_sub)


@pytest.mark.slow
def test_impulse_is_momentum_lost_rigid(k6_tight, ts_sub):
    """Impulse on a rigid target = M v_i + sum_i e_i m_i V_i once the rear part has stopped.

    Derivation: the rigid part obeys m dv/dt = -P_c with m(s) = int_s^L mu + sum_{not hit} m_i,
    so d(m v)/dt = -P_c - mu v^2 - sum_i m_i V_i delta(t - t0_i): the AIM impulse
    int (P_c + mu v^2) dt = M v_i - m_end v_end - sum_i m_i V_i, with m_end v_end = 0 (stopped).
    Pulse i adds V_i sqrt(k_e m_i) 2 t_f/pi = (1 + e_i) m_i V_i (MODEL.md 2.3). Sum:
    M v_i + sum_i e_i m_i V_i. The bound covers the trapezoid on ts: P_c dt/2 at the crush end
    and the curvature error of the two sampled half sines."""
    model, sol = k6_tight
    assert np.all(np.asarray(sol.reached))
    assert np.isfinite(float(sol.crush_end_time)) and float(sol.crush_end_time) < ts_sub[-1]
    comp = model.projectile.components
    e, m_i, V = (np.asarray(x) for x in (comp.restitution(), comp.mass, sol.contact_velocity))
    M = float(model.projectile.total_mass)
    expected = M * K6_VELOCITY + np.sum(e * m_i * V)
    dt = ts_sub[1] - ts_sub[0]
    pulse_impulse = (1 + e) * m_i * V
    bound = 0.5 * SUB_BURST_LOAD * dt + np.sum(pulse_impulse * (np.pi * dt / MOTOR_DURATION) ** 2 / 12)
    assert abs(float(sol.impulse) - expected) <= bound
    assert abs(np.trapezoid(np.asarray(sol.force), ts_sub) - expected) <= bound


@pytest.mark.slow
def test_hard_impact_with_huge_free_target_is_soft(solve_jit, ts_sub, sub_rigid):
    """2.2 with k_t = c_t = 0 and m_t -> infinity reduces to 2.1: m_t = 1e6 kg (1e7 x M), so the
    target velocity w ~ P t/m_t stays below 1e-6 v_i. The soft path starts each pulse sharply at
    its (smoothed) t0 while the hard path integrates the smoothed contact indicator into tau,
    so within one smoothing band eps L/v_i of each t0 the two may differ by up to the pulse
    slope V sqrt(k m) pi/t_f times the band; everywhere else they agree to 1e-5 of the peak."""
    soft = with_options(sub_rigid, **TIGHT)
    hard = with_options(substitute_model(plate_target(mass=1e6, stiffness=0.0, damping=0.0)), **TIGHT)
    a = solve_jit(soft, V_K6, ts_sub)
    b = solve_jit(hard, V_K6, ts_sub)
    # the target moves by < 1e-6 L, which shifts a contact by < 1e-6 L / v_i
    np.testing.assert_allclose(
        np.asarray(b.contact_time), np.asarray(a.contact_time), rtol=0, atol=1e-6 * SUB_LENGTH / K6_VELOCITY
    )
    np.testing.assert_allclose(np.asarray(b.contact_velocity), np.asarray(a.contact_velocity), rtol=1e-6)
    f_soft, f_hard = np.asarray(a.force), np.asarray(b.force)
    band = float(soft.smoothing) * SUB_LENGTH / K6_VELOCITY
    near = np.any(np.abs(ts_sub[:, None] - np.asarray(a.contact_time)[None]) <= band, axis=1)
    assert max_rel_error(f_hard[~near], f_soft[~near]) < 1e-5
    slope = K6_VELOCITY * math.sqrt(MOTOR_STIFFNESS * MOTOR_MASS) * math.pi / MOTOR_DURATION
    assert np.max(np.abs(f_hard - f_soft)[near]) <= slope * band
    assert float(np.max(np.abs(np.asarray(b.target_displacement)))) < 1e-6 * SUB_LENGTH


@pytest.mark.slow
def test_inclination_scales_force_on_rigid_target(solve_jit, ts_sub, sub_rigid):
    """Rigid target: the crush stays axial, the normal force is f = sin(gamma) cos(xi) times it."""
    upright = solve_jit(sub_rigid, V_K6, ts_sub)
    normal = np.asarray(upright.force)
    gamma, xi = math.radians(60.0), math.radians(25.0)
    tilted = set_leaf(set_leaf(sub_rigid, lambda m: m.target.gamma, gamma), lambda m: m.target.xi, xi)
    sol = solve_jit(tilted, V_K6, ts_sub)
    f = math.sin(gamma) * math.cos(xi)
    np.testing.assert_allclose(np.asarray(sol.force), f * normal, rtol=1e-12, atol=1e-12 * normal.max())
    assert float(sol.impulse) == pytest.approx(f * float(upright.impulse), rel=1e-12)


def test_constant_relative_velocity_closed_form(solve_jit, ts_sub, sub_rigid):
    """relative_velocity = "constant" (Sec. 6): dv/dt = 0, V_i = v_i, t0_i = (a_i - dplas_i)/v_i,
    P = P_c + mu v_i^2 until the rear part is used up at L/v_i, plus the half sines."""
    model = with_options(sub_rigid, relative_velocity="constant", **TIGHT)
    sol = solve_jit(model, V_K6, ts_sub)
    comp = model.projectile.components
    t0 = (np.asarray(comp.start) - np.array([0.0, X_PLAS])) / K6_VELOCITY
    np.testing.assert_allclose(np.asarray(sol.contact_time), t0, rtol=1e-9)
    np.testing.assert_allclose(np.asarray(sol.contact_velocity), K6_VELOCITY, rtol=1e-12)
    mu = SUB_SHELL_MASS / SUB_LENGTH
    t_end = SUB_LENGTH / K6_VELOCITY
    expected = np.where(ts_sub < t_end, SUB_BURST_LOAD + mu * K6_VELOCITY**2, 0.0)
    for i in range(2):
        expected += half_sine(ts_sub, t0[i], K6_VELOCITY, MOTOR_STIFFNESS, MOTOR_MASS, MOTOR_DURATION)
    band = 2 * float(model.smoothing) * t_end
    away = np.abs(ts_sub - t_end) > band
    assert max_rel_error(np.asarray(sol.force)[away], expected[away]) < 1e-8
    ref = sharp_simulate(case_from_model(model), K6_VELOCITY, ts_sub, rtol=1e-11)
    np.testing.assert_allclose(ref["t0"], t0, rtol=1e-9)
    assert max_rel_error(np.asarray(sol.force)[away], ref["force"][away]) < 1e-8


@pytest.mark.slow
def test_target_load_only_matters_for_deformable_target(solve_jit, ts_sub, sub_rigid, sub_plate):
    """target_load selects what drives the target: on a rigid target nothing moves, so "aim_only"
    and "full" give the same force; on the plate they differ, and each matches the sharp model."""
    rigid_aim = with_options(sub_rigid, target_load="aim_only")
    np.testing.assert_array_equal(
        np.asarray(solve_jit(rigid_aim, V_K6, ts_sub).force),
        np.asarray(solve_jit(sub_rigid, V_K6, ts_sub).force),
    )
    full = with_options(sub_plate, **TIGHT)
    aim = with_options(sub_plate, target_load="aim_only", **TIGHT)
    f_full = np.asarray(solve_jit(full, V_K6, ts_sub).force)
    f_aim = np.asarray(solve_jit(aim, V_K6, ts_sub).force)
    assert max_rel_error(f_aim, f_full) > 0.05
    for model, force in ((full, f_full), (aim, f_aim)):
        ref = sharp_simulate(case_from_model(model), K6_VELOCITY, ts_sub, rtol=1e-11)
        assert max_rel_error(force, ref["force"]) < 0.01


# --- convergence to the sharp reference ----------------------------------------------------

SMOOTHINGS = (1e-2, 3e-3, 1e-3, 3e-4)


@pytest.fixture(scope="module", params=["rigid", "plate", "plate inclined"])
def convergence(request, solve_jit, ts_sub):
    """Force, t0, V errors against the sharp reference (rtol 1e-11) for each smoothing width,
    the JAX model at rtol 1e-10 so that the smoothing error dominates."""
    if request.param == "rigid":
        base = substitute_model("rigid", **TIGHT)
    elif request.param == "plate":
        base = substitute_model("deformable", **TIGHT)
    else:
        base = substitute_model(plate_target(gamma=math.radians(70.0), xi=math.radians(15.0)), **TIGHT)
    ref = sharp_simulate(case_from_model(base), K6_VELOCITY, ts_sub, rtol=1e-11)
    rows = []
    for eps in SMOOTHINGS:
        sol = solve_jit(set_leaf(base, lambda m: m.smoothing, eps), V_K6, ts_sub)
        rows.append(
            dict(
                eps=eps,
                force=max_rel_error(sol.force, ref["force"]),
                t0=np.abs(np.asarray(sol.contact_time) - ref["t0"]),
                V=np.abs(np.asarray(sol.contact_velocity) - ref["V"]),
                y=float(np.max(np.abs(np.asarray(sol.target_displacement) - ref["y"]))),
            )
        )
    print(f"\nconvergence ({request.param}): eps, max|dP|/peak, |dt0| [s], |dV| [m/s], max|dy| [m]")
    for r in rows:
        print(f"  {r['eps']:.0e}  {r['force']:.3e}  {r['t0']}  {r['V']}  {r['y']:.3e}")
    return request.param, base, ref, rows


def test_force_converges_to_sharp_model(convergence):
    """As the smoothing width -> 0 the force converges to the sharp model (MODEL.md 6): the max
    error relative to the peak decreases with every step of eps and is < 1 % at eps = 1e-3."""
    name, base, ref, rows = convergence
    errors = [r["force"] for r in rows]
    assert all(b < a for a, b in zip(errors, errors[1:], strict=False)), errors
    assert rows[SMOOTHINGS.index(1e-3)]["force"] < 0.01
    assert errors[-1] < errors[0] / 10
    if base.hard:  # the target displacement converges as well (measured 6e-8 m of 1.1e-2 m)
        y_errors = [r["y"] for r in rows]
        assert all(b < a for a, b in zip(y_errors, y_errors[1:], strict=False)), y_errors
        assert rows[SMOOTHINGS.index(1e-3)]["y"] < 1e-4 * np.max(np.abs(ref["y"]))


def test_contact_times_and_velocities_match_sharp(convergence):
    """t0_i and V_i against the event-located sharp values. The contact indicator is a
    symmetric step of width eps L, so t0 is exact for a constant v and errs only through the
    smoothed mass steps: require |dt0| < 1 % of the band's duration eps L/v_i and
    |dV| < 5 % of eps v_i, and first-order convergence from eps = 1e-2 to 3e-4."""
    name, base, ref, rows = convergence
    assert all(np.isfinite(ref["t0"]))
    for r in rows:
        assert np.all(r["t0"] < 0.01 * r["eps"] * SUB_LENGTH / K6_VELOCITY), (r["eps"], r["t0"])
        assert np.all(r["V"] < 0.05 * r["eps"] * K6_VELOCITY), (r["eps"], r["V"])
    assert np.all(rows[-1]["V"] < rows[0]["V"] / 10)


@pytest.mark.slow
def test_default_options_close_to_sharp(solve_jit, ts_sub, sub_rigid, sub_plate):
    """The shipped defaults (smoothing, rtol, atol) stay within 1 % of the peak of the sharp model."""
    for model in (sub_rigid, sub_plate):
        ref = sharp_simulate(case_from_model(model), K6_VELOCITY, ts_sub, rtol=1e-11)
        sol = solve_jit(model, V_K6, ts_sub)
        assert max_rel_error(sol.force, ref["force"]) < 0.01
        np.testing.assert_allclose(np.asarray(sol.contact_time), ref["t0"], rtol=1e-4)


def test_target_motion_obeys_newton(solve_jit, ts_sub, sub_plate):
    """Hard impact, target_load = "full": by Newton's third law the target carries the whole
    reported contact force, m_t y'' + c_t y' + k_t y = P(t) (f = 1), y(0) = y'(0) = 0. Its
    solution is the Duhamel integral y(t) = int_0^t h(t - s) P(s) ds with the damped
    impulse response h(t) = exp(-zeta w t) sin(w_d t) / (m_t w_d); evaluated by the trapezoid
    rule on ts from the reported force, it must reproduce the reported displacement. The
    quadrature errs most at the crush-end jump, by about P_c dt / (2 m_t w) ~ 1e-5 y_max."""
    model = with_options(sub_plate, **TIGHT)
    sol = solve_jit(model, V_K6, ts_sub)
    P, y = np.asarray(sol.force), np.asarray(sol.target_displacement)
    m_t, k_t, c_t = (float(x) for x in (model.target.mass, model.target.stiffness, model.target.damping))
    w = math.sqrt(k_t / m_t)
    zeta = c_t / (2 * math.sqrt(k_t * m_t))
    w_d = w * math.sqrt(1 - zeta**2)

    def h(t):
        return np.exp(-zeta * w * t) * np.sin(w_d * t) / (m_t * w_d)

    y_duhamel = np.array(
        [
            np.trapezoid(h(ts_sub[k] - ts_sub[: k + 1]) * P[: k + 1], ts_sub[: k + 1])
            for k in range(0, ts_sub.size, 40)
        ]
    )
    y_max = np.max(np.abs(y))
    assert y_max > 1e-4  # the plate does move
    jump_error = SUB_BURST_LOAD * (ts_sub[1] - ts_sub[0]) / (2 * m_t * w)
    np.testing.assert_allclose(y[::40], y_duhamel, rtol=0, atol=2 * jump_error)


def test_crush_stays_ended_when_the_target_swings_back(solve_jit):
    """Hard impact on a light spring target: the rear part stops (relative velocity 0) while the
    target still moves forward; the target then swings back into the stopped rear part. The
    sharp model's crush end is final (MODEL.md 6: the end latches), so after its stop and the
    latch's band the force is exactly 0 (compact-support smoothing) and the impulse is the
    sharp one. (Before the latch's clock ran on by itself, the swing restarted the smoothed
    crush at 1.6 % of P_c for 0.5 ms: 2.6 % too much impulse.)"""
    length, mass, burst, v_i = 0.095, 0.07, 1500.0, 25.0
    projectile = dsm_jax.make_projectile(length, [dsm_jax.Segment(0.0, length, mass, burst)], None, [])
    target = dsm_jax.DeformableTarget(mass=0.5, stiffness=2e6, damping=0.0)
    model = dsm_jax.DroneStrikeModel(projectile, target)
    ts = np.linspace(0.0, 2.5e-3, 5001)
    sol = _np(solve_jit(model, jnp.asarray(v_i), ts))
    ref = sharp_simulate(case_from_model(model), v_i, ts, rtol=1e-10)
    t_end = ref["t_crush_end"]
    assert np.any(ref["w"][ts > t_end] < 0)  # the target does swing back
    # The latch closes eps T (T = L / v_i) after its clock starts, which the velocity band of
    # the stop delays by up to as much again (measured: 1.04 eps T after the sharp stop).
    after = ts > t_end + 2 * float(model.smoothing) * length / v_i
    assert np.all(sol["force"][after] == 0.0)
    dt = ts[1] - ts[0]
    assert np.trapezoid(sol["force"], ts) == pytest.approx(np.trapezoid(ref["force"], ts), abs=burst * dt)


# --- x_plas and unreached components --------------------------------------------------------


def test_plastic_offset_moves_second_contact_earlier(solve_jit, ts_sub, sub_rigid):
    """x_plas applies to the stacking motor only: t0_1 is unchanged, t0_2 moves earlier by
    about x_plas / V_2 (the rear part barely slows over 8 mm); both runs match the sharp t0."""
    with_offset = with_options(sub_rigid, **TIGHT)
    without = set_leaf(with_offset, lambda m: m.x_plas, 0.0)
    a = solve_jit(with_offset, V_K6, ts_sub)
    b = solve_jit(without, V_K6, ts_sub)
    t_a, t_b = np.asarray(a.contact_time), np.asarray(b.contact_time)
    assert t_a[0] == pytest.approx(t_b[0], rel=1e-9)
    shift = t_b[1] - t_a[1]
    assert shift == pytest.approx(X_PLAS / float(a.contact_velocity[1]), rel=0.02)
    for model, t0 in ((with_offset, t_a), (without, t_b)):
        ref = sharp_simulate(case_from_model(model), K6_VELOCITY, ts_sub, rtol=1e-11)
        np.testing.assert_allclose(t0, ref["t0"], rtol=0, atol=1e-8)


def test_unreached_component_gives_no_pulse(solve_jit, sub_rigid):
    """At 20 m/s the rear part stops at s ~ 43 mm, before motor 2's threshold 66 - 8 = 58 mm:
    motor 2 is never reached (NaN t0, no pulse), the force after the crush end and motor 1's
    pulse is exactly 0, and the curve matches the sharp model."""
    ts = np.linspace(0.0, 5e-3, 3201)
    model = with_options(sub_rigid, **TIGHT)
    v = 20.0
    sol = solve_jit(model, jnp.asarray(v), ts)
    ref = sharp_simulate(case_from_model(model), v, ts, rtol=1e-11)
    assert np.isnan(ref["t0"][1]) and np.isfinite(ref["t_crush_end"])
    assert ref["s"][-1] < 0.058 - 0.01
    np.testing.assert_array_equal(np.asarray(sol.reached), [True, False])
    assert np.isnan(float(sol.contact_time[1])) and np.isnan(float(sol.contact_velocity[1]))
    late = ts > max(ref["t_crush_end"], ref["t0"][0] + MOTOR_DURATION) * 1.01
    amplitude = float(sol.contact_velocity[0]) * math.sqrt(MOTOR_STIFFNESS * MOTOR_MASS)
    assert np.all(np.abs(np.asarray(sol.force)[late]) <= 1e-15 * amplitude)  # sin(pi) in floats
    assert max_rel_error(sol.force, ref["force"]) < 0.01
    assert float(sol.contact_time[0]) == pytest.approx(ref["t0"][0], abs=1e-8)


# --- the example input against the published K6 timeline (MODEL.md section 7) --------------

EXAMPLE = Path(__file__).parents[1] / "examples" / "substitute_k6.toml"


@pytest.fixture(scope="module")
def k6_example(solve_jit, ts_sub):
    scenario = dsm_jax.load_config(EXAMPLE)
    assert scenario.velocity == pytest.approx(K6_VELOCITY)
    return scenario, solve_jit(scenario.model, jnp.asarray(scenario.velocity), ts_sub)


def test_example_k6_published_values(k6_example):
    """Test K6 (107.4 m/s, rigid): first motor contact about 0.2 ms, impact over by 1.4 ms,
    v_ls = 82.5 m/s, motor restitution 0.18."""
    scenario, sol = k6_example
    assert float(sol.contact_time[0]) == pytest.approx(0.2e-3, rel=0.1)
    assert float(sol.crush_end_time) <= 1.4e-3
    assert float(scenario.model.projectile.lower_limit_velocity) == pytest.approx(82.5, abs=0.05)
    np.testing.assert_allclose(np.asarray(sol.restitution), 0.18, atol=0.005)
