"""LS-DYNA `rcforc` (ASCII contact resultant forces) and the other LS-DYNA ASCII files.

One line per interface, side and output time (`slave`/`master` in older writers,
`SURFA`/`SURFB` in newer ones; extra `key value` fields such as moments are ignored). The
other ASCII database files (`nodout`, `glstat`, `secforc`, ...) are recognised by their
headings ([`other_dyna_file`][]) and refused by name: they hold no contact forces.
"""

from __future__ import annotations

import re

import numpy as np

from ..._errors import ConfigError
from ._common import Reader, Series, at, is_number, number, short

SIDES = {"slave": "SURFA", "surfa": "SURFA", "master": "SURFB", "surfb": "SURFB"}
_RC_LINE = re.compile(r"\s*(slave|master|surfa|surfb)\b", re.IGNORECASE)
DETECT = re.compile(r"\s*(slave|master|surfa|surfb)\s+\d+\s+time\b", re.IGNORECASE)
_SINGLE_SURFACE_LINE = re.compile(r"\s*interface number,\s*\d+\s*,\s*is single surface", re.IGNORECASE)
_GLUED = re.compile(r"([A-Za-z]+)([-+]?(?:\d|\.\d).*)")
_FIELD = re.compile(r"[A-Za-z_]+")
_LEGEND_ENTRY = re.compile(r"\s*(\d+)")
SINGLE_SURFACE_NOTE = (
    "single-surface contacts (e.g. *CONTACT_AUTOMATIC_SINGLE_SURFACE) write no forces to rcforc; "
    "define a force transducer (*CONTACT_FORCE_TRANSDUCER_PENALTY) on the surfaces of interest "
    "and read its interface"
)

#: Headings of the other LS-DYNA ASCII database files: (pattern, name, what it holds).
_OTHER_DYNA = (
    (
        r"n\s?o\s?d\s?a\s?l\s+p\s?r\s?i\s?n\s?t\s+o\s?u\s?t",
        "nodout",
        "nodal displacements, velocities and accelerations",
    ),
    (r"n\s?o\s?d\s?a\s?l\s+f\s?o\s?r\s?c\s?e\s+g\s?r\s?o\s?u\s?p", "nodfor", "nodal force groups"),
    (r"^\s*time\.{5,}\s", "glstat", "global energies and the time step"),
    (r"dt of cycle\s+\d+\s+is controlled by", "glstat", "global energies and the time step"),
    (r"m\s?a\s?t\s?e\s?r\s?i\s?a\s?l\s+s\s?u\s?m\s?m\s?a\s?r\s?y", "matsum", "part energies and momenta"),
    (r"r\s?i\s?g\s?i\s?d\s+w\s?a\s?l\s?l", "rwforc", "rigid wall forces"),
    (
        r"^\s*line#\d+\s+section\s*#|s\s?e\s?c\s?t\s?i\s?o\s?n\s+f\s?o\s?r\s?c\s?e",
        "secforc",
        "section forces",
    ),
    (r"e\s?l\s?e\s?m\s?e\s?n\s?t\s+s\s?t\s?r\s?e\s?s\s?s", "elout", "element stresses"),
    (
        r"s\s?l\s?i\s?d\s?i\s?n\s?g\s+i\s?n\s?t\s?e\s?r\s?f\s?a\s?c\s?e\s+e\s?n\s?e\s?r\s?g",
        "sleout",
        "contact energies",
    ),
    (r"j\s?o\s?i\s?n\s?t\s+f\s?o\s?r\s?c\s?e", "jntforc", "joint forces"),
    (r"s\s?p\s?c\s+f\s?o\s?r\s?c\s?e|single point constraint", "spcforc", "single-point constraint forces"),
    (r"d\s?i\s?s\s?c\s?r\s?e\s?t\s?e\s+e\s?l\s?e\s?m\s?e\s?n\s?t", "deforc", "discrete element forces"),
    (r"r\s?i\s?g\s?i\s?d\s+b\s?o\s?d\s?y\s+m\s?o\s?t\s?i\s?o\s?n", "rbdout", "rigid body motion"),
    (
        r"b\s?o\s?u\s?n\s?d\s?a\s?r\s?y\s+c\s?o\s?n\s?d\s?i\s?t\s?i\s?o\s?n",
        "bndout",
        "boundary condition forces",
    ),
)
_OTHER_DYNA_RE = tuple((re.compile(p, re.IGNORECASE), n, d) for p, n, d in _OTHER_DYNA)
_DYNA_BANNER = re.compile(r"ls-dyna\b.*\bdate\b", re.IGNORECASE)


