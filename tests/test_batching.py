"""Batching (vmap), compilation reuse and the float32 path.

A vmapped solve integrates every element with its own adaptive step sequence, so batched and
looped results agree up to round-off -- but XLA's vectorised (batched) code does not round
bit-for-bit like the scalar code, and the adaptive step sequence amplifies round-off: measured
here, a 1-ulp change of v_i changes the accepted steps (91 -> 98) and the force by up to
1.2e-4 of the peak at the default rtol 1e-6 on the plate (5e-6 on the rigid target), and by
~1e-7 at rtol 1e-10. The batched-vs-looped checks therefore run at rtol 1e-10 and allow
1e-6 of the peak; elements of one batch must not influence each other at all (1e-12).
Changing only values (velocity, stiffness, offsets, smoothing, angles) must never retrace or
recompile.
"""

import math
import pickle
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import dsm_jax
from tests.helpers import K6_VELOCITY, max_rel_error, set_leaf, substitute_model, with_options

EXAMPLE = Path(__file__).parents[1] / "examples" / "substitute_k6.toml"
TIGHT = dict(rtol=1e-10, atol=1e-12, max_steps=8192)
ROUND_OFF = 1e-6  # of the peak / of each field's scale, see the module docstring
VELOCITIES = np.array([88.0, 95.0, K6_VELOCITY, 125.0])
FIELDS = ("force", "contact_time", "contact_velocity", "crushed_length", "target_displacement", "impulse")


def _assert_same(batched, singles, rtol=ROUND_OFF):
    for field in FIELDS:
        b = np.asarray(getattr(batched, field))
        s = np.stack([np.asarray(getattr(x, field)) for x in singles])
        scale = np.max(np.abs(s), axis=tuple(range(1, s.ndim)), keepdims=True) if s.ndim > 1 else np.abs(s)
        error = np.max(np.abs(b - s) / np.maximum(scale, 1e-300))
        assert error <= rtol, (field, error)


@pytest.fixture(scope="module")
def vmapped_solve():
    return eqx.filter_jit(eqx.filter_vmap(dsm_jax.solve, in_axes=(None, 0, None)))


# The deformable target's batch checks repeat the rigid ones on a second compile: -m slow.
@pytest.fixture(scope="module", params=["rigid", pytest.param("deformable", marks=pytest.mark.slow)])
def tight_model(request):
    return substitute_model(request.param, **TIGHT)


@pytest.mark.slow
def test_vmap_over_velocity_equals_loop(tight_model, vmapped_solve, solve_jit, ts_sub):
    batched = vmapped_solve(tight_model, jnp.asarray(VELOCITIES), ts_sub)
    singles = [solve_jit(tight_model, jnp.asarray(v), ts_sub) for v in VELOCITIES]
    _assert_same(batched, singles)
    assert np.all(np.asarray(batched.result._value) == 0)


@pytest.mark.slow
def test_batch_elements_are_independent(tight_model, vmapped_solve, ts_sub):
    """An element's result does not depend on its companions in the batch."""
    a = vmapped_solve(tight_model, jnp.asarray(VELOCITIES), ts_sub)
    b = vmapped_solve(tight_model, jnp.asarray(VELOCITIES[[3, 1, 2, 0]] * [1.0, 1.1, 1.0, 1.0]), ts_sub)
    j = 2  # K6_VELOCITY in both batches, with different companions
    for field in FIELDS:
        x, y = np.asarray(getattr(a, field))[j], np.asarray(getattr(b, field))[j]
        assert np.max(np.abs(x - y)) <= 1e-12 * np.max(np.abs(x)), field
    assert int(a.num_steps[j]) == int(b.num_steps[j])


