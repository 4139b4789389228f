"""Calibration: study validation before any fit, bounded transforms, identifiability, recovery."""

import dataclasses
import json
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

import dsm_jax
from dsm_jax import ConfigError
from dsm_jax._analysis.calibration.fit import to_physical, to_unconstrained
from dsm_jax._cli.main import main
from dsm_jax._io.calibration_study import load_study

ROOT = Path(__file__).parents[1]
MOTOR = ROOT / "reference_curves" / "motor.toml"

STUDY = """
[study]
config = "{config}"
output = "out"

[[study.curve]]
file = "{curve}"
velocity = "100 m/s"

[parameters.k_e]
initial = "10000 kN/m"
bounds = ["2000 kN/m", "50000 kN/m"]
[parameters.t_f]
initial = "0.1 ms"
bounds = ["0.03 ms", "0.3 ms"]

[fit]
starts = 3
max_steps = 300
"""


def write_curve(path, t, f):
    np.savetxt(path, np.c_[t, f], delimiter=",", header="time_s,force_N", comments="")


@pytest.fixture()
def study_dir(tmp_path):
    """The half-sine pulse of MODEL.md 2.3 for one motor at the nose: V sqrt(k m) sin(pi t / t_f)."""
    t = np.linspace(0, 0.3e-3, 301)
    f = 100.0 * np.sqrt(12701.2e3 * 0.0423) * np.sin(np.pi * np.clip(t / 0.107e-3, 0, 1))
    write_curve(tmp_path / "curve.csv", t, f)
    return tmp_path


def write_study(folder, text=STUDY, **fmt):
    fmt = {"config": MOTOR.as_posix(), "curve": "curve.csv", **fmt}
    path = folder / "study.toml"
    path.write_text(text.format(**fmt))
    return path


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (("[parameters.t_f]", "[parameters.t_fall]"), ["t_fall", "unknown parameter"]),
        (('["2000 kN/m"', '["-2000 kN/m"'), ["bounds[0]", ">= 0"]),
        (('initial = "10000 kN/m"', 'initial = "60000 kN/m"'), ["initial", "inside bounds"]),
        (('initial = "10000 kN/m"', 'initial = "10000 kN"'), ["initial", "not a stiffness"]),
        (("starts = 3", "starts = -1"), ["fit.starts", "positive integer"]),
        (('velocity = "100 m/s"', 'velocity = "-100 m/s"'), ["velocity", "> 0"]),
        (("[fit]", '[fit]\nmethod = "bfgs"'), ["fit.method", "adam"]),
        (("[fit]", "[fit]\nlearning_rate = 0.1\nschedule = 1"), ["fit.schedule", "unknown key"]),
    ],
)
def test_bad_study_fails_before_fit(study_dir, edit, words):
    path = write_study(study_dir, STUDY.replace(*edit))
    with pytest.raises(ConfigError) as info:
        dsm_jax.calibrate(path)
    for w in words:
        assert w in str(info.value)


def test_missing_curve_and_bad_curves(study_dir):
    with pytest.raises(ConfigError, match="no such file"):
        dsm_jax.calibrate(write_study(study_dir, curve="nope.csv"))
    t = np.linspace(0, 1e-4, 11)
    f = np.sin(t / 1e-4 * np.pi)
    f[4] = np.nan
    write_curve(study_dir / "nan.csv", t, f)
    with pytest.raises(ConfigError, match="study.curve\\[0\\].*(NaN|non-finite|nan)"):
        dsm_jax.calibrate(write_study(study_dir, curve="nan.csv"))
    t[5] = t[4]
    write_curve(study_dir / "dup.csv", t, np.sin(t))
    with pytest.raises(ConfigError, match="study.curve\\[0\\]"):
        dsm_jax.calibrate(write_study(study_dir, curve="dup.csv"))


def test_target_parameter_needs_deformable_target(study_dir):
    text = STUDY + '\n[parameters.k_t]\ninitial = "1000 kN/m"\nbounds = ["100 kN/m", "5000 kN/m"]\n'
    with pytest.raises(ConfigError, match="k_t.*deformable"):
        dsm_jax.calibrate(write_study(study_dir, text))


def test_transforms_respect_bounds():
    lower, upper = jnp.asarray([2e6, 0.0]), jnp.asarray([5e7, 0.02])
    log = jnp.asarray([True, False])
    for u in (-1e3, -30.0, 0.0, 30.0, 1e3):
        x = np.asarray(to_physical(jnp.full(2, u), lower, upper, log))
        assert np.all(x >= np.asarray(lower)) and np.all(x <= np.asarray(upper))
    x = np.array([1.27e7, 0.008])
    back = to_physical(jnp.asarray(to_unconstrained(x, lower, upper, log)), lower, upper, log)
    np.testing.assert_allclose(back, x, rtol=1e-9)


