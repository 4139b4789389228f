"""The benchmarks' scipy baseline (benchmarks/scipy_baseline.py) solves the same model as the
independent sharp reference: a speed-up against it is a speed-up on the same physics.

Both are event-driven RK45 solves without smoothing, written separately; the baseline runs
at rtol 1e-6 (the benchmarks' setting), the reference at 1e-10. Agreement to 5e-4 of the
peak on every sample is what an rtol 1e-6 solve gives (measured: 2e-7 to 6e-5 of the peak on
the presets), far inside the 1 % accuracy target of the model itself. Under `-m slow`: the benchmarks'
helper, not the library, and the default suite is near its 5-minute limit.
"""

import math

import numpy as np
import pytest

import dsm_jax
from benchmarks.scipy_baseline import scipy_force
from dsm_reference.sharp import sharp_simulate
from tests.helpers import case_from_model, max_rel_error

pytestmark = pytest.mark.slow


@pytest.mark.parametrize(
    "preset, velocity",
    [("substitute_rigid_k6", 150.0), ("substitute_plate_k10", 104.2), ("quadcopter_0deg_rigid", 100.0)],
)
def test_baseline_matches_the_sharp_reference_on_presets(preset, velocity):
    scenario = dsm_jax.preset(preset)
    case = case_from_model(scenario.model)
    ts = np.asarray(dsm_jax.time_grid(scenario))
    reference = sharp_simulate(case, velocity, ts, rtol=1e-10)["force"]
    assert max_rel_error(scipy_force(case, velocity, ts), reference) < 5e-4


def table_case(**changes):
    """A tabulated structure with segments on top, two components (one hit at once, one
    never reached), on a tilted target; every branch of the baseline's piece table."""
    case = dict(
        length=0.2,
        segments=[(0.02, 0.08, 0.03, 400.0), (0.08, 0.2, 0.02, 150.0)],
        table=([0.0, 0.05, 0.12, 0.2], [0.4, 1.2, 0.3, 0.1], [200.0, 900.0, 300.0, 50.0]),
        components=[
            dict(start=0.004, plastic_offset=0.006, mass=0.03, stiffness=8e6, duration=1.2e-4),
            dict(start=0.06, plastic_offset=0.0, mass=0.05, stiffness=1.2e7, duration=1.0e-4),
            dict(start=0.26, plastic_offset=0.0, mass=0.02, stiffness=1e7, duration=1e-4),
        ],
        target=dict(type="rigid"),
        gamma=math.radians(70.0),
        xi=math.radians(15.0),
        relative_velocity="variable",
        target_load="full",
        mass_scale=1.3,
        burst_scale=0.8,
    )
    return case | changes


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"relative_velocity": "constant"},
        {"target": dict(type="deformable", mass=0.4, stiffness=3e6, damping=25.0)},
        {"target": dict(type="deformable", mass=0.4, stiffness=3e6, damping=25.0), "target_load": "aim_only"},
    ],
    ids=["soft", "constant", "hard", "hard-aim-only"],
)
def test_baseline_matches_the_sharp_reference_on_a_table(changes):
    case = table_case(**changes)
    ts = np.linspace(0.0, 4e-3, 3001)
    for velocity in (35.0, 140.0):
        reference = sharp_simulate(case, velocity, ts, rtol=1e-10)["force"]
        assert max_rel_error(scipy_force(case, velocity, ts), reference) < 5e-4


def test_baseline_refuses_the_contact_law():
    case = table_case()
    case["components"][0] |= dict(contact="elastic-plastic", yield_force=500.0, hardening=1e6)
    with pytest.raises(ValueError, match="half-sine"):
        scipy_force(case, 100.0, np.linspace(0.0, 1e-3, 11))