@pytest.mark.slow
def test_vmap_over_stiffness_equals_loop(solve_jit, ts_sub):
    """eqx.filter_vmap over the components' k_e (shape (B, 2)) equals single solves."""
    model = substitute_model("rigid", **TIGHT)
    v = jnp.asarray(K6_VELOCITY)
    k_base = np.asarray(model.projectile.components.stiffness)
    ks = k_base[None, :] * np.array([[0.5, 1.0], [1.0, 1.0], [1.0, 2.0], [3.0, 0.7]])

    def with_stiffness(k):
        return eqx.tree_at(lambda m: m.projectile.components.stiffness, model, k)

    batched = eqx.filter_jit(eqx.filter_vmap(lambda k: dsm_jax.solve(with_stiffness(k), v, ts_sub)))(
        jnp.asarray(ks)
    )
    singles = [solve_jit(with_stiffness(jnp.asarray(k)), v, ts_sub) for k in ks]
    _assert_same(batched, singles)
    # the pulse amplitude goes as sqrt(k_e): the batch really varied the input
    peaks = np.asarray(batched.peak_force)
    assert peaks[3] > peaks[1] > peaks[0]


K6_TS = np.linspace(0.0, 1.5e-3, 1501)


@pytest.fixture(scope="module")
def k6_scenario():
    """The example input file, at rtol 1e-10."""
    scenario = dsm_jax.load_config(EXAMPLE)
    return scenario.replace(model=with_options(scenario.model, **TIGHT))


@pytest.mark.slow
def test_simulate_with_velocity_array_equals_single_simulates(k6_scenario):
    """simulate(velocity=array) (one vmapped program) equals one simulate per velocity."""
    scenario, ts = k6_scenario, K6_TS
    batched = dsm_jax.simulate(scenario, velocity=VELOCITIES, ts=ts, warn=False)
    assert batched.force.shape == (VELOCITIES.size, ts.size)
    singles = [dsm_jax.simulate(scenario, velocity=float(v), ts=ts, warn=False) for v in VELOCITIES]
    for j, single in enumerate(singles):
        assert single.force.shape == ts.shape
        np.testing.assert_allclose(
            batched.force[j], single.force, rtol=0, atol=ROUND_OFF * single.force.max()
        )
        np.testing.assert_allclose(batched.contact_time[j], single.contact_time, rtol=ROUND_OFF)
        np.testing.assert_allclose(batched.contact_velocity[j], single.contact_velocity, rtol=ROUND_OFF)
    rows = batched.diagnostics()
    assert [r["velocity_m_s"] for r in rows] == pytest.approx(list(VELOCITIES))


@pytest.mark.slow
def test_no_retrace_when_only_values_change(ts_sub, sub_rigid, sub_plate):
    """A jitted wrapper traces once for a model structure: new velocities, stiffnesses,
    durations, offsets, smoothing, scalings and angles are values, not static."""

    @eqx.filter_jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def peak(model, v, ts):
        return dsm_jax.solve(model, v, ts).peak_force

    model = sub_rigid
    results = [float(peak(model, jnp.asarray(K6_VELOCITY), ts_sub))]
    variants = [
        (lambda m: m.x_plas, 0.004),
        (lambda m: m.smoothing, 3e-3),
        (lambda m: m.projectile.structure.burst_scale, 1.2),
        (lambda m: m.projectile.components.stiffness, [1.1e7, 1.4e7]),
        (lambda m: m.projectile.components.duration, [1.0e-4, 1.2e-4]),
        (lambda m: m.projectile.components.start, [0.02, 0.07]),
        (lambda m: m.target.gamma, math.radians(70.0)),
    ]
    for where, value in variants:
        model = set_leaf(model, where, value)
        results.append(float(peak(model, jnp.asarray(100.0), ts_sub)))
    results.append(float(peak(model, jnp.asarray(120.0), jnp.asarray(ts_sub) * 1.1)))
    assert len(set(results)) == len(results)  # every call computed something different

    @eqx.filter_jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def peak_hard(model, v, ts):
        return dsm_jax.solve(model, v, ts).peak_force

    plate = sub_plate
    for mass, stiffness, damping in ((0.197, 2487e3, 40.0), (0.3, 1.1e6, 0.0), (1.0, 3.5e6, 100.0)):
        plate = set_leaf(
            set_leaf(set_leaf(plate, lambda m: m.target.mass, mass), lambda m: m.target.stiffness, stiffness),
            lambda m: m.target.damping,
            damping,
        )
        peak_hard(plate, jnp.asarray(K6_VELOCITY), ts_sub)