def other_dyna_file(lines: list[str], filename: str = "") -> tuple[str, str] | None:
    """(name, contents) when a text file is an LS-DYNA ASCII file other than rcforc: its
    banner (`ls-dyna ... date ...` in the first lines) or its file name, and its headings."""
    head = [line[:200] for line in lines[:200]]
    if any(DETECT.match(line) or _SINGLE_SURFACE_LINE.match(line) for line in head):
        return None
    banner = any(_DYNA_BANNER.search(line) for line in head[:6])
    if not banner and filename.lower() not in {n for _, n, _ in _OTHER_DYNA}:
        return None
    for pattern, name, what in _OTHER_DYNA_RE:
        if any(pattern.search(line) for line in head):
            return name, what
    if banner:
        return "ASCII output", "no contact force lines"
    return None


def refuse_other(src: str, found: tuple[str, str]) -> ConfigError:
    name, what = found
    return ConfigError(
        f"{src}: an LS-DYNA {name} file ({what}), not rcforc: it holds no contact forces. Write the contact "
        "forces with *DATABASE_RCFORC (and a *CONTACT_FORCE_TRANSDUCER_PENALTY for single-surface "
        "contacts) and read the rcforc file"
    )


def component(src: str, spec, allowed=("resultant", "x", "y", "z")) -> tuple[str, int]:
    text = "resultant" if spec is None else spec
    name, sign = None, 1
    if isinstance(text, str):
        t = "".join(text.split()).lower()
        if t[:1] in "+-" and t:
            sign, t = (-1 if t[0] == "-" else 1), t[1:]
        t = "resultant" if t == "magnitude" else t
        name = t if t in allowed else None
    if name is None:
        listed = ", ".join(f"'{a}'" for a in allowed)
        raise ConfigError(
            f"{src}: component = {short(spec)}: expected one of {listed}, optionally signed ('-z')"
        )
    return name, sign


def side_of(src: str, spec) -> str:
    if spec is None:
        return "SURFA"
    side = SIDES.get(str(spec).strip().lower()) if isinstance(spec, str) else None
    if side is None:
        raise ConfigError(
            f"{src}: side = {short(spec)}: expected 'SURFA' (= 'slave') or 'SURFB' (= 'master')"
        )
    return side


def pick_interface(src: str, spec, available: list[int], titles: dict[int, str], what="contact force") -> int:
    if spec is None:
        if not available:
            raise ConfigError(f"{src}: no {what} lines in the file; {SINGLE_SURFACE_NOTE}")
        return available[0]
    number_ = None
    if isinstance(spec, int) and not isinstance(spec, bool):
        number_ = spec
    elif (
        isinstance(spec, str) and spec.strip().isascii() and spec.strip().isdigit() and len(spec.strip()) < 20
    ):
        number_ = int(spec)
    elif isinstance(spec, str):
        hits = [k for k, title in titles.items() if title.strip().lower() == spec.strip().lower()]
        number_ = hits[0] if len(hits) == 1 else None
    if number_ is None or number_ not in available:
        listed = ", ".join(
            f"{k}" + (f" ({short(titles[k], 60)})" if titles.get(k) else "") for k in available[:50]
        )
        legend_only = number_ is not None and number_ in titles
        raise ConfigError(
            f"{src}: interface = {short(spec)}: no {what} data for it"
            + (" (listed in the legend, but no force lines)" if legend_only else "")
            + f"; interfaces with data: {listed or 'none'}. Note: {SINGLE_SURFACE_NOTE}"
        )
    return number_


def combine(parts: dict, name: str, sign: int) -> np.ndarray:
    if name == "resultant":
        value = np.sqrt(parts["x"] ** 2 + parts["y"] ** 2 + parts["z"] ** 2)
    else:
        value = parts[name]
    return sign * value


def rcforc_meta(interface, title, side, label, name, sign):
    flip = ", multiplied by -1" if sign < 0 else ""
    named = side if label.upper() == side else f"{side} ({label})"
    if name == "resultant":
        text = f"magnitude sqrt(x^2 + y^2 + z^2) of the {named} force{flip}"
    else:
        text = f"global {name} component of the {named} force as written by LS-DYNA{flip}"
    meta = {"interface": interface, "side": side, "side_label": label, "component": name, "sign": sign}
    if title:
        meta["interface_title"] = title
    meta["sign_convention"] = text
    return meta


def _force_line(raw: str):
    """(word, rest) when the line is a force line `slave 1 time ...`, else None."""
    m = _RC_LINE.match(raw)
    if m is None:
        return None
    rest = raw[m.end() :]
    if rest[:1].isalnum() or rest[:1] == "_":  # the word continues: not a side keyword
        return None
    stripped = rest.strip()
    if not stripped or stripped.split(None, 1)[0][:1].isdigit() or " time" in f" {stripped.lower()}":
        return m.group(1), rest
    return None  # a title or heading starting with the word, not a force line


