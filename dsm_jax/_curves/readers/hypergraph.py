"""Altair HyperGraph: `.col` column files and `XYDATA, <name>` ... `ENDATA` blocks."""

from __future__ import annotations

import re

import numpy as np

from ..._errors import ConfigError
from ._common import Reader, Series, at, number, short, sign_text, split_unit, strip_sign, unit_factor
from ._table import parse_table, table_series

XYDATA = re.compile(r"^[ \t]*XYDATA\b", re.IGNORECASE | re.MULTILINE)
_BLOCK = re.compile(r"XYDATA\b[\s,]*", re.IGNORECASE)
_END = re.compile(r"ENDATA\b", re.IGNORECASE)


def read(src, lines, select):
    if any(XYDATA.match(line) for line in lines):
        if select.get("time_column") is not None or select.get("force_column") is not None:
            raise ConfigError(
                f"{src}: XYDATA blocks hold one x-y curve each: pick it with curve=, not columns"
            )
        return _read_xydata(src, lines, select.get("curve"))
    if select.get("curve") is not None:
        raise ConfigError(f"{src}: curve= picks an XYDATA block, but the file has none (use force_column=)")
    return table_series(src, parse_table(src, lines), select)


def _read_xydata(src: str, lines: list[str], spec) -> Series:
    blocks: list[dict] = []
    current = None
    for i, raw in enumerate(lines, 1):
        s = raw.strip()
        if not s or s.startswith(("$", "#")):
            continue
        m = _BLOCK.match(s)
        if m:
            if current is not None:
                raise ConfigError(
                    f"{at(src, i)}: XYDATA starts before the block opened at line {current['line']} "
                    "ended (ENDATA missing)"
                )
            name = s[m.end() :].strip()
            current = {"name": name or f"curve {len(blocks) + 1}", "line": i, "rows": []}
            continue
        if _END.match(s):
            if current is None:
                raise ConfigError(f"{at(src, i)}: ENDATA without an XYDATA line before it")
            blocks.append(current)
            current = None
            continue
        if current is None:
            continue  # text outside the blocks (titles)
        cells = s.replace(",", " ").split()
        if len(cells) < 2:
            raise ConfigError(f"{at(src, i)}: truncated line: expected 'x, y', found {short(s)}")
        if len(cells) > 2:
            raise ConfigError(f"{at(src, i)}: expected 'x, y' (2 values), found {len(cells)}: {short(s)}")
        where = at(src, i)
        current["rows"].append((i, number(cells[0], where, "x"), number(cells[1], where, "y")))
    if current is not None:
        raise ConfigError(
            f"{at(src, current['line'])}: the XYDATA block {short(current['name'])} opened here has no ENDATA "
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
            raise ConfigError(
                f"{src}: curve = {spec}: no such block (the file has {len(blocks)}: {short(names, 400)})"
            )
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
            unsigned, sign = strip_sign(spec)
            hits = find(unsigned) if unsigned != spec else []
        if not hits:
            raise ConfigError(
                f"{src}: curve = {short(spec)}: no such XYDATA block; the file has {short(names, 400)}"
            )
        if len(hits) > 1:
            raise ConfigError(
                f"{src}: curve = {short(spec)} matches several blocks {short([b['name'] for b in hits], 400)}"
            )
        block = hits[0]
    else:
        raise ConfigError(f"{src}: curve = {short(spec)}: expected a block name or a 0-based index")
    if len(block["rows"]) == 0:
        raise ConfigError(
            f"{at(src, block['line'])}: the XYDATA block {short(block['name'])} has no data lines"
        )
    data = np.array([(r[1], r[2]) for r in block["rows"]], dtype=np.float64)
    series = Series(
        t=data[:, 0],
        f=sign * data[:, 1],
        rows=np.array([r[0] for r in block["rows"]], dtype=np.int64),
        meta={"curve": block["name"], "sign": sign, "sign_convention": sign_text(sign)},
    )
    _, unit, bracketed = split_unit(block["name"], "force")
    if unit is not None:
        where = f"{at(src, block['line'])}, curve {short(block['name'])}"
        if bracketed:
            unit_factor(unit, "force", where)
        series.force_unit, series.force_where = unit, where
    return series


READER = Reader(
    name="hypergraph",
    keys=("curve", "time_column", "force_column"),
    read=read,
    description="Altair HyperGraph .col columns or XYDATA ... ENDATA blocks",
    no_units="HyperGraph curves carry no units here",
)
