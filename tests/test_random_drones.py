"""Random valid drones (Hypothesis, issue 15): finite results or a SolveError, momentum, sharp reference.

Every drawn projectile is valid by construction: fragmenting segments and/or a tabulated
distribution, 0-3 components (half-sine with a restitution in (0, 1), or elastic-plastic),
offset or geometric stacking, rigid or deformable targets, 20-150 m/s. Positions are drawn in
whole millimetres and written either in metres from mm or from cm (`11 mm` and `1.1 cm`
differ by rounding), so that geometric checks must use a tolerance relative to L.

- `simulate` at default settings solves every drawn drone (no `SolveError`, which issue 15
  counts as a failure on a valid drone) and gives finite curves and diagnostics (never a
  silent NaN, never another exception).
- Soft impact (rigid target, normal incidence, no stacking), impact over within the grid:
  the impulse equals the momentum given up, `M v_i + sum_i e_i m_i V_i` (each reached
  component leaves with `-e_i V_i`; all other mass is stopped).
- A few drones against the sharp, event-based reference (dsm_reference/sharp.py).

All under `-m slow` (each new structure compiles: 20-50 s on a loaded 2-core VM): 3 drones
(`DSM_JAX_DRONES=1000` for the issue's full check), and 3 against the reference
(`DSM_JAX_SHARP_DRONES` for more; the curve within 1 % of the peak outside the smoothed
switches' bands, the impulse to 0.5 %).
"""

import math
import os
import warnings

import jax
import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import dsm_jax
from dsm_reference.sharp import sharp_simulate
from tests.helpers import case_from_model, error_within_one_sample

