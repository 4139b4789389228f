"""Shared fixtures. Importing dsm_jax enables float64 in JAX, which the tight checks need.

The session compiles into its own, new persistent compilation cache (`DSM_JAX_CACHE_DIR`,
inherited by the CLI and other subprocesses the tests start, removed at the end), so that a
program compiled once serves every test and process of the run, a run starts cold as on CI,
and the user's own cache is left alone. Set `DSM_JAX_CACHE_DIR` to choose the folder (kept).
"""

import gc
import os
import shutil
import tempfile

if not os.environ.get("DSM_JAX_CACHE_DIR"):  # before dsm_jax configures JAX (the import below)
    _SESSION_CACHE = tempfile.mkdtemp(prefix="dsm-jax-test-cache-")
    os.environ["DSM_JAX_CACHE_DIR"] = _SESSION_CACHE
else:
    _SESSION_CACHE = None

import equinox as eqx  # noqa: E402
import jax  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import dsm_jax  # noqa: E402
from tests import helpers  # noqa: E402


def pytest_configure(config):
    if not jax.config.jax_enable_x64:
        raise pytest.UsageError("the tests need float64: import dsm_jax with DSM_JAX_ENABLE_X64 unset")


def pytest_unconfigure(config):
    if _SESSION_CACHE is not None:
        shutil.rmtree(_SESSION_CACHE, ignore_errors=True)


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Drop JAX's in-memory compiled programs after each test module.

    One process runs the whole suite; a run of 710 tests crashed inside XLA's CPU compiler
    (a segmentation fault) after about 600 of them, where each alone passes. Every compiled
    CPU program holds its own code mappings; releasing them per module keeps the process
    small, and the session's persistent cache makes the recompiles that follow cheap.
    """
    yield
    jax.clear_caches()
    gc.collect()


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
