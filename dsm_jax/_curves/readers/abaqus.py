"""Abaqus XY data reports (`.rpt`): an `X` column and named columns; summary lines end the data."""

from __future__ import annotations

import re

from ._common import Reader
from ._table import parse_table, table_series

_SUMMARY = re.compile(r"\s*(MINIMUM|MAXIMUM|TOTAL)\b", re.IGNORECASE)


def read(src, lines, select):
    return table_series(src, parse_table(src, lines, stop=_SUMMARY.match), select)


READER = Reader(
    name="abaqus",
    keys=("time_column", "force_column"),
    read=read,
    description="Abaqus XY data report (.rpt)",
    no_units="Abaqus reports carry no units (values are in the model's unit system)",
)
