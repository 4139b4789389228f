"""The stored-step adjoint (`adjoint = "reverse"`) is the derivative diffrax computes.

diffrax's `RecursiveCheckpointAdjoint` (`adjoint = "checkpoint"`) differentiates the same
discretisation: the accepted steps with their step sizes held constant and the last step
ending at `t1`. The two reverse passes are different code (a VJP of each saved step against
diffrax's recomputation inside its checkpointed loop), so agreement to round-off checks the
adjoint's bookkeeping: the step order, the saved rates, the end point that moves with `v_i`
(the scaled end time is `T v_i / L`), batches of solves with different step counts, and
inputs that are not differentiated. Agreement with finite differences: tests/test_gradients.py.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import dsm_jax
from tests.helpers import K6_VELOCITY, substitute_model, with_options

TS = jnp.linspace(0.0, 1.5e-3, 601)
#: Three velocities with three different step counts (below v_ls, K6, the top of the range).
VELOCITIES = jnp.asarray([40.0, K6_VELOCITY, 150.0])


def _functional(model, velocity):
    """A weighted sum of every differentiable output kind, so that each cotangent path counts:
    the force and the states on the grid (through the interpolated steps and their rates), the
    contact times (the crossing of the interpolant) and velocities (the state at t1). Also
    returns the number of steps."""
    sol = dsm_jax.solve(model, velocity, TS, uniform=True)
    window = jnp.sin(jnp.pi * TS / TS[-1])
    functional = (
        jnp.trapezoid(sol.force * window, TS) / 1e-3
        + jnp.sum(sol.crushed_length[::25]) / 1e-3
        + jnp.sum(sol.target_displacement[::25]) / 1e-6
        + jnp.nansum(sol.contact_time) / 1e-6
        + 3.0 * jnp.nansum(sol.contact_velocity)
    )
    return functional, sol.num_steps


_GRAD = jax.grad(_functional, argnums=(0, 1), has_aux=True)


def _elasticities(derivatives, params):
    """Derivatives times the magnitude of their input (`d J / d ln p`), over every float leaf."""
    leaves = jax.tree.leaves(eqx.filter(params, eqx.is_inexact_array))
    return np.concatenate(
        [np.ravel(d) * np.abs(np.ravel(p)) for d, p in zip(jax.tree.leaves(derivatives), leaves, strict=True)]
    )


def _assert_same_derivatives(ours, theirs, params, rtol):
    """The elasticities agree to `rtol` of the largest one."""
    a, b = _elasticities(ours, params), _elasticities(theirs, params)
    error = np.max(np.abs(a - b)) / np.max(np.abs(b))
    assert error <= rtol, error


@pytest.fixture(scope="module")
def rigid_single_grad():
    model = substitute_model("rigid")
    return model, eqx.filter_jit(_GRAD)(model, jnp.asarray(K6_VELOCITY))[0]


@pytest.mark.slow
def test_reverse_equals_diffrax_checkpoint_adjoint():
    """On the plate (every state in play: the target's too), in a batch of three velocities with
    different step counts (the reverse loop runs as long as the batch's longest solve): each
    gradient equals diffrax's to round-off. One target only, to keep CI's slow step short: the
    plate's states include the rigid wall's, and the rigid single solve's gradient is checked
    against finite differences in tests/test_gradients.py and against its parts below."""
    model = substitute_model("deformable")
    batched = eqx.filter_jit(jax.vmap(_GRAD, in_axes=(None, 0)))
    ours, steps = batched(model, VELOCITIES)
    theirs, _ = batched(with_options(model, adjoint="checkpoint"), VELOCITIES)
    assert len(set(np.asarray(steps).tolist())) == 3, steps
    for i, v in enumerate(VELOCITIES):
        mine = jax.tree.map(lambda x, i=i: x[i], ours)
        _assert_same_derivatives(mine, jax.tree.map(lambda x, i=i: x[i], theirs), (model, v), rtol=1e-10)
    # not vacuous: J reacts to v_i and to the motor stiffnesses
    assert np.all(np.abs(np.asarray(ours[1])) > 0)
    assert np.all(np.abs(np.asarray(ours[0].projectile.components.stiffness[1:])) > 0)


@pytest.mark.slow
def test_gradient_in_the_velocity_only_and_in_the_model_only(rigid_single_grad):
    """Inputs not differentiated get no cotangent; each half equals the full gradient's."""
    model, (full_model, full_velocity) = rigid_single_grad
    v = jnp.asarray(K6_VELOCITY)
    d_velocity, _ = jax.jit(jax.grad(_functional, argnums=1, has_aux=True))(model, v)
    d_model, _ = eqx.filter_jit(eqx.filter_grad(_functional, has_aux=True))(model, v)
    np.testing.assert_allclose(d_velocity, full_velocity, rtol=1e-12)
    _assert_same_derivatives(d_model, full_model, model, rtol=1e-12)


def _first_moment(model, velocity):
    """The force's first moment on `TS`, `integral of F t dt` over 1 ms [N s]."""
    sol = dsm_jax.solve(model, velocity, TS.astype(model.projectile.length.dtype), uniform=True)
    return jnp.trapezoid(sol.force * sol.ts, sol.ts) / 1e-3


@pytest.mark.slow  # two gradient compiles (float32 and float64 at the float32 setting)
def test_float32_gradient_agrees_with_float64():
    """The documented float32 setting (rtol 1e-5, atol 1e-7) differentiates too, with the
    derivatives of float64 at the same setting in the components' stiffnesses (measured 4e-6
    of the largest). Not in a contact's position (a component's start, `x_plas`): at that
    setting the steps jump the smoothed contact switch, so those derivatives sample it, in
    either precision (README, Precision; `x_plas`: float32 -89.2, float64 -59.9, converged
    -59.5). tests/test_gradients.py checks those against finite differences at the default
    tolerances."""
    model = substitute_model("rigid", rtol=1e-5, atol=1e-7)
    g64 = eqx.filter_jit(eqx.filter_grad(_first_moment))(model, jnp.asarray(K6_VELOCITY))
    m32 = dsm_jax.astype(model, jnp.float32)
    g32 = eqx.filter_jit(eqx.filter_grad(_first_moment))(m32, jnp.asarray(K6_VELOCITY, jnp.float32))
    a, b = np.asarray(g32.projectile.components.stiffness), np.asarray(g64.projectile.components.stiffness)
    assert a.dtype == np.float32
    np.testing.assert_allclose(a, b, rtol=0, atol=5e-3 * np.max(np.abs(b)))
