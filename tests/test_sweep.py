"""Batched predictions (sweeps): engine, study files, CLI, shards.

References are independent: single-case `simulate` on models built by hand with
`eqx.tree_at`, `classify` case by case, and the physics of a rigid target (the normal
force scales with `sin(gamma)` and nothing else changes). Batched and single solves differ
by round-off amplified by the adaptive steps (see test_batching.py), so those comparisons
run at rtol 1e-10 and allow 1e-6 of the value; runs through the same compiled program with
the same batch composition (shards with chunk = shard size) must agree exactly.
"""

import json
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import dsm_jax
from dsm_jax._cli.main import main
from dsm_jax._io.sweep_study import read_table, shard_cases, sweep_from_dict
from dsm_jax._solver.summary import time_above
from tests.helpers import K6_VELOCITY, starved, with_options

EXAMPLE = Path(__file__).parents[1] / "examples" / "substitute_k6.toml"
TIGHT = dict(rtol=1e-10, atol=1e-12, max_steps=8192)
TS = np.linspace(0.0, 1.6e-3, 801)
NAMES = ["velocity", "k_e[motor 2]", "gamma"]
DEG = np.pi / 180
VALUES = np.array(
    [
        [88.0, 12701.2e3, 90 * DEG],
        [K6_VELOCITY, 12701.2e3, 90 * DEG],
        [K6_VELOCITY, 12701.2e3, 30 * DEG],
        [K6_VELOCITY, 25000e3, 90 * DEG],
    ]
)


@pytest.fixture(scope="module")
def scenario():
    sc = dsm_jax.load_config(EXAMPLE)
    return sc.replace(model=with_options(sc.model, **TIGHT))


@pytest.fixture(scope="module")
def swept(scenario):
    return dsm_jax.evaluate_cases(scenario, NAMES, VALUES, ts=TS, threshold=40e3)


def by_hand(model, k_e2, gamma):
    """The model with motor 2's k_e and the target's gamma set without dsm_jax._analysis.inputs."""
    k = model.projectile.components.stiffness
    model = eqx.tree_at(lambda m: m.projectile.components.stiffness, model, k.at[1].set(k_e2))
    return eqx.tree_at(lambda m: m.target.gamma, model, jnp.asarray(gamma))


def rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b)) / np.maximum(np.abs(np.asarray(b)), 1e-300))


# --- the engine ------------------------------------------------------------------------------


@pytest.mark.slow
def test_sweep_equals_single_simulate(scenario, swept):
    comp = scenario.model.projectile.components
    for i, (v, k_e2, gamma) in enumerate(VALUES):
        model = by_hand(scenario.model, k_e2, gamma)
        single = dsm_jax.simulate(scenario.replace(model=model), velocity=v, ts=TS, warn=False)
        assert rel(swept["peak_force_N"][i], single.peak_force) < 1e-6
        assert rel(swept["impulse_Ns"][i], single.impulse) < 1e-6
        assert abs(swept["t_peak_s"][i] - float(single.peak_time)) <= TS[1]
        # component peaks: f V_i sqrt(k_e m_i) (MODEL.md 2.3, 2.4) from the single solve's V_i
        k = np.array([comp.stiffness[0], k_e2])
        expected = np.sin(gamma) * np.asarray(single.contact_velocity) * np.sqrt(k * np.asarray(comp.mass))
        got = [swept["peak_motor_1_N"][i], swept["peak_motor_2_N"][i]]
        assert rel(got, expected) < 1e-6
        # the same crossings between the single solve's samples (batched and single agree to round-off)
        above = float(time_above(jnp.asarray(TS), jnp.asarray(single.force), 40e3))
        assert abs(swept["time_above_threshold_s"][i] - above) <= 1e-12
        c = dsm_jax.classify(model, scenario.classification, v)
        assert (swept["impact"][i], bool(swept["valid"][i])) == (c.impact, c.valid)
        assert swept["max_deflection_m"][i] == 0.0  # rigid target


