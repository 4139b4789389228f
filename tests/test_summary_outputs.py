"""Summary outputs (peak, its time, impulse, body peaks, crush end) and their derivatives are
those of the physics, not of the output sampling (issue 15).

Each check uses a grid far coarser than the feature it measures, so that a grid maximum or a
trapezoid would miss; the references are closed forms, momentum balances and the sharp model.
"""

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import dsm_jax
from dsm_jax._analysis.sensitivity import ATOL, MAX_STEPS, RTOL
from dsm_jax._solver.solve import still_running
from dsm_reference.sharp import sharp_simulate
from tests.helpers import (
    MOTOR_1,
    MOTOR_DURATION,
    MOTOR_MASS,
    MOTOR_STIFFNESS,
    SUB_BURST_LOAD,
    SUB_LENGTH,
    SUB_SHELL_MASS,
    case_from_model,
    motor,
    substitute_model,
    with_options,
)

MU = SUB_SHELL_MASS / SUB_LENGTH  # kg/m
#: The tolerances of the sensitivity solves (dsm_jax._analysis.sensitivity).
TIGHT = dict(rtol=RTOL, atol=ATOL, max_steps=MAX_STEPS)


def one_motor_constant_velocity(smoothing=1e-3):
    """The substitute shell with motor 1 only, at constant relative velocity: the force is
    `P_c + mu v_i^2 + v_i sqrt(k_e m) sin(pi (t - a / v_i) / t_f)` until the crush ends."""
    proj = dsm_jax.make_projectile(
        SUB_LENGTH,
        segments=[dsm_jax.Segment(0.0, SUB_LENGTH, SUB_SHELL_MASS, SUB_BURST_LOAD)],
        components=[motor("motor 1", MOTOR_1)],
    )
    return dsm_jax.DroneStrikeModel(
        proj, dsm_jax.RigidTarget(), relative_velocity="constant", smoothing=smoothing, rtol=1e-9
    )


def outputs(model, velocity, ts):
    sol = dsm_jax.solve(model, velocity, ts)
    return jnp.stack([sol.peak_force, sol.peak_time, sol.impulse])


@pytest.mark.slow
def test_half_sine_peak_between_samples_is_the_closed_form():
    """21 samples over 0.6 ms (30 us apart, a quarter of the pulse): the peak, its time and the
    impulse and their velocity and stiffness derivatives are the closed forms."""
    v = 100.0
    ts = np.linspace(0.0, 0.6e-3, 21)
    amp = np.sqrt(MOTOR_STIFFNESS * MOTOR_MASS)
    t0 = MOTOR_1[0] / v
    peak = SUB_BURST_LOAD + MU * v**2 + v * amp
    impulse = (SUB_BURST_LOAD + MU * v**2) * ts[-1] + 2.0 * v * amp * MOTOR_DURATION / np.pi

    base = one_motor_constant_velocity()

    def run(velocity, k_factor):
        return outputs(_with_stiffness(base, k_factor), velocity, ts)

    y = np.asarray(jax.jit(run)(v, 1.0))
    dv, dk = (np.asarray(d) for d in jax.jit(jax.jacrev(run, argnums=(0, 1)))(v, 1.0))
    assert y[0] == pytest.approx(peak, rel=1e-9)
    assert y[1] == pytest.approx(t0 + MOTOR_DURATION / 2, abs=1e-11)
    assert y[2] == pytest.approx(impulse, rel=1e-9)
    assert dv[0] == pytest.approx(2 * MU * v + amp, rel=1e-7)
    assert dv[1] == pytest.approx(-MOTOR_1[0] / v**2, rel=1e-6)
    assert dv[2] == pytest.approx(2 * MU * v * ts[-1] + 2 * amp * MOTOR_DURATION / np.pi, rel=1e-7)
    assert dk[0] == pytest.approx(0.5 * v * amp, rel=1e-7)  # dP/d(ln k_e): sqrt(k_e) scaling
    assert dk[1] == pytest.approx(0.0, abs=1e-12)
    assert dk[2] == pytest.approx(v * amp * MOTOR_DURATION / np.pi, rel=1e-7)


