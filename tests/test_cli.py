"""The `dsm-jax` command line: outputs as contracted, errors with field, value and rule."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import dsm_jax
from dsm_jax._cli.main import main

EXAMPLE = str(Path(__file__).parents[1] / "examples" / "substitute_k6.toml")


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.asarray(rows[1:], dtype=float)


@pytest.mark.slow
def test_predict_one_velocity(tmp_path, capsys):
    out, png = tmp_path / "k6.csv", tmp_path / "k6.png"
    assert main(["predict", EXAMPLE, "--out", str(out), "--plot", str(png)]) == 0
    header, data = read_csv(out)
    assert header == ["time_s", "force_N"]
    assert data.shape == (1501, 2)
    np.testing.assert_allclose(data[:, 0], np.linspace(0, 1.5e-3, 1501))
    # at first contact P = P_c + mu v_i^2 (no component at the nose)
    assert data[0, 1] == pytest.approx(303.45 + 0.0107 / 0.12 * 107.4**2, rel=1e-9)
    assert png.stat().st_size > 10_000
    text = capsys.readouterr().out
    assert "motor 1" in text and "motor 2" in text and "peak" in text


@pytest.mark.slow
def test_predict_several_velocities_long_format(tmp_path, capsys):
    out = tmp_path / "sweep.csv"
    assert main(["predict", EXAMPLE, "--velocity", "90", "100", "120", "--out", str(out)]) == 0
    header, data = read_csv(out)
    assert header == ["velocity_m_s", "time_s", "force_N"]
    assert data.shape == (3 * 1501, 3)
    np.testing.assert_array_equal(np.unique(data[:, 0]), [90.0, 100.0, 120.0])


def test_predict_warns_outside_validity(capsys):
    assert main(["predict", EXAMPLE, "--velocity", "60"]) == 0
    err = capsys.readouterr().err
    assert "validity range" in err and "v_ls" in err


def test_output_not_overwritten_without_force(tmp_path, capsys):
    out = tmp_path / "k6.csv"
    out.write_text("keep me")
    assert main(["predict", EXAMPLE, "--out", str(out)]) == 2
    assert out.read_text() == "keep me"
    assert "--force" in capsys.readouterr().err


def test_classify_json(capsys):
    assert main(["classify", EXAMPLE]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["impact"] == "soft"
    assert result["v_ls_m_s"] == pytest.approx(82.5, rel=1e-3)
    assert result["v50_m_s"] is None
    assert result["valid"] is True
    assert main(["classify", EXAMPLE, "--velocity", "50"]) == 0
    assert json.loads(capsys.readouterr().out)["valid"] is False


def test_cli_errors(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(EXAMPLE).read_text().replace('mass = "42.3 g"', 'mass = "-42.3 g"', 1))
    assert main(["predict", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "component[0]" in err and "mass" in err and "> 0" in err
    assert main(["predict", EXAMPLE, "--velocity", "-3"]) == 2
    assert "velocity" in capsys.readouterr().err
    assert main(["predict"]) == 2
    assert "CONFIG.toml or --preset" in capsys.readouterr().err
    assert main(["predict", "--preset", "nope"]) == 2
    assert "unknown" in capsys.readouterr().err


CURVES = Path(__file__).parent / "fixtures" / "curves"


def test_parser_knows_every_command_module():
    from dsm_jax._cli.parser import COMMANDS, build_parser

    choices = build_parser()._subparsers._group_actions[0].choices
    assert set(choices) == set(COMMANDS)
    for module in COMMANDS.values():
        assert callable(__import__(f"dsm_jax._cli.{module}", fromlist=["run"]).run)


def test_presets_listing_matches_the_presets(capsys):
    assert main(["presets"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(dsm_jax.preset_names())
    for line, name in zip(lines, dsm_jax.preset_names(), strict=True):
        sc = dsm_jax.preset(name)
        assert line == f"{name:24s} {sc.velocity:7.4g} m/s  {sc.about.get('description', sc.name)}"


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--time-unit", "parsec"], ["--time-unit 'parsec'", "not a time unit"]),
        ([], ["--time-unit 'ms'", "--force-unit 'kN'", "--unit-system"]),
        (
            ["--unit-system", "mm-ms-kg-kN", "--time-unit", "s"],
            ["either --unit-system or --time-unit/--force-unit"],
        ),
        (["--unit-system", "mm-ms"], ["--unit-system = 'mm-ms'"]),
    ],
)
def test_compare_messages_name_flags(extra, words, capsys):
    assert main(["compare", EXAMPLE, str(CURVES / "cfn_history.csv"), *extra]) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err
    for python_name in ("time_unit", "force_unit", "unit_system"):
        assert python_name not in err


def test_compare_filter_message_names_flag(capsys):
    assert main(["compare", EXAMPLE, str(CURVES / "halfsine_ms_kN.csv"), "--filter", "bogus"]) == 2
    assert "--filter = 'bogus'" in capsys.readouterr().err


def test_predict_velocity_message_names_flag(capsys):
    assert main(["predict", EXAMPLE, "--velocity", "-3"]) == 2
    assert "--velocity = -3" in capsys.readouterr().err


def test_plots_checked_before_the_solve(tmp_path, capsys):
    png = tmp_path / "k6.png"
    png.write_bytes(b"keep me")
    assert main(["predict", EXAMPLE, "--plot", str(png)]) == 2
    assert "--plot" in (err := capsys.readouterr().err) and "--force" in err
    assert png.read_bytes() == b"keep me"
    assert main(["predict", EXAMPLE, "--plot", str(tmp_path / "k6.nope")]) == 2
    assert "--plot" in (err := capsys.readouterr().err) and "unknown image format" in err
    assert main(["predict", EXAMPLE, "--out", str(tmp_path)]) == 2
    assert "--out" in capsys.readouterr().err


def test_calibrate_output_naming_a_file(tmp_path, capsys):
    root = Path(__file__).parents[1]
    study = tmp_path / "study.toml"
    study.write_text(
        f'[study]\nconfig = "{(root / "reference_curves" / "motor.toml").as_posix()}"\noutput = "out"\n'
        f'[[study.curve]]\nfile = "{(root / "reference_curves" / "motor_rigid_v100.csv").as_posix()}"\n'
        'velocity = "100 m/s"\n[parameters.k_e]\ninitial = "10000 kN/m"\nbounds = ["2000 kN/m", "50000 kN/m"]\n'
    )
    taken = tmp_path / "taken.txt"
    taken.write_text("keep me")
    assert main(["calibrate", str(study), "--output", str(taken)]) == 2
    err = capsys.readouterr().err
    assert "--output" in err and "is a file, not a folder" in err
    assert taken.read_text() == "keep me"
    (tmp_path / "out").write_text("")
    assert main(["calibrate", str(study)]) == 2
    assert "study.output" in capsys.readouterr().err


def test_executable_exits_with_the_command_code(tmp_path):
    """`python -m dsm_jax._cli.main` (the executable's path, `console`): the command's exit code
    and its message, a clean run's outputs written in full."""
    import subprocess
    import sys

    def run(*args):
        return subprocess.run(
            [sys.executable, "-m", "dsm_jax._cli.main", *args], capture_output=True, text=True
        )

    bad = run("predict", "--preset", "no_such_preset")
    assert bad.returncode == 2
    assert bad.stderr.startswith("error:") and "no_such_preset" in bad.stderr
    out = tmp_path / "k6.csv"
    good = run("predict", EXAMPLE, "--out", str(out))
    assert good.returncode == 0, good.stderr
    assert len(read_csv(out)[1]) == 1501
