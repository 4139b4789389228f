"""The one registry of curve formats: name -> reader, selection keys, units note.

Every list of formats or selection keys (the `read_curve` check, the calibration study
schema, the CLI) is derived from [`READERS`][] through [`formats`][] and [`reader_keys`][].
"""

from __future__ import annotations

from ._common import Reader


def _build() -> dict[str, Reader]:
    from . import abaqus, binout, hypergraph, openradioss, rcforc
    from . import csv as csv_reader

    readers = (
        csv_reader.READER,
        rcforc.READER,
        openradioss.READER,
        abaqus.READER,
        hypergraph.READER,
        binout.READER,
    )
    return {r.name: r for r in readers}


READERS: dict[str, Reader] = _build()

#: The format names, in the registry's order.
FORMATS: tuple[str, ...] = tuple(READERS)


def formats() -> tuple[str, ...]:
    """The names `read_curve(format=...)` accepts: `("csv", "rcforc", "radioss", ...)`."""
    return FORMATS


def reader_keys(format: str | None = None) -> tuple[str, ...]:
    """The selection keys of `format` (e.g. `("interface", "side", "component")` for rcforc), or
    of every format, each once in registry order, when `format` is None.

    **Raises:** `KeyError` for an unknown format name (callers name the field in their message).
    """
    if format is not None:
        return READERS[format].keys
    return tuple(dict.fromkeys(k for r in READERS.values() for k in r.keys))