@pytest.mark.slow
def test_rigid_target_force_scales_with_sin_gamma(swept):
    """On a rigid target gamma only scales the reported normal force (MODEL.md 2.4)."""
    ratio = swept["peak_force_N"][2] / swept["peak_force_N"][1]
    assert abs(ratio - np.sin(30 * DEG)) < 1e-9
    assert swept["impulse_Ns"][2] / swept["impulse_Ns"][1] == pytest.approx(np.sin(30 * DEG), rel=1e-9)
    assert abs(swept["t_peak_s"][2] - swept["t_peak_s"][1]) == 0.0
    assert swept["peak_force_N"][3] > swept["peak_force_N"][1]  # stiffer motor 2: higher pulse


@pytest.mark.slow
def test_chunk_size_does_not_change_results(scenario, swept, monkeypatch):
    traces = []
    one_case = dsm_jax._analysis.sweep._one_case
    monkeypatch.setattr(dsm_jax._analysis.sweep, "_one_case", lambda *a: traces.append(1) or one_case(*a))
    monkeypatch.setenv("DSM_JAX_CACHE_DIR", "off")  # count the traces: no program kept from an earlier test
    chunked = dsm_jax.evaluate_cases(scenario, NAMES, VALUES, ts=TS, threshold=40e3, chunk=2)
    dsm_jax.evaluate_cases(scenario, NAMES, VALUES[::-1] * [1.01, 1, 1], ts=TS, threshold=40e3, chunk=2)
    assert len(traces) == 1  # one program for 2 x 3 chunks of new values (the last one padded)
    assert chunked.keys() == swept.keys()
    for key in ("peak_force_N", "impulse_Ns", "peak_motor_1_N", "peak_motor_2_N"):
        assert rel(chunked[key], swept[key]) < 1e-6, key
    assert np.array_equal(chunked["impact"], swept["impact"])


def test_classification_matches_classify_case_by_case():
    """Vectorised classes against `classify`, with inputs that change v_ls, m_p and v_50."""
    sc = dsm_jax.preset("substitute_plate_k10")
    names = ["velocity", "mass[motor 1]", "burst_scale"]
    grid = np.array(np.meshgrid([60.0, 85.0, 100.0, 110.0, 200.0], [0.02, 0.0423], [0.5, 1.5]))
    values = grid.reshape(3, -1).T
    impact, valid = dsm_jax.classify_cases(sc, names, values)
    for row, imp, ok in zip(values, impact, valid, strict=True):
        k = sc.model.projectile.components.mass
        model = eqx.tree_at(lambda m: m.projectile.components.mass, sc.model, k.at[0].set(row[1]))
        model = eqx.tree_at(lambda m: m.projectile.structure.burst_scale, model, jnp.asarray(row[2]))
        c = dsm_jax.classify(model, sc.classification, row[0])
        assert (imp, bool(ok)) == (c.impact, c.valid), row
    assert set(impact) == {"soft", "hard"} and set(valid) == {True, False}


def test_time_grid_covers_the_slowest_case(scenario):
    values = np.array([[60.0, 0.2e-3], [150.0, 0.05e-3]])
    ts = dsm_jax.study_grid(
        scenario, [dsm_jax._analysis.inputs.resolve(n, scenario.model) for n in ("velocity", "t_f")], values
    )
    for v, t_f in values:
        model = eqx.tree_at(lambda m: m.projectile.components.duration, scenario.model, jnp.full(2, t_f))
        assert ts[-1] >= dsm_jax.estimate_duration(model, v)
    assert ts[1] - ts[0] <= 0.05e-3 / 50 * (1 + 1e-9)  # >= 50 points on the shortest pulse


def test_truncated_cases_warn(scenario):
    with pytest.warns(dsm_jax.DurationWarning, match=r"4 of 4 cases .*case 0 \(velocity = 88 m/s"):
        dsm_jax.evaluate_cases(scenario, NAMES, VALUES, ts=TS * 0.25, threshold=40e3)


@pytest.mark.slow
def test_failed_solve_names_the_cases(scenario):
    short = scenario.replace(model=starved(scenario.model))
    with pytest.raises(
        dsm_jax.SolveError,
        match=r"case 1 \(velocity = 107\.4 m/s, k_e\[motor 2\] = 1\.27012e\+07 N/m, gamma = 90 deg\)",
    ):
        dsm_jax.evaluate_cases(short, NAMES, VALUES[:2], ts=TS)


