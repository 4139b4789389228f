"""The synthetic virtual-test generator (dsm_reference/virtual_test.py) and its shipped curves.

The generator is an independent 1-D multi-body impact model (not the DSM): these tests check
its integrator and bookkeeping on small, coarse cases and that the shipped files are complete,
consistent with their metadata and reproducible.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from dsm_reference import virtual_test as vt

ROOT = Path(__file__).resolve().parents[1]
CURVES = ROOT / "reference_curves"


#: A coarse substitute structure: 30 shell nodes, the shipped physics otherwise.
COARSE_SHELL = dataclasses.replace(vt.ShellModel(), nodes=30)


def coarse_substitute(target=None, **changes):
    base = vt.case_by_name("ss_rigid_v100")
    case = dataclasses.replace(base, name="coarse", shell=COARSE_SHELL, duration=1.6e-3)
    if target is not None:
        case = dataclasses.replace(case, target=target, duration=2.0e-3)
    return dataclasses.replace(case, **changes)


@pytest.fixture(scope="module")
def coarse_rigid():
    return vt.run(coarse_substitute())


@pytest.fixture(scope="module")
def coarse_plate():
    return vt.run(coarse_substitute(target=vt.PLATE))


# --- the generator's physics -------------------------------------------------------------------


@pytest.mark.parametrize("which", ["coarse_rigid", "coarse_plate"])
def test_momentum_balance_rebound_included(which, request):
    result = request.getfixturevalue(which)
    mo = result.checks["momentum"]
    # rebound included: the motors fly back, so the force's impulse exceeds the initial momentum
    assert mo["final_momentum_Ns"] < 0.0
    assert mo["momentum_lost_Ns"] > mo["initial_momentum_Ns"]
    # the leapfrog conserves momentum exactly: impulse over the steps = momentum lost
    assert abs(mo["rel_error_steps"]) < 1e-12
    # the sampled curve (1 us) integrates to the momentum lost within a fraction of a percent
    assert abs(mo["rel_error_samples"]) < 2e-3
    t, f = result.t, result.force
    impulse = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))
    assert impulse == pytest.approx(mo["momentum_lost_Ns"], rel=2e-3)
    assert result.checks["event_complete"]


def test_deformable_target_side_balance(coarse_plate):
    mo = coarse_plate.checks["momentum"]
    # impulse on the target = its momentum at the end + impulse of its spring and damper
    side = mo["target_momentum_end_Ns"] + mo["target_support_impulse_Ns"]
    assert side == pytest.approx(mo["impulse_steps_Ns"], rel=1e-10)
    assert coarse_plate.checks["max_target_displacement_m"] > 1e-3  # the plate really moves


@pytest.mark.parametrize("which", ["coarse_rigid", "coarse_plate"])
def test_energy_balance(which, request):
    en = request.getfixturevalue(which).checks["energy"]
    assert abs(en["rel_residual"]) < 1e-3
    for key in ("crush_dissipation_J", "motor_plastic_J", "pile_damping_J", "fracture_J", "target_damping_J"):
        assert en[key] >= -1e-9 * en["initial_kinetic_J"], key
    # most of the energy goes into flattening the motors; the shell's crush takes the rest
    assert en["motor_plastic_J"] > 0.5 * en["initial_kinetic_J"]
    assert en["crush_dissipation_J"] > 0.0


def test_single_elastic_body_on_load_cell_is_the_closed_form_half_sine():
    """A rigid mass on a linear spring (elastic contact in series with the load cell)."""
    contact = dataclasses.replace(vt.MotorContact(), yield_force=math.inf)
    case = dataclasses.replace(vt.case_by_name("motor_rigid_v100"), name="elastic", contact=contact)
    result = vt.run(case)
    m, v = case.motors[0].mass, case.velocity
    k = (
        contact.stiffness
        * case.target.load_cell_stiffness
        / (contact.stiffness + case.target.load_cell_stiffness)
    )
    omega = math.sqrt(k / m)
    t_c = math.pi / omega
    inside = result.t <= t_c
    exact = np.where(inside, v * math.sqrt(k * m) * np.sin(omega * result.t), 0.0)
    peak = v * math.sqrt(k * m)
    assert np.max(np.abs(result.force - exact)) < 2e-3 * peak
    assert result.checks["peak_force_N"] == pytest.approx(peak, rel=1e-3)
    motor = result.checks["motors"][0]
    assert motor["contact_end_s"] == pytest.approx(t_c, abs=2 * result.checks["time_step_s"])
    assert motor["final_velocity_m_s"] == pytest.approx(-v, rel=5e-4)  # restitution 1 (exit between steps)
    assert motor["permanent_set_m"] == 0.0
    assert result.checks["energy"]["motor_plastic_J"] == 0.0
    assert abs(result.checks["energy"]["rel_residual"]) < 1e-3


def test_plastic_motor_restitution_and_permanent_set():
    result = vt.run(vt.case_by_name("motor_rigid_v100"))
    motor = result.checks["motors"][0]
    e = -motor["final_velocity_m_s"] / 100.0
    assert 0.1 < e < 0.3
    assert motor["permanent_set_m"] > 1e-3
    assert 0.08e-3 < motor["contact_end_s"] < 0.13e-3  # a pulse of about 0.1 ms
    assert 60e3 < result.checks["peak_force_N"] < 90e3  # V sqrt(k_e m) = 73 kN at 100 m/s


def test_second_motor_contacts_earlier_with_plastic_flattening(coarse_rigid):
    """Motor 2 hits the flattened motor 1 (still in front of the target) earlier than the bare
    geometry says (motor 2 reaching the target itself, the DSM without x_plas)."""
    motors = tuple(dataclasses.replace(m, stacks_on=None) for m in vt.SUBSTITUTE_MOTORS)
    bare = vt.run(coarse_substitute(motors=motors))
    first, second = coarse_rigid.checks["motors"]
    first_bare, second_bare = bare.checks["motors"]
    assert second["hits"] == "motor 1" and second_bare["hits"] == "target"
    assert first["contact_time_s"] == pytest.approx(first_bare["contact_time_s"])
    # motor 1 is flattened by several millimetres: its permanent set shortens the stack
    length_1 = vt.SUBSTITUTE_MOTORS[0].end - vt.SUBSTITUTE_MOTORS[0].start
    assert 3e-3 < first["permanent_set_m"] < 0.5 * length_1
    # motor 2 meets it earlier than the bare geometry; the time gained corresponds to the
    # height of the flattened motor 1 (plus its rebound drift), well below its bare length
    gain = second_bare["contact_time_s"] - second["contact_time_s"]
    assert gain > 0.0
    offset = gain * second_bare["contact_velocity_m_s"]  # the DSM's x_plas equivalent
    assert length_1 - first["permanent_set_m"] - 5e-3 < offset < length_1 + 5e-3


def test_stable_time_step_is_stated(coarse_rigid):
    ch = coarse_rigid.checks
    assert 0.0 < ch["stability_ratio"] < 1.0
    assert ch["time_step_s"] * ch["substeps_per_sample"] == pytest.approx(1e-6)
    assert ch["time_step_s"] * ch["omega_max_rad_s"] / 2 == pytest.approx(ch["stability_ratio"])


def test_find_peaks_on_a_known_signal():
    t = np.linspace(0.0, 1e-3, 1001)
    f = 10.0 * np.exp(-(((t - 0.2e-3) / 20e-6) ** 2)) + 6.0 * np.exp(-(((t - 0.6e-3) / 20e-6) ** 2))
    peaks = vt.find_peaks(t, f)
    assert [round(p[1] * 1e3, 3) for p in peaks] == [0.2, 0.6]
    assert peaks[0][0] == pytest.approx(10.0, rel=1e-6)


# --- the shipped files ---------------------------------------------------------------------


CASES = vt.shipped_cases()


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_shipped_curve_matches_its_metadata(case):
    csv, meta_path = CURVES / f"{case.name}.csv", CURVES / f"{case.name}.json"
    assert csv.is_file() and meta_path.is_file()
    with csv.open(encoding="utf-8") as fh:
        assert fh.readline().strip() == "time_s,force_N"
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    t, f = data[:, 0], data[:, 1]
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    assert meta["synthetic"] is True
    assert meta["filter"] == "none"
    assert meta["generator_version"] == vt.GENERATOR_VERSION
    assert meta["inputs"]["velocity_m_s"] == case.velocity
    assert meta["sampling_interval_s"] == case.sample_interval
    assert meta["samples"] == t.size
    assert t[0] == 0.0
    np.testing.assert_allclose(np.diff(t), meta["sampling_interval_s"], rtol=1e-4)
    assert t[-1] == pytest.approx(meta["duration_s"], rel=1e-6)
    assert np.all(np.isfinite(f)) and np.all(f >= 0.0)
    assert abs(f[0]) < 1e-3 * f.max() + 1e-9 or case.name.startswith("motor")  # starts at 0 N
    assert np.max(np.abs(f[t >= t[-1] - 50e-6])) < 1e-3 * f.max()  # ends at 0 N
    checks = meta["checks"]
    assert f.max() == pytest.approx(checks["peak_force_N"], rel=1e-6)
    impulse = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))
    assert impulse == pytest.approx(checks["momentum"]["momentum_lost_Ns"], rel=1e-3)
    assert abs(checks["energy"]["rel_residual"]) < 1e-3
    assert checks["event_complete"]
    assert len(checks["motors"]) == len(case.motors)
    assert all(m["contact_time_s"] is not None for m in checks["motors"])


@pytest.mark.parametrize("name", ["motor_rigid_v100", "ss_rigid_v100"])
def test_regenerating_a_shipped_curve_reproduces_it(name, tmp_path):
    result = vt.run(vt.case_by_name(name))
    csv, _ = vt.write_curve(result, tmp_path)
    t_new, f_new = vt.load_curve(csv)
    t_old, f_old = vt.load_curve(CURVES / f"{name}.csv")
    np.testing.assert_array_equal(t_new, t_old)
    np.testing.assert_allclose(f_new, f_old, rtol=1e-6, atol=1e-6 * f_old.max())
    old = json.loads((CURVES / f"{name}.json").read_text(encoding="utf-8"))["checks"]
    assert result.checks["peak_force_N"] == pytest.approx(old["peak_force_N"], rel=1e-9)


@pytest.mark.parametrize("stem", sorted(vt._DSM_FILES))
def test_dsm_input_files_match_the_virtual_tests(stem):
    import dsm_jax

    path = CURVES / f"{stem}.toml"
    assert path.read_text(encoding="utf-8") == vt.dsm_toml(stem)  # written by this generator version
    scenario = dsm_jax.load_config(path)
    family = vt._DSM_FILES[stem][0]
    case = next(c for c in CASES if c.family == family)
    proj = scenario.model.projectile
    total = sum(s.mass for s in case.segments) + sum(m.mass for m in case.motors)
    assert float(proj.total_mass) == pytest.approx(total, rel=1e-9)
    assert float(proj.length) == pytest.approx(case.length, rel=1e-12)
    assert proj.components.names == tuple(m.name for m in case.motors)
    np.testing.assert_allclose(np.asarray(proj.components.start), [m.start for m in case.motors], rtol=1e-12)
    assert scenario.model.hard == (case.target.kind != "rigid")
    if scenario.model.hard:
        assert float(scenario.model.target.mass) == pytest.approx(case.target.mass)
        assert float(scenario.model.target.stiffness) == pytest.approx(case.target.stiffness)
    assert scenario.samples == int(round(case.duration / case.sample_interval)) + 1