def test_existing_output_is_not_overwritten(study_dir, capsys):
    out = study_dir / "out"
    out.mkdir()
    (out / "report.json").write_text("{}")
    assert main(["calibrate", str(write_study(study_dir))]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "report.json").read_text() == "{}"


@pytest.mark.slow
def test_single_motor_recovery_and_identifiability(study_dir):
    """k_e, t_f of a half-sine recovered from three starts; x_plas (nothing stacks) flagged."""
    text = STUDY + '\n[parameters.x_plas]\ninitial = "5 mm"\nbounds = ["0 mm", "20 mm"]\n'
    result = dsm_jax.calibrate(write_study(study_dir, text), output=study_dir / "out")
    assert result.parameters["k_e"]["value"] == pytest.approx(12701.2e3, rel=2e-2)
    assert result.parameters["t_f"]["value"] == pytest.approx(0.107e-3, rel=2e-2)
    assert result.parameters["x_plas"]["stderr"] is None
    assert "not identifiable" in result.parameters["x_plas"]["identifiability"]
    good = [s for s in result.starts if s["loss"] < 1e-6]
    assert len(good) >= 3
    for s in good:
        assert s["values"]["k_e"] == pytest.approx(12701.2e3, rel=2e-2)
    report = json.loads((study_dir / "out" / "report.json").read_text())
    assert report["parameters"]["k_e"]["unit"] == "N/m"
    assert report["curves"][0]["r2"] > 0.999
    assert (study_dir / "out" / "fit.png").stat().st_size > 10_000


TRUTH = {"k_e": 9.0e6, "t_f": 0.125e-3, "x_plas": 11e-3, "burst_scale": 1.6, "time_shift": 20e-6}

RECOVERY_STUDY = """
[study]
config = "{config}"

[[study.curve]]
file = "curve.csv"
velocity = "107.4 m/s"

[parameters.k_e]
initial = "20000 kN/m"
bounds = ["2000 kN/m", "50000 kN/m"]
[parameters.t_f]
initial = "0.06 ms"
bounds = ["0.03 ms", "0.3 ms"]
[parameters.x_plas]
initial = "2 mm"
bounds = ["0 mm", "20 mm"]
[parameters.burst_scale]
initial = 0.5
bounds = [0.2, 5.0]
[parameters.time_shift]
initial = "0 ms"
bounds = ["-0.05 ms", "0.05 ms"]

[fit]
method = "{method}"
starts = 6
max_steps = {max_steps}
"""


@pytest.fixture(scope="module")
def recovery_dir(tmp_path_factory):
    """A substitute-structure curve made by the model with known parameters, first contact
    20 us after t = 0, plus white noise of 0.05 % of the peak (seeded). The noise is chosen so that the 2 %
    band is >= 5 Gauss-Newton standard errors of every parameter: the burst-load scale, seen
    only through the ~1.5 kN crush plateau, is the least determined (stderr 0.6 % at 0.1 %
    noise, 6 % at 1 % noise, where the data no longer pin it to 2 %)."""
    import dataclasses

    folder = tmp_path_factory.mktemp("recovery")
    sc = dsm_jax.load_config(ROOT / "reference_curves" / "substitute.toml")
    model = sc.model
    comp = model.projectile.components
    comp = dataclasses.replace(
        comp,
        stiffness=jnp.full_like(comp.stiffness, TRUTH["k_e"]),
        duration=jnp.full_like(comp.duration, TRUTH["t_f"]),
    )
    structure = dataclasses.replace(model.projectile.structure, burst_scale=jnp.asarray(TRUTH["burst_scale"]))
    projectile = dataclasses.replace(model.projectile, components=comp, structure=structure)
    model = dataclasses.replace(model, projectile=projectile, x_plas=jnp.asarray(TRUTH["x_plas"]))
    t = np.arange(0, 1.2e-3 + 1e-9, 2e-6)
    shift = TRUTH["time_shift"]
    pred = dsm_jax.simulate(sc.replace(model=model), 107.4, t[t >= shift] - shift, warn=False)
    f = np.zeros_like(t)
    f[t >= shift] = pred.force
    rng = np.random.default_rng(7)
    f += 5e-4 * f.max() * rng.standard_normal(t.size)
    write_curve(folder / "curve.csv", t, f)
    return folder


