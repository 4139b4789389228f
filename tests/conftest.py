"""Shared fixtures. Importing dsm_jax enables float64 in JAX, which the tight checks need."""

import equinox as eqx
import jax
import numpy as np
import pytest

import dsm_jax
from tests import helpers


def pytest_configure(config):
    if not jax.config.jax_enable_x64:
        raise pytest.UsageError("the tests need float64: import dsm_jax with DSM_JAX_ENABLE_X64 unset")


@pytest.fixture(scope="session")
def solve_jit():
    """One jitted `dsm_jax.solve` for the whole session: models that differ only in values share
    one compiled program (pass velocities as arrays, not Python floats, which would be static)."""
    return eqx.filter_jit(dsm_jax.solve)


@pytest.fixture(scope="session")
def ts_sub():
    """Output grid of the substitute-structure runs: 1.6 ms, dt = 0.5 us (214 points per pulse)."""
    return np.linspace(0.0, 1.6e-3, 3201)


@pytest.fixture(scope="session")
def sub_rigid():
    """The substitute structure on a rigid target, default options."""
    return helpers.substitute_model("rigid")


@pytest.fixture(scope="session")
def sub_plate():
    """The substitute structure on the deformable plate, default options."""
    return helpers.substitute_model("deformable")
