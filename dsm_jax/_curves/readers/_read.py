"""`read_curve` and `detect_format`: load, decode, detect by signature, read, units, clean."""

from __future__ import annotations

import codecs
import dataclasses
import math
import os
import re
import warnings

import numpy as np

from ..._errors import ConfigError, CurveWarning
from ..curve import ReferenceCurve
from . import openradioss, rcforc
from ._common import MAX_NAME, Series, at, looks_numeric, short, unit_factor, unit_system
from ._registry import FORMATS, READERS
from ._table import split
from .binout import looks_like_lsda
from .hypergraph import XYDATA

_HEAD_BYTES = 4096


def load(path) -> tuple[str, bytes]:
    try:
        src = os.fspath(path)
    except TypeError:
        raise ConfigError(f"path = {short(path)}: expected a file path") from None
    if isinstance(src, bytes):
        src = os.fsdecode(src)
    try:
        with open(src, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise ConfigError(f"{src}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{src}: a directory, expected a file") from None
    except (OSError, ValueError) as err:
        raise ConfigError(f"{src}: cannot read the file ({getattr(err, 'strerror', None) or err})") from None
    return src, raw


_BOMS = (
    (codecs.BOM_UTF32_LE, "utf-32-le"),
    (codecs.BOM_UTF32_BE, "utf-32-be"),
    (codecs.BOM_UTF8, "utf-8"),
    (codecs.BOM_UTF16_LE, "utf-16-le"),
    (codecs.BOM_UTF16_BE, "utf-16-be"),
)
_CONTROL = frozenset(range(0, 32)) - {9, 10, 11, 12, 13}


def _encoding(raw: bytes) -> tuple[str | None, int]:
    """(encoding, BOM length) from a byte-order mark or the NUL pattern of UTF-16 text."""
    for bom, name in _BOMS:
        if raw.startswith(bom):
            return name, len(bom)
    head = raw[:_HEAD_BYTES]
    if len(head) >= 4 and 0 in head:
        even, odd = head[0::2], head[1::2]
        if odd.count(0) >= 0.4 * len(odd) and even.count(0) <= 0.02 * len(even):
            return "utf-16-le", 0
        if even.count(0) >= 0.4 * len(even) and odd.count(0) <= 0.02 * len(odd):
            return "utf-16-be", 0
    return None, 0


def decode(raw: bytes) -> str | None:
    """The text of the file (UTF-8, UTF-16/32 with or without a BOM, else Latin-1), or None
    when it is binary (NUL or other control characters in it)."""
    name, skip = _encoding(raw)
    if name is not None:
        text = raw[skip:].decode(name, errors="replace")
    else:
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            text = raw.decode("latin-1")
    head = text[:_HEAD_BYTES]
    controls = sum(1 for c in head if ord(c) in _CONTROL)
    if "\x00" in head or controls > 0.01 * max(len(head), 1):
        return None
    return text


_SUPPORTED = "a text table (csv, OpenRadioss th_to_csv, Abaqus .rpt, HyperGraph), an LS-DYNA rcforc or binout"


def detect(src: str, raw: bytes) -> str:
    name = os.path.basename(src).lower()
    if looks_like_lsda(raw):
        return "binout"
    if openradioss.looks_like_t01(raw):
        raise ConfigError(f"{src}: {openradioss.T01_NOTE}")
    text = decode(raw)
    if text is None:
        if name.startswith("binout"):
            return "binout"
        raise ConfigError(
            f"{src}: a binary file without the signature of a format dsm-jax reads (expected {_SUPPORTED})"
        )
    lines = text.splitlines()
    head = lines[:400]
    if any(rcforc.DETECT.match(line[:200]) for line in head):
        return "rcforc"
    other = rcforc.other_dyna_file(lines, name)
    if other is not None:
        raise rcforc.refuse_other(src, other)
    if name.startswith("rcforc") and any(
        line.strip()[:20].upper().startswith("{BEGIN LEGEND") for line in head
    ):
        return "rcforc"
    first = next((line.strip() for line in head if line.strip()), "")
    if first.lower() == "curveplot":
        raise ConfigError(
            f"{src}: an LS-PrePost curve file ('Curveplot' on line 1), not a format dsm-jax reads: save the "
            "curve from LS-PrePost as CSV (time, force columns) and read that"
        )
    if any(XYDATA.match(line) for line in lines):
        return "hypergraph"
    suffix = os.path.splitext(name)[1]
    if suffix == ".col":
        return "hypergraph"
    if suffix == ".rpt":
        return "abaqus"
    body = [(i, line) for i, line in enumerate(head, 1) if line.strip() and not line.lstrip().startswith("#")]
    first_data = next((k for k, (_, line) in enumerate(body) if looks_numeric(line)), None)
    pre = body[:first_data] if first_data is not None else body[:1]
    if pre:
        header_no, header = pre[-1]
        cells = split(header, ",", at(src, header_no))
        names = [c for c in cells[1:] if len(c) <= MAX_NAME]
        if cells[0].lower() == "time" and any(
            openradioss.NAME.fullmatch(c) and c[:1].isupper() for c in names
        ):
            return "radioss"  # th_to_csv: "time","<GROUP> <id> <name> <VAR>",...
        if (
            header.lstrip().startswith('"time",')
            and names
            and sum(c == c.upper() for c in names) >= 0.8 * len(names)
        ):
            return "radioss"  # th_to_csv of global variables: "time","INTERNAL ENERGY",...
        if not re.search(r"[,;\t]", header) and header.split()[0] == "X":
            return "abaqus"
        if any(re.search(r"\bxy\s+data\b|\babaqus\b", line[:1000], re.IGNORECASE) for _, line in pre[:-1]):
            return "abaqus"
    if any(re.search(r"(?<![\w])NoValue(?![\w])", line) for line in head):
        return "abaqus"
    return "csv"


def detect_format(path) -> str:
    """The format [`read_curve`][] would read `path` as: one of `FORMATS`.

    **Raises:** `ConfigError` for a file that cannot be read, or one recognised as a format
    dsm-jax does not read (an LS-DYNA nodout or glstat, an OpenRadioss T01 binary, ...),
    naming what it is.
    """
    src, raw = load(path)
    return detect(src, raw)


def _resolve_units(src, reader, series: Series, time_unit, force_unit, system):
    """(time unit, force unit, where each came from) for the picked series."""
    if system is not None:
        if time_unit is not None or force_unit is not None:
            raise ConfigError(f"{src}: give either unit_system= or time_unit=/force_unit=, not both")
        time_unit, force_unit = unit_system(system)
        given = f"unit_system={short(system)}"
    else:
        given = None
    chosen, origin = {}, {}
    for kind, argument in (("time", time_unit), ("force", force_unit)):
        found = getattr(series, f"{kind}_unit")
        where = getattr(series, f"{kind}_where")
        label = given or f"{kind}_unit={short(argument)}"
        if argument is not None:
            factor = unit_factor(argument, kind, f"{src}: {label}")
            if found is not None and not math.isclose(factor, unit_factor(found, kind, where), rel_tol=1e-12):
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
        if reader.no_units and series.time_unit is None and series.force_unit is None:
            raise ConfigError(
                f"{src}: {reader.no_units}: give unit_system= (e.g. 'mm-ms-kg-kN', 'mm-s-t-N', 'm-s-kg-N', "
                "'mm-ms-g-N') or both time_unit= and force_unit="
            )
        parts = []
        for kind in missing:
            column = series.meta.get(f"{kind}_column", series.meta.get("column", series.meta.get("curve")))
            parts.append(f"{kind} ({short(column)})" if column is not None else kind)
        raise ConfigError(
            f"{src}: no unit for {' and '.join(parts)} in the file and none given: pass "
            + " and ".join(f"{k}_unit=" + ("'ms'" if k == "time" else "'kN'") for k in missing)
            + " (or unit_system=, e.g. 'mm-ms-kg-kN')"
        )
    return chosen["time"], chosen["force"], origin


def _clean(src: str, s: Series, drop_invalid: bool):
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
                    f"{at(src, int(rows[k]), word)}: the {which} value is NaN or missing (or infinite); "
                    "fix the file or pass drop_invalid=True to drop such rows"
                )
            keep[k] = False
            n_value += 1
        elif t[k] <= last:
            if not drop_invalid:
                how = "repeats" if t[k] == last else "is smaller than"
                raise ConfigError(
                    f"{at(src, int(rows[k]), word)}: the time {t[k]:.9g} {how} the time {last:.9g} of "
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
      `"binout"` (`dsm_jax._curves.readers.formats()`); detected from the content when None.
    - `time_unit`, `force_unit`: units of the file's values (`"ms"`, `"kN"`, ...); they fill
      in or override units in the header.
    - `unit_system`: a consistent FE unit system length-time-mass-force (`"mm-ms-kg-kN"`,
      `"mm-s-t-N"`, `"m-s-kg-N"`, `"mm-ms-g-N"`, ...), giving both units.
    - `drop_invalid`: drop rows with NaN/missing values or a repeated/decreasing time (with
      a CurveWarning) instead of raising.
    - `**select`: what to read (`dsm_jax._curves.readers.reader_keys()` lists them per format): `time_column`,
      `force_column` (tables), `column` (Radioss), `curve` (HyperGraph blocks), `interface`,
      `side`, `component` (rcforc, binout), `branch` (binout: `"rcforc"`, `"rwforc"`,
      `"secforc"`).

    **Returns:** a [`ReferenceCurve`][]; `meta` holds `source`, `format`, `time_unit`,
    `force_unit` (of the file), `units_from`, the selection (column, interface, side,
    component, curve, branch), `sign`, `sign_convention`, `dropped_rows` and `filter: "none"`.

    **Raises:** `ConfigError` naming the file, the line and what was expected, for any
    input the readers cannot use (and for files recognised as formats they do not read).
    """
    src, raw = load(path)
    if format is None:
        fmt = detect(src, raw)
    else:
        fmt = format.strip().lower() if isinstance(format, str) else None
        if fmt not in READERS:
            raise ConfigError(f"format = {short(format)}: expected one of {', '.join(FORMATS)}")
    reader = READERS[fmt]
    unknown = sorted(set(select) - set(reader.keys))
    if unknown:
        raise ConfigError(
            f"{src}: unknown selection key(s) {short(unknown)} for the {fmt} format; valid: {', '.join(reader.keys)}"
        )
    if not isinstance(drop_invalid, bool):
        raise ConfigError(f"drop_invalid = {short(drop_invalid)}: expected True or False")
    if reader.binary:
        data = raw
    else:
        text = decode(raw)
        if text is None:
            raise ConfigError(f"{src}: a binary file, expected a {fmt} text file ({reader.description})")
        data = text.splitlines()
        if not any(line.strip() for line in data):
            raise ConfigError(f"{src}: the file is empty")
    series = reader.read(src, data, select)
    # Units before cleaning, so that a unit problem is reported before row problems.
    t_unit, f_unit, origin = _resolve_units(src, reader, series, time_unit, force_unit, unit_system)
    series, dropped = _clean(src, series, drop_invalid)
    if len(series.t) < 2:
        raise ConfigError(f"{src}: fewer than 2 valid rows")
    label = series.meta.get("column", series.meta.get("force_column", series.meta.get("curve", "force")))
    if series.check_impulse:
        steps = np.diff(series.f)
        if np.any(series.f != 0) and (np.all(steps >= 0) or np.all(steps <= 0)):
            warnings.warn(
                f"{src}: the column {short(label)} is monotonic over the whole record (from {series.f[0]:.4g} to "
                f"{series.f[-1]:.4g}): it may be an impulse (cumulative) rather than a force; differentiate "
                "it over time or pick the force variable",
                CurveWarning,
                stacklevel=2,
            )
    if series.all_zero:
        warnings.warn(
            f"{src}: interface {series.meta.get('interface')} has zero force at every output time; "
            f"{series.zero_note}",
            CurveWarning,
            stacklevel=2,
        )
    t_factor = unit_factor(t_unit, "time", src)
    f_factor = unit_factor(f_unit, "force", src)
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
    with np.errstate(over="ignore", invalid="ignore"):
        t, force = series.t * t_factor, series.f * f_factor
    return ReferenceCurve(t=t, force=force, meta=meta)
