"""The `dsm-jax` command line: outputs as contracted, errors with field, value and rule."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from dsm_jax._cli.main import main

EXAMPLE = str(Path(__file__).parents[1] / "examples" / "substitute_k6.toml")


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.asarray(rows[1:], dtype=float)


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
