"""The sharp reference's elastic-plastic contact laws and geometric stacking (MODEL.md 9).

Checked against closed forms and balances derived here, never against earlier outputs:
the closed-form pulse of 9.1, the elastic half-sine, the paper's (k_e, t_f) pulse as an
elastic law with (m*, k*), the impulse m V (1 + e), the energy balance of the loading, an
independent dense solve of m p'' = -F(p) for n != 1, two-body reduced-mass pulses on a free
target, the momentum balance and contact geometry of a stacked pair, and the heavy-target
limit of a hard impact. Half-sine cases must be untouched by the extension.
"""

import copy
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp, trapezoid

from dsm_reference.sharp import (
    elastic_plastic_duration,
    elastic_plastic_flattening,
    elastic_plastic_peak,
    elastic_plastic_pulse,
    elastic_plastic_restitution,
    half_sine_equivalent,
    sharp_simulate,
)

M, K_EL, F_Y, K_P, K_U = 0.0423, 12.7e6, 2.0e4, 2.0e6, 3.0e7  # kg, N/m, N, N/m, N/m
V_I = 100.0  # m/s


def _case(components, target=None, **extra):
    """A plain projectile: 0.12 m shell, 10.7 g, burst load 600 N, normal impact."""
    case = dict(
        length=0.12,
        segments=[(0.0, 0.12, 0.0107, 600.0)],
        components=components,
        target=target or dict(type="rigid"),
        gamma=math.pi / 2,
        xi=0.0,
        relative_velocity="variable",
        target_load="full",
    )
    case.update(extra)
    return case


def _ep(start=0.0, mass=M, k_el=K_EL, F_y=F_Y, k_p=K_P, k_u=K_U, **extra):
    comp = dict(
        start=start,
        plastic_offset=0.0,
        mass=mass,
        stiffness=k_el,
        contact="elastic-plastic",
        yield_force=F_y,
        hardening=k_p,
        unloading_stiffness=k_u,
    )
    comp.update(extra)
    return comp


def _rel(a, b):
    """max |a - b| / max |b|."""
    return float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))


# --- one component on a rigid target: MODEL.md 9.1 ---------------------------------------------

LAWS = {
    "hardening": dict(k_p=K_P, k_u=K_U),
    "perfectly_plastic": dict(k_p=0.0, k_u=K_U),
    "unloading_default": dict(k_p=K_P, k_u=None),
    "soft_unloading": dict(k_p=5.0e5, k_u=2.0e7),
}


@pytest.mark.parametrize("name", LAWS)
def test_single_component_matches_closed_form(name):
    """Component at s = 0 (t0 = 0, V = v_i): the integrated wall force is 9.1's closed form."""
    k_p, k_u = LAWS[name]["k_p"], LAWS[name]["k_u"]
    comp = _ep(k_p=k_p, k_u=k_u) if k_u is not None else _ep(k_p=k_p)
    if k_u is None:
        del comp["unloading_stiffness"]
    k_u_eff = K_EL if k_u is None else k_u
    t_end = elastic_plastic_duration(V_I, M, K_EL, F_Y, k_p, k_u_eff)
    ts = np.linspace(0.0, 1.3 * t_end, 1501)
    out = sharp_simulate(_case([comp]), V_I, ts, rtol=1e-11)
    closed = elastic_plastic_pulse(ts, V_I, M, K_EL, F_Y, k_p, k_u_eff)
    assert out["t0"] == [0.0] and out["V"] == [V_I]
    assert _rel(out["component_force"][0], closed) < 1e-8
    peak = elastic_plastic_peak(V_I, M, K_EL, F_Y, k_p, k_u_eff)
    assert out["peak_force"][0] == pytest.approx(peak, rel=1e-9)
    e = elastic_plastic_restitution(V_I, M, K_EL, F_Y, k_p, k_u_eff)
    assert out["restitution"][0] == pytest.approx(e, rel=1e-8)
    assert out["flattening"][0] == pytest.approx(
        elastic_plastic_flattening(V_I, M, K_EL, F_Y, k_p, k_u_eff), rel=1e-8
    )
    # The wall force is part of the reported force: P = P_c + mu v^2 + F.
    crushing = ~(ts >= out["t_crush_end"])  # nan: still crushing at ts[-1]
    aim = np.where(crushing, 600.0 + 0.0107 / 0.12 * out["v"] ** 2, 0.0)
    assert _rel(out["force"], aim + closed) < 1e-8