@pytest.mark.parametrize(
    "names, values, match",
    [
        (["speed"], [[100.0]], "unknown input"),
        (["velocity"], [[100.0], [-5.0]], r"names\[0\] = 'velocity' = \[-5\.\] m/s: must be > 0"),
        (["gamma"], [[4.0]], r"gamma.*must lie in \(0, 180\] deg"),
        (["k_t"], [[1e6]], "the target is rigid"),
        (["velocity", "k_e"], [[100.0]], r"shape \(1, 1\), expected \(n, 2\)"),
        (["velocity"], np.zeros((0, 1)), "no cases"),
        (["velocity", "velocity"], [[100.0, 100.0]], "named twice"),
    ],
)
def test_bad_cases_fail_before_any_solve(scenario, names, values, match):
    with pytest.raises(dsm_jax.ConfigError, match=match):
        dsm_jax.evaluate_cases(scenario, names, values)


SHARDED = """
import json, numpy as np, jax, dsm_jax
sc = dsm_jax.load_config({example!r})
values = np.array([[90.0, 80.0], [107.4, 60.0], [130.0, 90.0]]) * [1, np.pi / 180]
ts = np.linspace(0, 1.6e-3, 801)
both = dsm_jax.evaluate_cases(sc, ["velocity", "gamma"], values, ts=ts, chunk=2)
one = dsm_jax.evaluate_cases(sc, ["velocity", "gamma"], values, ts=ts, chunk=2, devices=jax.devices()[:1])
print(json.dumps({{"devices": len(jax.local_devices()),
    "diff": max(float(np.max(np.abs(both[k] - one[k]) / np.abs(one[k]))) for k in ("peak_force_N", "impulse_Ns")),
    "same_class": bool(np.array_equal(both["impact"], one["impact"]) and np.array_equal(both["valid"], one["valid"]))}}))
"""


@pytest.mark.slow
def test_sharded_equals_unsharded():
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2", JAX_PLATFORMS="cpu")
    code = SHARDED.format(example=str(EXAMPLE))
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["devices"] == 2
    assert out["diff"] < 1e-4  # default rtol 1e-6: round-off amplified by the steps (test_batching.py)
    assert out["same_class"]


# --- study files -----------------------------------------------------------------------------


def study(grid=None, sample=None, **sweep):
    table = {"preset": "substitute_rigid_k6", **sweep}
    if grid is not None:
        table["grid"] = grid
    if sample is not None:
        table["sample"] = sample
    return {"sweep": table}


V_RANGE = {"start": "80 m/s", "stop": "150 m/s", "num": 3}


