"""The elastic-plastic contact law and geometric stacking (MODEL.md 9) against closed forms,
the independent sharp reference (dsm_reference.sharp), conservation and finite differences."""

import warnings

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import dsm_jax
from dsm_jax._physics import contact
from dsm_reference.sharp import elastic_plastic_pulse, half_sine_equivalent, sharp_simulate
from tests.helpers import (
    MOTOR_1,
    MOTOR_2,
    MOTOR_MASS,
    SUB_BURST_LOAD,
    SUB_LENGTH,
    SUB_SHELL_MASS,
    case_from_model,
    plate_target,
)

#: A motor law in the range the virtual tests calibrate to (k_el, F_y, k_p).
LAW = dict(stiffness=1.0e8, yield_force=5.0e3, hardening=1.2e7)


def ep_motor(name, window, stacks_on=None, **changes):
    values = dict(name=name, start=window[0], end=window[1], mass=MOTOR_MASS, contact="elastic-plastic")
    values.update(LAW, stacks_on=stacks_on)
    values.update(changes)
    return dsm_jax.Component(**values)


def single_motor(target=None, **changes):
    """One motor at the nose and nothing else: the force is its contact force alone."""
    proj = dsm_jax.make_projectile(0.024, components=[ep_motor("motor", (0.0, 0.024), **changes)])
    return dsm_jax.DroneStrikeModel(proj, target or dsm_jax.RigidTarget(), rtol=1e-9)


def ep_substitute(target=None, stacking="geometric", **model_kwargs):
    proj = dsm_jax.make_projectile(
        SUB_LENGTH,
        segments=[dsm_jax.Segment(0.0, SUB_LENGTH, SUB_SHELL_MASS, SUB_BURST_LOAD)],
        components=[ep_motor("motor 1", MOTOR_1), ep_motor("motor 2", MOTOR_2, stacks_on="motor 1")],
    )
    return dsm_jax.DroneStrikeModel(proj, target or dsm_jax.RigidTarget(), stacking=stacking, **model_kwargs)


TS_MOTOR = np.linspace(0.0, 0.3e-3, 3001)
TS_SUB = np.linspace(0.0, 1.6e-3, 3201)


def peak_error(force, reference):
    force, reference = np.asarray(force), np.asarray(reference)
    return float(np.max(np.abs(force - reference)) / np.max(np.abs(reference)))


# --- closed forms ----------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("smoothing", [1e-3, 0.0])
def test_single_motor_is_the_closed_form_pulse(solve_jit, smoothing):
    model = eqx.tree_at(lambda m: m.smoothing, single_motor(), jnp.asarray(smoothing))
    sol = solve_jit(model, jnp.asarray(100.0), TS_MOTOR)
    k, f_y, k_p = LAW["stiffness"], LAW["yield_force"], LAW["hardening"]
    ref = elastic_plastic_pulse(TS_MOTOR, 100.0, MOTOR_MASS, k, f_y, k_p)
    assert peak_error(sol.force, ref) < 1e-4
    # The library's own closed form (used for pulse lengths) agrees with the reference's.
    assert peak_error(contact.pulse(TS_MOTOR, 100.0, MOTOR_MASS, k, f_y, k_p, k), ref) < 1e-10


@pytest.mark.slow
def test_no_yield_is_the_elastic_half_sine(solve_jit):
    """F_y >= V sqrt(k_el m): the elastic half-sine of the paper with t_f = pi sqrt(m / k_el)."""
    k = LAW["stiffness"]
    model = single_motor(yield_force=1e6)
    sol = solve_jit(model, jnp.asarray(80.0), TS_MOTOR)
    t_f = np.pi * np.sqrt(MOTOR_MASS / k)
    sine = np.where(TS_MOTOR <= t_f, 80.0 * np.sqrt(k * MOTOR_MASS) * np.sin(np.pi * TS_MOTOR / t_f), 0.0)
    assert peak_error(sol.force, sine) < 1e-4
    assert float(sol.restitution[0]) == pytest.approx(1.0, abs=1e-4)
    assert float(sol.flattening[0]) == pytest.approx(0.0, abs=1e-9)