@pytest.mark.slow
def test_curves_are_solved_for_when_read(k6_scenario, solve_jit):
    """s, v, y of a prediction, solved for when first read (also after pickling) or returned
    at once with `curves=True`, are those of `solve`, for one velocity and a batch; until
    read, the solution holds none of them."""
    from dsm_jax._solver.simulate import CURVES

    scenario, ts = k6_scenario, K6_TS
    single = solve_jit(scenario.model, jnp.asarray(VELOCITIES[2]), jnp.asarray(ts))
    for velocity in (VELOCITIES, float(VELOCITIES[2])):
        lazy = dsm_jax.simulate(scenario, velocity=velocity, ts=ts, warn=False)
        assert all(getattr(lazy.solution, name) is None for name in CURVES)
        pickled = pickle.loads(pickle.dumps(lazy))
        eager = dsm_jax.simulate(scenario, velocity=velocity, ts=ts, warn=False, curves=True)
        for name in CURVES:
            got = getattr(lazy, name)
            assert got.shape == lazy.force.shape, name
            np.testing.assert_array_equal(got, getattr(eager, name))
            np.testing.assert_array_equal(getattr(pickled, name), got)
            want = np.asarray(getattr(single, name))
            scale = max(float(np.max(np.abs(want))), 1e-300)
            row = got[2] if got.ndim == 2 else got  # VELOCITIES[2]
            np.testing.assert_allclose(row, want, rtol=0, atol=ROUND_OFF * scale)


@pytest.mark.slow
def test_simulate_does_not_recompile_for_new_velocities(k6_scenario):
    """Count XLA backend compilations: after a warm-up, simulate at other velocities (scalar
    and array of the same length, same ts) compiles nothing."""
    scenario, ts = k6_scenario, K6_TS
    dsm_jax.simulate(scenario, velocity=100.0, ts=ts, warn=False)
    dsm_jax.simulate(scenario, velocity=VELOCITIES, ts=ts, warn=False)
    compiles = []

    def listener(event, duration, **kwargs):
        if event == "/jax/core/compile/backend_compile_duration":
            compiles.append(event)

    jax.monitoring.register_event_duration_secs_listener(listener)
    try:
        dsm_jax.simulate(scenario, velocity=97.3, ts=ts, warn=False)
        dsm_jax.simulate(scenario, velocity=VELOCITIES + 1.5, ts=ts, warn=False)
    finally:
        jax.monitoring.unregister_event_duration_listener(listener)
    assert compiles == []


@pytest.mark.slow
@pytest.mark.parametrize("target", ["rigid", pytest.param("deformable", marks=pytest.mark.slow)])
def test_float32_agrees_with_float64(target, solve_jit, ts_sub, sub_rigid, sub_plate):
    """dsm_jax.astype(model, float32) with rtol 1e-5, atol 1e-7 (its documented setting) stays
    within 1 % of the float64 peak everywhere, with contact times within 1e-3 t_f."""
    model = sub_rigid if target == "rigid" else sub_plate
    ref = solve_jit(model, jnp.asarray(K6_VELOCITY), ts_sub)
    m32 = with_options(dsm_jax.astype(model, jnp.float32), rtol=1e-5, atol=1e-7)
    assert m32.projectile.length.dtype == jnp.float32
    sol = solve_jit(m32, jnp.asarray(K6_VELOCITY, dtype=jnp.float32), jnp.asarray(ts_sub, dtype=jnp.float32))
    assert sol.force.dtype == jnp.float32
    assert int(sol.result._value) == 0
    force = np.asarray(sol.force, dtype=float)
    assert np.all(np.isfinite(force))
    error = max_rel_error(force, ref.force)
    print(f"\nfloat32 vs float64 ({target}): max |dP| / peak = {error:.2e}")
    assert error < 0.01
    tf = float(model.projectile.components.duration[0])
    np.testing.assert_allclose(
        np.asarray(sol.contact_time, dtype=float), np.asarray(ref.contact_time), rtol=0, atol=1e-3 * tf
    )
    assert float(sol.peak_force) == pytest.approx(float(ref.peak_force), rel=0.01)