@pytest.mark.parametrize(
    "data, match",
    [
        (study({"speed": V_RANGE}), r"sweep.grid.speed = 'speed': unknown input"),
        (study({"velocity": {"values": []}}), r"sweep.grid.velocity.values = \[\]: empty range"),
        (study({"velocity": {"start": "80 m/s", "stop": "80 m/s", "num": 5}}), "empty range"),
        (study({"velocity": {**V_RANGE, "num": 0}}), r"sweep.grid.velocity.num = 0: must be an integer >= 1"),
        (study({"velocity": {**V_RANGE, "num": -3}}), "num = -3: must be an integer >= 1"),
        (study({"velocity": {**V_RANGE, "stop": "150 kg"}}), r"stop = '150 kg': the unit kg is not a velocity"),
        (study({"velocity": {**V_RANGE, "start": 80}}), "a bare number is ambiguous"),
        (study({"velocity": {**V_RANGE, "step": "1 m/s"}}), r"sweep.grid.velocity.step: unknown key"),
        (study({"velocity": {**V_RANGE, "start": "-10 m/s"}}), "must be > 0"),
        (study({"gamma": {"values": ["200 deg"]}}), r"gamma.*must lie in \(0, 180\] deg"),
        (study({"velocity": V_RANGE}, outptu="x.csv"), r"sweep.outptu: unknown key.*did you mean 'output'"),
        (study(), "give \\[sweep.grid\\] and/or \\[sweep.sample\\]"),
        (study({"velocity": V_RANGE}, config="case.toml"), "exactly one of config, preset"),
        ({"sweep": {"presets": ["nope"], "grid": {"velocity": V_RANGE}}}, "preset = 'nope': unknown"),
        (study(sample={"method": "sobol", "samples": -4, "k_e": {"low": "1 kN/m", "high": "2 kN/m"}}),
         r"sweep.sample.samples = -4: must be an integer >= 1"),
        (study(sample={"method": "halton", "samples": 4}), r"method = 'halton': must be one of"),
        (study(sample={"samples": 4, "k_e": {"low": "2 kN/m", "high": "1 kN/m"}}), "empty range"),
        (study(sample={"samples": 4}), "no input ranges"),
        (study({"velocity": V_RANGE}, sample={"samples": 2, "velocity": {"low": "1 m/s", "high": "2 m/s"}}),
         "also in sweep.grid"),
        (study({"velocity": V_RANGE}, threshold="5 m"), r"sweep.threshold = '5 m'.* not a force"),
    ],
)  # fmt: skip
def test_bad_study_specs_fail_with_clear_messages(data, match):
    with pytest.raises(dsm_jax.ConfigError, match=match):
        sweep_from_dict(data)


def test_grid_is_full_factorial_in_si():
    s = sweep_from_dict(study({"velocity": V_RANGE, "gamma": {"values": ["60 deg", "90 deg"]}}))
    assert s.names == ("velocity", "gamma") and s.n_cases == 6
    expected = [[v, g] for v in (80.0, 115.0, 150.0) for g in (np.pi / 3, np.pi / 2)]
    np.testing.assert_allclose(s.values, expected, rtol=1e-15)


@pytest.mark.parametrize("method", ["sobol", "lhs", "random"])
def test_sample_lies_in_the_ranges(method):
    sample = {"method": method, "samples": 8, "seed": 3, "k_e": {"low": "5000 kN/m", "high": "20000 kN/m"},
              "x_plas": {"low": "2 mm", "high": "10 mm"}}  # fmt: skip
    s = sweep_from_dict(study({"velocity": {"values": ["90 m/s", "120 m/s"]}}, sample=sample))
    assert s.names == ("velocity", "k_e", "x_plas") and s.values.shape == (16, 3)
    assert np.all((s.values[:, 1] >= 5e6) & (s.values[:, 1] <= 2e7))
    assert np.all((s.values[:, 2] >= 2e-3) & (s.values[:, 2] <= 10e-3))
    np.testing.assert_array_equal(s.values[:8, 1:], s.values[8:, 1:])  # the sample at each velocity
    if method == "lhs":  # one point in each of the 8 strata
        assert sorted(np.floor((s.values[:8, 2] - 2e-3) / 1e-3).astype(int)) == list(range(8))


def test_shards_split_the_cases_deterministically():
    parts = [shard_cases(10, (i, 3)) for i in range(3)]
    assert np.array_equal(np.concatenate(parts), np.arange(10))
    assert [p.size for p in parts] == [4, 3, 3]
    with pytest.raises(dsm_jax.ConfigError, match="no cases in this shard"):
        shard_cases(2, (2, 3))


# --- command line ----------------------------------------------------------------------------


# The engine tests' inputs, model options, grid, threshold and chunk of 2: the same program.
STUDY = """
[sweep]
config = "inputs/case.toml"
output = "out/sweep.csv"
threshold = "40 kN"
chunk = 2
duration = "1.6 ms"
time_points = 801
[sweep.grid]
velocity = { start = "90 m/s", stop = "110 m/s", num = 2 }
"k_e[motor 2]" = { values = ["12701.2 kN/m"] }
gamma = { values = ["60 deg", "90 deg"] }
"""


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    (root / "inputs").mkdir()
    text = EXAMPLE.read_text().replace("[model]", "[model]\nrtol = 1e-10\natol = 1e-12\nmax_steps = 8192")
    (root / "inputs" / "case.toml").write_text(text)
    (root / "study.toml").write_text(STUDY)
    return root