def test_closed_form_perfectly_plastic_is_limit_of_hardening():
    """k_p = 0 is the limit k_p -> 0 of the hardening formula (constant-force plastic phase)."""
    ts = np.linspace(0.0, 2e-4, 2001)
    flat = elastic_plastic_pulse(ts, V_I, M, K_EL, F_Y, 0.0, K_U)
    soft = elastic_plastic_pulse(ts, V_I, M, K_EL, F_Y, 1e-3, K_U)
    assert _rel(soft, flat) < 1e-6
    rise_end = np.flatnonzero(flat == F_Y)
    assert rise_end.size > 10  # a real plateau at F_y


def test_no_yield_is_the_elastic_half_sine():
    """F_y >= V sqrt(k_el m), k_u = k_el: V sqrt(k m) sin(pi t / t_f), t_f = pi sqrt(m/k), e = 1."""
    amp = V_I * math.sqrt(K_EL * M)
    t_f = math.pi * math.sqrt(M / K_EL)
    ts = np.linspace(0.0, 1.5 * t_f, 1501)
    half = np.where(ts <= t_f, amp * np.sin(np.pi * ts / t_f), 0.0)
    out = sharp_simulate(_case([_ep(F_y=1.5 * amp, k_u=K_EL)]), V_I, ts, rtol=1e-11)
    assert _rel(out["component_force"][0], half) < 1e-8
    assert _rel(elastic_plastic_pulse(ts, V_I, M, K_EL, 1.5 * amp, K_P, K_EL), half) < 1e-12
    assert out["restitution"][0] == pytest.approx(1.0, rel=1e-8)
    assert abs(out["flattening"][0]) < 1e-9 * V_I * math.sqrt(M / K_EL)
    assert out["peak_force"][0] == pytest.approx(amp, rel=1e-9)


def test_no_yield_unloads_with_k_u():
    """Never yielding, k_u != k_el: quarter period up with k_el, quarter period down with k_u."""
    amp = V_I * math.sqrt(K_EL * M)
    w_el, w_u = math.sqrt(K_EL / M), math.sqrt(K_U / M)
    ts = np.linspace(0.0, 2e-4, 2001)
    t_peak = 0.5 * math.pi / w_el
    expect = np.where(ts < t_peak, amp * np.sin(w_el * ts), amp * np.cos(w_u * (ts - t_peak)))
    expect[ts > t_peak + 0.5 * math.pi / w_u] = 0.0
    out = sharp_simulate(_case([_ep(F_y=2 * amp)]), V_I, ts, rtol=1e-11)
    assert _rel(out["component_force"][0], expect) < 1e-8
    assert out["restitution"][0] == pytest.approx(math.sqrt(K_EL / K_U), rel=1e-8)
    assert out["flattening"][0] == pytest.approx(amp / K_EL - amp / K_U, rel=1e-8)