def test_paper_half_sine_is_the_elastic_law_of_an_equivalent_contact():
    """(k_e, t_f) with mass m is the elastic half-sine of m* = t_f sqrt(k_e m)/pi, k* = pi sqrt(k_e m)/t_f."""
    k_e, t_f, m, V = 12701.2e3, 0.107e-3, MOTOR_MASS, 107.4
    m_star, k_star = half_sine_equivalent(k_e, t_f, m)
    assert m_star == pytest.approx(t_f * np.sqrt(k_e * m) / np.pi, rel=1e-12)
    tau = np.linspace(0.0, 1.2 * t_f, 601)
    paper = np.where(tau <= t_f, V * np.sqrt(k_e * m) * np.sin(np.pi * tau / t_f), 0.0)
    law = contact.pulse(tau, V, m_star, k_star, 1e9, 0.0, k_star)
    assert peak_error(law, paper) < 1e-12


def test_model_with_the_equivalent_contact_equals_the_half_sine_model(solve_jit):
    k_e, t_f = 12701.2e3, 0.107e-3
    m_star, k_star = half_sine_equivalent(k_e, t_f, MOTOR_MASS)
    half = dsm_jax.make_projectile(
        0.024,
        components=[dsm_jax.Component("motor", 0.0, 0.024, MOTOR_MASS, k_e, contact_duration=t_f)],
    )
    paper = solve_jit(
        dsm_jax.DroneStrikeModel(half, dsm_jax.RigidTarget(), rtol=1e-9), jnp.asarray(100.0), TS_MOTOR
    )
    law = single_motor(mass=m_star, stiffness=k_star, yield_force=1e9, hardening=0.0)
    sol = solve_jit(law, jnp.asarray(100.0), TS_MOTOR)
    assert peak_error(sol.force, paper.force) < 1e-4


@pytest.mark.slow
@pytest.mark.parametrize(
    "changes", [{}, {"unloading_stiffness": 4.0e8}, {"hardening": 0.0, "yield_force": 3.0e4}]
)
def test_impulse_restitution_and_flattening(solve_jit, changes):
    """Impulse m V (1 + e); e = F_m / (V sqrt(k_u m)); flattening p_max - F_m / k_u."""
    V = 100.0
    sol = solve_jit(single_motor(**changes), jnp.asarray(V), TS_MOTOR)
    law = {**LAW, **changes}
    k, f_y, k_p = law["stiffness"], law["yield_force"], law["hardening"]
    k_u = law.get("unloading_stiffness", k)
    v1 = np.sqrt(V**2 - f_y**2 / (k * MOTOR_MASS))
    if k_p > 0:
        f_m = np.sqrt(f_y**2 + k_p * MOTOR_MASS * v1**2)
        p_max = f_y / k + (f_m - f_y) / k_p
    else:
        f_m = f_y
        p_max = f_y / k + MOTOR_MASS * v1**2 / (2 * f_y)
    e = f_m / (V * np.sqrt(k_u * MOTOR_MASS))
    assert float(sol.restitution[0]) == pytest.approx(e, rel=1e-4)
    impulse = float(np.trapezoid(np.asarray(sol.force), TS_MOTOR))
    assert impulse == pytest.approx(MOTOR_MASS * V * (1 + e), rel=1e-3)
    assert float(sol.flattening[0]) == pytest.approx(p_max - f_m / k_u, rel=1e-4)
    assert float(sol.component_peak[0]) == pytest.approx(f_m, rel=1e-3)


def test_hardening_exponent_against_the_sharp_reference(solve_jit):
    model = single_motor(hardening_exponent=1.35, hardening=2.0e6)
    sol = solve_jit(model, jnp.asarray(100.0), TS_MOTOR)
    ref = sharp_simulate(case_from_model(model), 100.0, TS_MOTOR)
    assert peak_error(sol.force, ref["force"]) < 1e-3
    assert float(sol.flattening[0]) == pytest.approx(ref["flattening"][0], rel=1e-3)


# --- the substitute structure: sharp reference, convergence, momentum ---------------------------


@pytest.fixture(scope="module")
def sharp_geometric():
    model = ep_substitute(smoothing=0.0)
    return sharp_simulate(case_from_model(model), 100.0, TS_SUB)


