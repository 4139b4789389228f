"""`UnrolledDopri5` is diffrax's `Dopri5` with its stages written out: the same method.

The error estimate is a small difference of large stage terms, so the two differ in its
last bits, and the step sizes by ~1e-7 relative; solutions agree to the tolerance.
"""

import dataclasses

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import dsm_jax
import dsm_jax._solver.integrate as integrate_module
from dsm_jax._solver.dopri5 import UnrolledDopri5
from tests.helpers import error_within_one_sample


def _pendulum(t, y, args):
    return jnp.stack([y[1], -jnp.sin(y[0]) * (1.0 + t), jnp.cos(t * y[0])])


def _solve(solver, **kwargs):
    return diffrax.diffeqsolve(
        diffrax.ODETerm(_pendulum),
        solver,
        t0=0.0,
        t1=3.0,
        dt0=0.01,
        y0=jnp.array([1.0, 0.2, 0.3]),
        stepsize_controller=diffrax.PIDController(rtol=1e-8, atol=1e-10),
        saveat=diffrax.SaveAt(steps=True, dense=True),
        **kwargs,
    )


def test_same_steps_and_states_as_diffrax_dopri5():
    ours, theirs = _solve(UnrolledDopri5()), _solve(diffrax.Dopri5())
    n = int(theirs.stats["num_accepted_steps"])
    assert int(ours.stats["num_accepted_steps"]) == n
    assert int(ours.stats["num_rejected_steps"]) == int(theirs.stats["num_rejected_steps"])
    np.testing.assert_allclose(ours.ts[:n], theirs.ts[:n], rtol=1e-5, atol=0)
    # the solution at t1 (rtol 1e-8) and the 5th-order dense output between steps
    tq = jnp.linspace(0.0, 3.0, 97)
    np.testing.assert_allclose(
        jax.vmap(ours.evaluate)(tq), jax.vmap(theirs.evaluate)(tq), rtol=1e-7, atol=1e-9
    )
    np.testing.assert_allclose(ours.evaluate(3.0), theirs.evaluate(3.0), rtol=1e-7)


@pytest.mark.slow
def test_gradients_equal_diffrax_dopri5():
    def final(solver, y0):
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(_pendulum),
            solver,
            t0=0.0,
            t1=2.0,
            dt0=0.01,
            y0=y0,
            stepsize_controller=diffrax.PIDController(rtol=1e-8, atol=1e-10),
        )
        return jnp.sum(sol.ys[-1] ** 2)

    y0 = jnp.array([1.0, 0.2, 0.3])
    ours = jax.grad(lambda y: final(UnrolledDopri5(), y))(y0)
    theirs = jax.grad(lambda y: final(diffrax.Dopri5(), y))(y0)
    np.testing.assert_allclose(ours, theirs, rtol=1e-7)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["quadcopter_0deg_rigid", "substitute_plate_k10"])
def test_model_solve_equals_diffrax_dopri5(name, monkeypatch):
    """The whole DSM solve (soft and hard impact) with either solver: the same curve, to the
    solver's tolerance (a jump of the burst load may land one output sample apart)."""
    scenario = dsm_jax.preset(name)
    ts = dsm_jax.time_grid(scenario)
    ours = dsm_jax.solve(scenario.model, scenario.velocity, ts)
    monkeypatch.setattr(integrate_module, "UnrolledDopri5", diffrax.Dopri5)
    theirs = dsm_jax.solve(scenario.model, scenario.velocity, ts)
    assert abs(int(ours.num_steps) - int(theirs.num_steps)) <= 0.05 * int(theirs.num_steps)
    assert error_within_one_sample(ours.force, theirs.force) < 1e-4
    np.testing.assert_allclose(ours.contact_time, theirs.contact_time, rtol=0, atol=1e-8)


def test_solver_state_survives_a_jump():
    """After a jump (`jump_ts`) the start-of-step derivative is re-evaluated, as in diffrax."""

    def solve(solver):
        return diffrax.diffeqsolve(
            diffrax.ODETerm(lambda t, y, a: jnp.where(t < 0.5, -y, 2.0 * y)),
            solver,
            t0=0.0,
            t1=1.0,
            dt0=0.01,
            y0=jnp.ones(2),
            stepsize_controller=diffrax.PIDController(rtol=1e-9, atol=1e-12, jump_ts=[0.5]),
        ).ys[-1]

    np.testing.assert_allclose(solve(UnrolledDopri5()), solve(diffrax.Dopri5()), rtol=1e-12)
    np.testing.assert_allclose(solve(UnrolledDopri5()), np.exp(-0.5 + 1.0), rtol=1e-8)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["quadcopter_0deg_rigid", "quadcopter_45deg_rigid", "wle_between_ribs"])
def test_default_tolerances_match_the_converged_solution_across_velocities(name):
    """At the default rtol the contact times and curves agree with the same smoothed model
    solved to rtol 1e-10, over +-10 % of the preset velocity (solver error only; the
    smoothing error against the sharp model is tests/test_presets_sharp.py's). Before the
    contact states were weighted in the error norm, steps straddling a contact switch moved
    contact times by up to 10 us here."""
    scenario = dsm_jax.preset(name)
    ts = dsm_jax.time_grid(scenario)
    tight = dataclasses.replace(scenario.model, rtol=1e-10, atol=1e-13, max_steps=8192)
    default_solve = jax.jit(lambda v: dsm_jax.solve(scenario.model, v, ts))
    tight_solve = jax.jit(lambda v: dsm_jax.solve(tight, v, ts))
    # soft impact: t0 from the crossing of s(t) (measured <= 0.07 us); hard: integrated clocks
    # tau_i (measured <= 0.5 us)
    t0_tol = 1e-6 if scenario.model.hard else 1e-7
    for v in scenario.velocity * np.array([0.9, 0.95, 0.98, 1.02, 1.05, 1.1]):
        a, b = default_solve(v), tight_solve(v)
        reached = np.asarray(b.reached)
        np.testing.assert_array_equal(np.asarray(a.reached), reached)
        np.testing.assert_allclose(
            np.asarray(a.contact_time)[reached], np.asarray(b.contact_time)[reached], rtol=0, atol=t0_tol
        )
        err = error_within_one_sample(a.force, b.force)
        assert err < 2e-3, (v, err)