def test_paper_half_sine_is_elastic_law_with_equivalent_mass():
    """(k_e, t_f, m) half-sine == elastic law with m* = t_f sqrt(k_e m)/pi, k* = pi sqrt(k_e m)/t_f."""
    k_e, t_f = 12701.2e3, 0.107e-3
    m_star, k_star = half_sine_equivalent(k_e, t_f, M)
    assert m_star == pytest.approx(t_f * math.sqrt(k_e * M) / math.pi, rel=1e-15)
    ts = np.linspace(0.0, 2.0 * t_f, 1001)
    paper = dict(start=0.0, plastic_offset=0.0, mass=M, stiffness=k_e, duration=t_f)
    pulse = sharp_simulate(_case([paper]), V_I, ts, rtol=1e-11)
    elastic = _ep(mass=m_star, k_el=k_star, F_y=1e12, k_p=0.0, k_u=k_star)
    law = sharp_simulate(_case([elastic]), V_I, ts, rtol=1e-11)
    assert _rel(law["component_force"][0], pulse["component_force"][0]) < 1e-8
    assert _rel(law["force"], pulse["force"]) < 1e-8
    closed = elastic_plastic_pulse(ts, V_I, m_star, k_star, 1e12, 0.0, k_star)
    assert _rel(closed, pulse["component_force"][0]) < 1e-12
    # Half-sine outputs: peak V sqrt(k_e m), implied e = 2 t_f sqrt(k_e/m)/pi - 1 = 2 m*/m - 1.
    assert pulse["peak_force"][0] == pytest.approx(V_I * math.sqrt(k_e * M), rel=1e-12)
    assert pulse["restitution"][0] == pytest.approx(2 * m_star / M - 1, rel=1e-12)
    assert math.isnan(pulse["flattening"][0])


def test_impulse_is_m_V_one_plus_e():
    """Wall impulse of one component: m V (1 + e), e = F_m / (V sqrt(k_u m)) (MODEL.md 9.1)."""
    t_end = elastic_plastic_duration(V_I, M, K_EL, F_Y, K_P, K_U)
    ts = np.linspace(0.0, 1.05 * t_end, 40001)
    out = sharp_simulate(_case([_ep()]), V_I, ts, rtol=1e-11)
    e = elastic_plastic_restitution(V_I, M, K_EL, F_Y, K_P, K_U)
    impulse = trapezoid(out["component_force"][0], ts)
    assert impulse == pytest.approx(M * V_I * (1 + e), rel=1e-7)
    # The body leaves with -e V, constant after separation (rigid target).
    assert out["component_velocity"][0, -1] == pytest.approx(-e * V_I, rel=1e-8)


def test_flattening_from_energy_balance():
    """n = 1: the loading work F_y p_y/2 + (F_y + F_m)(p_max - p_y)/2 = m V^2/2 gives p_max;
    flattening = p_max - F_m/k_u, and the body leaves the wall where F = 0 at that overlap."""
    t_end = elastic_plastic_duration(V_I, M, K_EL, F_Y, K_P, K_U)
    ts = np.linspace(0.0, 1.2 * t_end, 3001)
    out = sharp_simulate(_case([_ep()]), V_I, ts, rtol=1e-11)
    F_m, p_y = out["peak_force"][0], F_Y / K_EL
    p_max = p_y + (M * V_I**2 - F_Y * p_y) / (F_Y + F_m)
    assert F_m == pytest.approx(F_Y + K_P * (p_max - p_y), rel=1e-9)
    assert out["flattening"][0] == pytest.approx(p_max - F_m / K_U, rel=1e-8)
    overlap = out["component_overlap"][0]
    assert np.nanmax(overlap) == pytest.approx(p_max, rel=1e-6)
    free = out["component_force"][0] == 0.0
    free[0] = False
    first_free = np.flatnonzero(free)[0]
    assert overlap[first_free] < out["flattening"][0] < overlap[first_free - 1]