@pytest.mark.slow
def test_geometric_stacking_matches_the_sharp_reference(solve_jit, sharp_geometric):
    sol = solve_jit(ep_substitute(), jnp.asarray(100.0), TS_SUB)
    ref = sharp_geometric
    assert peak_error(sol.force, ref["force"]) < 0.01
    np.testing.assert_allclose(np.asarray(sol.contact_time), ref["t0"], atol=1e-6)
    np.testing.assert_allclose(np.asarray(sol.contact_velocity), ref["V"], rtol=1e-3)
    np.testing.assert_allclose(np.asarray(sol.component_peak), ref["peak_force"], rtol=0.01)
    np.testing.assert_allclose(np.asarray(sol.flattening), ref["flattening"], rtol=0.01)
    np.testing.assert_allclose(np.asarray(sol.restitution), ref["restitution"], rtol=0.01)


@pytest.mark.slow
def test_converges_to_the_sharp_model_as_smoothing_shrinks(solve_jit, sharp_geometric):
    errors = []
    for smoothing in (1e-2, 1e-3, 0.0):
        model = eqx.tree_at(lambda m: m.smoothing, ep_substitute(rtol=1e-8), jnp.asarray(smoothing))
        sol = solve_jit(model, jnp.asarray(100.0), TS_SUB)
        errors.append(peak_error(sol.force, sharp_geometric["force"]))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 2e-3


@pytest.mark.slow
def test_hard_impact_matches_the_sharp_reference(solve_jit):
    model = ep_substitute(target=plate_target())
    ts = np.linspace(0.0, 2.5e-3, 2501)
    sol = solve_jit(model, jnp.asarray(104.2), ts)
    ref = sharp_simulate(
        case_from_model(eqx.tree_at(lambda m: m.smoothing, model, jnp.asarray(0.0))), 104.2, ts
    )
    assert peak_error(sol.force, ref["force"]) < 0.01
    np.testing.assert_allclose(np.asarray(sol.target_displacement), ref["y"], atol=0.01 * np.max(ref["y"]))


@pytest.mark.slow
def test_offset_stacking_with_elastic_plastic_motors(solve_jit):
    """With stacking = 'offset' motor 2 hits the target x_plas early, as in the paper."""
    model = ep_substitute(stacking="offset", x_plas=0.012)
    sol = solve_jit(model, jnp.asarray(100.0), TS_SUB)
    ref = sharp_simulate(
        case_from_model(eqx.tree_at(lambda m: m.smoothing, model, jnp.asarray(0.0))), 100.0, TS_SUB
    )
    assert peak_error(sol.force, ref["force"]) < 0.01
    np.testing.assert_allclose(np.asarray(sol.contact_time), ref["t0"], atol=1e-6)


def test_stacked_pair_conserves_momentum():
    """In contact the pair's momentum changes by the wall force only (F_ji cancels), soft and hard."""
    for target in (dsm_jax.RigidTarget(), plate_target()):
        model = ep_substitute(target=target)
        v_i = jnp.asarray(100.0)
        state = model.initial_state(v_i)
        k, b = (5 if model.hard else 3), model.n_bodies
        # Both bodies in contact, motor 2 loading motor 1: overlaps 2 mm and 1 mm, crushed length 80 mm.
        state = (
            state.at[0]
            .set(0.08)
            .at[k : k + b]
            .set(jnp.array([2e-3, 1e-3]))
            .at[k + b : k + 2 * b]
            .set(jnp.array([20.0, 40.0]))
        )
        rates = model.rates(state, v_i)
        p, d = state[k : k + b], state[k + 2 * b : k + 3 * b]
        forces = model.body_forces(p, d)
        assert float(forces[1]) > 0
        frame = 0.0
        if model.hard:
            frame = float(model.target.normal_factor() * rates[3])
        momentum = MOTOR_MASS * (rates[k + b] + frame) + MOTOR_MASS * (rates[k + b + 1] + frame)
        assert float(momentum) == pytest.approx(-float(forces[0]), rel=1e-10)


