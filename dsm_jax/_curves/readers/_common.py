"""What every reader shares: error locations, bounded messages, numbers, units, the series.

Every helper here runs in time linear in its input (no backtracking regular expressions
over unbounded text) and raises only `ConfigError`, so that no file, however malformed,
can crash or hang a reader.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from collections.abc import Callable

import numpy as np

from ..._errors import ConfigError

#: Longest header cell (column name, units-row cell) accepted [characters]. A longer cell
#: is no column name; refusing it bounds the work of the unit parsing that follows.
MAX_NAME = 1000

#: Longest unit text handed to pint [characters]; longer text is not a unit.
MAX_UNIT = 64

#: Longest excerpt of the file quoted in a message [characters].
MAX_QUOTE = 120

_SYSTEM_ALIASES = {"si": "m-s-kg-N"}
_SI = {"time": "s", "force": "N", "length": "m", "mass": "kg"}
_UNIT_FALLBACK = {"kn": "kN", "n": "N", "sec": "s", "msec": "ms", "usec": "us", "secs": "s"}
_UNIT_EXAMPLES = {"time": "s, ms, us", "force": "N, kN, MN", "length": "m, mm", "mass": "kg, g, t"}

MISSING = ("", "novalue")
_FORTRAN_EXP = re.compile(r"([-+]?(?:\d+\.\d*|\.\d+))([-+]\d{3})")  # 1.23456-100
_OPENING, _CLOSING = "[({", "])}"


def at(src: str, line: int | None, word: str = "line") -> str:
    """`file, line n` (or just the file)."""
    return f"{src}" if line is None else f"{src}, {word} {line}"


def short(value, limit: int = MAX_QUOTE) -> str:
    """`repr(value)`, cut to about `limit` characters (messages stay readable on any input)."""
    text = repr(value)
    if len(text) <= limit:
        return text
    return f"{text[: limit - 20]}...{text[-12:]} ({len(text):,} characters)"


def check_name_length(src: str, line: int | None, cell: str, what: str = "header cell") -> None:
    if len(cell) > MAX_NAME:
        raise ConfigError(
            f"{at(src, line)}: a {what} of {len(cell):,} characters ({short(cell, 60)}): expected a column "
            f"name of at most {MAX_NAME} characters"
        )


# --- numbers -------------------------------------------------------------------------------


def number(text: str, where: str, what: str) -> float:
    """A float from a number field; NaN for a missing cell (empty, NoValue, Fortran ****)."""
    try:
        return float(text)
    except ValueError:
        pass
    s = text.strip().strip('"').strip()
    if s.lower() in MISSING or (s and set(s) == {"*"}):
        return math.nan
    try:
        return float(s)
    except ValueError:
        pass
    t = s.replace("D", "E").replace("d", "e")
    m = _FORTRAN_EXP.fullmatch(t)
    if m:
        t = f"{m.group(1)}e{m.group(2)}"
    try:
        return float(t)
    except ValueError:
        raise ConfigError(f"{where}: {what}: {short(text.strip())} is not a number") from None


def is_number(text: str) -> bool:
    try:
        number(text, "", "")
    except ConfigError:
        return False
    return True


_TOKEN_SPLIT = re.compile(r"[\s,;]+")


def looks_numeric(line: str) -> bool:
    """Whether a line is a row of numbers (missing cells allowed, at least one number)."""
    seen_number = False
    for tok in _TOKEN_SPLIT.split(line.strip()):
        if not tok:
            continue
        tok = tok.strip('"')
        if tok.lower() in MISSING or (tok and set(tok) == {"*"}):
            continue
        if not is_number(tok):
            return False
        seen_number = True
    return seen_number


# --- units ---------------------------------------------------------------------------------


@functools.lru_cache(maxsize=4096)
def _factor(unit: str, kind: str) -> tuple[float | None, str]:
    """(factor to SI, '') or (None, why not) for a unit text; cached (headers repeat units)."""
    import pint

    from ..._io.units import registry

    examples = _UNIT_EXAMPLES[kind]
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
    if quantity is None:
        return None, f"is not a unit pint knows (expected a {kind} unit: {examples})"
    try:
        value = float(quantity.to(_SI[kind]).magnitude)
    except pint.errors.DimensionalityError:
        return None, f"is not a {kind} unit (expected one of {examples}, or another {kind} unit)"
    except Exception:  # noqa: BLE001 - pint on odd units (offsets, overflow)
        return None, f"cannot be converted to {_SI[kind]}"
    if not (math.isfinite(value) and value > 0.0):
        return None, f"is not a usable {kind} unit (factor {value!r} to {_SI[kind]})"
    return value, ""


def unit_factor(text: str, kind: str, where: str) -> float:
    """Factor from `text` (a unit) to SI for `kind` ("time", "force", ...), or a ConfigError."""
    if not isinstance(text, str) or len(text.strip()) > MAX_UNIT:
        raise ConfigError(
            f"{where}: {short(text)} is not a unit (expected a {kind} unit: {_UNIT_EXAMPLES[kind]})"
        )
    value, why = _factor(text.strip(), kind)
    if value is None:
        raise ConfigError(f"{where}: {text!r} {why}")
    return value


def valid_unit(text: str, kind: str) -> bool:
    try:
        unit_factor(text, kind, "")
    except ConfigError:
        return False
    return True


@functools.lru_cache(maxsize=4096)
def is_pint_unit(text: str) -> bool:
    from ..._io.units import registry

    if len(text) > MAX_UNIT:
        return False
    try:
        registry().Unit(text)
    except Exception:  # pint raises several kinds on unparsable text
        return False
    return True


def unit_system(name: str) -> tuple[str, str]:
    """(time unit, force unit) of a named consistent unit system length-time-mass-force."""
    where = f"unit_system = {short(name)}"
    if not isinstance(name, str):
        raise ConfigError(f"{where}: expected a string such as 'mm-ms-kg-kN'")
    text = _SYSTEM_ALIASES.get(name.strip().lower(), name.strip())
    parts = [p for p in re.split(r"[-/,\s]+", text) if p]
    if len(parts) != 4:
        raise ConfigError(
            f"{where}: expected length-time-mass-force, e.g. 'mm-ms-kg-kN', 'mm-s-t-N', 'm-s-kg-N', "
            "'mm-ms-g-N'"
        )
    length, time, mass, force = parts
    factors = {}
    for kind, unit in (("length", length), ("time", time), ("mass", mass), ("force", force)):
        factors[kind] = unit_factor(unit, kind, f"{where} ({kind})")
    derived = factors["mass"] * factors["length"] / factors["time"] ** 2
    if not math.isclose(derived, factors["force"], rel_tol=1e-9):
        raise ConfigError(
            f"{where}: not a consistent unit system: 1 {mass}*{length}/{time}^2 = "
            f"{derived / factors['force']:.6g} {force}, not 1 {force} (e.g. 'mm-ms-kg-kN' or 'mm-s-t-N')"
        )
    return time, force


def _bracketed(text: str) -> tuple[str, str] | None:
    """(base, inner) of `base [inner]` / `base (inner)` / `base {inner}` with no bracket inside."""
    if not text or text[-1] not in _CLOSING:
        return None
    inner_end = len(text) - 1
    start = max(text.rfind(c, 0, inner_end) for c in _OPENING)
    if start < 0:
        return None
    inner = text[start + 1 : inner_end]
    if any(c in inner for c in _OPENING + _CLOSING):
        return None
    return text[:start].strip(), inner.strip()


def split_unit(name: str, kind: str) -> tuple[str, str | None, bool]:
    """Split a column name into (base name, unit or None, unit was bracketed).

    Spellings: `time [ms]`, `time (ms)`, `time {ms}`, `t/ms`, `load in kN`, `force_kN`.
    Linear in the length of the name; names over `MAX_NAME` characters carry no unit.
    """
    name = name.strip()
    if len(name) > MAX_NAME:
        return name, None, False
    found = _bracketed(name)
    if found and found[1]:
        return found[0], found[1], True
    candidates = []
    if name.count("/") == 1:  # t/ms, t / ms
        base, unit = name.split("/")
        base, unit = base.rstrip(), unit.lstrip()
        if base and unit and not any(c.isspace() for c in unit):
            candidates.append((base, unit))
    words = name.rsplit(None, 2)
    if len(words) == 3 and words[1].lower() == "in":  # load in kN
        candidates.append((words[0], words[2]))
    base, sep, unit = name.rpartition("_")  # force_kN
    if sep and base and not base[-1].isspace() and base[-1] != "_" and unit:
        if all(c.isalpha() and (c.isascii() or c in "µμ") for c in unit):
            candidates.append((base, unit))
    for base, unit in candidates:
        if valid_unit(unit, kind):
            return base.strip(), unit, False
    return name, None, False


def unit_cell(cell: str) -> str | None:
    """The unit in a units-row cell (`[ms]`, `(kN)`, `ms`), '' for an empty one, None if not a unit."""
    text = cell.strip()
    bracketed = len(text) >= 2 and text[0] in _OPENING and text[-1] in _CLOSING
    if bracketed:
        inner = text[1:-1]
        if any(c in _CLOSING for c in inner):
            return None
        text = inner.strip()
    if text in ("", "-"):
        return ""
    if bracketed:  # any unit (a displacement column may say [mm])
        return text if is_pint_unit(text) else None
    if valid_unit(text, "time") or valid_unit(text, "force"):
        return text
    return None


def base_name(name: str) -> str:
    """A column name without its unit, lower case."""
    for kind in ("time", "force"):
        base, unit, _ = split_unit(name, kind)
        if unit is not None:
            return base.lower()
    return name.strip().lower()


def strip_sign(spec):
    if isinstance(spec, str) and spec.strip().startswith("-"):
        return spec.strip()[1:].strip(), -1
    if isinstance(spec, str) and spec.strip().startswith("+"):
        return spec.strip()[1:].strip(), 1
    return spec, 1


def sign_text(sign: int) -> str:
    return "as written in the file" + (", multiplied by -1" if sign < 0 else "")


# --- the picked series, shared by the readers -----------------------------------------------


@dataclasses.dataclass
class Series:
    """What a reader returns: the raw time and force columns, their line numbers and meta."""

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
    zero_note: str = ""  # what the all-zero warning adds


@dataclasses.dataclass(frozen=True)
class Reader:
    """One curve format.

    - `name`: the `format=` value.
    - `keys`: the selection keys `read_curve(..., **select)` accepts for it.
    - `read`: `read(src, data, select) -> Series`, `data` the file's lines (text formats) or
      bytes (`binary=True`).
    - `no_units`: why the file carries no units (None when a header may give them).
    - `description`: one line for messages and docs.
    """

    name: str
    keys: tuple[str, ...]
    read: Callable
    description: str
    no_units: str | None = None
    binary: bool = False
