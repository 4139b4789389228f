"""Delimited tables (csv, OpenRadioss th_to_csv, Abaqus reports, HyperGraph .col columns)."""

from __future__ import annotations

import csv
import dataclasses
import re

import numpy as np

from ..._errors import ConfigError
from ._common import (
    MAX_NAME,
    Series,
    at,
    base_name,
    check_name_length,
    is_number,
    looks_numeric,
    number,
    short,
    sign_text,
    split_unit,
    strip_sign,
    unit_cell,
    unit_factor,
)


@dataclasses.dataclass
class Table:
    names: list[str] | None  # None: no header
    units: list[str] | None  # a units row under the header, per column
    header_line: int | None
    rows: list[tuple[int, list[str]]]
    delimiter: str | None  # None: whitespace
    decimal_comma: bool


_QUOTED_OR_WORD = re.compile(r'"([^"]*)"|(\S+)')


def split(line: str, delimiter: str | None, where: str = "a line") -> list[str]:
    """The cells of a line (quotes honoured), stripped."""
    if delimiter is None:
        if '"' not in line:
            return line.split()
        return [a if a else b for a, b in _QUOTED_OR_WORD.findall(line)]
    if '"' not in line:
        return [c.strip() for c in line.split(delimiter)]
    try:
        cells = next(csv.reader([line], delimiter=delimiter, skipinitialspace=True))
    except csv.Error as err:  # a quoted field over the csv module's field size limit
        raise ConfigError(
            f"{where}: a line of {len(line):,} characters that the csv module cannot split ({err}); "
            "expected delimited fields of a sane length"
        ) from None
    return [c.strip() for c in cells]


def split_row(line: str, delimiter: str | None, where: str) -> list[str]:
    """`split` for data rows: cells are not stripped (float() ignores surrounding blanks)."""
    if '"' in line:
        return split(line, delimiter, where)
    return line.split(delimiter)


def trim(cells: list[str], n: int) -> list[str]:
    """Drop empty cells beyond the n-th (a trailing delimiter)."""
    end = len(cells)
    while end > n and not cells[end - 1].strip():
        end -= 1
    return cells if end == len(cells) else cells[:end]


def mode(values: list[int]) -> tuple[int, int]:
    counts: dict[int, int] = {}
    for v in values:
        counts[v] = counts.get(v, 0) + 1
    best = max(sorted(counts), key=counts.__getitem__)  # ties: the smallest value
    return best, counts[best]


_DECIMAL_COMMA = re.compile(r"[-+]?\d*,\d+(?:[eE][-+]?\d+)?")


def sniff(src: str, sample: list[tuple[int, str]]) -> tuple[str | None, bool]:
    """(delimiter, decimal comma) from a few data lines: `;`, tab, `,`, then whitespace."""
    for delimiter in (";", "\t", ",", None):
        counts = [len(trim(split(line, delimiter, at(src, i)), 1)) for i, line in sample]
        count, times = mode(counts)
        if count >= 2 and times * 2 >= len(sample):
            decimal_comma = False
            if delimiter != ",":
                cells = [c for i, line in sample for c in split(line, delimiter, at(src, i))]
                decimal_comma = any(_DECIMAL_COMMA.fullmatch(c) for c in cells) and not any(
                    "." in c for c in cells
                )
            return delimiter, decimal_comma
    return None, False


_WIDE_GAP = re.compile(r"\s{2,}|\t")


def header_names(src: str, line_no: int, line: str, delimiter: str | None, ncols: int) -> list[str]:
    names = trim(split(line, delimiter, at(src, line_no)), ncols)
    if len(names) == ncols:
        return names
    if delimiter is None:
        wide = [c.strip().strip('"') for c in _WIDE_GAP.split(line.strip()) if c.strip()]
        if len(wide) == ncols:
            return wide
        merged: list[str] = []
        for tok in names:
            if merged and len(tok) >= 2 and tok[0] in "[({" and tok[-1] in "])}":
                merged[-1] = f"{merged[-1]} {tok}"
            else:
                merged.append(tok)
        if len(merged) == ncols:
            return merged
    raise ConfigError(
        f"{at(src, line_no)}: the header has {len(names)} column name(s) {short(names)} but the data rows "
        f"have {ncols} fields"
    )