@pytest.mark.slow
@pytest.mark.parametrize("smoothing", [1e-3, 0.0])
def test_peak_on_a_burst_load_jump_falls_back_to_the_plateau(smoothing):
    """A burst-load step up at s = 40 mm (constant velocity): the peak is the plateau after the
    jump, `P_c2 + mu v^2`, whatever the samples; no Newton step runs off a flat or a jump."""
    v, s1, p2 = 100.0, 0.040, 3.0 * SUB_BURST_LOAD
    proj = dsm_jax.make_projectile(
        SUB_LENGTH,
        segments=[
            dsm_jax.Segment(0.0, s1, MU * s1, SUB_BURST_LOAD),
            dsm_jax.Segment(s1, SUB_LENGTH, MU * (SUB_LENGTH - s1), p2),
        ],
    )
    model = dsm_jax.DroneStrikeModel(
        proj, dsm_jax.RigidTarget(), relative_velocity="constant", smoothing=smoothing
    )
    ts = np.linspace(0.0, 0.9e-3, 37)
    sol = dsm_jax.solve(model, v, ts)
    assert float(sol.peak_force) == pytest.approx(p2 + MU * v**2, rel=1e-9)
    assert float(sol.peak_time) >= s1 / v - 2e-6


@pytest.mark.slow
def test_elastic_body_peak_and_impulse_between_samples():
    """An elastic body alone (yield force out of reach): a half-sine of peak `V sqrt(k m)` at
    `t_f / 2 = pi sqrt(m / k) / 2` and impulse `2 m V` (restitution 1), on 31 samples over
    0.3 ms (10 us apart, a sixth of the pulse)."""
    k, m, v = 1.0e8, MOTOR_MASS, 80.0
    proj = dsm_jax.make_projectile(
        0.024,
        components=[
            dsm_jax.Component(
                "motor", 0.0, 0.024, m, k, contact="elastic-plastic", yield_force=1e6, hardening=1.2e7
            )
        ],
    )
    model = dsm_jax.DroneStrikeModel(proj, dsm_jax.RigidTarget(), rtol=1e-9)
    ts = np.linspace(0.0, 0.3e-3, 31)

    def run(velocity):
        sol = dsm_jax.solve(model, velocity, ts)
        return jnp.stack([sol.peak_force, sol.component_peak[0], sol.peak_time, sol.impulse])

    y = np.asarray(jax.jit(run)(v))
    dv = np.asarray(jax.jit(jax.jacrev(run))(v))
    amp = np.sqrt(k * m)
    # The smoothed contact switch (width 1e-3 L) adds 2e-6 to the pulse; its end, a kink in
    # the force, lies inside a solver step, where the step's quadrature is second order: the
    # impulse's derivative is within 3e-4.
    assert y[0] == pytest.approx(v * amp, rel=1e-5)
    assert y[1] == pytest.approx(v * amp, rel=1e-5)
    assert y[2] == pytest.approx(0.5 * np.pi * np.sqrt(m / k), rel=1e-6)
    assert y[3] == pytest.approx(2.0 * m * v, rel=1e-5)
    assert dv[0] == pytest.approx(amp, rel=1e-5)
    assert dv[1] == pytest.approx(amp, rel=1e-5)
    assert dv[2] == pytest.approx(0.0, abs=1e-11)
    assert dv[3] == pytest.approx(2.0 * m, rel=1e-3)


@pytest.mark.slow
def test_plate_deflection_between_samples_matches_a_fine_grid():
    """The plate's largest deflection on 41 samples is its maximum on a 40x finer grid."""
    model = substitute_model("deformable")
    coarse = dsm_jax.solve(model, 100.0, np.linspace(0.0, 2.5e-3, 41))
    fine = dsm_jax.solve(model, 100.0, np.linspace(0.0, 2.5e-3, 1601))
    # The fine grid's maximum is below the true one by up to (omega dt)^2 / 8 = 4e-6 of it.
    fine_max = float(np.max(fine.target_displacement))
    assert fine_max * (1 - 1e-9) <= float(coarse.max_deflection) <= fine_max * (1 + 5e-6)


@pytest.mark.slow
def test_crush_end_at_zero_smoothing(ts_sub):
    """At smoothing 0 the rear part stops a solver rounding above v = 0: the crush end is the
    sharp model's (within a sample) and the impact is over, no false 'still going on'."""
    model = substitute_model("rigid", smoothing=0.0)
    sol = dsm_jax.solve(model, 100.0, ts_sub)
    ref = sharp_simulate(case_from_model(model), 100.0, ts_sub)
    dt = ts_sub[1] - ts_sub[0]
    assert abs(float(sol.crush_end_time) - ref["t_crush_end"]) <= dt
    assert not bool(still_running(model, sol))


