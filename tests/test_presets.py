"""The shipped presets (dsm_jax/presets/*.toml): they load, keep the paper's printed values
and give physically consistent curves at their own velocity.

One simulate per preset at its default velocity, shared by the module (about 3 s each).
"""

import functools
from pathlib import Path

import jax
import numpy as np
import pytest

import dsm_jax

SUBSTITUTE = ("substitute_rigid_k6", "substitute_plate_k10")
QUADCOPTER = (
    "quadcopter_0deg_rigid",
    "quadcopter_45deg_rigid",
    "quadcopter_0deg_plate",
    "quadcopter_45deg_plate",
    "wle_rib",
    "wle_between_ribs",
)
PRESETS = SUBSTITUTE + QUADCOPTER
RIGID = ("substitute_rigid_k6", "quadcopter_0deg_rigid", "quadcopter_45deg_rigid")
EXAMPLE_K6 = Path(__file__).resolve().parents[1] / "examples" / "substitute_k6.toml"


@functools.cache
def _run(name):
    scenario = dsm_jax.preset(name)
    return scenario, dsm_jax.simulate(scenario, warn=False)


@pytest.fixture(scope="module")
def run():
    return _run


def test_preset_names_list_every_preset():
    assert set(PRESETS) <= set(dsm_jax.preset_names())


@pytest.mark.parametrize("name", PRESETS)
def test_preset_loads_and_says_what_it_assumes(name):
    scenario = dsm_jax.preset(name)
    assert scenario.velocity > 0
    assert scenario.model.hard == (name not in RIGID)
    about = scenario.about
    assert about.get("description") and about.get("source")
    assert isinstance(about.get("assumed"), list) and about["assumed"]
    assert all(isinstance(line, str) and line for line in about["assumed"])


@pytest.mark.parametrize("name", SUBSTITUTE)
def test_substitute_lower_limit_velocity_is_printed_value(name):
    v_ls = float(dsm_jax.preset(name).model.projectile.lower_limit_velocity)
    assert v_ls == pytest.approx(82.5, rel=1e-3)


@pytest.mark.parametrize("name", SUBSTITUTE)
def test_substitute_projectile_is_the_reference_example(name):
    reference = dsm_jax.load_config(EXAMPLE_K6).model
    model = dsm_jax.preset(name).model
    for got, want in zip(
        jax.tree.leaves(model.projectile), jax.tree.leaves(reference.projectile), strict=True
    ):
        np.testing.assert_array_equal(np.asarray(got), np.asarray(want))
    assert model.projectile.components.stacks_on == reference.projectile.components.stacks_on
    assert float(model.x_plas) == float(reference.x_plas)


@pytest.mark.parametrize("name", QUADCOPTER)
def test_quadcopter_total_mass_is_1380_g(name):
    projectile = dsm_jax.preset(name).model.projectile
    assert float(projectile.total_mass) == pytest.approx(1.380, rel=1e-9)
    assert projectile.components.count == 4


@pytest.mark.parametrize("name", PRESETS)
def test_restitution_of_every_motor_is_physical(name):
    e = np.asarray(dsm_jax.preset(name).model.projectile.components.restitution())
    assert np.all((e > 0) & (e < 1)), e


@pytest.mark.slow
@pytest.mark.parametrize("name", PRESETS)
def test_own_velocity_reaches_every_motor_within_the_duration(run, name):
    scenario, pred = run(name)
    assert np.all(np.isfinite(pred.force))
    assert np.all(pred.reached), dict(zip(pred.component_names, pred.reached.tolist(), strict=True))
    # every pulse has ended inside the simulated time, and the crush is over
    pulse_end = pred.contact_time + np.asarray(scenario.model.projectile.components.duration)
    assert np.all(pulse_end <= pred.ts[-1])
    assert np.isfinite(pred.crush_end_time) and pred.crush_end_time <= pred.ts[-1]
    assert pred.force[-1] == pytest.approx(0.0, abs=1e-6 * pred.peak_force)


@pytest.mark.parametrize(
    "name", [RIGID[0], *(pytest.param(n, marks=pytest.mark.slow) for n in RIGID[1:])]
)  # each quadcopter compiles a program of its own (7 s): the slow step runs them
def test_impulse_is_the_momentum_balance_on_a_rigid_target(run, name):
    """Rigid target, f = 1: all mass ends at rest, and each pulse adds its rebound e_i m_i V_i.

    The fragmenting mass is stopped at the interface (mu v^2 and P_c), each component
    takes its momentum m_i V_i out of the rear part at contact and its pulse delivers
    V_i sqrt(k_e m_i) 2 t_f / pi = (1 + e_i) m_i V_i, and the rear part ends at rest, so
    impulse = M v_i + sum_i e_i m_i V_i.
    """
    scenario, pred = run(name)
    model = scenario.model
    assert not model.hard
    assert float(model.target.normal_factor()) == pytest.approx(1.0)
    comp = model.projectile.components
    e, m = np.asarray(comp.restitution()), np.asarray(comp.mass)
    expected = float(model.projectile.total_mass) * scenario.velocity + np.sum(e * m * pred.contact_velocity)
    assert float(pred.impulse) == pytest.approx(expected, rel=5e-3)
