"""The output policy (dsm_jax._io.outputs): outputs refused before any work, written atomically."""

import numpy as np
import pytest

from dsm_jax import ConfigError
from dsm_jax._io import outputs
from dsm_jax._io.sweep_study import read_table, write_table


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir())


def test_existing_file_refused_unless_force(tmp_path):
    path = tmp_path / "out.csv"
    assert outputs.check_file(path, False, "--out") == path  # absent: fine
    path.write_text("keep me")
    with pytest.raises(
        ConfigError, match=r"--out = '.*out\.csv': the file exists; pass --force to overwrite"
    ):
        outputs.check_file(path, False, "--out")
    with pytest.raises(ConfigError, match=r"sweep.output = .*pass force=True"):
        outputs.check_file(path, False, "sweep.output", flag="force=True")
    outputs.check_file(path, True, "--out")
    assert path.read_text() == "keep me"  # checking writes nothing


def test_folder_where_a_file_goes_and_file_where_a_folder_goes(tmp_path):
    with pytest.raises(ConfigError, match="--out = .*: is a folder"):
        outputs.check_file(tmp_path, True, "--out")
    taken = tmp_path / "taken"
    taken.write_text("")
    with pytest.raises(ConfigError, match="--output = .*: is a file, not a folder"):
        outputs.check_folder(taken, True, "--output")
    folder = tmp_path / "results"
    outputs.check_folder(folder, False, "--output")  # absent
    folder.mkdir()
    outputs.check_folder(folder, False, "--output")  # empty
    (folder / "report.json").write_text("{}")
    with pytest.raises(ConfigError, match="study.output = .*not empty; pass --force"):
        outputs.check_folder(folder, False, "study.output")
    outputs.check_folder(folder, True, "study.output")


def test_plot_format_checked(tmp_path):
    outputs.check_plot(tmp_path / "a.png", False, "--plot")
    outputs.check_plot(tmp_path / "a.PDF", False, "--plot")
    with pytest.raises(ConfigError, match=r"--plot = .*unknown image format '\.xyz'"):
        outputs.check_plot(tmp_path / "a.xyz", False, "--plot")


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_failed_write_leaves_nothing(tmp_path, error):
    def writer(tmp):
        tmp.write_text("half of it")
        raise error("stop")

    with pytest.raises(error):
        outputs.write_with(tmp_path / "new.csv", writer)
    assert leftovers(tmp_path) == []
    old = tmp_path / "old.csv"
    old.write_text("whole")
    with pytest.raises(error):
        outputs.write_with(old, writer)
    assert old.read_text() == "whole"
    assert leftovers(tmp_path) == ["old.csv"]


def test_atomic_write_replaces_and_keeps_the_suffix(tmp_path):
    seen = []

    def writer(tmp):
        seen.append(tmp)
        assert tmp.parent == tmp_path / "sub" and tmp.suffix == ".npz" and tmp.exists()
        np.savez_compressed(tmp, x=np.arange(3))  # would append .npz to any other suffix

    path = tmp_path / "sub" / "table.npz"  # parent folders are created
    outputs.write_with(path, writer)
    assert leftovers(path.parent) == ["table.npz"]
    with np.load(path) as data:
        np.testing.assert_array_equal(data["x"], [0, 1, 2])
    outputs.write_text(path.with_suffix(".json"), "{}")
    assert path.with_suffix(".json").read_text() == "{}"


def test_write_table_is_atomic(tmp_path, monkeypatch):
    table = {"case_index": np.arange(3), "case": np.array(["a", "a", "b"]), "peak_force_N": np.ones(3)}
    path = tmp_path / "sweep.csv"
    write_table(table, path)
    np.testing.assert_array_equal(read_table(path)["case_index"], [0, 1, 2])
    before = path.read_text()
    broken = dict(table, peak_force_N=np.ones(2))  # a ragged table: zip(strict=True) raises mid-write
    with pytest.raises(ValueError):
        write_table(broken, path)
    assert path.read_text() == before
    assert leftovers(tmp_path) == ["sweep.csv"]


def test_figure_without_suffix_written_at_the_path(tmp_path):
    from matplotlib.figure import Figure

    fig = Figure()
    fig.subplots().plot([0, 1], [0, 1])
    outputs.save_figure(fig, tmp_path / "plot", dpi=50)
    assert leftovers(tmp_path) == ["plot"]
    assert (tmp_path / "plot").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