@pytest.mark.slow
def test_long_simulated_time_solves_within_the_default_step_limit():
    """A 50 mm drone at 200 m/s for 15 ms (300 of its travel times): solved with the default
    max_steps, and its impulse is the momentum it lost (fully crushed: the shell's momentum,
    what the motor lost riding on the rear part, and the motor's pulse)."""
    length, shell, v = 0.05, 0.01, 200.0
    proj = dsm_jax.make_projectile(
        length, segments=[dsm_jax.Segment(0.0, length, shell, 300.0)], components=[motor("m", (0.01, 0.02))]
    )
    model = dsm_jax.DroneStrikeModel(proj, dsm_jax.RigidTarget())
    sol = dsm_jax.solve(model, v, np.linspace(0.0, 15e-3, 3001))
    assert bool(diffrax.is_successful(sol.result)) and int(sol.num_steps) < model.max_steps
    V = float(sol.contact_velocity[0])
    pulse = 2.0 * V * np.sqrt(MOTOR_STIFFNESS * MOTOR_MASS) * MOTOR_DURATION / np.pi
    momentum = shell * v + MOTOR_MASS * (v - V) + pulse
    assert float(sol.impulse) == pytest.approx(momentum, rel=1e-5)


@pytest.mark.slow  # compiles a model of its own (~20 s)
def test_impulse_of_a_drone_used_up_at_speed_is_its_momentum():
    """A random drone of issue 15 (segments and a table, no component, 132 m/s): the rear part
    is used up at speed and the load drops at once while `s` and `v` barely change. Its
    impulse is `M v_i` only if the steps resolve the load `J` integrates (5.1e-3 off when
    they followed the motion alone, 7.5e-5 now)."""
    length = 0.102
    segments = [
        dsm_jax.Segment(0.0, 0.017, 0.289 * 0.017, 2517.0),
        dsm_jax.Segment(0.017, 0.043, 0.949 * 0.026, 320.0),
        dsm_jax.Segment(0.043, length, 2.611 * 0.059, 100.0),
    ]
    table = dsm_jax.Distribution(
        s=[0.0, 0.003, 0.038, 0.087, length],
        mass_per_length=[0.033, 1.231, 0.735, 0.644, 0.643],
        burst_load=[2711.0, 265.0, 478.0, 2999.0, 2144.0],
    )
    proj = dsm_jax.make_projectile(length, segments, table)
    p = dsm_jax.simulate(
        dsm_jax.Scenario(model=dsm_jax.DroneStrikeModel(proj, dsm_jax.RigidTarget()), velocity=131.9)
    )
    assert float(p.crushed_length[-1]) >= length  # used up, not stopped
    assert float(p.impulse) == pytest.approx(float(proj.total_mass) * 131.9, rel=2e-4)


# --- against the sharp reference (slow) ------------------------------------------------------


def _with_stiffness(model, factor):
    comp = model.projectile.components
    return eqx.tree_at(lambda m: m.projectile.components.stiffness, model, comp.stiffness * factor)


def _sharp_peak_impulse(model, v, ts):
    """The sharp model's peak (on a 2,001-point grid across the samples around its grid
    maximum) and impulse (trapezoid on 100,001 points: a jump's error ~ P_c dt / 2)."""
    case = case_from_model(model)
    coarse = sharp_simulate(case, v, ts)["force"]
    i = int(np.argmax(coarse))
    local = np.linspace(ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)], 2001)
    peak = np.max(sharp_simulate(case, v, local)["force"])
    dense = np.linspace(ts[0], ts[-1], 100_001)
    return np.array([peak, np.trapezoid(sharp_simulate(case, v, dense)["force"], dense)])