@pytest.fixture(scope="module")
def full_csv(study_dir):
    cwd = os.getcwd()
    os.chdir(study_dir.parent)  # paths are relative to the study file, not to the working directory
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            assert main(["sweep", str(study_dir / "study.toml"), "--plot", str(study_dir / "env.png")]) == 0
    finally:
        os.chdir(cwd)
    return study_dir / "out" / "sweep.csv"


def test_csv_has_one_row_per_case_with_units(full_csv, study_dir):
    lines = full_csv.read_text().splitlines()
    assert lines[0].split(",") == [
        "case_index", "case", "velocity_m_s", "k_e_motor_2_N_m", "gamma_deg", "peak_force_N", "t_peak_s",
        "impulse_Ns", "max_deflection_m", "peak_motor_1_N", "peak_motor_2_N", "time_above_threshold_s",
        "impact", "valid", "in_velocity_range", "restitution_physical", "status", "error",
    ]  # fmt: skip
    t = read_table(full_csv)
    assert len(lines) == 5 and list(t["case_index"]) == list(range(4))
    assert list(t["velocity_m_s"]) == [90.0, 90.0, 110.0, 110.0]
    assert list(t["k_e_motor_2_N_m"]) == [12701.2e3] * 4
    assert list(t["gamma_deg"]) == [60.0, 90.0] * 2
    assert set(t["case"]) == {"case"} and set(t["impact"]) == {"soft"} and t["valid"].all()
    assert set(t["status"]) == {"ok"} and set(t["error"]) == {""}  # no solve failed
    assert t["in_velocity_range"].all() and t["restitution_physical"].all()  # 90-110 m/s, e = 0.18
    # rigid target: the 60 deg row is sin(60 deg) times the 90 deg row
    np.testing.assert_allclose(t["peak_force_N"][::2], np.sin(np.pi / 3) * t["peak_force_N"][1::2], rtol=1e-9)
    assert np.all((t["time_above_threshold_s"] > 0) & (t["time_above_threshold_s"] < 1.6e-3))
    assert (study_dir / "env.png").stat().st_size > 0


def test_existing_output_is_not_overwritten(full_csv, study_dir, capsys):
    before = full_csv.read_bytes()
    assert main(["sweep", str(study_dir / "study.toml")]) == 2
    assert "the file exists; pass --force" in capsys.readouterr().err
    assert full_csv.read_bytes() == before


