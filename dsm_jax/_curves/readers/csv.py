"""CSV/TXT tables with a header, any delimiter (`,` `;` tab, whitespace) and `#` comments."""

from __future__ import annotations

from ._common import Reader
from ._table import parse_table, table_series


def read(src, lines, select):
    return table_series(src, parse_table(src, lines), select)


READER = Reader(
    name="csv",
    keys=("time_column", "force_column"),
    read=read,
    description="CSV/TXT table with a header (dsm-jax predict output, Abaqus CFN/RF history CSV, ...)",
)