@pytest.mark.parametrize("n", [0.5, 2.0])
def test_hardening_exponent_against_dense_solve(n):
    """n != 1: an independent solve of m p'' = -F_env(p) (elastic part closed form, plastic part
    DOP853 at rtol 1e-13 up to the peak event), then the elastic k_u quarter period."""
    k_p = 4.0e6
    amp = V_I * math.sqrt(K_EL * M)
    w_el, w_u, p_y = math.sqrt(K_EL / M), math.sqrt(K_U / M), F_Y / K_EL
    tau_1 = math.asin(F_Y / amp) / w_el
    v_1 = math.sqrt(V_I**2 - F_Y**2 / (K_EL * M))

    def plastic_force(p):
        return F_Y + k_p * p_y ** (1 - n) * max(p - p_y, 0.0) ** n

    def peak(t, y):
        return y[1]

    peak.terminal, peak.direction = True, -1
    sol = solve_ivp(
        lambda t, y: [y[1], -plastic_force(y[0]) / M],
        (tau_1, 1.0),
        [p_y, v_1],
        method="DOP853",
        rtol=1e-13,
        atol=[1e-18, 1e-13],
        events=peak,
        dense_output=True,
    )
    tau_2 = sol.t_events[0][0]
    p_max = sol.y_events[0][0][0]
    F_m = plastic_force(p_max)
    t_end = tau_2 + 0.5 * math.pi / w_u
    ts = np.linspace(0.0, 1.2 * t_end, 2001)
    expect = np.zeros_like(ts)
    rise = ts < tau_1
    expect[rise] = amp * np.sin(w_el * ts[rise])
    plastic = (ts >= tau_1) & (ts < tau_2)
    expect[plastic] = [plastic_force(p) for p in sol.sol(ts[plastic])[0]]
    drop = (ts >= tau_2) & (ts <= t_end)
    expect[drop] = F_m * np.cos(w_u * (ts[drop] - tau_2))

    out = sharp_simulate(_case([_ep(k_p=k_p, hardening_exponent=n)]), V_I, ts, rtol=1e-11)
    assert _rel(out["component_force"][0], expect) < 1e-7
    assert out["peak_force"][0] == pytest.approx(F_m, rel=1e-8)
    assert out["flattening"][0] == pytest.approx(p_max - F_m / K_U, rel=1e-7)
    assert out["restitution"][0] == pytest.approx(F_m / (V_I * math.sqrt(K_U * M)), rel=1e-8)


# --- hard impact (deformable target) -----------------------------------------------------------


def _massless_case(components, target, **extra):
    """No fragmenting mass, no burst load: the target feels the components only."""
    case = _case(components, target, **extra)
    case["segments"] = [(0.0, 0.12, 0.0, 0.0)]
    return case


@pytest.mark.parametrize("k_p", [K_P, 0.0])
def test_free_target_gives_reduced_mass_pulse(k_p):
    """Free target m_t (k_t = c_t = 0), one component at s = 0, no AIM terms: the overlap obeys
    mu p'' = -F(p), mu = m m_t/(m + m_t), so the force is 9.1's pulse with m -> mu (checks the
    frame term -m f w' of the relative velocity); the target leaves with m_t w = mu V (1 + e_mu)."""
    m_t = 0.2
    mu = M * m_t / (M + m_t)
    target = dict(type="deformable", mass=m_t, stiffness=0.0, damping=0.0)
    t_end = elastic_plastic_duration(V_I, mu, K_EL, F_Y, k_p, K_U)
    ts = np.linspace(0.0, 1.2 * t_end, 1501)
    out = sharp_simulate(_massless_case([_ep(k_p=k_p)], target), V_I, ts, rtol=1e-11)
    closed = elastic_plastic_pulse(ts, V_I, mu, K_EL, F_Y, k_p, K_U)
    assert _rel(out["component_force"][0], closed) < 1e-8
    assert _rel(out["force"], closed) < 1e-8
    e = elastic_plastic_restitution(V_I, mu, K_EL, F_Y, k_p, K_U)
    assert out["restitution"][0] == pytest.approx(e, rel=1e-8)
    assert m_t * out["w"][-1] == pytest.approx(mu * V_I * (1 + e), rel=1e-8)