def parse_table(src: str, lines: list[str], *, stop=None) -> Table:
    body = [
        (i, line) for i, line in enumerate(lines, 1) if line.strip() and not line.lstrip().startswith("#")
    ]
    first = next((k for k, (_, line) in enumerate(body) if looks_numeric(line)), None)
    if first is None:
        raise ConfigError(
            f"{src}: no rows of numbers found (expected a header line followed by numeric rows)"
        )
    pre, data = body[:first], body[first:]
    if stop is not None:
        end = next((k for k, (_, line) in enumerate(data) if stop(line)), len(data))
        data = data[:end]
    if len(data) < 2:
        raise ConfigError(
            f"{at(src, data[0][0])}: only one row of numbers in the file; a curve needs at least 2 output times"
        )
    delimiter, decimal_comma = sniff(src, data[:20])
    ncols = mode([len(trim(split(line, delimiter, at(src, i)), 1)) for i, line in data[:20]])[0]

    names = units = None
    header_line = None
    if pre:
        header_line, header = pre[-1]
        cells = trim(split(header, delimiter, at(src, header_line)), ncols)
        for cell in cells:
            check_name_length(src, header_line, cell)
        numeric = [c for c in cells if c.strip() and is_number(c)]
        if len(pre) >= 2 and len(cells) == ncols and 2 * len(numeric) >= ncols:
            text = [c for c in cells if not is_number(c)]
            raise ConfigError(
                f"{at(src, header_line)}: {short(text[0])} is not a number (a row of data with text in it)"
            )
        unit_cells = [unit_cell(c) for c in cells] if len(cells) == ncols else []
        if len(pre) >= 2 and len(cells) == ncols and all(u is not None for u in unit_cells):
            units = unit_cells
            header_line, header = pre[-2]
        names = header_names(src, header_line, header, delimiter, ncols)
        for name in names:
            check_name_length(src, header_line, name, "column name")

    rows = []
    for line_no, line in data:
        cells = trim(split_row(line, delimiter, at(src, line_no)), ncols)
        if len(cells) < ncols:
            raise ConfigError(
                f"{at(src, line_no)}: truncated line: {len(cells)} field(s), expected {ncols}"
                + (f" ({short(', '.join(names))})" if names else "")
                + "; complete or delete the line"
            )
        if len(cells) > ncols:
            raise ConfigError(
                f"{at(src, line_no)}: {len(cells)} fields, expected {ncols}"
                + (f" ({short(', '.join(names))})" if names else "")
            )
        rows.append((line_no, cells))
    return Table(names, units, header_line, rows, delimiter, decimal_comma)


def column_values(src: str, table: Table, index: int, label: str) -> np.ndarray:
    cells = [cells[index] for _, cells in table.rows]
    if table.decimal_comma:
        cells = [c.replace(",", ".") for c in cells]
    try:
        return np.array(cells, dtype=np.float64)  # fast path: plain numbers
    except (ValueError, OverflowError):
        pass
    out = np.empty(len(cells))
    for k, cell in enumerate(cells):
        try:
            out[k] = float(cell)
        except ValueError:
            out[k] = number(cell, at(src, table.rows[k][0]), f"column {short(label)}")
    return out