@pytest.mark.slow
def test_a_body_touching_the_other_from_the_start_has_no_restitution():
    """Motor 2 starts where motor 1 ends: the two ride together and motor 2 never strikes
    motor 1, so its restitution (separation over approach velocity) is undefined: NaN with a
    note, and neither the NaN nor the pair counts as an impact still going on."""
    proj = dsm_jax.make_projectile(
        SUB_LENGTH,
        segments=[dsm_jax.Segment(0.0, SUB_LENGTH, SUB_SHELL_MASS, SUB_BURST_LOAD)],
        components=[
            ep_motor("motor 1", MOTOR_1),
            ep_motor("motor 2", (MOTOR_1[1], 0.069), stacks_on="motor 1"),
        ],
    )
    model = dsm_jax.DroneStrikeModel(proj, dsm_jax.RigidTarget(), stacking="geometric")
    with warnings.catch_warnings():
        warnings.simplefilter("error", dsm_jax.DurationWarning)
        p = dsm_jax.simulate(dsm_jax.Scenario(model=model, velocity=100.0), ts=np.linspace(0.0, 3e-3, 3001))
    e, touching = p.restitution, p.diagnostics()[0]["components"]
    assert np.isfinite(e[0]) and 0.0 < e[0] < 1.0 and np.isnan(e[1])
    assert not np.any(p.in_contact)
    assert touching[0]["note"] == "" and "without approach" in touching[1]["note"]
    # the same pair with a gap: motor 2 strikes motor 1 and rebounds from it
    gap = proj.components.start.at[1].add(5e-3)
    spaced = eqx.tree_at(lambda m: m.projectile.components.start, model, gap)
    q = dsm_jax.simulate(dsm_jax.Scenario(model=spaced, velocity=100.0), ts=np.linspace(0.0, 3e-3, 3001))
    assert np.all(np.isfinite(q.restitution)) and np.all((q.restitution > 0) & (q.restitution < 1))


# --- gradients against central differences -----------------------------------------------------

INPUTS = [
    "stiffness",
    "yield_force",
    "hardening",
    "unloading_stiffness",
    "hardening_exponent",
    "stack_hardening",
]


def _outputs(model, names, x, velocity, ts):
    from dsm_jax._analysis import inputs as named

    resolved = [named.resolve(n, model) for n in names]
    m, v = named.apply(model, velocity, resolved, x)
    sol = dsm_jax.solve(m, v, ts)
    # A failed solve (max_steps at these tolerances) would compare garbage: make it NaN.
    ok = diffrax.is_successful(sol.result)
    if model.hard:
        # Against a moving target the end velocities (restitution) depend on its phase.
        out = [sol.flattening[0], sol.flattening[1], sol.contact_time[1], sol.target_displacement[-1]]
    else:
        out = [sol.flattening[0], sol.flattening[1], sol.contact_time[1], sol.restitution[0]]
    return jnp.where(ok, jnp.stack(out), jnp.nan)


@pytest.mark.slow
@pytest.mark.parametrize("hard", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_gradients_of_the_new_inputs_match_central_differences(hard):
    target = plate_target() if hard else None
    model = ep_substitute(target=target, rtol=1e-10, atol=1e-13, max_steps=16384)
    model = eqx.tree_at(lambda m: m.stack_hardening, model, jnp.asarray(1.3))
    ts = np.linspace(0.0, 1.6e-3 if not hard else 2.5e-3, 4001)
    from dsm_jax._analysis import inputs as named

    x0 = np.asarray([named.nominal(model, 100.0, named.resolve(n, model)) for n in INPUTS])
    x0[INPUTS.index("hardening_exponent")] = 1.2
    f = jax.jit(lambda x: _outputs(model, INPUTS, x, jnp.asarray(100.0), ts))
    jac = np.asarray(jax.jacrev(f)(jnp.asarray(x0)))
    for j in range(len(INPUTS)):
        h = 1e-4 * x0[j]
        up, down = x0.copy(), x0.copy()
        up[j] += h
        down[j] -= h
        fd = (np.asarray(f(jnp.asarray(up))) - np.asarray(f(jnp.asarray(down)))) / (2 * h)
        scale = np.abs(np.asarray(f(jnp.asarray(x0)))) / abs(x0[j])
        ok = np.abs(jac[:, j] - fd) <= 2e-3 * np.abs(fd) + 1e-3 * scale
        assert np.all(ok), f"{INPUTS[j]}: AD {jac[:, j]} against central differences {fd}"


# --- bad inputs -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"yield_force": None}, "yield_force: missing"),
        (
            {"contact_duration": 1e-4},
            "contact_duration = 0.0001 s: not used with contact = 'elastic-plastic'",
        ),
        ({"hardening": -1.0}, "hardening = -1: must be >= 0"),
        ({"hardening_exponent": 20.0}, "hardening_exponent = 20: must lie in [0.1, 10]"),
        ({"contact": "plastic"}, "contact = 'plastic': must be one of"),
        ({"yield_force": 0.0}, "yield_force = 0: must be > 0"),
    ],
)
def test_bad_contact_law_inputs(changes, message):
    with pytest.raises(dsm_jax.ConfigError, match=message.replace("[", r"\[").replace("(", r"\(")):
        dsm_jax.make_projectile(0.024, components=[ep_motor("motor", (0.0, 0.024), **changes)])