def test_aim_only_target_is_not_driven_by_components():
    """target_load = "aim_only" with no AIM terms: the target stays at rest and the component sees a
    rigid wall (mass m, not the reduced mass)."""
    target = dict(type="deformable", mass=0.2, stiffness=0.0, damping=0.0)
    t_end = elastic_plastic_duration(V_I, M, K_EL, F_Y, K_P, K_U)
    ts = np.linspace(0.0, 1.2 * t_end, 1501)
    out = sharp_simulate(_massless_case([_ep()], target, target_load="aim_only"), V_I, ts, rtol=1e-11)
    assert np.all(out["w"] == 0.0)
    assert _rel(out["component_force"][0], elastic_plastic_pulse(ts, V_I, M, K_EL, F_Y, K_P, K_U)) < 1e-8


def _stacked_pair(**extra):
    """Substitute-like structure: motor i at 21 mm (length 20 mm), motor j at 66 mm on i."""
    comps = [_ep(start=0.021, F_y=3.0e4, length=0.02), _ep(start=0.066, F_y=3.0e4, length=0.02, stacks_on=0)]
    comps[1]["plastic_offset"] = 0.008  # ignored by geometric stacking
    return _case(comps, stacking="geometric", **extra)


def test_heavy_stiff_target_reduces_to_rigid():
    """m_t = 1e8 kg, k_t = 1e8 N/m: the hard impact with elastic-plastic and stacked components
    equals the soft one (target motion ~1e-7 m/s)."""
    ts = np.linspace(0.0, 1.5e-3, 1501)
    rigid = sharp_simulate(_stacked_pair(), V_I, ts, rtol=1e-10)
    heavy = _stacked_pair(target=dict(type="deformable", mass=1e8, stiffness=1e8, damping=0.0))
    hard = sharp_simulate(heavy, V_I, ts, rtol=1e-10)
    assert _rel(hard["force"], rigid["force"]) < 1e-6
    for k in range(2):
        assert _rel(hard["component_force"][k], rigid["component_force"][k]) < 1e-6
    np.testing.assert_allclose(hard["t0"], rigid["t0"], rtol=1e-8)
    np.testing.assert_allclose(hard["V"], rigid["V"], rtol=1e-8)


def test_hard_impact_target_momentum():
    """k_t = c_t = 0, full target load: m_t w(T) = integral of the reported force, with a half-sine
    component, an elastic-plastic one and the AIM terms all driving the target."""
    comps = [
        _ep(start=0.021),
        dict(start=0.066, plastic_offset=0.008, mass=M, stiffness=12701.2e3, duration=0.107e-3),
    ]
    target = dict(type="deformable", mass=0.5, stiffness=0.0, damping=0.0)
    ts = np.linspace(0.0, 2e-3, 40001)
    out = sharp_simulate(_case(comps, target), V_I, ts, rtol=1e-10)
    assert 0.5 * out["w"][-1] == pytest.approx(trapezoid(out["force"], ts), rel=2e-6)
    assert out["peak_force"][0] > 0 and out["peak_force"][1] > 0


# --- geometric stacking: MODEL.md 9.2 ----------------------------------------------------------


def test_stacked_pair_momentum_balance():
    """Only F_iw acts on the pair from outside after j's contact (in a soft impact the bodies do not
    act on the rear part): integral of F_iw = m_i (V_i - r_i(T)) + m_j (V_j - r_j(T))."""
    ts = np.linspace(0.0, 1.6e-3, 64001)
    out = sharp_simulate(_stacked_pair(), V_I, ts, rtol=1e-10)
    V, r = out["V"], out["component_velocity"][:, -1]
    wall = trapezoid(out["component_force"][0], ts)
    assert wall == pytest.approx(M * (V[0] - r[0]) + M * (V[1] - r[1]), rel=1e-7)
    assert out["t0"][1] > out["t0"][0] > 0
    assert np.all(np.isfinite(out["restitution"]))
    # The wall sees F_iw only: P = P_c + mu v^2 + F_iw (F_ji is internal to the pair).
    crushing = ~(ts >= out["t_crush_end"])
    aim = np.where(crushing, 600.0 + 0.0107 / 0.12 * out["v"] ** 2, 0.0)
    np.testing.assert_allclose(out["force"], aim + out["component_force"][0], rtol=1e-12, atol=1e-9)


