"""OpenRadioss time histories converted by `th_to_csv` (`"time","<GROUP> <id> <name> <VAR>",...`).

The binary `T01` files themselves are recognised by their Fortran record framing and refused
with the conversion to run ([`looks_like_t01`][]).
"""

from __future__ import annotations

import re

from ..._errors import ConfigError
from ._common import Reader, at, short
from ._table import parse_table, table_series

NAME = re.compile(r"(?P<group>\S+)\s+(?P<id>\d+)\s+(?:(?P<name>.*\S)\s+)?(?P<var>\S+)")

T01_NOTE = (
    "an OpenRadioss binary time history (T01): convert it with th_to_csv (OpenRadioss tools, "
    "output_converters/th_to_csv) and read the CSV it writes"
)


def looks_like_t01(raw: bytes) -> bool:
    """Fortran sequential records: a 4-byte length, that many bytes, the same length again."""
    if len(raw) < 12:
        return False
    for order in ("big", "little"):
        length = int.from_bytes(raw[:4], order)
        if 0 < length <= 4096 and len(raw) >= length + 8 and raw[length + 4 : length + 8] == raw[:4]:
            title = raw[4 : 4 + length]
            if sum(32 <= b < 127 for b in title) >= 0.5 * length:  # a title or version record
                return True
    return False


def read(src, lines, select):
    table = parse_table(src, lines)
    if table.names is None:
        raise ConfigError(f"{src}: no header line; th_to_csv output starts with '\"time\",...' column names")
    select = dict(select)
    if select.get("column") is None:
        others = [n for n in table.names if n.strip().lower() != "time"]
        if len(others) != 1:
            raise ConfigError(
                f"{at(src, table.header_line)}: several time histories in the file; "
                f"pick one with column= (a full name or part of it, e.g. 'FNZ' or 'INTER 1'): {short(others, 400)}"
            )
    if select.get("time_column") is None and any(n.strip().lower() == "time" for n in table.names):
        select["time_column"] = next(n for n in table.names if n.strip().lower() == "time")
    series = table_series(src, table, select, force_key="column", units=False, sub=True)
    series.meta["column"] = series.meta.pop("force_column")
    m = NAME.fullmatch(series.meta["column"].strip())
    if m:
        series.meta.update(group=m.group("group"), entity=int(m.group("id")), variable=m.group("var"))
        if m.group("name"):
            series.meta["entity_title"] = m.group("name")
    series.check_impulse = True
    return series


READER = Reader(
    name="radioss",
    keys=("column", "time_column"),
    read=read,
    description="OpenRadioss time history converted by th_to_csv",
    no_units="OpenRadioss time histories carry no units (values are in the model's unit system)",
)