#: The slow run's drones: 3 in CI (each new drone shape compiles anew, 10-50 s on 2 cores);
#: `DSM_JAX_DRONES=1000 python -m pytest -m slow tests/test_random_drones.py` is the issue's
#: full check: 6.5-11 min per 100 drones on this 2-core machine (2026-12-24, two processes at
#: a time), so 1-2 hours; it stops at the first failure.
SLOW = settings(
    max_examples=int(os.environ.get("DSM_JAX_DRONES", "3")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
)


def metres(draw, mm: int) -> float:
    """`mm` millimetres in metres, from "mm" or from "cm" (the two round differently)."""
    return mm * 1e-3 if draw(st.booleans()) else (mm / 10) * 1e-2


@st.composite
def drones(draw, rigid=None, stacking=None, components=(0, 3)):
    """`(Scenario, info)` of a random valid drone; `info` says what was drawn."""
    length_mm = draw(st.integers(50, 400))
    length = metres(draw, length_mm)
    use_segments = draw(st.booleans())
    use_table = draw(st.booleans()) or not use_segments
    segments = []
    if use_segments:
        cuts = sorted(draw(st.sets(st.integers(1, length_mm - 1), max_size=2)))
        edges = [0, *cuts, length_mm]
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            mass = draw(st.floats(1e-3, 0.3)) * (b - a) / length_mm
            segments.append(
                dsm_jax.Segment(metres(draw, a), metres(draw, b), mass, draw(st.floats(50, 3000)))
            )
    distribution = None
    if use_table:
        n = draw(st.integers(2, 5))
        inner = sorted(draw(st.sets(st.integers(1, length_mm - 1), min_size=n - 2, max_size=n - 2)))
        s = [0.0, *[metres(draw, x) for x in inner], length]
        mu = [draw(st.floats(0.01, 2.0)) for _ in s]  # kg/m
        pc = [draw(st.floats(20, 3000)) for _ in s]  # N
        distribution = dsm_jax.Distribution(s=s, mass_per_length=mu, burst_load=pc)
    count = draw(st.integers(*components))
    stations = sorted(draw(st.sets(st.integers(0, length_mm), min_size=2 * count, max_size=2 * count)))
    comps, stack = [], draw(st.sampled_from(["offset", "geometric"])) if stacking is None else stacking
    for i in range(count):
        a, b = stations[2 * i], stations[2 * i + 1]
        if i and draw(st.booleans()):  # touching windows: this one starts where the last ended
            a = stations[2 * i - 1]
        mass = draw(st.floats(5e-3, 0.2))
        k = draw(st.floats(1e6, 5e7))
        law = draw(st.sampled_from(["half-sine", "elastic-plastic"]))
        stacks_on = comps[-1].name if comps and draw(st.booleans()) else None
        if stack == "geometric" and stacks_on and (law, comps[-1].contact) != ("elastic-plastic",) * 2:
            stacks_on = None  # geometric stacking: both bodies of a pair elastic-plastic
        extra = {}
        if law == "half-sine":
            e = draw(st.floats(0.05, 0.95))
            extra["contact_duration"] = (1 + e) * math.pi / 2 * math.sqrt(mass / k)
        else:
            extra["yield_force"] = draw(st.floats(0.05, 0.5)) * k * 1e-3  # yields within 0.05-0.5 mm
            extra["hardening"] = draw(st.floats(0.0, 0.5)) * k
            if draw(st.booleans()):
                extra["unloading_stiffness"] = draw(st.floats(1.0, 3.0)) * k
            if draw(st.booleans()):
                extra["hardening_exponent"] = draw(st.floats(0.5, 2.0))
        comps.append(
            dsm_jax.Component(
                name=f"c{i}",
                start=metres(draw, a),
                end=metres(draw, b),
                mass=mass,
                stiffness=k,
                contact=law,
                stacks_on=stacks_on,
                **extra,
            )
        )
    projectile = dsm_jax.make_projectile(length, segments, distribution, comps, name="random drone")
    on_rigid = draw(st.booleans()) if rigid is None else rigid
    if on_rigid:
        target = dsm_jax.RigidTarget()
    else:
        target = dsm_jax.DeformableTarget(
            mass=draw(st.floats(0.2, 20.0)),
            stiffness=draw(st.floats(1e5, 1e7)),
            damping=draw(st.floats(0, 200)),
        )
    stacked = any(c.stacks_on for c in comps)
    geometric = stacked and stack == "geometric"
    x_plas = 0.0 if geometric else metres(draw, draw(st.integers(0, 10)))  # geometric: no x_plas
    stacking = "geometric" if geometric else "offset"
    model = dsm_jax.DroneStrikeModel(projectile, target, stacking=stacking, x_plas=x_plas)
    velocity = draw(st.floats(20.0, 150.0))
    info = {"rigid": on_rigid, "stacked": stacked, "components": comps}
    return dsm_jax.Scenario(model=model, velocity=velocity, name="random drone"), info


def solved(scenario):
    """The prediction and whether the impact ran past the grid; a `SolveError` fails the test."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            p = dsm_jax.simulate(scenario)
        except dsm_jax.SolveError as error:
            pytest.fail(f"a valid drone did not solve at default settings: {error}")
    running = any(issubclass(w.category, dsm_jax.DurationWarning) for w in caught)
    return p, running


def check_finite(p) -> None:
    assert np.all(np.isfinite(p.force)), "silent NaN in the force"
    for key in ("peak_force", "peak_time", "impulse", "max_deflection"):
        assert np.isfinite(getattr(p, key)), key
    reached = np.asarray(p.reached)
    assert np.all(np.isfinite(np.asarray(p.contact_time)[reached]))
    assert np.all(np.isfinite(np.asarray(p.component_peak)))


def check_drone(scenario, info) -> None:
    p, running = solved(scenario)
    check_finite(p)
    if info["rigid"] and not info["stacked"] and not running:
        model = scenario.model
        reached = np.asarray(p.reached)
        e = np.asarray(p.restitution)
        m = np.asarray(model.projectile.components.mass)
        V = np.asarray(p.contact_velocity)
        rebound = float(np.sum(np.where(reached, e * m * V, 0.0))) if m.size else 0.0
        given_up = float(model.projectile.total_mass) * scenario.velocity + rebound
        assert float(p.impulse) == pytest.approx(given_up, rel=5e-3), (float(p.impulse), given_up)


@pytest.mark.slow
@SLOW
@given(drones())
def test_random_drones_many(drone):
    check_drone(*drone)
    # Most drones are a structure of their own: release their compiled programs (the
    # persistent cache still serves a repeat). Kept in memory, hundreds of them exhaust the
    # kernel's memory-map limit (vm.max_map_count 65,530): LLVM "Cannot allocate memory" after
    # about 300 drones in one process.
    jax.clear_caches()


def check_against_sharp(scenario) -> None:
    ts = dsm_jax.time_grid(scenario)
    try:
        p = dsm_jax.simulate(scenario, ts=ts, warn=False)
    except dsm_jax.SolveError as error:
        pytest.fail(f"a valid drone did not solve at default settings: {error}")
    sharp = sharp_simulate(case_from_model(scenario.model), scenario.velocity, ts, rtol=1e-9)
    model = scenario.model
    length, eps = float(model.projectile.length), float(model.smoothing)
    dt, end = ts[1] - ts[0], sharp["t_crush_end"]
    # The smoothed switches (MODEL.md 6) differ from the sharp ones within their bands: the
    # crush end's latch ends the load over eps T (T = L / v_i) after the sharp stop and the
    # end of the projectile is rounded over its last eps L (the largest smoothing error, where
    # a nearly consumed drone's force falls within a few samples); an elastic-plastic body's
    # contact switches on over eps L of travel. Measured: a 50 mm, 0.5 g, 20 N drone at 20 m/s
    # has 8.3 N of its 24 N peak 0.1 us after the sharp stop; a 50 mm, 1 kg/m one at 20 m/s is
    # off by 10 %, 6.8 %, 2.4 % of the peak at eps = 0.02, 0.005, 0.001 over its tail, 2.2e-4
    # elsewhere; a 95 mm drone's body at 39 m/s is 1.3 % of the peak off 1 us before its sharp
    # contact. Those samples are checked through the impulse; the curve everywhere else.
    band = (sharp["s"] >= length * (1 - 3 * eps)) & (ts <= end + dt)
    band |= np.abs(ts - end) <= eps * length / scenario.velocity + dt
    for t0, v0 in zip(sharp["t0"], sharp["V"], strict=True):
        if np.isfinite(t0) and v0 != 0:
            band |= np.abs(ts - t0) <= eps * length / abs(v0) + dt
    assert np.mean(band) < 0.2  # the bands are narrow: the comparison is not vacuous
    assert error_within_one_sample(p.force[~band], sharp["force"][~band]) < 0.01
    # The sharp trapezoid misses up to half a sample of a jump; the library integrates its steps.
    impulse = np.trapezoid(sharp["force"], ts)
    assert float(p.impulse) == pytest.approx(impulse, rel=5e-3, abs=np.max(sharp["force"]) * dt)


@pytest.mark.slow
@settings(
    max_examples=int(os.environ.get("DSM_JAX_SHARP_DRONES", "3")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
    phases=[Phase.explicit, Phase.generate],  # no shrinking: each drone compiles anew
)
@given(drones())
def test_random_drones_against_the_sharp_reference_many(drone):
    check_against_sharp(drone[0])