def test_stacked_contact_geometry():
    """t0_j solves a_j - s(t) = l_i - p_i(t) (no x_plas), V_j = v(t0_j); checked on the outputs
    s(t), p_i(t) of a fine grid, and at t0_j itself."""
    ts = np.linspace(0.0, 1.0e-3, 20001)
    case = _stacked_pair()
    out = sharp_simulate(case, V_I, ts, rtol=1e-10)
    t0_j = out["t0"][1]
    gap = 0.066 - out["s"] - (0.02 - out["component_overlap"][0])
    k = np.flatnonzero((gap[:-1] > 0) & (gap[1:] <= 0))[0]
    t_cross = ts[k] - gap[k] * (ts[k + 1] - ts[k]) / (gap[k + 1] - gap[k])
    assert t_cross == pytest.approx(t0_j, abs=1e-10)
    ts2 = np.sort(np.append(ts, t0_j))
    at = np.searchsorted(ts2, t0_j)
    out2 = sharp_simulate(case, V_I, ts2, rtol=1e-10)
    assert out2["t0"] == out["t0"]
    s, p_i = out2["s"][at], out2["component_overlap"][0, at]
    assert abs(0.066 - s - (0.02 - p_i)) < 1e-12
    assert out2["v"][at] == pytest.approx(out["V"][1], rel=1e-12)
    assert out2["component_overlap"][1, at] == 0.0
    # Later than the bare geometry says (i is flattened), and no x_plas used.
    assert s > 0.066 - 0.02
    # Before its contact j rides with the rear part: no body state, no force.
    before = ts < t0_j
    assert np.all(np.isnan(out["component_overlap"][1, before]))
    assert np.all(np.isnan(out["component_velocity"][1, before]))
    assert np.all(out["component_force"][1, before] == 0.0)


def test_stacked_series_law():
    """F_ji is j's law in series with itself: k_el/2, F_y, stack_hardening * k_p/2, k_u/2.
    Peak from the largest q on a fine grid, flattening q_max - F_peak/(k_u/2)."""
    ts = np.linspace(0.0, 1.2e-3, 48001)
    h = 0.5
    out = sharp_simulate(_stacked_pair(stack_hardening=h), V_I, ts, rtol=1e-10)
    q = out["component_overlap"][1]
    q_max = np.nanmax(q)
    q_y = 3.0e4 / (K_EL / 2)
    assert q_max > q_y
    peak = 3.0e4 + h * K_P / 2 * (q_max - q_y)
    assert out["peak_force"][1] == pytest.approx(peak, rel=1e-7)
    assert np.max(out["component_force"][1]) == pytest.approx(peak, rel=1e-7)
    assert out["flattening"][1] == pytest.approx(q_max - peak / (K_U / 2), rel=1e-5)
    # Loading stiffness k_el/2 on the virgin elastic part.
    F = out["component_force"][1]
    rising = (q > 0) & (q < 0.5 * q_y) & (np.arange(q.size) < np.nanargmax(q))
    np.testing.assert_allclose(F[rising], K_EL / 2 * q[rising], rtol=1e-9)


def test_stacked_on_never_reached_component():
    """The rear part stops before i: j is never reached either (nan outputs, no force)."""
    ts = np.linspace(0.0, 2e-3, 201)
    out = sharp_simulate(_stacked_pair(), 5.0, ts, rtol=1e-10)
    assert np.isnan(out["t0"]).all() and np.isnan(out["peak_force"]).all()
    assert np.all(out["component_force"] == 0.0)


def test_overlapping_windows_touch_at_contact_of_i():
    """a_j < a_i + l_i: j touches i at t0_i with q = 0 and the same velocity."""
    case = _stacked_pair()
    case["components"][1]["start"] = 0.030
    ts = np.linspace(0.0, 1e-3, 501)
    out = sharp_simulate(case, V_I, ts, rtol=1e-10)
    assert out["t0"][1] == out["t0"][0]
    assert out["V"][1] == out["V"][0]
    assert out["peak_force"][1] > 0