@pytest.mark.slow
@pytest.mark.parametrize("target, duration", [("rigid", 1.6e-3), ("deformable", 2.5e-3)])
def test_elasticities_match_central_differences_of_the_sharp_model(target, duration):
    """Elasticities of peak force and impulse w.r.t. velocity and k_e (both motors) by AD
    within 1 % of central differences (1e-3 relative steps) of the sharp model."""
    v, h = 100.0, 1e-3
    ts = np.linspace(0.0, duration, 2001)
    base = substitute_model(target)

    def run(velocity, k_factor):
        sol = dsm_jax.solve(_with_stiffness(base, k_factor), velocity, ts)
        return jnp.stack([sol.peak_force, sol.impulse])

    y = np.asarray(jax.jit(run)(v, 1.0))
    dv, dk = (np.asarray(d) for d in jax.jit(jax.jacrev(run, argnums=(0, 1)))(v, 1.0))
    ref = _sharp_peak_impulse(base, v, ts)
    ref_v = (_sharp_peak_impulse(base, v * (1 + h), ts) - _sharp_peak_impulse(base, v * (1 - h), ts)) / (
        2 * h
    )
    k_hi, k_lo = _with_stiffness(base, 1 + h), _with_stiffness(base, 1 - h)
    ref_k = (_sharp_peak_impulse(k_hi, v, ts) - _sharp_peak_impulse(k_lo, v, ts)) / (2 * h)
    np.testing.assert_allclose(dv * v / y, ref_v / ref, rtol=1e-2)
    np.testing.assert_allclose(dk / y, ref_k / ref, rtol=1e-2)


def _sharp_pulse_maxima(model, v, ts, split):
    """The sharp model's largest force before and after the time `split` [s]."""
    force = sharp_simulate(case_from_model(model), v, ts)["force"]
    return force[ts < split].max(), force[ts >= split].max()


@pytest.mark.slow
@pytest.mark.parametrize(
    "target, duration, tolerances", [("rigid", 1.6e-3, None), ("deformable", 2.5e-3, TIGHT)]
)
def test_elasticities_are_smooth_along_a_velocity_sweep(target, duration, tolerances):
    """Elasticities of peak force and impulse at 1 m/s steps over 80-120 m/s on a 2,001-point
    grid: no jumps from sample to sample (second differences below 2e-3; on the grid maximum
    and a trapezoid they jumped by 0.02-0.1 at 5 m/s steps), except where the largest peak
    moves from one motor's pulse to the other's, a kink of the physical peak.

    On the plate that happens between 84 and 85 m/s: below, motor 2's pulse is the higher
    (t_peak 0.83 ms), above, motor 1's (0.30 ms); the peak's velocity elasticity jumps from
    0.678 to 1.026 (the one second difference of 0.35 seen before). The sharp model switches
    there too (its two maxima: 61.00 / 61.20 kN at 84 m/s, 61.75 / 61.70 kN at 85 m/s). Each
    side is smooth at the sensitivity tolerances (rtol 1e-9: second differences <= 3e-4);
    at the model's default rtol 1e-6 the plate's derivatives carry the discretisation's
    noise (measured: 2.1e-3 in the impulse's, 3.8e-3 in motor 2's peak's), so this target
    runs at the tolerances `local_sensitivity` uses."""
    ts = np.linspace(0.0, duration, 2001)
    base = substitute_model(target)
    if tolerances is not None:
        base = with_options(base, **tolerances)

    def run(velocity, k_factor):
        sol = dsm_jax.solve(_with_stiffness(base, k_factor), velocity, ts, uniform=True)
        return jnp.stack([sol.peak_force, sol.impulse]), sol.peak_time

    vs = np.arange(80.0, 121.0)
    y, t_peak = (np.asarray(a) for a in jax.jit(jax.vmap(run, (0, None)))(vs, 1.0))
    dv, dk = jax.jit(jax.vmap(jax.jacrev(lambda v, k: run(v, k)[0], (0, 1)), (0, None)))(vs, 1.0)
    # Where the peak moves to another pulse, t_peak jumps by far more than it drifts.
    switch = np.flatnonzero(np.abs(np.diff(t_peak)) > 0.1e-3)
    if target == "deformable":
        assert switch.tolist() == [4]  # between 84 and 85 m/s
        split = 0.5 * (t_peak[4] + t_peak[5])
        at_84, at_85 = (
            _sharp_pulse_maxima(base, v, np.linspace(0.0, duration, 20001), split) for v in vs[4:6]
        )
        assert at_84[0] < at_84[1] and at_85[0] > at_85[1]  # the sharp peak switches there too
    else:
        assert switch.size == 0
    for e in (np.asarray(dv) * vs[:, None] / y, np.asarray(dk) / y):
        assert np.all(np.isfinite(e))
        for side in np.split(e, switch + 1):
            assert np.max(np.abs(np.diff(side, 2, axis=0))) < 2e-3
