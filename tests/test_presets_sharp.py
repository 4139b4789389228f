"""Every preset at its own velocity: the smoothed model at the default width stays within 1 % of
the peak force of the independent sharp, event-based reference (dsm_reference/sharp.py).

Where the burst load jumps (the ends of uniform segments) the force is discontinuous in time,
and the smoothed model's timing differs from the sharp one by O(smoothing) (here up to ~1.5 us,
less than one output sample): a jump can then land one sample earlier or later, and the
pointwise error is the whole jump however small the timing difference. So each sample is
compared with the sharp curve at the same or a neighbouring output time, and the contact
times are checked directly (within 2 us).
"""

import numpy as np
import pytest

import dsm_jax
from dsm_reference.sharp import sharp_simulate
from tests.helpers import case_from_model, error_within_one_sample


def test_error_metric_is_strict_away_from_jumps():
    t = np.linspace(0.0, 1.0, 1001)
    reference = np.sin(np.pi * t)
    assert error_within_one_sample(reference * 1.02, reference) > 0.019
    assert error_within_one_sample(np.roll(reference, 1), reference) < 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("name", dsm_jax.preset_names())
def test_default_smoothing_within_one_percent_of_sharp(name):
    scenario = dsm_jax.preset(name)
    ts = dsm_jax.time_grid(scenario)
    smoothed = dsm_jax.simulate(scenario, ts=ts, warn=False)
    sharp = sharp_simulate(case_from_model(scenario.model), scenario.velocity, ts, rtol=1e-9)
    error = error_within_one_sample(smoothed.force, sharp["force"])
    print(f"\n{name}: max |P - P_sharp| / peak = {error:.2e} (within one sample)")
    assert error < 0.01
    reached = ~np.isnan(np.asarray(sharp["t0"], dtype=float))
    np.testing.assert_array_equal(smoothed.reached, reached)
    np.testing.assert_allclose(smoothed.contact_time[reached], np.asarray(sharp["t0"])[reached], atol=2e-6)