def test_half_sine_refuses_plastic_keys():
    with pytest.raises(dsm_jax.ConfigError, match="yield_force: only an elastic-plastic component"):
        dsm_jax.make_projectile(
            0.024,
            components=[
                dsm_jax.Component("m", 0.0, 0.024, MOTOR_MASS, 1e7, contact_duration=1e-4, yield_force=5e3)
            ],
        )


def test_geometric_stacking_refusals():
    with pytest.raises(dsm_jax.ConfigError, match="model.x_plas = 0.008: is not used with model.stacking"):
        ep_substitute(x_plas=0.008)
    with pytest.raises(dsm_jax.ConfigError, match="model.stacking = 'nested': must be one of"):
        ep_substitute(stacking="nested")
    half = dsm_jax.make_projectile(
        SUB_LENGTH,
        components=[
            dsm_jax.Component("motor 1", *MOTOR_1, MOTOR_MASS, 1e7, contact_duration=1e-4),
            ep_motor("motor 2", MOTOR_2, stacks_on="motor 1"),
        ],
    )
    with pytest.raises(dsm_jax.ConfigError, match="needs both elastic-plastic"):
        dsm_jax.DroneStrikeModel(half, dsm_jax.RigidTarget(), stacking="geometric")


MOTOR_TOML = """
[impact]
velocity = "100 m/s"
[projectile]
length = "24 mm"
[[projectile.component]]
name = "motor"
start = "0 mm"
end = "24 mm"
mass = "42.3 g"
contact = "elastic-plastic"
stiffness = "100000 kN/m"
yield_force = "5 kN"
hardening = "12000 kN/m"
{extra}
"""


def test_config_file_with_the_contact_law(tmp_path, solve_jit):
    path = tmp_path / "motor.toml"
    path.write_text(MOTOR_TOML.format(extra='unloading_stiffness = "400000 kN/m"'))
    scenario = dsm_jax.load_config(path)
    comp = scenario.model.projectile.components
    assert comp.contact == ("elastic-plastic",)
    assert float(comp.unloading_stiffness[0]) == pytest.approx(4e8)
    assert float(comp.yield_force[0]) == pytest.approx(5e3)


def test_cli_names_the_key_of_a_bad_contact_law(tmp_path, capsys):
    from dsm_jax._cli.main import main

    path = tmp_path / "motor.toml"
    path.write_text(MOTOR_TOML.format(extra='contact_duration = "0.1 ms"'))
    assert main(["predict", str(path)]) == 2
    err = capsys.readouterr().err
    assert "projectile.component[0] ('motor').contact_duration" in err
    assert "not used with contact = 'elastic-plastic'" in err


def test_calibration_takes_the_new_parameters_by_name():
    from dsm_jax._io.calibration_study import PARAMETERS

    for name in ("stiffness", "yield_force", "hardening", "stack_hardening", "unloading_stiffness"):
        assert name in PARAMETERS
    model = ep_substitute()
    from dsm_jax._analysis import inputs as named

    inp = named.resolve("yield_force[motor 2]", model)
    changed, _ = named.apply(model, 100.0, [inp], [7e3])
    assert np.asarray(changed.projectile.components.yield_force).tolist() == [5e3, 7e3]
    with pytest.raises(dsm_jax.ConfigError, match="t_f belongs to the 'half-sine' law"):
        named.resolve("t_f[motor 1]", model)