def read(src, lines, select):
    titles: dict[int, str] = {}
    order: list[int] = []
    series: dict[tuple[int, str], list] = {}
    labels: dict[str, str] = {}
    legend_open = None
    for i, raw in enumerate(lines, 1):
        s = raw.strip()
        if not s:
            continue
        upper = s[:20].upper()
        if upper.startswith("{BEGIN LEGEND"):
            if legend_open is not None:
                raise ConfigError(
                    f"{at(src, i)}: a second {{BEGIN LEGEND}} inside the legend opened at line {legend_open}"
                )
            legend_open = i
            continue
        if upper.startswith("{END LEGEND"):
            if legend_open is None:
                raise ConfigError(f"{at(src, i)}: {{END LEGEND}} without a {{BEGIN LEGEND}} before it")
            legend_open = None
            continue
        found = _force_line(raw)
        if legend_open is not None:
            if found:
                raise ConfigError(
                    f"{at(src, legend_open)}: the legend opened here by {{BEGIN LEGEND}} has no "
                    f"{{END LEGEND}} before the contact force data at line {i}"
                )
            lm = _LEGEND_ENTRY.match(raw)
            if lm and len(lm.group(1)) < 20:
                titles[int(lm.group(1))] = raw[lm.end() :].strip()
            continue
        if found is None:
            continue  # titles, version line, headings, single-surface notes
        word, rest = found
        side = SIDES[word.lower()]
        labels.setdefault(side, word)
        where = at(src, i)
        tokens: list[str] = []
        for tok in rest.split():
            g = _GLUED.fullmatch(tok)
            if g and not is_number(tok):
                tokens += [g.group(1), g.group(2)]
            else:
                tokens.append(tok)
        if not tokens:
            raise ConfigError(f"{where}: truncated line: no interface number after {word!r}")
        if not (tokens[0].isascii() and tokens[0].isdigit()) or len(tokens[0]) > 18:
            raise ConfigError(
                f"{where}: expected the interface number after {word!r}, found {short(tokens[0])}"
            )
        entity = int(tokens[0])
        pairs = tokens[1:]
        if len(pairs) % 2:
            raise ConfigError(
                f"{where}: truncated line: the field {short(pairs[-1])} has no value "
                "(expected 'time t x fx y fy z fz ...')"
            )
        fields = {}
        for key, value in zip(pairs[0::2], pairs[1::2], strict=True):
            if not _FIELD.fullmatch(key):
                raise ConfigError(f"{where}: expected a field name (time, x, y, z, ...), found {short(key)}")
            fields[key.lower()] = value
        missing = [k for k in ("time", "x", "y", "z") if k not in fields]
        if missing:
            raise ConfigError(
                f"{where}: truncated line: no {', '.join(missing)} field(s) "
                "(expected 'time t x fx y fy z fz ...')"
            )
        values = [number(fields[k], where, f"field {k!r}") for k in ("time", "x", "y", "z")]
        if entity not in order:
            order.append(entity)
        series.setdefault((entity, side), []).append((i, *values))
    if legend_open is not None:
        raise ConfigError(
            f"{at(src, legend_open)}: {{BEGIN LEGEND}} is never closed by {{END LEGEND}} "
            f"(end of file at line {len(lines)})"
        )
    if not order:
        other = other_dyna_file(lines, src.replace("\\", "/").rsplit("/", 1)[-1])
        if other is not None:
            raise refuse_other(src, other)
    interface = pick_interface(src, select.get("interface"), order, titles)
    side = side_of(src, select.get("side"))
    name, sign = component(src, select.get("component"))
    rows = series.get((interface, side))
    if not rows:
        raise ConfigError(
            f"{src}: interface {interface} has no {side} lines "
            f"(only {sorted({s for e, s in series if e == interface})})"
        )
    data = np.array([r[1:] for r in rows], dtype=np.float64)
    parts = {"x": data[:, 1], "y": data[:, 2], "z": data[:, 3]}
    label = labels.get(side, side)
    return Series(
        t=data[:, 0],
        f=combine(parts, name, sign),
        rows=np.array([r[0] for r in rows], dtype=np.int64),
        meta=rcforc_meta(interface, titles.get(interface), side, label, name, sign),
        all_zero=not np.any(np.nan_to_num(data[:, 1:4])),
        zero_note=SINGLE_SURFACE_NOTE,
    )


READER = Reader(
    name="rcforc",
    keys=("interface", "side", "component"),
    read=read,
    description="LS-DYNA rcforc (ASCII contact resultant forces)",
    no_units="LS-DYNA rcforc files carry no units (values are in the model's unit system)",
)