def test_shards_merged_equal_the_full_sweep(full_csv, study_dir):
    study_file = str(study_dir / "study.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i in range(2):
            assert main(["sweep", study_file, "--shard", f"{i}/2"]) == 0
    parts = [study_dir / "out" / f"sweep.shard-{i}-of-2.csv" for i in range(2)]
    assert [len(p.read_text().splitlines()) for p in parts] == [3, 3]
    merged = study_dir / "out" / "merged.csv"
    assert main(["sweep-merge", study_file, *map(str, parts), "--output", str(merged)]) == 0
    # chunk = 2 = shard size: the same program and batches, so the tables agree exactly
    assert merged.read_text() == full_csv.read_text()
    assert main(["sweep-merge", study_file, str(parts[0]), "--output", str(merged), "--force"]) == 2


@pytest.mark.slow
def test_npz_output_holds_the_curves(study_dir):
    (study_dir / "curves.toml").write_text(
        STUDY.replace('"out/sweep.csv"', '"out/sweep.npz"').replace("chunk = 2", "chunk = 4")
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["sweep", str(study_dir / "curves.toml")]) == 0
    with np.load(study_dir / "out" / "sweep.npz") as data:
        assert data["force"].shape == (4, 801) and np.array_equal(data["ts"], np.linspace(0, 1.6e-3, 801))
        # The peak is found on the solution between samples: at or above the curve's largest
        # sample, and within what a 2 us sample spacing can hide of a 0.1 ms pulse.
        grid_max = data["force"].max(axis=1)
        assert np.all(data["peak_force_N"] >= grid_max * (1 - 1e-12))
        np.testing.assert_allclose(data["peak_force_N"], grid_max, rtol=2e-3)
        assert list(data["impact"]) == ["soft"] * 4


def test_envelope_and_heatmap_plots(tmp_path):
    from dsm_jax._plot.sweep import plot_envelope, plot_heatmap

    v, g = np.meshgrid([70.0, 90.0, 110.0], [60.0, 90.0], indexing="ij")
    n = v.size
    table = {
        "case_index": np.arange(2 * n),
        "case": np.repeat(["0 deg", "45 deg"], n),
        "velocity_m_s": np.tile(v.ravel(), 2),
        "gamma_deg": np.tile(g.ravel(), 2),
        "peak_force_N": np.linspace(1e4, 9e4, 2 * n),
        "valid": np.tile(v.ravel() > 80, 2),
    }
    plot_envelope(table, tmp_path / "env.png")
    plot_heatmap(table, tmp_path / "heat.png", "velocity_m_s", "gamma_deg")
    sample = {k: v[1:] for k, v in table.items()}  # not a full grid: a scatter plot
    plot_heatmap(sample, tmp_path / "scatter.png", "velocity_m_s", "gamma_deg")
    for name in ("env.png", "heat.png", "scatter.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_example_studies_parse():
    for path in sorted((Path(__file__).parents[1] / "examples").glob("sweep_*.toml")):
        s = dsm_jax.load_sweep(path)
        assert s.n_cases > 0, path


def test_relative_paths_and_unknown_top_level_key(tmp_path):
    (tmp_path / "s.toml").write_text(textwrap.dedent("""
        [sweep]
        config = "missing.toml"
        [sweep.grid]
        velocity = { values = ["100 m/s"] }
    """))  # fmt: skip
    with pytest.raises(dsm_jax.ConfigError, match=r"config = 'missing.toml': no such file"):
        dsm_jax.load_sweep(tmp_path / "s.toml")
    with pytest.raises(dsm_jax.ConfigError, match=r"study.swep: unknown key"):
        sweep_from_dict({"swep": {}})


@pytest.mark.slow
def test_plate_sweep_over_model_inputs_equals_single_simulate():
    """Deformable target; target stiffness, a window position, a component mass, the burst scale."""
    sc = dsm_jax.preset("substitute_plate_k10")
    sc = sc.replace(model=with_options(sc.model, **TIGHT))
    names = ["velocity", "k_t", "position[motor 1]", "mass[motor 2]", "burst_scale"]
    values = np.array([[95.0, 2.0e6, 0.021, 0.0423, 1.0], [104.2, 3.0e6, 0.015, 0.06, 1.3]])
    ts = np.linspace(0.0, 3e-3, 1501)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        swept = dsm_jax.evaluate_cases(sc, names, values, ts=ts)
    for i, (v, k_t, a1, m2, burst) in enumerate(values):
        m = sc.model
        comp = m.projectile.components
        shift = a1 - float(comp.start[0])
        m = eqx.tree_at(lambda m: m.target.stiffness, m, jnp.asarray(k_t))
        m = eqx.tree_at(
            lambda m: (
                m.projectile.components.start,
                m.projectile.components.end,
                m.projectile.components.mass,
            ),
            m,
            (comp.start.at[0].add(shift), comp.end.at[0].add(shift), comp.mass.at[1].set(m2)),
        )
        m = eqx.tree_at(lambda m: m.projectile.structure.burst_scale, m, jnp.asarray(burst))
        single = dsm_jax.simulate(sc.replace(model=m), velocity=v, ts=ts, warn=False)
        for key, field in (
            ("peak_force_N", "peak_force"),
            ("impulse_Ns", "impulse"),
            ("max_deflection_m", "max_deflection"),
        ):
            assert rel(swept[key][i], getattr(single, field)) < 1e-6, key
        c = dsm_jax.classify(m, sc.classification, v)
        assert (swept["impact"][i], bool(swept["valid"][i])) == (c.impact, c.valid)
    assert np.all(swept["max_deflection_m"] > 0)