@pytest.mark.parametrize("hard", [False, True])
def test_identical_motors_at_one_station(hard):
    """Two identical motors side by side (equal a): every event of one is a tie with the other;
    both follow the same pulse, on a rigid wall 9.1's closed form with their own t0, V."""
    target = dict(type="deformable", mass=0.3, stiffness=2.5e6, damping=40.0) if hard else None
    ts = np.linspace(0.0, 8e-4, 1601)
    out = sharp_simulate(_case([_ep(start=0.021), _ep(start=0.021)], target), V_I, ts, rtol=1e-11)
    assert out["t0"][0] == out["t0"][1] > 0
    np.testing.assert_allclose(out["component_force"][0], out["component_force"][1], rtol=1e-12, atol=1e-9)
    assert np.all(np.isfinite(out["restitution"]))
    if not hard:
        t0, V = out["t0"][0], out["V"][0]
        closed = elastic_plastic_pulse(ts - t0, V, M, K_EL, F_Y, K_P, K_U)
        assert _rel(out["component_force"][0], closed) < 1e-8
        assert out["restitution"][0] == pytest.approx(elastic_plastic_restitution(V, M, K_EL, F_Y, K_P, K_U))


def test_geometric_stacking_rejects_half_sine():
    case = _stacked_pair()
    case["components"][0] = dict(start=0.021, plastic_offset=0.0, mass=M, stiffness=1e7, duration=1e-4)
    with pytest.raises(ValueError, match="elastic-plastic"):
        sharp_simulate(case, V_I, np.linspace(0, 1e-3, 11))


def test_offset_stacking_ignores_stacks_on():
    """stacking = "offset" (default): stacks_on plays no role, plastic_offset does."""
    ts = np.linspace(0.0, 1.5e-3, 301)
    case = _stacked_pair()
    del case["stacking"]
    bare = copy.deepcopy(case)
    del bare["components"][1]["stacks_on"]
    a, b = sharp_simulate(case, V_I, ts), sharp_simulate(bare, V_I, ts)
    np.testing.assert_array_equal(a["force"], b["force"])
    assert a["t0"][1] > 0


# --- the half-sine model is untouched ----------------------------------------------------------


@pytest.mark.parametrize("hard", [False, True])
def test_explicit_half_sine_identical(hard):
    comps = [
        dict(start=0.021, plastic_offset=0.0, mass=M, stiffness=12701.2e3, duration=0.107e-3),
        dict(start=0.066, plastic_offset=0.008, mass=M, stiffness=12701.2e3, duration=0.107e-3),
    ]
    target = dict(type="deformable", mass=0.197, stiffness=2.487e6, damping=40.0) if hard else None
    case = _case(comps, target)
    explicit = copy.deepcopy(case)
    for c in explicit["components"]:
        c["contact"] = "half-sine"
    ts = np.linspace(0.0, 1.5e-3, 1501)
    a, b = sharp_simulate(case, V_I, ts), sharp_simulate(explicit, V_I, ts)
    for key in a:
        np.testing.assert_array_equal(np.asarray(a[key]), np.asarray(b[key]), err_msg=key)
    if not hard:
        # Fast path: the half-sine pulses are added afterwards, only (s, v) integrated.
        expect = sum(
            np.where(
                (ts >= t0) & (ts <= t0 + 0.107e-3),
                V * math.sqrt(12701.2e3 * M) * np.sin(np.pi * (ts - t0) / 0.107e-3),
                0.0,
            )
            for t0, V in zip(a["t0"], a["V"], strict=True)
        )
        np.testing.assert_allclose(a["component_force"].sum(axis=0), expect, rtol=0, atol=1e-9)
        assert np.isnan(a["component_overlap"]).all()
