"""`force_solver` and chunked batches give the same curves as single solves."""

from pathlib import Path

import numpy as np
import pytest

import dsm_jax
from dsm_jax._solver.batch import in_chunks
from tests.helpers import starved

EXAMPLE = Path(__file__).parents[1] / "examples" / "substitute_k6.toml"


@pytest.fixture(scope="module")
def scenario():
    return dsm_jax.load_config(EXAMPLE)


@pytest.mark.slow
def test_force_solver_equals_solve(scenario):
    ts = np.linspace(0.0, 1.5e-3, 1501)
    solver = dsm_jax.force_solver(scenario.model, ts)
    for v in (90.0, 107.4):
        np.testing.assert_allclose(
            solver(v), dsm_jax.solve(scenario.model, v, ts).force, rtol=0, atol=1e-6 * 8e4
        )
    batch = np.asarray(solver(np.array([90.0, 107.4])))
    np.testing.assert_allclose(batch[1], solver(107.4), rtol=0, atol=1e-6 * 8e4)


@pytest.mark.slow
def test_chunk_size_does_not_change_results(scenario):
    """At tight tolerances (batched code rounds differently, which at the default rtol can
    flip a step and move the curve by ~1e-5 of peak) chunks of 3 equal one batch of 7."""
    import dataclasses

    scenario = scenario.replace(
        model=dataclasses.replace(scenario.model, rtol=1e-10, atol=1e-12, max_steps=8192)
    )
    v = np.linspace(85.0, 150.0, 7)
    whole = dsm_jax.simulate(scenario, velocity=v, warn=False)  # 85 m/s outlasts 1.5 ms: not the point
    import dsm_jax._solver.batch as batch_module

    old = dict(batch_module.CPU_CHUNKS)
    try:
        batch_module.CPU_CHUNKS["dopri5"] = 3  # 7 velocities: chunks of 3, 3 and 1 padded to 3
        chunked = dsm_jax.simulate(scenario, velocity=v, warn=False)
    finally:
        batch_module.CPU_CHUNKS.update(old)
    np.testing.assert_allclose(chunked.force, whole.force, rtol=0, atol=1e-8 * np.max(whole.force))
    np.testing.assert_allclose(chunked.contact_time, whole.contact_time, rtol=1e-9)
    assert chunked.force.shape == (7, whole.ts.size)


def test_in_chunks_pads_and_trims():
    import jax.numpy as jnp

    out = in_chunks(lambda x: {"a": x * 2, "b": x[:, None] + jnp.zeros(3)}, jnp.arange(5.0), chunk=2)
    np.testing.assert_array_equal(out["a"], 2 * np.arange(5.0))
    assert out["b"].shape == (5, 3)


@pytest.mark.slow
def test_step_limit_raises_a_solve_error_naming_the_cases(scenario):
    """A solve that runs out of steps, on the retry too, says so and names the velocities and
    the limits tried, never returns NaNs."""
    short = scenario.replace(model=starved(scenario.model))
    with pytest.raises(dsm_jax.SolveError, match=r"v_i = 107\.4 m/s: .*maximum number of solver steps"):
        dsm_jax.simulate(short, warn=False)
    with pytest.raises(dsm_jax.SolveError, match=r"v_i = 90, 107\.4 m/s: .*tried 16 and 128"):
        dsm_jax.simulate(short, velocity=np.array([90.0, 107.4]), warn=False)


@pytest.mark.slow
def test_a_solve_out_of_steps_is_solved_again_with_more(scenario):
    """16 steps are too few for the example (~65 needed): the retry with 8x as many gives the
    solution of a model given 128 steps to start with, alone and in a batch."""
    import dataclasses

    v = np.array([90.0, 107.4])
    few = scenario.replace(model=dataclasses.replace(scenario.model, max_steps=16))
    enough = scenario.replace(model=dataclasses.replace(scenario.model, max_steps=128))
    for velocity in (v, v[1]):
        got, want = dsm_jax.simulate(few, velocity=velocity), dsm_jax.simulate(enough, velocity=velocity)
        np.testing.assert_array_equal(got.force, want.force)
        np.testing.assert_array_equal(got.peak_force, want.peak_force)
        np.testing.assert_array_equal(got.crushed_length, want.crushed_length)  # read later: solved again
    got = dsm_jax.evaluate_cases(few, ["velocity"], v[:, None])
    want = dsm_jax.evaluate_cases(enough, ["velocity"], v[:, None])
    for key in ("peak_force_N", "impulse_Ns", "status"):
        np.testing.assert_array_equal(got[key], want[key])


def test_replace_rows_puts_the_new_cases_in_order():
    from dsm_jax._solver.batch import replace_rows

    tree = {"a": np.arange(5.0), "b": np.zeros((5, 2))}
    new = {"a": np.array([10.0, 30.0]), "b": np.ones((2, 2))}
    out = replace_rows(tree, np.array([False, True, False, True, False]), new)
    np.testing.assert_array_equal(out["a"], [0.0, 10.0, 2.0, 30.0, 4.0])
    np.testing.assert_array_equal(out["b"][:, 0], [0.0, 1.0, 0.0, 1.0, 0.0])
    assert tree["a"][1] == 1.0  # the input is not changed


def test_compiler_options_fall_back_when_unknown():
    """An XLA option this jaxlib does not know gives no options, not a compile error."""
    from dsm_jax._solver import compile as _compile

    known = _compile._CANDIDATES
    _compile._CANDIDATES = {"xla_cpu_no_such_option": ""}
    _compile.compiler_options.cache_clear()
    try:
        assert _compile.compiler_options() == {}
    finally:
        _compile._CANDIDATES = known
        _compile.compiler_options.cache_clear()
    assert set(dsm_jax.compiler_options()) <= set(known)
