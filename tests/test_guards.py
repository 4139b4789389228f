"""Guards before any solve (memory, scope) and failed solves reported as failures (issue 15).

- Memory: a grid too large for the limit is refused at once with the estimate, by `simulate`,
  `evaluate_cases` and sweep studies (CLI: exit 2, no output file).
- Scope: velocities outside the model's stated 20-150 m/s (MODEL.md introduction) and a
  half-sine restitution `e = 2 t_f sqrt(k_e/m)/pi - 1` outside `[0, 1]` make an impact not
  valid, in `classify`, the diagnostics and the sweep table.
- Failures: a case whose solve fails is a row with `status = "failed"` and NaN outputs (the
  others are kept; the CLI exits 3), a `SolveError` naming its inputs in the APIs, never a result.
"""

import math
import textwrap
import warnings

import numpy as np
import pytest

import dsm_jax
from dsm_jax._cli.main import main
from dsm_jax._io.sweep_study import read_table
from dsm_jax._physics.target import DeformableTarget
from dsm_jax._solver.simulate import memory_estimate, memory_limit
from tests.helpers import MOTOR_MASS, MOTOR_STIFFNESS, PLATE, motor, substitute_projectile

K6 = "substitute_rigid_k6"


@pytest.fixture(scope="module")
def k6():
    return dsm_jax.preset(K6)


def stiff_light_plate(max_steps=1024) -> dsm_jax.Scenario:
    """A stiff, light, undamped plate: its period (0.6 us) needs far more than 1024 steps."""
    target = DeformableTarget(mass=0.001, stiffness=1e10, damping=0.0)
    model = dsm_jax.DroneStrikeModel(substitute_projectile(), target, max_steps=max_steps)
    return dsm_jax.Scenario(model=model, velocity=100.0, name="stiff light plate")


# --- memory ----------------------------------------------------------------------------------


def test_memory_limit_parsing(monkeypatch):
    monkeypatch.delenv("DSM_JAX_MAX_MEMORY", raising=False)
    assert memory_limit("2 GB") == 2 * 2**30 and memory_limit("512M") == 512 * 2**20
    assert memory_limit(1e6) == 1_000_000
    physical = __import__("os").sysconf("SC_PAGE_SIZE") * __import__("os").sysconf("SC_PHYS_PAGES")
    assert memory_limit() == physical // 2
    monkeypatch.setenv("DSM_JAX_MAX_MEMORY", "3k")
    assert memory_limit() == 3072
    monkeypatch.setenv("DSM_JAX_MAX_MEMORY", "lots")
    with pytest.raises(dsm_jax.ConfigError, match=r"DSM_JAX_MAX_MEMORY = 'lots': must be a number of bytes"):
        memory_limit()
    with pytest.raises(dsm_jax.ConfigError, match=r"max_memory = -1: must be > 0"):
        memory_limit(-1)


def test_memory_estimate_counts_the_grid_the_cases_and_the_saved_steps(k6):
    model = k6.model
    one = memory_estimate(model, 1, 1000, chunk=1024, kept=4)
    # kept arrays grow with cases x samples, the working set with the cases solved at once
    assert memory_estimate(model, 2, 1000, chunk=1024, kept=4) == 2 * one
    assert memory_estimate(model, 2000, 1000, chunk=1, kept=0) == memory_estimate(
        model, 1, 1000, chunk=1, kept=0
    )
    assert memory_estimate(model, 1, 2000, chunk=1, kept=4) - one == 1000 * 8 * (4 + 26)


def test_huge_grid_refused_at_once(k6, monkeypatch):
    monkeypatch.delenv("DSM_JAX_MAX_MEMORY", raising=False)
    # 10^10 samples: 2.4 TB, above half of any machine's memory; refused before a grid is built
    with pytest.raises(dsm_jax.ConfigError, match=r"impact.samples = 10000000000: .*estimated memory 2.4 TB"):
        dsm_jax.simulate(k6.replace(samples=10**10))
    monkeypatch.setenv("DSM_JAX_MAX_MEMORY", "1 GB")
    with pytest.raises(
        dsm_jax.ConfigError, match=r"100000000 time samples: estimated memory 24 GB, above the limit"
    ):
        dsm_jax.simulate(k6.replace(samples=100_000_000))
    with pytest.raises(dsm_jax.ConfigError, match=r"ts \(2000000 times\): .*above the limit of 1.05 MB"):
        dsm_jax.simulate(k6, ts=np.linspace(0, 1e-3, 2_000_000), max_memory="1M")


