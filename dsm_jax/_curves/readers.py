"""Read reference force-time curves from FE and test output files.

[`read_curve`][] returns a [`ReferenceCurve`][] in SI units (time in s, force in N) whatever
the file, with its provenance in `meta`. The format is detected from the content unless
`format=` is given:

- `"csv"`: CSV/TXT tables with a header, any delimiter (`,` `;` tab, whitespace), `#`
  comments; also the `time_s,force_N` files of `dsm-jax predict`, Abaqus CFN/RF history CSVs
  and HyperGraph CSV exports. Select keys `time_column`, `force_column`.
- `"rcforc"`: LS-DYNA `rcforc` (ASCII contact resultant forces). Keys `interface`, `side`,
  `component`.
- `"radioss"`: OpenRadioss time histories converted by `th_to_csv`. Keys `column`,
  `time_column`.
- `"abaqus"`: Abaqus XY data reports (`.rpt`). Keys `time_column`, `force_column`.
- `"hypergraph"`: Altair HyperGraph `.col` column files (keys `time_column`, `force_column`)
  and `XYDATA` ... `ENDATA` blocks (key `curve`: name or index, default the first).
- `"binout"`: LS-DYNA `binout` (rcforc branch) through the optional `lasso-python` package.
  Keys as for rcforc.

**Units.** A table header may carry units: `time [ms]`, `time (ms)`, `time_ms`, `t_s`,
`Force [kN]`, `force_kN`, `t/ms`, or a units row under the header (`[ms]  [kN]`).
`time_unit=`/`force_unit=` fill in or override them (a CurveWarning says when they
disagree with the header), and `unit_system=` names a consistent FE unit system
(length-time-mass-force: `"mm-ms-kg-kN"`, `"mm-s-t-N"`, `"m-s-kg-N"`, `"mm-ms-g-N"`, or
any other consistent one; `"SI"` is `"m-s-kg-N"`), which gives both. Files without units
(rcforc, binout, Radioss, Abaqus, HyperGraph blocks) need `unit_system=` or both units.

**Selection.** Columns are picked by name or 0-based index; by default the first column whose
name starts with `t`/`time` (or is `X`) is the time and the first other one starting with
`f`/`force`/`fz`/`load`/`rf`/`cfn` (or the only other column) is the force. A leading `-`
(`force_column="-CFN3"`, `component="-z"`) flips the sign; `meta["sign"]` records it.

**LS-DYNA rcforc.** One line per interface, side and output time (`slave`/`master` in older
writers, `SURFA`/`SURFB` in newer ones, extra `key value` fields such as moments ignored).
`interface` is the entity number (or its legend title; default: the first interface with
data), `side` is `"SURFA"` (= `"slave"`, default) or `"SURFB"` (= `"master"`), `component`
is `"resultant"` (default, sqrt(x^2 + y^2 + z^2)), `"x"`, `"y"`, `"z"` or a sign-flipped
`"-z"`. Single-surface contacts (e.g. *CONTACT_AUTOMATIC_SINGLE_SURFACE) write no forces to
rcforc: to measure the drone-structure force in such a model, define a force transducer
(*CONTACT_FORCE_TRANSDUCER_PENALTY) on the surfaces of interest and read its interface.

**OpenRadioss.** Time histories store some contact variables as impulses (cumulative): a
column that never decreases (or never increases) over the whole record draws a CurveWarning;
differentiate it or pick the force variable.

**Invalid rows.** NaN or missing values (`NoValue`, empty cells), and repeated or decreasing
times are errors naming the line, unless `drop_invalid=True`, which drops those rows (the
later of two equal times) with a CurveWarning giving the count. Malformed lines (truncated,
text in a number field) are always errors. No filter is applied (`meta["filter"] = "none"`).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import re
import warnings

import numpy as np

from .._errors import ConfigError, CurveWarning
from .._io.units import registry
from .curve import ReferenceCurve

FORMATS = ("csv", "rcforc", "radioss", "abaqus", "hypergraph", "binout")

_SELECT_KEYS = {
    "csv": ("time_column", "force_column"),
    "abaqus": ("time_column", "force_column"),
    "hypergraph": ("curve", "time_column", "force_column"),
    "radioss": ("column", "time_column"),
    "rcforc": ("interface", "side", "component"),
    "binout": ("interface", "side", "component"),
}

_NO_UNITS = {
    "rcforc": "LS-DYNA rcforc files carry no units (values are in the model's unit system)",
    "binout": "LS-DYNA binout files carry no units (values are in the model's unit system)",
    "radioss": "OpenRadioss time histories carry no units (values are in the model's unit system)",
    "abaqus": "Abaqus reports carry no units (values are in the model's unit system)",
    "hypergraph": "HyperGraph curves carry no units here",
}

_SYSTEM_ALIASES = {"si": "m-s-kg-N"}
_SI = {"time": "s", "force": "N", "length": "m", "mass": "kg"}
_UNIT_FALLBACK = {"kn": "kN", "n": "N", "sec": "s", "msec": "ms", "usec": "us", "secs": "s"}

_MISSING = ("", "novalue")
_FORTRAN_EXP = re.compile(r"^([-+]?(?:\d+\.\d*|\.\d+))([-+]\d{3})$")  # 1.23456-100


# --- small helpers --------------------------------------------------------------------------


def _at(src: str, line: int | None, word: str = "line") -> str:
    return f"{src}" if line is None else f"{src}, {word} {line}"


def _number(text: str, where: str, what: str) -> float:
    """A float from a number field; NaN for a missing cell (empty, NoValue, Fortran ****)."""
    try:
        return float(text)
    except ValueError:
        pass
    s = text.strip().strip('"').strip()
    if s.lower() in _MISSING or (s and set(s) == {"*"}):
        return math.nan
    try:
        return float(s)
    except ValueError:
        pass
    t = s.replace("D", "E").replace("d", "e")
    m = _FORTRAN_EXP.match(t)
    if m:
        t = f"{m.group(1)}e{m.group(2)}"
    try:
        return float(t)
    except ValueError:
        raise ConfigError(f"{where}: {what}: {text.strip()!r} is not a number") from None


def _is_number(text: str) -> bool:
    try:
        _number(text, "", "")
    except ConfigError:
        return False
    return True


def _looks_numeric(line: str) -> bool:
    """Whether a line is a row of numbers (missing cells allowed, at least one number)."""
    tokens = [x for x in re.split(r"[\s,;]+", line.strip()) if x]
    if not tokens:
        return False
    seen_number = False
    for tok in tokens:
        tok = tok.strip('"')
        if tok.lower() in _MISSING or set(tok) == {"*"}:
            continue
        if not _is_number(tok):
            return False
        seen_number = True
    return seen_number


def _unit_factor(text: str, kind: str, where: str) -> float:
    """Factor from `text` (a unit) to SI for `kind` ("time" or "force"), with a ConfigError."""
    import pint

    unit = text.strip()
    ureg = registry()
    quantity = None
    for candidate in (unit, _UNIT_FALLBACK.get(unit.lower())):
        if not candidate:
            continue
        try:
            quantity = ureg.Quantity(1.0, candidate)
            break
        except Exception:  # pint raises several kinds on unparsable text
            continue
    examples = {"time": "s, ms, us", "force": "N, kN, MN", "length": "m, mm", "mass": "kg, g, t"}[kind]
    if quantity is None:
        raise ConfigError(f"{where}: {text!r} is not a unit pint knows (expected a {kind} unit: {examples})")
    try:
        return float(quantity.to(_SI[kind]).magnitude)
    except pint.errors.DimensionalityError:
        raise ConfigError(
            f"{where}: {text!r} is not a {kind} unit (expected one of {examples}, or another {kind} unit)"
        ) from None


def _valid_unit(text: str, kind: str) -> bool:
    try:
        _unit_factor(text, kind, "")
    except ConfigError:
        return False
    return True


def _unit_system(name: str) -> tuple[str, str]:
    """(time unit, force unit) of a named consistent unit system length-time-mass-force."""
    where = f"unit_system = {name!r}"
    if not isinstance(name, str):
        raise ConfigError(f"{where}: expected a string such as 'mm-ms-kg-kN'")
    text = _SYSTEM_ALIASES.get(name.strip().lower(), name.strip())
    parts = [p for p in re.split(r"\s*[-/,]\s*|\s+", text) if p]
    if len(parts) != 4:
        raise ConfigError(
            f"{where}: expected length-time-mass-force, e.g. 'mm-ms-kg-kN', 'mm-s-t-N', 'm-s-kg-N', "
            "'mm-ms-g-N'"
        )
    length, time, mass, force = parts
    factors = {}
    for kind, unit in (("length", length), ("time", time), ("mass", mass), ("force", force)):
        factors[kind] = _unit_factor(unit, kind, f"{where} ({kind})")
    derived = factors["mass"] * factors["length"] / factors["time"] ** 2
    if not math.isclose(derived, factors["force"], rel_tol=1e-9):
        raise ConfigError(
            f"{where}: not a consistent unit system: 1 {mass}*{length}/{time}^2 = "
            f"{derived / factors['force']:.6g} {force}, not 1 {force} (e.g. 'mm-ms-kg-kN' or 'mm-s-t-N')"
        )
    return time, force


_BRACKET_UNIT = re.compile(r"^(?P<base>.*?)\s*[\[({](?P<unit>[^\[\](){}]*)[\])}]\s*$")
_SLASH_UNIT = re.compile(r"^(?P<base>[^/]*?\S)\s*/\s*(?P<unit>[^/\s]+)$")
_IN_UNIT = re.compile(r"^(?P<base>.*?\S)\s+in\s+(?P<unit>\S+)$", re.IGNORECASE)
_SUFFIX_UNIT = re.compile(r"^(?P<base>.*?[^_\s])_(?P<unit>[A-Za-zµμ]+)$")


def _split_unit(name: str, kind: str) -> tuple[str, str | None, bool]:
    """Split a column name into (base name, unit or None, unit was bracketed)."""
    name = name.strip()
    m = _BRACKET_UNIT.match(name)
    if m and m.group("unit").strip():
        return m.group("base").strip(), m.group("unit").strip(), True
    for pattern in (_SLASH_UNIT, _IN_UNIT, _SUFFIX_UNIT):
        m = pattern.match(name)
        if m and _valid_unit(m.group("unit"), kind):
            return m.group("base").strip(), m.group("unit"), False
    return name, None, False


def _base(name: str) -> str:
    """A column name without its unit, lower case."""
    for kind in ("time", "force"):
        base, unit, _ = _split_unit(name, kind)
        if unit is not None:
            return base.lower()
    return name.strip().lower()


# --- tables (csv, radioss, abaqus, hypergraph .col) -----------------------------------------


@dataclasses.dataclass
class _Table:
    names: list[str] | None  # None: no header
    units: list[str] | None  # a units row under the header, per column
    header_line: int | None
    rows: list[tuple[int, list[str]]]
    delimiter: str | None  # None: whitespace
    decimal_comma: bool


def _split(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        if '"' not in line:
            return line.split()
        return [a if a else b for a, b in re.findall(r'"([^"]*)"|(\S+)', line)]
    if '"' not in line:
        return [c.strip() for c in line.split(delimiter)]
    cells = next(csv.reader([line], delimiter=delimiter, skipinitialspace=True))
    return [c.strip() for c in cells]


def _split_row(line: str, delimiter: str | None) -> list[str]:
    """`_split` for data rows: cells are not stripped (float() ignores surrounding blanks)."""
    if '"' in line:
        return _split(line, delimiter)
    return line.split(delimiter)


def _trim(cells: list[str], n: int) -> list[str]:
    """Drop empty cells beyond the n-th (a trailing delimiter)."""
    while len(cells) > n and not cells[-1].strip():
        cells = cells[:-1]
    return cells


def _mode(values: list[int]) -> tuple[int, int]:
    best = max(set(values), key=values.count)
    return best, values.count(best)


def _sniff(sample: list[str]) -> tuple[str | None, bool]:
    """(delimiter, decimal comma) from a few data lines: `;`, tab, `,`, then whitespace."""
    for delimiter in (";", "\t", ",", None):
        counts = [len(_trim(_split(line, delimiter), 1)) for line in sample]
        count, times = _mode(counts)
        if count >= 2 and times * 2 >= len(sample):
            decimal_comma = False
            if delimiter != ",":
                cells = [c for line in sample for c in _split(line, delimiter)]
                decimal_comma = any(
                    re.fullmatch(r"[-+]?\d*,\d+(?:[eE][-+]?\d+)?", c) for c in cells
                ) and not any("." in c for c in cells)
            return delimiter, decimal_comma
    return None, False


def _unit_cell(cell: str) -> str | None:
    """The unit in a units-row cell (`[ms]`, `(kN)`, `ms`), '' for an empty one, None if not a unit."""
    text = cell.strip()
    m = re.fullmatch(r"[\[({]\s*([^\])}]*?)\s*[\])}]", text)
    if m:
        text = m.group(1)
    if text in ("", "-"):
        return ""
    if m:  # bracketed: any unit (a displacement column may say [mm])
        return text if _is_pint_unit(text) else None
    if _valid_unit(text, "time") or _valid_unit(text, "force"):
        return text
    return None


def _is_pint_unit(text: str) -> bool:
    try:
        registry().Unit(text)
    except Exception:  # pint raises several kinds on unparsable text
        return False
    return True


def _header_names(src: str, line_no: int, line: str, delimiter: str | None, ncols: int) -> list[str]:
    names = _trim(_split(line, delimiter), ncols)
    if len(names) == ncols:
        return names
    if delimiter is None:
        wide = [c.strip().strip('"') for c in re.split(r"\s{2,}|\t", line.strip()) if c.strip()]
        if len(wide) == ncols:
            return wide
        merged: list[str] = []
        for tok in names:
            if merged and re.fullmatch(r"[\[({].*[\])}]", tok):
                merged[-1] = f"{merged[-1]} {tok}"
            else:
                merged.append(tok)
        if len(merged) == ncols:
            return merged
    raise ConfigError(
        f"{_at(src, line_no)}: the header has {len(names)} column name(s) {names} but the data rows "
        f"have {ncols} fields"
    )


def _parse_table(src: str, lines: list[str], *, stop=None) -> _Table:
    body = [
        (i, line) for i, line in enumerate(lines, 1) if line.strip() and not line.lstrip().startswith("#")
    ]
    first = next((k for k, (_, line) in enumerate(body) if _looks_numeric(line)), None)
    if first is None:
        raise ConfigError(
            f"{src}: no rows of numbers found (expected a header line followed by numeric rows)"
        )
    pre, data = body[:first], body[first:]
    if stop is not None:
        end = next((k for k, (_, line) in enumerate(data) if stop(line)), len(data))
        data = data[:end]
    delimiter, decimal_comma = _sniff([line for _, line in data[:20]])
    ncols = _mode([len(_trim(_split(line, delimiter), 1)) for _, line in data[:20]])[0]

    names = units = None
    header_line = None
    if pre:
        header_line, header = pre[-1]
        cells = _trim(_split(header, delimiter), ncols)
        numeric = [c for c in cells if c.strip() and _is_number(c)]
        if len(pre) >= 2 and len(cells) == ncols and 2 * len(numeric) >= ncols:
            text = [c for c in cells if not _is_number(c)]
            raise ConfigError(
                f"{_at(src, header_line)}: {text[0]!r} is not a number (a row of data with text in it)"
            )
        unit_cells = [_unit_cell(c) for c in cells]
        if len(pre) >= 2 and len(cells) == ncols and all(u is not None for u in unit_cells):
            units = unit_cells
            header_line, header = pre[-2]
        names = _header_names(src, header_line, header, delimiter, ncols)

    rows = []
    for line_no, line in data:
        cells = _trim(_split_row(line, delimiter), ncols)
        if len(cells) < ncols:
            raise ConfigError(
                f"{_at(src, line_no)}: truncated line: {len(cells)} field(s), expected {ncols}"
                + (f" ({', '.join(names)})" if names else "")
                + "; complete or delete the line"
            )
        if len(cells) > ncols:
            raise ConfigError(
                f"{_at(src, line_no)}: {len(cells)} fields, expected {ncols}"
                + (f" ({', '.join(names)})" if names else "")
            )
        rows.append((line_no, cells))
    return _Table(names, units, header_line, rows, delimiter, decimal_comma)


def _column_values(src: str, table: _Table, index: int, label: str) -> np.ndarray:
    cells = [cells[index] for _, cells in table.rows]
    if table.decimal_comma:
        cells = [c.replace(",", ".") for c in cells]
    try:
        return np.array(cells, dtype=np.float64)  # fast path: plain numbers
    except ValueError:
        pass
    out = np.empty(len(cells))
    for k, cell in enumerate(cells):
        try:
            out[k] = float(cell)
        except ValueError:
            out[k] = _number(cell, _at(src, table.rows[k][0]), f"column {label!r}")
    return out


def _strip_sign(spec):
    if isinstance(spec, str) and spec.strip().startswith("-"):
        return spec.strip()[1:].strip(), -1
    if isinstance(spec, str) and spec.strip().startswith("+"):
        return spec.strip()[1:].strip(), 1
    return spec, 1


def _find_column(src: str, table: _Table, spec, key: str, *, substring: bool = False) -> tuple[int, int]:
    """(index, sign) of the column `spec` (a name or a 0-based index) of `table`."""
    where = _at(src, table.header_line)
    ncols = len(table.rows[0][1])
    if isinstance(spec, bool) or not isinstance(spec, int | str):
        raise ConfigError(f"{src}: {key} = {spec!r}: expected a column name or a 0-based index")
    if isinstance(spec, int):
        if not 0 <= spec < ncols:
            raise ConfigError(
                f"{where}: {key} = {spec}: no such column (the file has {ncols}, indices 0..{ncols - 1})"
            )
        return spec, 1
    if table.names is None:
        raise ConfigError(
            f"{src}: {key} = {spec!r}: the file has no header; give the column as a 0-based index"
        )
    names = table.names

    def lookup(text: str) -> list[int]:
        low = text.lower()
        for test in (
            lambda n: n == text,
            lambda n: n.lower() == low,
            lambda n: _base(n) == low,
        ):
            hits = [i for i, n in enumerate(names) if test(n)]
            if hits:
                return hits
        if substring:
            token = re.compile(r"(?<!\S)" + re.escape(low) + r"(?!\S)")
            hits = [i for i, n in enumerate(names) if token.search(n.lower())]
            if not hits:
                hits = [i for i, n in enumerate(names) if low in n.lower()]
            return hits
        return []

    hits, sign = lookup(spec), 1
    if not hits:
        unsigned, sign = _strip_sign(spec)
        if unsigned != spec:
            hits = lookup(unsigned)
    if not hits:
        raise ConfigError(f"{where}: {key} = {spec!r}: no such column; the header has {names}")
    if len(hits) > 1:
        raise ConfigError(
            f"{where}: {key} = {spec!r} matches {len(hits)} columns {[names[i] for i in hits]}; "
            "give more of the name"
        )
    return hits[0], sign


_FORCE_PREFIXES = ("f", "load", "rf", "cfn")


def _default_time(src: str, table: _Table, key: str) -> int:
    if table.names is None:
        return 0
    for i, name in enumerate(table.names):
        base = _base(name)
        if base.startswith("t") or base == "x":
            return i
    raise ConfigError(
        f"{_at(src, table.header_line)}: no time column (a name starting with 't'/'time'); "
        f"the header has {table.names}: give {key}="
    )


def _default_force(src: str, table: _Table, time_index: int, key: str) -> int:
    ncols = len(table.rows[0][1])
    others = [i for i in range(ncols) if i != time_index]
    if table.names is not None:
        for i in others:
            if _base(table.names[i]).startswith(_FORCE_PREFIXES):
                return i
    if len(others) == 1:
        return others[0]
    listing = table.names if table.names is not None else f"{ncols} unnamed columns"
    raise ConfigError(
        f"{_at(src, table.header_line)}: no force column (a name starting with force/f/fz/load/rf/cfn) "
        f"among {listing}: give {key}="
    )


# --- the picked series, shared by the readers -----------------------------------------------


@dataclasses.dataclass
class _Series:
    t: np.ndarray
    f: np.ndarray
    rows: np.ndarray  # line (or sample) number of each value, 1-based
    meta: dict
    row_word: str = "line"
    time_unit: str | None = None  # found in the file
    force_unit: str | None = None
    time_where: str = ""
    force_where: str = ""
    check_impulse: bool = False
    all_zero: bool = False  # rcforc/binout: x, y and z are 0 at every time


def _table_series(src: str, fmt: str, table: _Table, select: dict, *, units=True, sub=False) -> _Series:
    force_key = "column" if fmt == "radioss" else "force_column"
    if select.get("time_column") is not None:
        ti, _ = _find_column(src, table, select["time_column"], "time_column")
    else:
        ti = _default_time(src, table, "time_column")
    if select.get(force_key) is not None:
        fi, sign = _find_column(src, table, select[force_key], force_key, substring=sub)
    else:
        fi, sign = _default_force(src, table, ti, force_key), 1
    if fi == ti:
        raise ConfigError(
            f"{_at(src, table.header_line)}: the time and force columns are the same (index {ti})"
        )
    names = table.names or [f"column {i}" for i in range(len(table.rows[0][1]))]
    rows = np.array([ln for ln, _ in table.rows], dtype=np.int64)
    series = _Series(
        t=_column_values(src, table, ti, names[ti]),
        f=sign * _column_values(src, table, fi, names[fi]),
        rows=rows,
        meta={
            "time_column": names[ti],
            "force_column": names[fi],
            "sign": sign,
            "sign_convention": "as written in the file" + (", multiplied by -1" if sign < 0 else ""),
        },
    )
    if units and table.names is not None:
        for kind, index in (("time", ti), ("force", fi)):
            unit = table.units[index] if table.units and table.units[index] else None
            bracketed = unit is not None
            if unit is None:
                _, unit, bracketed = _split_unit(table.names[index], kind)
            if unit is not None:
                where = f"{_at(src, table.header_line)}, column {table.names[index]!r}"
                if bracketed:
                    _unit_factor(unit, kind, where)  # a bracketed unit must be right
                setattr(series, f"{kind}_unit", unit)
                setattr(series, f"{kind}_where", where)
    return series


def _read_csv(src, lines, select):
    return _table_series(src, "csv", _parse_table(src, lines), select)


_SUMMARY = re.compile(r"^\s*(MINIMUM|MAXIMUM|TOTAL)\b", re.IGNORECASE)


def _read_abaqus(src, lines, select):
    return _table_series(src, "abaqus", _parse_table(src, lines, stop=_SUMMARY.match), select)


_RADIOSS_NAME = re.compile(r"^(?P<group>\S+)\s+(?P<id>\d+)\s+(?:(?P<name>.*\S)\s+)?(?P<var>\S+)$")


def _read_radioss(src, lines, select):
    table = _parse_table(src, lines)
    if table.names is None:
        raise ConfigError(f"{src}: no header line; th_to_csv output starts with '\"time\",...' column names")
    select = dict(select)
    if select.get("column") is None:
        others = [n for n in table.names if n.strip().lower() != "time"]
        if len(others) != 1:
            raise ConfigError(
                f"{_at(src, table.header_line)}: several time histories in the file; "
                f"pick one with column= (a full name or part of it, e.g. 'FNZ' or 'INTER 1'): {others}"
            )
    if select.get("time_column") is None and any(n.strip().lower() == "time" for n in table.names):
        select["time_column"] = next(n for n in table.names if n.strip().lower() == "time")
    series = _table_series(src, "radioss", table, select, units=False, sub=True)
    series.meta["column"] = series.meta.pop("force_column")
    m = _RADIOSS_NAME.match(series.meta["column"].strip())
    if m:
        series.meta.update(group=m.group("group"), entity=int(m.group("id")), variable=m.group("var"))
        if m.group("name"):
            series.meta["entity_title"] = m.group("name")
    series.check_impulse = True
    return series


_XYDATA = re.compile(r"^[ \t]*XYDATA\b", re.IGNORECASE | re.MULTILINE)


def _read_hypergraph(src, lines, select):
    if _XYDATA.search("\n".join(lines)):
        if select.get("time_column") is not None or select.get("force_column") is not None:
            raise ConfigError(
                f"{src}: XYDATA blocks hold one x-y curve each: pick it with curve=, not columns"
            )
        return _read_xydata(src, lines, select.get("curve"))
    if select.get("curve") is not None:
        raise ConfigError(f"{src}: curve= picks an XYDATA block, but the file has none (use force_column=)")
    return _table_series(src, "hypergraph", _parse_table(src, lines), select)


def _read_xydata(src: str, lines: list[str], spec) -> _Series:
    blocks: list[dict] = []
    current = None
    for i, raw in enumerate(lines, 1):
        s = raw.strip()
        if not s or s.startswith(("$", "#")):
            continue
        m = re.match(r"^XYDATA\b\s*,?\s*(.*)$", s, re.IGNORECASE)
        if m:
            if current is not None:
                raise ConfigError(
                    f"{_at(src, i)}: XYDATA starts before the block opened at line {current['line']} "
                    "ended (ENDATA missing)"
                )
            current = {"name": m.group(1).strip() or f"curve {len(blocks) + 1}", "line": i, "rows": []}
            continue
        if re.fullmatch(r"ENDATA\b.*", s, re.IGNORECASE):
            if current is None:
                raise ConfigError(f"{_at(src, i)}: ENDATA without an XYDATA line before it")
            blocks.append(current)
            current = None
            continue
        if current is None:
            continue  # text outside the blocks (titles)
        cells = [c for c in re.split(r"\s*,\s*|\s+", s) if c]
        if len(cells) < 2:
            raise ConfigError(f"{_at(src, i)}: truncated line: expected 'x, y', found {s!r}")
        if len(cells) > 2:
            raise ConfigError(f"{_at(src, i)}: expected 'x, y' (2 values), found {len(cells)}: {s!r}")
        where = _at(src, i)
        current["rows"].append((i, _number(cells[0], where, "x"), _number(cells[1], where, "y")))
    if current is not None:
        raise ConfigError(
            f"{_at(src, current['line'])}: the XYDATA block {current['name']!r} opened here has no ENDATA "
            f"(end of file at line {len(lines)})"
        )
    if not blocks:
        raise ConfigError(f"{src}: no XYDATA ... ENDATA block")
    names = [b["name"] for b in blocks]
    sign = 1
    if spec is None:
        block = blocks[0]
    elif isinstance(spec, int) and not isinstance(spec, bool):
        if not 0 <= spec < len(blocks):
            raise ConfigError(f"{src}: curve = {spec}: no such block (the file has {len(blocks)}: {names})")
        block = blocks[spec]
    elif isinstance(spec, str):

        def find(text):
            low = text.lower()
            for test in (lambda n: n == text, lambda n: n.lower() == low, lambda n: low in n.lower()):
                hits = [b for b in blocks if test(b["name"])]
                if hits:
                    return hits
            return []

        hits = find(spec)
        if not hits:
            unsigned, sign = _strip_sign(spec)
            hits = find(unsigned) if unsigned != spec else []
        if not hits:
            raise ConfigError(f"{src}: curve = {spec!r}: no such XYDATA block; the file has {names}")
        if len(hits) > 1:
            raise ConfigError(f"{src}: curve = {spec!r} matches several blocks {[b['name'] for b in hits]}")
        block = hits[0]
    else:
        raise ConfigError(f"{src}: curve = {spec!r}: expected a block name or a 0-based index")
    if len(block["rows"]) == 0:
        raise ConfigError(f"{_at(src, block['line'])}: the XYDATA block {block['name']!r} has no data lines")
    data = np.array([(r[1], r[2]) for r in block["rows"]], dtype=np.float64)
    series = _Series(
        t=data[:, 0],
        f=sign * data[:, 1],
        rows=np.array([r[0] for r in block["rows"]], dtype=np.int64),
        meta={
            "curve": block["name"],
            "sign": sign,
            "sign_convention": "as written in the file" + (", multiplied by -1" if sign < 0 else ""),
        },
    )
    _, unit, bracketed = _split_unit(block["name"], "force")
    if unit is not None:
        where = f"{_at(src, block['line'])}, curve {block['name']!r}"
        if bracketed:
            _unit_factor(unit, "force", where)
        series.force_unit, series.force_where = unit, where
    return series


# --- LS-DYNA rcforc and binout --------------------------------------------------------------

_SIDES = {"slave": "SURFA", "surfa": "SURFA", "master": "SURFB", "surfb": "SURFB"}
_RC_LINE = re.compile(r"^\s*(slave|master|surfa|surfb)\b(.*)$", re.IGNORECASE)
_RC_DETECT = re.compile(r"^\s*(slave|master|surfa|surfb)\s+\d+\s+time\b", re.IGNORECASE)
_GLUED = re.compile(r"^([A-Za-z]+)([-+]?(?:\d|\.\d).*)$")
_SINGLE_SURFACE_NOTE = (
    "single-surface contacts (e.g. *CONTACT_AUTOMATIC_SINGLE_SURFACE) write no forces to rcforc; "
    "define a force transducer (*CONTACT_FORCE_TRANSDUCER_PENALTY) on the surfaces of interest "
    "and read its interface"
)


def _component(src: str, spec) -> tuple[str, int]:
    text = "resultant" if spec is None else spec
    m = None
    if isinstance(text, str):
        m = re.fullmatch(r"\s*([-+]?)\s*(resultant|magnitude|x|y|z)\s*", text.lower())
    if m is None:
        raise ConfigError(
            f"{src}: component = {spec!r}: expected 'resultant', 'x', 'y' or 'z', optionally signed ('-z')"
        )
    name = "resultant" if m.group(2) == "magnitude" else m.group(2)
    return name, (-1 if m.group(1) == "-" else 1)


def _side(src: str, spec) -> str:
    if spec is None:
        return "SURFA"
    side = _SIDES.get(str(spec).strip().lower()) if isinstance(spec, str) else None
    if side is None:
        raise ConfigError(f"{src}: side = {spec!r}: expected 'SURFA' (= 'slave') or 'SURFB' (= 'master')")
    return side


def _pick_interface(src: str, spec, available: list[int], titles: dict[int, str]) -> int:
    if spec is None:
        if not available:
            raise ConfigError(f"{src}: no contact force lines in the file; {_SINGLE_SURFACE_NOTE}")
        return available[0]
    number = None
    if isinstance(spec, int) and not isinstance(spec, bool):
        number = spec
    elif isinstance(spec, str) and spec.strip().isdigit():
        number = int(spec)
    elif isinstance(spec, str):
        hits = [k for k, title in titles.items() if title.strip().lower() == spec.strip().lower()]
        number = hits[0] if len(hits) == 1 else None
    if number is None or number not in available:
        listed = ", ".join(f"{k}" + (f" ({titles[k]})" if titles.get(k) else "") for k in available) or "none"
        legend_only = number is not None and number in titles
        raise ConfigError(
            f"{src}: interface = {spec!r}: no contact force data for it"
            + (" (listed in the legend, but no force lines)" if legend_only else "")
            + f"; interfaces with data: {listed}. Note: {_SINGLE_SURFACE_NOTE}"
        )
    return number


def _combine(x, y, z, component: str, sign: int) -> np.ndarray:
    if component == "resultant":
        value = np.sqrt(x**2 + y**2 + z**2)
    else:
        value = {"x": x, "y": y, "z": z}[component]
    return sign * value


def _rcforc_meta(interface, title, side, label, component, sign):
    flip = ", multiplied by -1" if sign < 0 else ""
    named = side if label.upper() == side else f"{side} ({label})"
    if component == "resultant":
        text = f"magnitude sqrt(x^2 + y^2 + z^2) of the {named} force{flip}"
    else:
        text = f"global {component} component of the {named} force as written by LS-DYNA{flip}"
    meta = {"interface": interface, "side": side, "side_label": label, "component": component, "sign": sign}
    if title:
        meta["interface_title"] = title
    meta["sign_convention"] = text
    return meta


def _read_rcforc(src, lines, select):
    titles: dict[int, str] = {}
    order: list[int] = []
    series: dict[tuple[int, str], list] = {}
    labels: dict[str, str] = {}
    legend_open = None
    for i, raw in enumerate(lines, 1):
        s = raw.strip()
        if not s:
            continue
        upper = s.upper()
        if upper.startswith("{BEGIN LEGEND"):
            if legend_open is not None:
                raise ConfigError(
                    f"{_at(src, i)}: a second {{BEGIN LEGEND}} inside the legend opened at line {legend_open}"
                )
            legend_open = i
            continue
        if upper.startswith("{END LEGEND"):
            if legend_open is None:
                raise ConfigError(f"{_at(src, i)}: {{END LEGEND}} without a {{BEGIN LEGEND}} before it")
            legend_open = None
            continue
        m = _RC_LINE.match(raw)
        if m and not (
            not m.group(2).strip()
            or m.group(2).split()[0][:1].isdigit()
            or " time" in f" {m.group(2).lower()}"
        ):
            m = None  # a title or heading starting with the word, not a force line
        if legend_open is not None:
            if m:
                raise ConfigError(
                    f"{_at(src, legend_open)}: the legend opened here by {{BEGIN LEGEND}} has no "
                    f"{{END LEGEND}} before the contact force data at line {i}"
                )
            lm = re.match(r"^\s*(\d+)\s*(.*?)\s*$", raw)
            if lm:
                titles[int(lm.group(1))] = lm.group(2)
            continue
        if m is None:
            continue  # titles, version line, headings
        word, rest = m.group(1), m.group(2)
        side = _SIDES[word.lower()]
        labels.setdefault(side, word)
        where = _at(src, i)
        tokens: list[str] = []
        for tok in rest.split():
            g = _GLUED.match(tok)
            if g and not _is_number(tok):
                tokens += [g.group(1), g.group(2)]
            else:
                tokens.append(tok)
        if not tokens:
            raise ConfigError(f"{where}: truncated line: no interface number after {word!r}")
        if not tokens[0].isdigit():
            raise ConfigError(f"{where}: expected the interface number after {word!r}, found {tokens[0]!r}")
        entity = int(tokens[0])
        pairs = tokens[1:]
        if len(pairs) % 2:
            raise ConfigError(
                f"{where}: truncated line: the field {pairs[-1]!r} has no value "
                "(expected 'time t x fx y fy z fz ...')"
            )
        fields = {}
        for key, value in zip(pairs[0::2], pairs[1::2], strict=True):
            if not re.fullmatch(r"[A-Za-z_]+", key):
                raise ConfigError(f"{where}: expected a field name (time, x, y, z, ...), found {key!r}")
            fields[key.lower()] = value
        missing = [k for k in ("time", "x", "y", "z") if k not in fields]
        if missing:
            raise ConfigError(
                f"{where}: truncated line: no {', '.join(missing)} field(s) "
                "(expected 'time t x fx y fy z fz ...')"
            )
        values = [_number(fields[k], where, f"field {k!r}") for k in ("time", "x", "y", "z")]
        if entity not in order:
            order.append(entity)
        series.setdefault((entity, side), []).append((i, *values))
    if legend_open is not None:
        raise ConfigError(
            f"{_at(src, legend_open)}: {{BEGIN LEGEND}} is never closed by {{END LEGEND}} "
            f"(end of file at line {len(lines)})"
        )
    interface = _pick_interface(src, select.get("interface"), order, titles)
    side = _side(src, select.get("side"))
    component, sign = _component(src, select.get("component"))
    rows = series.get((interface, side))
    if not rows:
        raise ConfigError(
            f"{src}: interface {interface} has no {side} lines "
            f"(only {sorted({s for e, s in series if e == interface})})"
        )
    data = np.array([r[1:] for r in rows], dtype=np.float64)
    label = labels.get(side, side)
    return _Series(
        t=data[:, 0],
        f=_combine(data[:, 1], data[:, 2], data[:, 3], component, sign),
        rows=np.array([r[0] for r in rows], dtype=np.int64),
        meta=_rcforc_meta(interface, titles.get(interface), side, label, component, sign),
        all_zero=not np.any(np.nan_to_num(data[:, 1:4])),
    )


def _read_binout(src, lines, select):
    try:
        from lasso.dyna import Binout
    except ImportError:
        raise ConfigError(
            f"{src}: reading LS-DYNA binout files needs the optional lasso-python package: "
            "pip install lasso-python (or write an ASCII rcforc with *DATABASE_RCFORC)"
        ) from None
    try:
        binout = Binout(src)
        t = np.asarray(binout.read("rcforc", "time"), dtype=np.float64).ravel()
        ids = np.asarray(binout.read("rcforc", "ids"))
        forces = [np.asarray(binout.read("rcforc", f"{c}_force"), dtype=np.float64) for c in "xyz"]
    except ConfigError:
        raise
    except Exception as err:  # lasso raises various errors for files without an rcforc branch
        raise ConfigError(
            f"{src}: could not read the rcforc branch of the binout ({err}); {_SINGLE_SURFACE_NOTE}"
        ) from None
    try:
        sides = np.asarray(binout.read("rcforc", "side"))
    except Exception:  # the record is absent in some writers
        sides = None
    ids = ids[0] if ids.ndim == 2 else ids
    if sides is not None and sides.ndim == 2:
        sides = sides[0]
    forces = [f.reshape(len(t), -1) for f in forces]
    order = list(dict.fromkeys(int(k) for k in ids))
    interface = _pick_interface(src, select.get("interface"), order, {})
    side = _side(src, select.get("side"))
    component, sign = _component(src, select.get("component"))
    if sides is None:
        columns = [j for j, k in enumerate(ids) if int(k) == interface]
        if side == "SURFB" or len(columns) != 1:
            raise ConfigError(
                f"{src}: the binout rcforc branch has no 'side' record: cannot tell SURFA from SURFB"
            )
    else:
        wanted = 1 if side == "SURFB" else 0
        columns = [
            j
            for j, (k, s) in enumerate(zip(ids, sides, strict=True))
            if int(k) == interface and int(s) == wanted
        ]
    if not columns:
        raise ConfigError(f"{src}: interface {interface} has no {side} record in the binout")
    j = columns[0]
    return _Series(
        t=t,
        f=_combine(forces[0][:, j], forces[1][:, j], forces[2][:, j], component, sign),
        rows=np.arange(1, len(t) + 1, dtype=np.int64),
        meta=_rcforc_meta(interface, None, side, "slave" if side == "SURFA" else "master", component, sign),
        row_word="sample",
        all_zero=not any(np.any(np.nan_to_num(f[:, j])) for f in forces),
    )


_READERS = {
    "csv": _read_csv,
    "rcforc": _read_rcforc,
    "radioss": _read_radioss,
    "abaqus": _read_abaqus,
    "hypergraph": _read_hypergraph,
    "binout": _read_binout,
}


# --- detection ------------------------------------------------------------------------------


def _load(path) -> tuple[str, bytes]:
    src = os.fspath(path)
    try:
        with open(src, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise ConfigError(f"{src}: no such file") from None
    except OSError as err:
        raise ConfigError(f"{src}: cannot read the file ({err.strerror})") from None
    return src, raw


def _decode(raw: bytes) -> str:
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _detect(src: str, raw: bytes) -> str:
    name = os.path.basename(src).lower()
    if b"\x00" in raw[:4096] or name.startswith("binout"):
        return "binout"
    text = _decode(raw)
    lines = text.splitlines()
    head = lines[:400]
    if any(line.strip().upper().startswith("{BEGIN LEGEND") for line in head) or any(
        _RC_DETECT.match(line) for line in head
    ):
        return "rcforc"
    if _XYDATA.search(text):
        return "hypergraph"
    suffix = os.path.splitext(name)[1]
    if suffix == ".col":
        return "hypergraph"
    if suffix == ".rpt":
        return "abaqus"
    body = [line for line in head if line.strip() and not line.lstrip().startswith("#")]
    first = next((k for k, line in enumerate(body) if _looks_numeric(line)), None)
    pre = body[:first] if first is not None else body[:1]
    if pre:
        header = pre[-1]
        cells = [c.strip() for c in next(csv.reader([header], skipinitialspace=True))]
        if cells[0].lower() == "time" and any(_RADIOSS_NAME.match(c) and c[:1].isupper() for c in cells[1:]):
            return "radioss"  # th_to_csv: "time","<GROUP> <id> <name> <VAR>",...
        if not re.search(r"[,;\t]", header) and header.split()[0] == "X":
            return "abaqus"
        if any(re.search(r"\bxy\s+data\b|\babaqus\b", line, re.IGNORECASE) for line in pre[:-1]):
            return "abaqus"
    if any(re.search(r"(?<![\w])NoValue(?![\w])", line) for line in head):
        return "abaqus"
    return "csv"


def detect_format(path) -> str:
    """The format [`read_curve`][] would read `path` as: one of `FORMATS`."""
    src, raw = _load(path)
    return _detect(src, raw)


# --- the public reader ----------------------------------------------------------------------


def _resolve_units(src, fmt, series: _Series, time_unit, force_unit, unit_system):
    """(time unit, force unit, where each came from) for the picked series."""
    if unit_system is not None:
        if time_unit is not None or force_unit is not None:
            raise ConfigError(f"{src}: give either unit_system= or time_unit=/force_unit=, not both")
        time_unit, force_unit = _unit_system(unit_system)
        given = f"unit_system={unit_system!r}"
    else:
        given = None
    chosen, origin = {}, {}
    for kind, argument in (("time", time_unit), ("force", force_unit)):
        found = getattr(series, f"{kind}_unit")
        where = getattr(series, f"{kind}_where")
        label = given or f"{kind}_unit={argument!r}"
        if argument is not None:
            factor = _unit_factor(argument, kind, f"{src}: {label}")
            if found is not None and not math.isclose(
                factor, _unit_factor(found, kind, where), rel_tol=1e-12
            ):
                warnings.warn(
                    f"{where}: the header says {found!r}, {label} says {argument!r}: using {argument!r}",
                    CurveWarning,
                    stacklevel=3,
                )
            chosen[kind], origin[kind] = argument, ("unit_system" if given else "argument")
        elif found is not None:
            chosen[kind], origin[kind] = found, "file"
    missing = [k for k in ("time", "force") if k not in chosen]
    if missing:
        if fmt in _NO_UNITS and series.time_unit is None and series.force_unit is None:
            raise ConfigError(
                f"{src}: {_NO_UNITS[fmt]}: give unit_system= (e.g. 'mm-ms-kg-kN', 'mm-s-t-N', 'm-s-kg-N', "
                "'mm-ms-g-N') or both time_unit= and force_unit="
            )
        parts = []
        for kind in missing:
            column = series.meta.get(f"{kind}_column", series.meta.get("column", series.meta.get("curve")))
            parts.append(f"{kind} ({column!r})" if column is not None else kind)
        raise ConfigError(
            f"{src}: no unit for {' and '.join(parts)} in the file and none given: pass "
            + " and ".join(f"{k}_unit=" + ("'ms'" if k == "time" else "'kN'") for k in missing)
            + " (or unit_system=, e.g. 'mm-ms-kg-kN')"
        )
    return chosen["time"], chosen["force"], origin


def _clean(src: str, s: _Series, drop_invalid: bool):
    """Keep the valid rows (finite, strictly increasing time), or raise on the first bad one."""
    t, f, rows, word = s.t, s.f, s.rows, s.row_word
    finite = np.isfinite(t) & np.isfinite(f)
    if finite.all() and (len(t) < 2 or np.all(np.diff(t) > 0)):
        return s, 0
    keep = np.ones(len(t), dtype=bool)
    n_value = n_time = 0
    last = -math.inf
    last_row = None
    for k in range(len(t)):
        if not finite[k]:
            if not drop_invalid:
                which = "time" if not np.isfinite(t[k]) else "force"
                raise ConfigError(
                    f"{_at(src, int(rows[k]), word)}: the {which} value is NaN or missing (or infinite); "
                    "fix the file or pass drop_invalid=True to drop such rows"
                )
            keep[k] = False
            n_value += 1
        elif t[k] <= last:
            if not drop_invalid:
                how = "repeats" if t[k] == last else "is smaller than"
                raise ConfigError(
                    f"{_at(src, int(rows[k]), word)}: the time {t[k]:.9g} {how} the time {last:.9g} of "
                    f"{word} {last_row}; times must strictly increase (drop_invalid=True drops such rows)"
                )
            keep[k] = False
            n_time += 1
        else:
            last, last_row = t[k], int(rows[k])
    dropped = int((~keep).sum())
    if dropped:
        first = int(rows[np.argmax(~keep)])
        warnings.warn(
            f"{src}: dropped {dropped} invalid row(s) ({n_value} with NaN or missing values, {n_time} with a "
            f"repeated or decreasing time; the first at {word} {first})",
            CurveWarning,
            stacklevel=3,
        )
    return dataclasses.replace(s, t=t[keep], f=f[keep], rows=rows[keep]), dropped


def read_curve(
    path,
    format: str | None = None,
    time_unit: str | None = None,
    force_unit: str | None = None,
    *,
    unit_system: str | None = None,
    drop_invalid: bool = False,
    **select,
) -> ReferenceCurve:
    """Read a force-time curve from an FE or test output file, in SI units.

    **Arguments:**

    - `path`: the file.
    - `format`: one of `"csv"`, `"rcforc"`, `"radioss"`, `"abaqus"`, `"hypergraph"`,
      `"binout"`; detected from the content when None.
    - `time_unit`, `force_unit`: units of the file's values (`"ms"`, `"kN"`, ...); they fill
      in or override units in the header.
    - `unit_system`: a consistent FE unit system length-time-mass-force (`"mm-ms-kg-kN"`,
      `"mm-s-t-N"`, `"m-s-kg-N"`, `"mm-ms-g-N"`, ...), giving both units.
    - `drop_invalid`: drop rows with NaN/missing values or a repeated/decreasing time (with
      a CurveWarning) instead of raising.
    - `**select`: what to read: `time_column`, `force_column` (tables), `column` (Radioss),
      `curve` (HyperGraph blocks), `interface`, `side`, `component` (rcforc, binout).

    **Returns:** a [`ReferenceCurve`][]; `meta` holds `source`, `format`, `time_unit`,
    `force_unit` (of the file), `units_from`, the selection (column, interface, side,
    component, curve), `sign`, `sign_convention`, `dropped_rows` and `filter: "none"`.

    **Raises:** `ConfigError` naming the file, the line and what was expected.
    """
    src, raw = _load(path)
    if format is None:
        fmt = _detect(src, raw)
    else:
        fmt = str(format).strip().lower()
        if fmt not in _READERS:
            raise ConfigError(f"format = {format!r}: expected one of {', '.join(FORMATS)}")
    unknown = sorted(set(select) - set(_SELECT_KEYS[fmt]))
    if unknown:
        raise ConfigError(
            f"{src}: unknown selection key(s) {unknown} for the {fmt} format; "
            f"valid: {', '.join(_SELECT_KEYS[fmt])}"
        )
    if not isinstance(drop_invalid, bool):
        raise ConfigError(f"drop_invalid = {drop_invalid!r}: expected True or False")
    lines = [] if fmt == "binout" else _decode(raw).splitlines()
    if fmt != "binout" and not any(line.strip() for line in lines):
        raise ConfigError(f"{src}: the file is empty")
    series = _READERS[fmt](src, lines, select)
    # Units before cleaning, so that a unit problem is reported before row problems.
    t_unit, f_unit, origin = _resolve_units(src, fmt, series, time_unit, force_unit, unit_system)
    series, dropped = _clean(src, series, drop_invalid)
    if len(series.t) < 2:
        raise ConfigError(f"{src}: fewer than 2 valid rows")
    label = series.meta.get("column", series.meta.get("force_column", series.meta.get("curve", "force")))
    if series.check_impulse:
        steps = np.diff(series.f)
        if np.any(series.f != 0) and (np.all(steps >= 0) or np.all(steps <= 0)):
            warnings.warn(
                f"{src}: the column {label!r} is monotonic over the whole record (from {series.f[0]:.4g} to "
                f"{series.f[-1]:.4g}): it may be an impulse (cumulative) rather than a force; differentiate "
                "it over time or pick the force variable",
                CurveWarning,
                stacklevel=2,
            )
    if series.all_zero:
        warnings.warn(
            f"{src}: interface {series.meta.get('interface')} has zero force at every output time; "
            f"{_SINGLE_SURFACE_NOTE}",
            CurveWarning,
            stacklevel=2,
        )
    t_factor = _unit_factor(t_unit, "time", src)
    f_factor = _unit_factor(f_unit, "force", src)
    meta = {
        "source": src,
        "format": fmt,
        "time_unit": t_unit,
        "force_unit": f_unit,
        "units_from": origin,
        **({"unit_system": unit_system} if unit_system is not None else {}),
        **series.meta,
        "dropped_rows": dropped,
        "filter": "none",
    }
    return ReferenceCurve(t=series.t * t_factor, force=series.f * f_factor, meta=meta)