def find_column(src: str, table: Table, spec, key: str, *, substring: bool = False) -> tuple[int, int]:
    """(index, sign) of the column `spec` (a name or a 0-based index) of `table`."""
    where = at(src, table.header_line)
    ncols = len(table.rows[0][1])
    if isinstance(spec, bool) or not isinstance(spec, int | str):
        raise ConfigError(f"{src}: {key} = {short(spec)}: expected a column name or a 0-based index")
    if isinstance(spec, int):
        if not 0 <= spec < ncols:
            raise ConfigError(
                f"{where}: {key} = {spec}: no such column (the file has {ncols}, indices 0..{ncols - 1})"
            )
        return spec, 1
    if table.names is None:
        raise ConfigError(
            f"{src}: {key} = {short(spec)}: the file has no header; give the column as a 0-based index"
        )
    if len(spec) > MAX_NAME:
        raise ConfigError(
            f"{src}: {key} = {short(spec)}: longer than any column name ({MAX_NAME} characters)"
        )
    names = table.names

    def lookup(text: str) -> list[int]:
        low = text.lower()
        for test in (
            lambda n: n == text,
            lambda n: n.lower() == low,
            lambda n: base_name(n) == low,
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
        unsigned, sign = strip_sign(spec)
        if unsigned != spec:
            hits = lookup(unsigned)
    if not hits:
        raise ConfigError(
            f"{where}: {key} = {short(spec)}: no such column; the header has {short(names, 400)}"
        )
    if len(hits) > 1:
        raise ConfigError(
            f"{where}: {key} = {short(spec)} matches {len(hits)} columns {short([names[i] for i in hits], 400)}; "
            "give more of the name"
        )
    return hits[0], sign


_FORCE_PREFIXES = ("f", "load", "rf", "cfn")


def default_time(src: str, table: Table, key: str) -> int:
    if table.names is None:
        return 0
    for i, name in enumerate(table.names):
        base = base_name(name)
        if base.startswith("t") or base == "x":
            return i
    raise ConfigError(
        f"{at(src, table.header_line)}: no time column (a name starting with 't'/'time'); "
        f"the header has {short(table.names, 400)}: give {key}="
    )


def default_force(src: str, table: Table, time_index: int, key: str) -> int:
    ncols = len(table.rows[0][1])
    others = [i for i in range(ncols) if i != time_index]
    if table.names is not None:
        for i in others:
            if base_name(table.names[i]).startswith(_FORCE_PREFIXES):
                return i
    if len(others) == 1:
        return others[0]
    listing = short(table.names, 400) if table.names is not None else f"{ncols} unnamed columns"
    raise ConfigError(
        f"{at(src, table.header_line)}: no force column (a name starting with force/f/fz/load/rf/cfn) "
        f"among {listing}: give {key}="
    )


def table_series(
    src: str, table: Table, select: dict, *, force_key="force_column", units=True, sub=False
) -> Series:
    """The time and force columns picked from `table` by `select` (or the defaults)."""
    if select.get("time_column") is not None:
        ti, _ = find_column(src, table, select["time_column"], "time_column")
    else:
        ti = default_time(src, table, "time_column")
    if select.get(force_key) is not None:
        fi, sign = find_column(src, table, select[force_key], force_key, substring=sub)
    else:
        fi, sign = default_force(src, table, ti, force_key), 1
    if fi == ti:
        raise ConfigError(
            f"{at(src, table.header_line)}: the time and force columns are the same (index {ti})"
        )
    names = table.names or [f"column {i}" for i in range(len(table.rows[0][1]))]
    rows = np.array([ln for ln, _ in table.rows], dtype=np.int64)
    series = Series(
        t=column_values(src, table, ti, names[ti]),
        f=sign * column_values(src, table, fi, names[fi]),
        rows=rows,
        meta={
            "time_column": names[ti],
            "force_column": names[fi],
            "sign": sign,
            "sign_convention": sign_text(sign),
        },
    )
    if units and table.names is not None:
        for kind, index in (("time", ti), ("force", fi)):
            unit = table.units[index] if table.units and table.units[index] else None
            bracketed = unit is not None
            if unit is None:
                _, unit, bracketed = split_unit(table.names[index], kind)
            if unit is not None:
                where = f"{at(src, table.header_line)}, column {short(table.names[index])}"
                if bracketed:
                    unit_factor(unit, kind, where)  # a bracketed unit must be right
                setattr(series, f"{kind}_unit", unit)
                setattr(series, f"{kind}_where", where)
    return series