def test_evaluate_cases_refuses_before_any_solve(k6, monkeypatch):
    monkeypatch.setenv("DSM_JAX_MAX_MEMORY", "10 MB")
    values = np.linspace(80.0, 150.0, 4000)[:, None]
    with pytest.raises(dsm_jax.ConfigError, match=r"4000 case\(s\) x 3001 time samples: estimated memory"):
        dsm_jax.evaluate_cases(k6, ["velocity"], values, ts=np.linspace(0, 1.5e-3, 3001), curves=True)


def test_sweep_study_with_a_huge_grid_writes_nothing(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(textwrap.dedent(f"""
        [sweep]
        preset = "{K6}"
        output = "out.csv"
        duration = "2 ms"
        time_points = 100000000
        [sweep.grid]
        velocity = {{ values = ["100 m/s", "120 m/s"] }}
    """))  # fmt: skip
    assert main(["sweep", str(tmp_path / "s.toml")]) == 2
    assert "sweep.time_points = 100000000: 2 case(s) x 100000000 time samples" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [tmp_path / "s.toml"]


# --- scope: velocity range and restitution -------------------------------------------------


@pytest.mark.parametrize("v", [10.0, 19.9, 150.1, 1000.0])
def test_velocity_outside_the_stated_range_is_not_valid(k6, v):
    c = dsm_jax.classify(k6.model, k6.classification, v)
    assert not c.valid and not c.in_velocity_range
    assert any("outside the model's stated range 20-150 m/s" in r for r in c.reasons)
    assert c.as_dict()["in_velocity_range"] is False


def test_velocity_in_range_and_physical_restitution_are_valid(k6):
    c = dsm_jax.classify(k6.model, k6.classification, 107.4)
    assert c.valid and c.in_velocity_range and c.unphysical_restitution == ()


@pytest.mark.slow
@pytest.mark.parametrize("t_f", [0.085e-3, 0.2e-3])
def test_unphysical_half_sine_restitution_is_flagged(t_f):
    e = 2 * t_f * math.sqrt(MOTOR_STIFFNESS / MOTOR_MASS) / math.pi - 1  # -0.063 or 1.21
    assert not 0 <= e <= 1
    proj = dsm_jax.make_projectile(
        0.12,
        [dsm_jax.Segment(0.0, 0.12, 0.0107, 303.45)],
        components=[motor("motor 1", (0.021, 0.045), contact_duration=t_f)],
    )
    model = dsm_jax.DroneStrikeModel(proj, dsm_jax.RigidTarget())
    c = dsm_jax.classify(model, None, 100.0)
    assert not c.valid and c.unphysical_restitution == ("motor 1",)
    assert any(f"'motor 1' e = {e:.4g}" in r for r in c.reasons)
    sc = dsm_jax.Scenario(model=model, velocity=100.0)
    with pytest.warns(dsm_jax.ValidityWarning, match="unphysical restitution"):
        p = dsm_jax.simulate(sc)
    d = p.diagnostics()[0]
    assert d["valid"] is False and d["components"][0]["restitution_physical"] is False
    assert d["components"][0]["restitution"] == pytest.approx(e, rel=1e-12)
    with pytest.warns(dsm_jax.ValidityWarning, match="1 with a half-sine restitution outside"):
        out = dsm_jax.evaluate_cases(sc, ["velocity"], [[100.0]])
    assert not out["valid"][0] and not out["restitution_physical"][0]


@pytest.mark.slow
def test_out_of_range_velocity_in_diagnostics_sweep_and_cli(k6, capsys):
    with pytest.warns(dsm_jax.ValidityWarning, match="stated range"):
        p = dsm_jax.simulate(k6, velocity=np.asarray([100.0, 200.0]))
    rows = p.diagnostics()
    assert [r["in_velocity_range"] for r in rows] == [True, False]
    assert [r["valid"] for r in rows] == [True, False] and rows[1]["reasons"]
    with pytest.warns(dsm_jax.ValidityWarning, match="1 outside the stated 20-150 m/s"):
        out = dsm_jax.evaluate_cases(k6, ["velocity"], [[100.0], [200.0]])
    assert list(out["in_velocity_range"]) == [True, False] and list(out["valid"]) == [True, False]
    assert main(["predict", "--preset", K6, "--velocity", "1000"]) == 0
    captured = capsys.readouterr()
    assert "outside the model's stated range 20-150 m/s" in captured.err
    assert "False" in captured.out.splitlines()[1]  # the valid column


def test_unreached_component_explained(k6, capsys):
    # at 20 m/s the rear part stops (v = 0) before the crush front reaches motor 2 at 66 mm
    with pytest.warns(dsm_jax.ValidityWarning):
        p = dsm_jax.simulate(k6.replace(duration=8e-3), velocity=20.0)
    (row,) = p.diagnostics()
    assert math.isfinite(row["crush_end_s"])
    m1, m2 = row["components"]
    assert m1["note"] == "" and math.isfinite(m1["t0_s"])
    assert math.isnan(m2["t0_s"]) and m2["note"].startswith("not reached: the rear part stopped")
    # the preset's 1.5 ms end before that: not reached within the simulated time
    with pytest.warns((dsm_jax.ValidityWarning, dsm_jax.DurationWarning)):
        short = dsm_jax.simulate(k6, velocity=20.0).diagnostics()[0]["components"][1]
    assert short["note"].startswith("not reached within the simulated time (1.5 ms)")
    assert main(["predict", "--preset", K6, "--velocity", "20"]) == 0
    assert "not reached within the simulated time" in capsys.readouterr().out


def test_simulate_warns_when_the_impact_outlasts_the_grid():
    """A grid that ends while the motors are still loading warns, naming the velocities;
    the preset's own grid, on which the impact is over, does not."""
    k6, v = dsm_jax.preset(K6), np.array([95.0, 105.0])
    ts = dsm_jax.time_grid(k6)
    with warnings.catch_warnings():
        warnings.simplefilter("error", dsm_jax.DurationWarning)
        dsm_jax.simulate(k6, velocity=v, ts=ts)
    with pytest.warns(dsm_jax.DurationWarning, match=r"at v_i = 95, 105 m/s the impact is still going on"):
        dsm_jax.simulate(k6, velocity=v, ts=ts * (0.2e-3 / ts[-1]))  # the same program


# --- failures kept and reported ---------------------------------------------------------------


def plate_cases():
    """Two cases on a plate: the paper's (solves) and a stiff light one (hits max_steps = 1024)."""
    model = dsm_jax.DroneStrikeModel(substitute_projectile(), DeformableTarget(**PLATE))
    sc = dsm_jax.Scenario(model=model, velocity=100.0, name="plate")
    values = np.asarray([[PLATE["stiffness"], PLATE["mass"], 40.0], [1e10, 0.001, 0.0]])
    return sc, ["k_t", "m_t", "c_t"], values


@pytest.mark.slow
def test_failed_cases_kept_as_failed_rows():
    sc, names, values = plate_cases()
    with pytest.raises(
        dsm_jax.SolveError, match=r"failed for 1 of 2 cases: case 1 \(k_t = 1e\+10 N/m, m_t = 0.001"
    ):
        dsm_jax.evaluate_cases(sc, names, values)
    out = dsm_jax.evaluate_cases(sc, names, values, failures="keep")
    assert list(out["status"]) == ["ok", "failed"]
    assert out["error"][0] == "" and "maximum number of solver steps" in out["error"][1]
    for key in ("peak_force_N", "impulse_Ns", "max_deflection_m", "peak_motor_1_N"):
        assert np.isfinite(out[key][0]) and np.isnan(out[key][1]), key
    # the case that solved is that of a study of the same width without the failing one (a
    # batch of another width is another program, whose round-off can move a step: 1.2e-9)
    alone = dsm_jax.evaluate_cases(sc, names, values[[0, 0]])
    assert out["peak_force_N"][0] == pytest.approx(alone["peak_force_N"][0], rel=1e-12)
    with pytest.raises(dsm_jax.ConfigError, match=r"failures = 'skip': must be 'raise' or 'keep'"):
        dsm_jax.evaluate_cases(sc, names, values, failures="skip")


def write_plate_study(tmp_path, extra=""):
    (tmp_path / "plate.toml").write_text(textwrap.dedent("""
        [impact]
        velocity = "100 m/s"
        [projectile]
        length = "120 mm"
        [[projectile.segment]]
        start = "0 mm"
        end = "120 mm"
        mass = "10.7 g"
        burst_load = "303.45 N"
        [[projectile.component]]
        name = "motor 1"
        start = "21 mm"
        end = "45 mm"
        mass = "42.3 g"
        stiffness = "12701.2 kN/m"
        contact_duration = "0.107 ms"
        [target]
        type = "deformable"
        mass = "0.197 kg"
        stiffness = "2487 kN/m"
        damping = "40 N*s/m"
    """))  # fmt: skip
    (tmp_path / "s.toml").write_text(textwrap.dedent("""
        [sweep]
        config = "plate.toml"
        output = "out.csv"
        [sweep.grid]
        k_t = { values = ["2487 kN/m", "1e7 kN/m"] }
        m_t = { values = ["0.197 kg", "1 g"] }
    """) + extra)  # fmt: skip
    return tmp_path / "s.toml"


@pytest.mark.slow
def test_sweep_cli_writes_every_case_and_exits_3_on_failures(tmp_path, capsys):
    study = write_plate_study(tmp_path)
    assert main(["sweep", str(study)]) == 3
    err = capsys.readouterr().err
    # The 1e10 N/m plate needs more than 1,024 steps: with 0.197 kg (period 28 us) the retry
    # with 8,192 solves it; with 1 g (2 us) that is too few too.
    assert "the solve failed for 1 of 4 cases" in err and "maximum number of solver steps" in err
    assert "case 3 (plate: k_t_N_m = 1e+10, m_t_kg = 0.001, velocity_m_s = 100)" in err
    t = read_table(tmp_path / "out.csv")
    assert list(t["status"]) == ["ok", "ok", "ok", "failed"]
    assert np.all(np.isfinite(t["peak_force_N"][:3])) and np.isnan(t["peak_force_N"][3])
    assert "maximum number of solver steps" in t["error"][3] and t["error"][0] == ""


def test_study_model_table_overrides_a_preset(tmp_path):
    (tmp_path / "s.toml").write_text(textwrap.dedent(f"""
        [sweep]
        presets = ["{K6}", "substitute_plate_k10"]
        [sweep.grid]
        velocity = {{ values = ["100 m/s"] }}
        [model]
        max_steps = 8192
        rtol = 1e-7
    """))  # fmt: skip
    study = dsm_jax.load_sweep(tmp_path / "s.toml")
    for _, sc in study.scenarios:
        assert sc.model.max_steps == 8192 and sc.model.rtol == 1e-7
    assert dsm_jax.preset(K6).model.max_steps == 1024  # the preset itself unchanged
    for bad, match in (
        ("max_steps = 8", r"model.max_steps = 8: must be >= 16"),
        ("max_step = 8", r"model.max_step: unknown key"),
        ("burst_scale = 2", r"model.burst_scale: not an option of a study's \[model\]; vary it as an input"),
    ):
        text = (tmp_path / "s.toml").read_text().split("[model]")[0] + "[model]\n" + bad + "\n"
        (tmp_path / "t.toml").write_text(text)
        with pytest.raises(dsm_jax.ConfigError, match=match):
            dsm_jax.load_sweep(tmp_path / "t.toml")


@pytest.mark.slow
def test_study_model_table_lets_the_failing_case_solve(tmp_path):
    study = write_plate_study(tmp_path, "[model]\nmax_steps = 65536\n")
    assert main(["sweep", str(study)]) == 0
    t = read_table(tmp_path / "out.csv")
    assert set(t["status"]) == {"ok"} and np.all(np.isfinite(t["peak_force_N"]))


@pytest.mark.slow
def test_sensitivity_of_a_failed_solve_is_a_solve_error(tmp_path, capsys):
    sc = stiff_light_plate()
    with pytest.raises(
        dsm_jax.SolveError, match=r"sensitivity solve failed .* k_t = 1e\+10 N/m.*No derivatives"
    ):
        dsm_jax.local_sensitivity(sc, ["velocity", "k_t"])
    write_plate_study(tmp_path)
    (tmp_path / "sens.toml").write_text(textwrap.dedent("""
        [sensitivity]
        config = "plate.toml"
        output = "sens.json"
        inputs = ["velocity", "k_t"]
        [model]
        max_steps = 16
    """))  # fmt: skip
    text = (tmp_path / "plate.toml").read_text()
    (tmp_path / "plate.toml").write_text(
        text.replace('stiffness = "2487 kN/m"', 'stiffness = "1e7 kN/m"').replace('"0.197 kg"', '"1 g"')
    )
    assert main(["sensitivity", str(tmp_path / "sens.toml")]) == 3
    assert "sensitivity solve failed" in capsys.readouterr().err
    assert not (tmp_path / "sens.json").exists() and not list(tmp_path.glob("*.png"))


@pytest.mark.slow
def test_design_study_of_a_failed_solve_is_a_solve_error():
    sc = stiff_light_plate()
    with pytest.raises(dsm_jax.SolveError, match=r"design study's solve failed at the initial design"):
        dsm_jax.minimise_peak_force(sc, 100.0, ["burst_scale"], {"burst_scale": (0.5, 2.0)}, steps=2)
