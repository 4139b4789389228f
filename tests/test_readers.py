"""Readers of reference curves: every fixture samples one analytic half-sine.

The fixtures in tests/fixtures/curves/ (written by make_fixtures.py there) hold
F(t) = PEAK sin(pi t / DURATION) for t < DURATION, 0 after, at t = k DT, k = 0..20, each in
the units and layout of one format. The checks compare the readers' output, in SI, with the
analytic values below, not with another reading of the files.
"""

import contextlib
import pathlib
import sys
import types
import warnings

import numpy as np
import pytest

from dsm_jax._curves.readers import FORMATS, detect_format, read_curve
from dsm_jax._errors import ConfigError, CurveWarning

FIXTURES = pathlib.Path(__file__).parent / "fixtures" / "curves"

PEAK = 12.5e3  # N
DURATION = 0.8e-3  # s
DT = 0.05e-3  # s
T = DT * np.arange(21)


def half_sine(t):
    return np.where(t < DURATION - 1e-12, PEAK * np.sin(np.pi * t / DURATION), 0.0)


def assert_curve(curve, scale=1.0, t=T, time_scale=1.0):
    """Time and force equal the analytic curve (times `scale`) at the times `t` (six digits)."""
    np.testing.assert_allclose(curve.t, t * time_scale, rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(curve.force, scale * half_sine(t), rtol=1e-5, atol=1e-5 * PEAK * abs(scale))


def fixture_lines(name):
    return (FIXTURES / name).read_text().splitlines()


def write(tmp_path, name, lines):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


@contextlib.contextmanager
def no_warnings():
    """Turn every warning into an error inside the block."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


# --- every fixture: round trip in SI, detection -----------------------------------------------

ROUND_TRIPS = [
    # file, arguments, detected format, force scale, meta entries
    (
        "halfsine_ms_kN.csv",
        {},
        "csv",
        1.0,
        {"time_unit": "ms", "force_unit": "kN", "force_column": "Force [kN]"},
    ),
    ("halfsine_semicolon.txt", {}, "csv", 1.0, {"time_unit": "s", "force_unit": "N", "time_column": "t_s"}),
    (
        "halfsine_tab.tsv",
        {},
        "csv",
        1.0,
        {"time_unit": "us", "force_unit": "MN", "force_column": "load (MN)"},
    ),
    (
        "halfsine_whitespace.txt",
        {"unit_system": "mm-ms-kg-kN"},
        "csv",
        1.0,
        {"time_unit": "ms", "force_unit": "kN"},
    ),
    (
        "rcforc",
        {"unit_system": "mm-ms-kg-kN", "component": "-z"},
        "rcforc",
        1.0,
        {"interface": 1, "side": "SURFA", "side_label": "slave", "component": "z", "sign": -1},
    ),
    ("rcforc_surfa", {"unit_system": "mm-s-t-N"}, "rcforc", 1.0, {"interface": 7, "component": "resultant"}),
    (
        "strikeT01.csv",
        {"unit_system": "mm-ms-g-N", "column": "INTER 1"},
        "radioss",
        1.0,
        {"column": "INTER 1 drone_skin FNZ", "variable": "FNZ", "entity": 1, "time_unit": "ms"},
    ),
    (
        "strike_cfn.rpt",
        {"time_unit": "s", "force_unit": "N", "force_column": "-CFN3 DRONE-SKIN"},
        "abaqus",
        1.0,
        {"time_column": "X", "force_column": "CFN3 DRONE-SKIN", "sign": -1},
    ),
    (
        "cfn_history.csv",
        {"time_unit": "s", "force_unit": "N", "force_column": "-CFN3"},
        "csv",
        1.0,
        {"sign": -1},
    ),
    ("strike.col", {"unit_system": "mm-ms-kg-kN"}, "hypergraph", 1.0, {"force_column": "Contact_force"}),
    (
        "strike_xydata.dat",
        {"unit_system": "m-s-kg-N"},
        "hypergraph",
        1.0,
        {"curve": "contact force transducer"},
    ),
]


@pytest.mark.parametrize("name, kwargs, fmt, scale, meta", ROUND_TRIPS, ids=[r[0] for r in ROUND_TRIPS])
def test_round_trip_in_si(name, kwargs, fmt, scale, meta):
    with no_warnings():
        curve = read_curve(FIXTURES / name, **kwargs)
    assert_curve(curve, scale)
    assert curve.t.dtype == np.float64 and curve.force.dtype == np.float64
    assert curve.meta["source"] == str(FIXTURES / name)
    assert curve.meta["format"] == fmt
    assert curve.meta["filter"] == "none"
    assert curve.meta["dropped_rows"] == 0
    assert "sign" in curve.meta and "sign_convention" in curve.meta
    for key, value in meta.items():
        assert curve.meta[key] == value, key


@pytest.mark.parametrize("name, kwargs, fmt, scale, meta", ROUND_TRIPS, ids=[r[0] for r in ROUND_TRIPS])
def test_detects_the_format(name, kwargs, fmt, scale, meta):
    assert detect_format(FIXTURES / name) == fmt
    explicit = read_curve(FIXTURES / name, format=fmt, **kwargs)
    assert_curve(explicit, scale)


def test_formats_listed():
    assert set(FORMATS) == {"csv", "rcforc", "radioss", "abaqus", "hypergraph", "binout"}


# --- units ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "system, time_scale, force_scale",
    [
        ("mm-ms-kg-kN", 1.0, 1.0),
        ("mm-s-t-N", 1e3, 1e-3),
        ("m-s-kg-N", 1e3, 1e-3),
        ("mm-ms-g-N", 1.0, 1e-3),
        ("SI", 1e3, 1e-3),
    ],
)
def test_unit_systems(system, time_scale, force_scale):
    # The file holds ms and kN; a system in s/N reads the same numbers as s and N.
    curve = read_curve(FIXTURES / "halfsine_whitespace.txt", unit_system=system)
    assert_curve(curve, force_scale, time_scale=time_scale)
    assert curve.meta["unit_system"] == system
    assert curve.meta["units_from"] == {"time": "unit_system", "force": "unit_system"}


def test_inconsistent_unit_system_is_refused():
    with pytest.raises(ConfigError, match="consistent"):
        read_curve(FIXTURES / "halfsine_whitespace.txt", unit_system="mm-ms-kg-N")
    with pytest.raises(ConfigError, match="length-time-mass-force"):
        read_curve(FIXTURES / "halfsine_whitespace.txt", unit_system="mm-ms")


def test_unit_system_and_units_exclude_each_other():
    with pytest.raises(ConfigError, match="either unit_system"):
        read_curve(FIXTURES / "halfsine_whitespace.txt", "csv", "ms", unit_system="mm-ms-kg-kN")


def test_explicit_units_fill_in_and_override_the_header(tmp_path):
    curve = read_curve(FIXTURES / "halfsine_whitespace.txt", time_unit="ms", force_unit="kN")
    assert_curve(curve)
    assert curve.meta["units_from"] == {"time": "argument", "force": "argument"}
    with no_warnings():
        same = read_curve(FIXTURES / "halfsine_ms_kN.csv", time_unit="ms")
    assert_curve(same)
    with pytest.warns(CurveWarning, match="header says 'ms'"):
        other = read_curve(FIXTURES / "halfsine_ms_kN.csv", time_unit="s")
    assert_curve(other, time_scale=1e3)
    assert other.meta["time_unit"] == "s"
    # Only the force unit in the header: the time unit comes from the argument.
    lines = ["time,force [kN]"] + [
        f"{t * 1e3:.6g},{f / 1e3:.6g}" for t, f in zip(T, half_sine(T), strict=True)
    ]
    assert_curve(read_curve(write(tmp_path, "half.csv", lines), time_unit="ms"))


def test_missing_units_ask_for_them(tmp_path):
    with pytest.raises(ConfigError, match=r"time_unit=.*force_unit="):
        read_curve(FIXTURES / "cfn_history.csv")
    with pytest.raises(ConfigError, match=r"force_unit="):
        read_curve(FIXTURES / "cfn_history.csv", time_unit="s")
    with pytest.raises(ConfigError, match="not a force unit"):
        read_curve(FIXTURES / "cfn_history.csv", time_unit="s", force_unit="mm")
    with pytest.raises(ConfigError, match="not a unit pint knows"):
        read_curve(FIXTURES / "cfn_history.csv", time_unit="fortnights_x", force_unit="N")


@pytest.mark.parametrize(
    "header, time_scale, force_scale",
    [
        ("time_s,force_N", 1.0, 1.0),  # dsm-jax predict output
        ("time_ms,force_kN", 1e-3, 1e3),
        ("t/ms,F/kN", 1e-3, 1e3),
        ("Time (us),Force [MN]", 1e-6, 1e6),
        ("time {ms},load in kN", 1e-3, 1e3),
    ],
)
def test_header_unit_spellings(tmp_path, header, time_scale, force_scale):
    rows = [f"{t / time_scale:.9g},{f / force_scale:.9g}" for t, f in zip(T, half_sine(T), strict=True)]
    assert_curve(read_curve(write(tmp_path, "c.csv", [header, *rows])))


def test_units_row_under_the_header(tmp_path):
    rows = [f"{t * 1e3:.9g}  {f / 1e3:.9g}" for t, f in zip(T, half_sine(T), strict=True)]
    curve = read_curve(write(tmp_path, "c.txt", ["# comment", "time  force", "[ms]  [kN]", *rows]))
    assert_curve(curve)
    assert (curve.meta["time_unit"], curve.meta["force_unit"]) == ("ms", "kN")


@pytest.mark.parametrize(
    "header", ["time [ms] force [kN]", "time [ms]    force [kN]", '"time [ms]" "force [kN]"']
)
def test_whitespace_headers_with_spaces_in_names(tmp_path, header):
    rows = [f"{t * 1e3:.9g} {f / 1e3:.9g}" for t, f in zip(T, half_sine(T), strict=True)]
    assert_curve(read_curve(write(tmp_path, "c.txt", [header, *rows])))


def test_number_spellings_and_report_summaries(tmp_path):
    # Fortran exponents (D, or a 3-digit exponent without E), blanks, a trailing delimiter;
    # a summary block after an Abaqus table ends the data.
    lines = ["time_s, force_N,"]
    for k, (t, f) in enumerate(zip(T, half_sine(T), strict=True)):
        if k == 2:
            lines.append(f" {t:.6E}".replace("E", "D") + f" , {f:.9g} ,")
        elif k == 3:
            mantissa, exponent = f"{f:.8E}".split("E")
            lines.append(f"{t:.9g}, {mantissa}{exponent[0]}{int(exponent[1:]):03d},")  # 6.94462791+003
        else:
            lines.append(f"{t:.9g},{f:.9g},")
    curve = read_curve(write(tmp_path, "odd.csv", lines))
    assert_curve(curve, t=T)
    report = ["  X  CFN3"] + [f"{t:.6E}  {f:.6E}" for t, f in zip(T, half_sine(T), strict=True)]
    report += ["", " MINIMUM  0.0  0.0", " MAXIMUM  1.0E-03  1.25E+04"]
    assert_curve(read_curve(write(tmp_path, "r.rpt", report), time_unit="s", force_unit="N"))


# --- column selection (tables) --------------------------------------------------------------


def test_csv_column_selection():
    path = FIXTURES / "cfn_history.csv"
    units = {"time_unit": "s", "force_unit": "N"}
    default = read_curve(path, **units)  # first CFN column
    assert default.meta["force_column"] == "CFN1"
    assert_curve(default, 0.1)
    by_index = read_curve(path, time_column=0, force_column=3, **units)
    assert by_index.meta["force_column"] == "CFN3"
    assert_curve(by_index, -1.0)
    assert_curve(read_curve(path, time_column="time", force_column="cfn3", **units), -1.0)
    # Picking the displacement column of a CSV as the force fails on its unit.
    with pytest.raises(ConfigError, match="not a force unit"):
        read_curve(FIXTURES / "halfsine_ms_kN.csv", force_column="displacement")


def test_missing_column_names_the_header_line():
    with pytest.raises(ConfigError, match=r"cfn_history.csv, line 1: force_column = 'CFN4': no such column"):
        read_curve(FIXTURES / "cfn_history.csv", "csv", "s", "N", force_column="CFN4")
    with pytest.raises(ConfigError, match=r"line 3: time_column = 7: no such column"):
        read_curve(FIXTURES / "halfsine_ms_kN.csv", time_column=7)


def test_headerless_table_by_index(tmp_path):
    rows = [f"{t:.9g},{0:.3g},{f:.9g}" for t, f in zip(T, half_sine(T), strict=True)]
    path = write(tmp_path, "bare.csv", rows)
    with pytest.raises(ConfigError, match="force_column"):
        read_curve(path, time_unit="s", force_unit="N")
    assert_curve(read_curve(path, time_unit="s", force_unit="N", force_column=2))


# --- LS-DYNA rcforc -------------------------------------------------------------------------

R109 = np.sqrt(1.0 + 0.3**2)


@pytest.mark.parametrize(
    "name, select, scale",
    [
        ("rcforc", {}, R109),
        ("rcforc", {"component": "resultant"}, R109),
        ("rcforc", {"component": "z"}, -1.0),
        ("rcforc", {"component": "x"}, 0.3),
        ("rcforc", {"component": "y"}, 0.0),
        ("rcforc", {"side": "master", "component": "z"}, 1.0),
        ("rcforc", {"side": "SURFB", "component": "-x"}, 0.3),
        ("rcforc", {"interface": 2, "component": "-z"}, 0.5),
        ("rcforc", {"interface": "2", "component": "-z"}, 0.5),
        ("rcforc", {"interface": "motor to skin", "side": "SURFA", "component": "resultant"}, 0.5),
        ("rcforc_surfa", {"side": "slave", "component": "-z"}, 1.0),
        ("rcforc_surfa", {"side": "SURFB", "component": "+z"}, 1.0),
        ("rcforc_surfa", {"interface": 7, "side": "master"}, 1.0),
    ],
)
def test_rcforc_selection(name, select, scale):
    system = "mm-ms-kg-kN" if name == "rcforc" else "mm-s-t-N"
    curve = read_curve(FIXTURES / name, unit_system=system, **select)
    assert_curve(curve, scale)


def test_rcforc_meta():
    curve = read_curve(FIXTURES / "rcforc", unit_system="mm-ms-kg-kN", side="master", component="-x")
    assert curve.meta["interface"] == 1
    assert curve.meta["interface_title"] == "drone to skin transducer"
    assert (curve.meta["side"], curve.meta["side_label"]) == ("SURFB", "master")
    assert (curve.meta["component"], curve.meta["sign"]) == ("x", -1)
    assert "multiplied by -1" in curve.meta["sign_convention"]
    newer = read_curve(FIXTURES / "rcforc_surfa", time_unit="s", force_unit="N")
    assert newer.meta["side_label"] == "SURFA"


def test_rcforc_missing_interface_explains_single_surface_contacts():
    with pytest.raises(ConfigError) as err:
        read_curve(FIXTURES / "rcforc", unit_system="mm-ms-kg-kN", interface=3)
    message = str(err.value)
    assert "interfaces with data: 1" in message
    assert "*CONTACT_AUTOMATIC_SINGLE_SURFACE" in message
    assert "*CONTACT_FORCE_TRANSDUCER_PENALTY" in message


def test_rcforc_needs_units():
    for kwargs in ({}, {"time_unit": "ms"}, {"force_unit": "kN"}):
        with pytest.raises(ConfigError, match="rcforc files carry no units"):
            read_curve(FIXTURES / "rcforc", **kwargs)


def test_rcforc_bad_selection():
    with pytest.raises(ConfigError, match="SURFA"):
        read_curve(FIXTURES / "rcforc", unit_system="mm-ms-kg-kN", side="left")
    with pytest.raises(ConfigError, match="resultant"):
        read_curve(FIXTURES / "rcforc", unit_system="mm-ms-kg-kN", component="mz")
    with pytest.raises(ConfigError, match="unknown selection key"):
        read_curve(FIXTURES / "rcforc", unit_system="mm-ms-kg-kN", column="z")


def test_rcforc_all_zero_force_warns(tmp_path):
    lines = fixture_lines("rcforc")[:8]
    for t in T:
        lines.append(f"  slave  3 time {t * 1e3:.5E}  x  0.0E+00  y  0.0E+00  z  0.0E+00 mass  0.0E+00")
    with pytest.warns(CurveWarning, match="SINGLE_SURFACE"):
        read_curve(write(tmp_path, "rcforc", lines), unit_system="mm-ms-kg-kN")


# --- OpenRadioss ----------------------------------------------------------------------------


def test_radioss_column_selection():
    path = FIXTURES / "strikeT01.csv"
    assert_curve(read_curve(path, unit_system="mm-ms-g-N", column="FNX"), 0.25)
    assert_curve(read_curve(path, unit_system="mm-ms-g-N", column="INTER 1 drone_skin FNZ"), 1.0)
    assert_curve(read_curve(path, unit_system="mm-ms-g-N", column="-inter 1"), -1.0)
    with pytest.raises(ConfigError, match=r"matches 2 columns"):
        read_curve(path, unit_system="mm-ms-g-N", column="FNZ")
    with pytest.raises(ConfigError, match=r"line 1: .*column="):
        read_curve(path, unit_system="mm-ms-g-N")
    with pytest.raises(ConfigError, match="no such column"):
        read_curve(path, unit_system="mm-ms-g-N", column="INTER 3")
    with pytest.raises(ConfigError, match="Radioss time histories carry no units"):
        read_curve(path, column="INTER 1")


def test_radioss_impulse_column_warns():
    with pytest.warns(CurveWarning, match="impulse"):
        curve = read_curve(
            FIXTURES / "strikeT01.csv", unit_system="mm-ms-g-N", column="INTER 2 drone_frame FNZ"
        )
    # The column is the running impulse of the half-sine, in N*ms: its end value is 2 P T / pi.
    np.testing.assert_allclose(curve.force[-1], 2 * PEAK * DURATION / np.pi * 1e3, rtol=1e-5)
    with no_warnings():
        read_curve(FIXTURES / "strikeT01.csv", unit_system="mm-ms-g-N", column="INTER 2 drone_frame FNX")


# --- Abaqus ---------------------------------------------------------------------------------


def test_abaqus_novalue_cells():
    path = FIXTURES / "strike_cfn.rpt"
    # Data start at line 6 (k = 0); NoValue at k = 3 and k = 10 of CFN1.
    with pytest.raises(ConfigError, match=r"strike_cfn.rpt, line 9: the force value is NaN or missing"):
        read_curve(path, time_unit="s", force_unit="N")
    with pytest.warns(CurveWarning, match=r"dropped 2 invalid row\(s\) \(2 with NaN"):
        curve = read_curve(path, time_unit="s", force_unit="N", drop_invalid=True)
    keep = np.ones(21, dtype=bool)
    keep[[3, 10]] = False
    assert_curve(curve, 0.1, t=T[keep])
    assert curve.meta["dropped_rows"] == 2
    with pytest.raises(ConfigError, match="Abaqus reports carry no units"):
        read_curve(path, force_column="CFN3 DRONE-SKIN")


# --- HyperGraph -----------------------------------------------------------------------------


def test_hypergraph_curve_selection():
    path = FIXTURES / "strike_xydata.dat"
    assert_curve(read_curve(path, unit_system="m-s-kg-N", curve="contact force motor"), 0.5)
    assert_curve(read_curve(path, unit_system="m-s-kg-N", curve=1), 0.5)
    assert_curve(read_curve(path, unit_system="m-s-kg-N", curve="TRANSDUCER"), 1.0)
    with pytest.raises(ConfigError, match="matches several blocks"):
        read_curve(path, unit_system="m-s-kg-N", curve="contact force")
    with pytest.raises(ConfigError, match="no such XYDATA block"):
        read_curve(path, unit_system="m-s-kg-N", curve="camera")
    with pytest.raises(ConfigError, match="HyperGraph curves carry no units"):
        read_curve(path)


# --- malformed files ------------------------------------------------------------------------


def edit(tmp_path, name, line_no, new):
    """A copy of the fixture `name` with line `line_no` (1-based) replaced (None: deleted)."""
    lines = fixture_lines(name)
    if new is None:
        del lines[line_no - 1]
    else:
        lines[line_no - 1] = new(lines[line_no - 1]) if callable(new) else new
    return write(tmp_path, pathlib.Path(name).name, lines)


RPT = {"force_column": "CFN3 DRONE-SKIN"}


@pytest.mark.parametrize(
    "name, line_no, new, kwargs, message",
    [
        # csv: data rows from line 4 (k = 0); line 10 holds k = 6
        ("halfsine_ms_kN.csv", 10, "0.3,30", {}, r"line 10: truncated line: 2 field\(s\), expected 3"),
        (
            "halfsine_ms_kN.csv",
            10,
            "0.3,30,abc",
            {},
            r"line 10: column 'Force \[kN\]': 'abc' is not a number",
        ),
        ("halfsine_ms_kN.csv", 10, "0.3,30,1,2,3", {}, r"line 10: 5 fields, expected 3"),
        ("halfsine_ms_kN.csv", 3, "time [ms],Force [kN]", {}, r"line 3: the header has 2 column name"),
        ("halfsine_ms_kN.csv", 4, "0,0,abc", {}, r"line 4: 'abc' is not a number"),
        # rcforc: force lines from line 9; line 21 is the slave line of interface 1 at k = 3
        ("rcforc", 21, lambda s: s[: s.index(" z ")], {}, r"rcforc, line 21: truncated line: no z field"),
        (
            "rcforc",
            21,
            lambda s: s[: s.index(" z ") + 2],
            {},
            r"rcforc, line 21: truncated line: the field 'z'",
        ),
        (
            "rcforc",
            21,
            lambda s: s.replace("y  0.00000E+00", "y  zero"),
            {},
            r"line 21: field 'y': 'zero' is not",
        ),
        (
            "rcforc",
            21,
            lambda s: s.replace("slave          1", "slave   one"),
            {},
            r"line 21: expected the interf",
        ),
        ("rcforc", 7, None, {}, r"rcforc, line 3: the legend opened here by \{BEGIN LEGEND\} has no"),
        # Abaqus: data from line 6
        (
            "strike_cfn.rpt",
            12,
            lambda s: s.replace("E-04", "x-04", 1),
            RPT,
            r"strike_cfn.rpt, line 12: column 'X'",
        ),
        # HyperGraph blocks: the first ENDATA is line 24, the second block opens at line 25
        (
            "strike_xydata.dat",
            24,
            None,
            {},
            r"line 24: XYDATA starts before the block opened at line 2 ended",
        ),
        (
            "strike_xydata.dat",
            47,
            None,
            {},
            r"line 25: the XYDATA block 'contact force motor' opened here has no",
        ),
        ("strike_xydata.dat", 10, "4.00000E-04", {}, r"line 10: truncated line: expected 'x, y'"),
        ("strike_xydata.dat", 10, "4.00000E-04, 1.2.5E+04", {}, r"line 10: y: '1.2.5E\+04' is not a number"),
    ],
)
def test_malformed_files_name_the_line(tmp_path, name, line_no, new, kwargs, message):
    path = edit(tmp_path, name, line_no, new)
    with pytest.raises(ConfigError, match=message):
        read_curve(path, time_unit="s", force_unit="N", **kwargs)


def test_rcforc_legend_never_closed_at_end_of_file(tmp_path):
    lines = [*fixture_lines("rcforc")[:6]]
    with pytest.raises(ConfigError, match=r"line 3: \{BEGIN LEGEND\} is never closed"):
        read_curve(write(tmp_path, "rcforc", lines), format="rcforc", unit_system="mm-ms-kg-kN")


def test_bad_files_and_arguments(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        read_curve(tmp_path / "absent.csv")
    with pytest.raises(ConfigError, match="empty"):
        read_curve(write(tmp_path, "empty.csv", ["", "  "]))
    with pytest.raises(ConfigError, match="no rows of numbers"):
        read_curve(write(tmp_path, "text.csv", ["time,force", "a,b"]))
    with pytest.raises(ConfigError, match="format = 'nastran'"):
        read_curve(FIXTURES / "halfsine_ms_kN.csv", format="nastran")
    with pytest.raises(ConfigError, match=r"unknown selection key\(s\) \['interface'\] for the csv format"):
        read_curve(FIXTURES / "halfsine_ms_kN.csv", interface=1)


# --- NaN, repeated and decreasing times -----------------------------------------------------

# In halfsine_ms_kN.csv line 10 holds k = 6 and line 11 holds k = 7.
KEEP_ALL = np.ones(21, dtype=bool)
WITHOUT_6 = KEEP_ALL.copy()
WITHOUT_6[6] = False


def nan_row(lines):
    lines[9] = lines[9].rsplit(",", 1)[0] + ",nan"
    return lines


def missing_time(lines):
    lines[9] = "," + lines[9].split(",", 1)[1]
    return lines


def repeated_row(lines):
    return lines[:10] + [lines[9]] + lines[10:]


def swapped_rows(lines):
    lines[9], lines[10] = lines[10], lines[9]
    return lines


@pytest.mark.parametrize(
    "change, message, keep",
    [
        (nan_row, r"line 10: the force value is NaN or missing", WITHOUT_6),
        (missing_time, r"line 10: the time value is NaN or missing", WITHOUT_6),
        (repeated_row, r"line 11: the time 0.3 repeats the time 0.3 of line 10", KEEP_ALL),
        (swapped_rows, r"line 11: the time 0.3 is smaller than the time 0.35 of line 10", WITHOUT_6),
    ],
    ids=["nan", "missing", "repeated", "decreasing"],
)
def test_invalid_rows_fail_or_are_dropped(tmp_path, change, message, keep):
    path = write(tmp_path, "bad.csv", change(fixture_lines("halfsine_ms_kN.csv")))
    with pytest.raises(ConfigError, match=message):
        read_curve(path)
    with pytest.warns(CurveWarning, match=r"dropped 1 invalid row\(s\)"):
        curve = read_curve(path, drop_invalid=True)
    assert_curve(curve, t=T[keep])
    assert curve.meta["dropped_rows"] == 1


def test_rcforc_repeated_time(tmp_path):
    lines = fixture_lines("rcforc")
    lines = lines[:28] + lines[24:28] + lines[28:]  # output k = 4 (lines 25-28) written twice
    path = write(tmp_path, "rcforc", lines)
    with pytest.raises(ConfigError, match=r"rcforc, line 29: the time 0.2 repeats the time 0.2 of line 25"):
        read_curve(path, unit_system="mm-ms-kg-kN")
    with pytest.warns(CurveWarning, match="dropped 1"):
        assert_curve(read_curve(path, unit_system="mm-ms-kg-kN", drop_invalid=True), R109)


# --- binout (optional lasso-python) ---------------------------------------------------------


def binout_file(tmp_path):
    path = tmp_path / "binout0000"
    path.write_bytes(b"\x08\x00\x00\x00lsda fixture\x00")
    return path


def test_binout_without_lasso_asks_to_install_it(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "lasso", None)
    monkeypatch.setitem(sys.modules, "lasso.dyna", None)
    path = binout_file(tmp_path)
    assert detect_format(path) == "binout"
    with pytest.raises(ConfigError, match="pip install lasso-python"):
        read_curve(path, unit_system="mm-ms-kg-kN")


def test_binout_through_a_stand_in_for_lasso(tmp_path, monkeypatch):
    # Interface 1 slave/master, interface 2 slave/master, as lasso's Binout.read returns them
    # (time x entries arrays; side 0 = slave/SURFA, 1 = master/SURFB); values in ms and kN.
    f = half_sine(T)[:, None] / 1e3
    records = {
        "time": T * 1e3,
        "ids": np.array([1, 1, 2, 2]),
        "side": np.array([0, 1, 0, 1]),
        "x_force": np.hstack([0.3 * f, -0.3 * f, 0 * f, 0 * f]),
        "y_force": np.hstack([0 * f] * 4),
        "z_force": np.hstack([-f, f, -0.5 * f, 0.5 * f]),
    }

    class Binout:
        def __init__(self, path):
            self.path = path

        def read(self, *keys):
            assert keys[0] == "rcforc"
            return records[keys[1]]

    lasso = types.ModuleType("lasso")
    dyna = types.ModuleType("lasso.dyna")
    dyna.Binout = Binout
    lasso.dyna = dyna
    monkeypatch.setitem(sys.modules, "lasso", lasso)
    monkeypatch.setitem(sys.modules, "lasso.dyna", dyna)
    path = binout_file(tmp_path)
    curve = read_curve(path, unit_system="mm-ms-kg-kN")
    assert_curve(curve, R109)
    assert curve.meta["format"] == "binout"
    assert_curve(read_curve(path, unit_system="mm-ms-kg-kN", side="master", component="z"), 1.0)
    assert_curve(read_curve(path, unit_system="mm-ms-kg-kN", interface=2, component="-z"), 0.5)
    with pytest.raises(ConfigError, match="FORCE_TRANSDUCER_PENALTY"):
        read_curve(path, unit_system="mm-ms-kg-kN", interface=5)