@pytest.mark.slow
@pytest.mark.parametrize(("method", "max_steps"), [("levenberg-marquardt", 200)])
def test_recovery_with_noise_and_shift_from_poor_starts(recovery_dir, method, max_steps):
    """Every free parameter within 2 % from >= 3 starts (the given one is poor: 2x off). Adam
    (6 x 2000 steps, 2.5-3 min of CI's slow step) passed too and is left out of CI; its fits
    are checked on the motor studies (test_virtual_motor_curves_reach_r2_099_with_the_contact_law)."""
    path = recovery_dir / f"{method}.toml"
    path.write_text(
        RECOVERY_STUDY.format(config=(ROOT / "reference_curves" / "substitute.toml").as_posix(), method=method,
                              max_steps=max_steps)
    )  # fmt: skip
    result = dsm_jax.calibrate(path)
    for name, value in TRUTH.items():
        fitted = result.parameters[name]
        assert fitted["value"] == pytest.approx(value, rel=2e-2), name
        # The error bars are honest: the truth lies within 4 standard errors.
        assert abs(fitted["value"] - value) < 4 * fitted["stderr"], name
    hits = [s for s in result.starts if all(abs(s["values"][k] / v - 1) < 2e-2 for k, v in TRUTH.items())]
    assert len(hits) >= 3
    assert result.curves[0]["r2"] > 0.99


def test_fixed_parameter_errors(study_dir):
    text = STUDY + '\n[parameters.time_shift]\nvalue = "0.01 ms"\n'
    with pytest.raises(ConfigError, match="time_shift.*study.curve.time_shift"):
        dsm_jax.calibrate(write_study(study_dir, text))
    text = STUDY.replace('[parameters.k_e]\ninitial = "10000 kN/m"\nbounds = ["2000 kN/m", "50000 kN/m"]',
                         '[parameters.k_e]\nvalue = "-5 kN/m"')  # fmt: skip
    with pytest.raises(ConfigError, match="parameters.k_e.value.*>= 0"):
        dsm_jax.calibrate(write_study(study_dir, text))
    text = STUDY.replace('[parameters.k_e]\ninitial = "10000 kN/m"\nbounds = ["2000 kN/m", "50000 kN/m"]',
                         '[parameters.k_e]\nvalue = "12701.2 kN/m"\ncomponent = "rotor"')  # fmt: skip
    with pytest.raises(ConfigError, match="rotor.*no such component"):
        dsm_jax.calibrate(write_study(study_dir, text))


@pytest.mark.slow
def test_fixed_stiffness_leaves_duration_to_fit(study_dir):
    """k_e fixed at its true value (value = ...): t_f alone is fitted and recovered."""
    text = STUDY.replace('[parameters.k_e]\ninitial = "10000 kN/m"\nbounds = ["2000 kN/m", "50000 kN/m"]',
                         '[parameters.k_e]\nvalue = "12701.2 kN/m"')  # fmt: skip
    result = dsm_jax.calibrate(write_study(study_dir, text))
    assert result.parameters["k_e"] == {
        "value": pytest.approx(12701.2e3),
        "unit": "N/m",
        "stderr": None,
        "at_bound": False,
        "fixed": True,
    }
    assert result.parameters["t_f"]["value"] == pytest.approx(0.107e-3, rel=1e-3)


@pytest.mark.slow
def test_virtual_motor_curves_reach_r2_099_with_the_contact_law():
    """Issue 13: with the elastic-plastic contact law (MODEL.md 9.1) the single-motor virtual
    curves at 80/100/120 m/s reach R^2 >= 0.99 in one joint fit from the study's generic start
    (the half-sine reaches 0.89-0.90: calibration/README.md). The generic start alone: the
    study's other seven starts only guard against a poor one, and cost seven times as much."""
    study = load_study(ROOT / "calibration" / "motor_elastic_plastic.toml")
    study = dataclasses.replace(study, fit=dataclasses.replace(study.fit, starts=1))
    result = dsm_jax.calibrate(study)
    assert [c["r2"] >= 0.99 for c in result.curves] == [True, True, True]


@pytest.mark.slow
def test_virtual_substitute_curves_reach_r2_097_jointly_with_geometric_stacking():
    """Issue 13: the substitute structure's rigid-target curves (90/100/107.4 m/s) reach
    R^2 >= 0.97 each in one joint fit with elastic-plastic motors stacked geometrically (the
    motor law from the single-motor study; the half-sine's joint fit reaches 0.69-0.78, and its
    R^2 >= 0.9 on one curve was never met: the strict xfail this replaces)."""
    result = dsm_jax.calibrate(ROOT / "calibration" / "substitute_ep_joint.toml")
    assert [c["r2"] >= 0.97 for c in result.curves] == [True, True, True]


@pytest.mark.parametrize("path", sorted((ROOT / "calibration").glob("*.toml")), ids=lambda p: p.stem)
def test_shipped_studies_load(path):
    """Every study of calibration/ reads (curves, config, parameters) without a solve, and its
    stored result is the one it writes."""
    study = load_study(path)
    assert study.curves and study.output is not None
    assert (study.output / "report.json").is_file(), f"{path.name}: no stored result in {study.output}"
