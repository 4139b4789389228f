"""Real third-party FE output files (../shared/external_fe_files, see its sources.md).

Each file is either read exactly -- the values checked here were read by hand from the file
text (first, last and peak samples) -- or refused with a ConfigError that names what the file
is. The files are used where they lie and never copied into the project; a test skips when
they are absent (or, for binouts, when the optional lasso-python is not installed).
"""

import math
import pathlib
import warnings

import numpy as np
import pytest

from dsm_jax._curves.readers import detect_format, read_curve
from dsm_jax._errors import ConfigError

ROOT = pathlib.Path(__file__).resolve().parents[1].parent / "shared" / "external_fe_files"


def external(relative):
    path = ROOT / relative
    if not path.is_file():
        pytest.skip(f"{path} is absent (third-party files live in ../shared/external_fe_files)")
    return path


def needs_lasso():
    pytest.importorskip("lasso.dyna", reason="binout files need the optional lasso-python package")


def no_warnings_read(path, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return read_curve(path, **kwargs)


# --- read exactly ---------------------------------------------------------------------------

# Abaqus reports (E. J. Barbero's book files): X = time [s], one force column; the peak row
# and the last row (t = 6.E-03) copied from the text.
ABAQUS = [
    ("barbero_abaqus/cohesive_elements.rpt", "cohesive elements", 913, (1.02868e-3, 63.7148), 26.293),
    ("barbero_abaqus/coh_ele_noheader.rpt", "column 1", 913, (1.02868e-3, 63.7148), 26.293),
    ("barbero_abaqus/cohesive_surface.rpt", "cohesive surface", 181, (1.10598e-3, 64.9525), 26.6444),
    ("barbero_abaqus/vcct.rpt", "vcct", 199, (1.04123e-3, 65.5867), 27.0423),
]


SECOND_ROW = {
    "barbero_abaqus/cohesive_elements.rpt": 3.93136,
    "barbero_abaqus/coh_ele_noheader.rpt": 3.93136,
    "barbero_abaqus/cohesive_surface.rpt": 3.93725,
    "barbero_abaqus/vcct.rpt": 3.93791,
}


@pytest.mark.parametrize("name, column, n, peak, last", ABAQUS, ids=[a[0] for a in ABAQUS])
def test_abaqus_reports(name, column, n, peak, last):
    path = external(name)
    assert detect_format(path) == "abaqus"
    curve = no_warnings_read(path, unit_system="m-s-kg-N")
    assert curve.meta["force_column"] == column
    assert curve.t.size == n
    assert (curve.t[0], curve.force[0]) == (0.0, 0.0)  # "0.  -0."
    assert (curve.t[1], curve.force[1]) == (60e-6, SECOND_ROW[name])  # "60.E-06  3.9..."
    k = int(np.argmax(curve.force))
    assert (curve.t[k], curve.force[k]) == peak
    assert (curve.t[-1], curve.force[-1]) == (6e-3, last)


def test_crash_box_csv():
    # time_ms, crush_mm, force_kN, force_CFC600_kN: the first force column is picked, in ms and kN.
    path = external("captain497_crashbox/AM_B_MG_M_force_disp_head.csv")
    assert detect_format(path) == "csv"
    curve = no_warnings_read(path)
    assert (curve.meta["time_column"], curve.meta["force_column"]) == ("time_ms", "force_kN")
    assert (curve.meta["time_unit"], curve.meta["force_unit"]) == ("ms", "kN")
    assert curve.t.size == 41
    assert (curve.t[0], curve.force[0]) == (0.0, 0.0)
    assert curve.t[1] == pytest.approx(5.156654864549636841e-03 * 1e-3, rel=1e-15)
    k = int(np.argmax(curve.force))  # data row 37 (file line 38)
    assert curve.t[k] == pytest.approx(1.801988929510116577e-01 * 1e-3, rel=1e-15)
    assert curve.force[k] == pytest.approx(3.172150790650914587e02 * 1e3, rel=1e-15)
    assert curve.force[-1] == pytest.approx(3.147940739845032567e02 * 1e3, rel=1e-15)
    filtered = read_curve(path, force_column="force_CFC600_kN")
    assert filtered.force[0] == pytest.approx(9.967812098575237201e01 * 1e3, rel=1e-15)


def test_ls_dyna_r16_rcforc():
    # SURFA/SURFB lines with moments; single-surface interfaces 3 and 4 write notes instead.
    path = external("praveenvenky_crimp/rcforc_head")
    assert detect_format(path) == "rcforc"
    curve = no_warnings_read(path, unit_system="mm-s-t-N", component="y")
    assert (curve.meta["interface"], curve.meta["interface_title"]) == (1, "FERRULE_TO_ANVIL")
    assert curve.t.size == 9
    assert (curve.t[0], curve.force[0]) == (0.0, 0.0)
    assert (curve.t[-2], curve.force[-2]) == (1.39998e-2, 1.12114e01)
    assert (curve.t[-1], curve.force[-1]) == (1.59999e-2, 1.10699e01)
    last = read_curve(path, unit_system="mm-s-t-N", interface=5, side="SURFB")
    assert last.force[-1] == pytest.approx(
        math.sqrt(1.22229e-2**2 + 1.60514e-1**2 + 2.60144e-3**2), rel=1e-12
    )
    with pytest.raises(ConfigError, match=r"interface = 3: no contact force data.*SINGLE_SURFACE"):
        read_curve(path, unit_system="mm-s-t-N", interface=3)


@pytest.mark.parametrize(
    "name, peak, end", [("R7_1_2", 165.0478057861328, 0.03478036820888519),
                        ("R9_3_1", 165.1858367919922, 0.03478037565946579),
                        ("R12_2_1", 137.5706329345703, 0.03475764021277428)],
)  # fmt: skip
def test_lasso_binouts_empty_rcforc_refused_rigid_wall_read(name, peak, end):
    path = external(f"lasso_sph_{name}/binout")
    assert detect_format(path) == "binout"
    needs_lasso()
    with pytest.raises(ConfigError, match=r"rcforc branch is empty \(0 entities.*branch='rwforc'"):
        read_curve(path, unit_system="m-s-kg-N")
    curve = no_warnings_read(path, unit_system="m-s-kg-N", branch="rwforc", component="normal")
    assert curve.meta["branch"] == "rwforc" and curve.meta["interface"] == 1
    assert curve.t.size == 88
    assert (curve.t[0], curve.t[-1]) == (0.0, end)
    assert (int(np.argmax(curve.force)), curve.peak) == (27, peak)
    resultant = read_curve(path, unit_system="m-s-kg-N", branch="rwforc")  # the wall's force is along x
    np.testing.assert_array_equal(resultant.force, curve.force)
    with pytest.raises(ConfigError, match="no secforc branch"):
        read_curve(path, unit_system="m-s-kg-N", branch="secforc")
    with pytest.raises(ConfigError, match="only the rcforc branch has sides"):
        read_curve(path, unit_system="m-s-kg-N", branch="rwforc", side="SURFB")


def test_binout_section_forces():
    path = external("scheckmate_root/binout")
    needs_lasso()
    with pytest.raises(ConfigError, match=r"no rcforc branch.*branch='secforc'"):
        read_curve(path, unit_system="m-s-kg-N")
    curve = no_warnings_read(path, unit_system="m-s-kg-N", branch="secforc", component="-z")
    assert curve.t.size == 1000
    assert (curve.t[0], curve.t[-1]) == (4.023982910439372e-05, 9.990143775939941)
    assert (curve.force[0], curve.force[-1]) == (0.002580975880846381, 95.47309112548828)


# --- refused for the right reason ----------------------------------------------------------


def test_binout_without_force_branches():
    path = external("scheckmate_T1_NIP3/binout")
    needs_lasso()
    with pytest.raises(
        ConfigError, match=r"no force branch \(rcforc, rwforc, secforc\): it has glstat, nodout"
    ):
        read_curve(path, unit_system="m-s-kg-N")


@pytest.mark.parametrize("name, what", [("nodout", "nodout"), ("glstat", "glstat")])
def test_ascii_ls_dyna_files_are_named(name, what):
    path = external(f"scheckmate_T1_NIP3/{name}")
    for call in (lambda: detect_format(path), lambda: read_curve(path, unit_system="m-s-kg-N"),
                 lambda: read_curve(path, format="rcforc", unit_system="m-s-kg-N")):  # fmt: skip
        with pytest.raises(ConfigError, match=f"an LS-DYNA {what} file .*not rcforc"):
            call()


def test_openradioss_t01_binary_names_th_to_csv(recwarn):
    path = external("yasu2019_openradioss/ASSY_OpenRadioss_PM7T1C_20260102T01")
    for call in (lambda: detect_format(path), lambda: read_curve(path, unit_system="mm-ms-g-N"),
                 lambda: read_curve(path, format="binout", unit_system="mm-ms-g-N")):  # fmt: skip
        with pytest.raises(ConfigError, match="OpenRadioss binary time history .*th_to_csv"):
            call()
    assert not [w for w in recwarn if issubclass(w.category, ResourceWarning)]


def test_th_to_csv_of_a_single_time_step():
    path = external("yasu2019_openradioss/ASSY_OpenRadioss_PM7T1C_20260102T01.csv.generated_by_th_to_csv")
    assert detect_format(path) == "radioss"
    with pytest.raises(ConfigError, match=r"line 2: only one row of numbers"):
        read_curve(path, unit_system="mm-ms-g-N", column="CONTACT ENERGY")


def test_ls_prepost_curveplot_is_named():
    path = external("gabriellac2002/curveplot_1")
    with pytest.raises(ConfigError, match="LS-PrePost curve file"):
        read_curve(path, unit_system="SI")


def test_summary_table_is_no_curve():
    path = external("praveenvenky_crimp/results.csv")  # quantity,value,unit rows
    with pytest.raises(ConfigError, match="no rows of numbers"):
        read_curve(path, unit_system="SI")
