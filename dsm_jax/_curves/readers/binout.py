"""LS-DYNA `binout` through the optional `lasso-python` package.

Three force branches are selectable with `branch=`: `"rcforc"` (contact resultants, the
default; keys `interface`, `side`, `component`), `"rwforc"` (rigid wall forces, with a
`"normal"` component besides x, y, z) and `"secforc"` (cross-section forces); for the last
two `interface` is the wall or section id. Empty branches (an rcforc branch of a model whose
contacts are all single-surface, for instance) are refused, naming the branches that do
hold forces.
"""

from __future__ import annotations

import numpy as np

from ..._errors import ConfigError
from ._common import Reader, Series, short
from .openradioss import T01_NOTE, looks_like_t01
from .rcforc import SINGLE_SURFACE_NOTE, combine, component, pick_interface, rcforc_meta, side_of

BRANCHES = ("rcforc", "rwforc", "secforc")
_WHAT = {"rcforc": "contact force", "rwforc": "rigid wall force", "secforc": "section force"}
_PATHS = {"rcforc": ("rcforc",), "rwforc": ("rwforc", "forces"), "secforc": ("secforc",)}
_COMPONENTS = {
    "rcforc": ("resultant", "x", "y", "z"),
    "rwforc": ("resultant", "x", "y", "z", "normal"),
    "secforc": ("resultant", "x", "y", "z"),
}


def looks_like_lsda(raw: bytes) -> bool:
    """The LSDA header of a binout: its length (8), then the sizes of lengths, offsets,
    commands and types, and the byte-order flag."""
    return (
        len(raw) >= 8
        and raw[0] == 8
        and raw[1] in (1, 2, 4, 8)
        and raw[2] in (1, 2, 4, 8)
        and raw[3] in (1, 2, 4, 8)
        and raw[4] in (1, 2, 4, 8)
        and raw[5] in (0, 1)
    )


def _close(binout) -> None:
    lsda = getattr(binout, "lsda", None)
    close = getattr(lsda, "close", None)
    if callable(close):
        try:
            close()
        except Exception:  # noqa: BLE001 - closing is best effort; the data were read
            pass


def read(src, raw: bytes, select):
    if looks_like_t01(raw):
        raise ConfigError(f"{src}: {T01_NOTE}; not an LS-DYNA binout")
    if raw[:1] != b"\x08":
        raise ConfigError(
            f"{src}: not an LS-DYNA binout (no LSDA header: the first byte is {raw[:1]!r}, expected b'\\x08')"
        )
    try:
        from lasso.dyna import Binout
    except ImportError:
        raise ConfigError(
            f"{src}: reading LS-DYNA binout files needs the optional lasso-python package: "
            "pip install lasso-python (or write an ASCII rcforc with *DATABASE_RCFORC)"
        ) from None
    try:
        binout = Binout(src)
    except Exception as err:  # noqa: BLE001 - lasso raises many kinds on a corrupt file
        raise ConfigError(f"{src}: not a readable LS-DYNA binout (lasso-python: {short(str(err))})") from None
    try:
        return _read(src, binout, select)
    finally:
        _close(binout)


def _list(binout, *path) -> list | None:
    """The names under `path`, or None when the reader cannot list them."""
    try:
        names = binout.read(*path)
    except Exception:  # noqa: BLE001 - absent branch, or a reader without listing
        return None
    return [str(n) for n in names] if isinstance(names, list) else None


def _record(src, binout, branch, name, *, required=True):
    path = _PATHS[branch]
    try:
        value = binout.read(*path, name)
    except ConfigError:
        raise
    except Exception as err:  # noqa: BLE001 - lasso raises various errors for absent records
        if not required:
            return None
        raise ConfigError(
            f"{src}: the binout {branch} branch has no readable {name!r} record (lasso-python: {short(str(err))})"
        ) from None
    if isinstance(value, list):  # a folder, not a record
        if not required:
            return None
        raise ConfigError(f"{src}: the binout {branch} branch: {name!r} is a folder, expected data")
    return np.asarray(value)


def _has_data(binout, branch) -> bool:
    try:
        ids = np.asarray(binout.read(*_PATHS[branch], "ids"))
        time = np.asarray(binout.read(*_PATHS[branch], "time"))
    except Exception:  # noqa: BLE001
        return False
    return ids.size > 0 and time.size > 0


def _read(src, binout, select) -> Series:
    top = _list(binout)
    spec = select.get("branch")
    if spec is not None:
        branch = str(spec).strip().lower() if isinstance(spec, str) else None
        if branch not in BRANCHES:
            raise ConfigError(f"{src}: branch = {short(spec)}: expected one of {', '.join(BRANCHES)}")
        if top is not None and branch not in top:
            raise ConfigError(f"{src}: the binout has no {branch} branch (it has {', '.join(top) or 'none'})")
    elif top is None or "rcforc" in top:
        branch = "rcforc"
    else:
        found = [b for b in BRANCHES if b in top]
        if not top:
            raise ConfigError(f"{src}: the binout holds no branches at all (an empty or corrupt LSDA file)")
        if not found:
            raise ConfigError(
                f"{src}: the binout holds no force branch ({', '.join(BRANCHES)}): it has "
                f"{', '.join(top) or 'nothing'}. Write contact forces with *DATABASE_RCFORC (binary=2 or 3)"
            )
        listed = ", ".join(f"branch={b!r} ({_WHAT[b]}s)" for b in found)
        raise ConfigError(f"{src}: the binout has no rcforc branch (contact forces); pick {listed}")
    if branch != "rcforc" and select.get("side") is not None:
        raise ConfigError(f"{src}: side = {short(select['side'])}: only the rcforc branch has sides")

    time = _record(src, binout, branch, "time").astype(np.float64, copy=False).ravel()
    ids = _record(src, binout, branch, "ids")
    ids = (ids[0] if ids.ndim == 2 else ids).ravel()
    if ids.size == 0 or time.size == 0:
        others = [
            b for b in BRANCHES if b != branch and top is not None and b in top and _has_data(binout, b)
        ]
        note = SINGLE_SURFACE_NOTE if branch == "rcforc" else "the model wrote no data to it"
        hint = f"; the file has data in {', '.join(f'branch={b!r}' for b in others)}" if others else ""
        raise ConfigError(
            f"{src}: the binout {branch} branch is empty ({ids.size} entities, {time.size} output times): "
            f"{note}{hint}"
        )
    try:
        order = list(dict.fromkeys(int(k) for k in ids))
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(
            f"{src}: the binout {branch} branch has non-integer ids {short(ids.tolist())}"
        ) from None
    n, k = time.size, ids.size
    names = {"x": "x_force", "y": "y_force", "z": "z_force"}
    if branch == "rwforc":
        names["normal"] = "normal_force"
    parts = {}
    for key, record in names.items():
        values = _record(src, binout, branch, record)
        try:
            values = values.astype(np.float64).reshape(n, k)
        except (TypeError, ValueError):
            raise ConfigError(
                f"{src}: the binout {branch} {record!r} record has shape {values.shape}, expected {n} output "
                f"times x {k} entities"
            ) from None
        parts[key] = values
    interface = pick_interface(src, select.get("interface"), order, {}, what=_WHAT[branch])
    name, sign = component(src, select.get("component"), _COMPONENTS[branch])
    if branch == "rcforc":
        side = side_of(src, select.get("side"))
        sides = _record(src, binout, branch, "side", required=False)
        if sides is not None and sides.ndim == 2:
            sides = sides[0]
        if sides is None or sides.size != k:
            columns = [j for j, e in enumerate(ids) if int(e) == interface]
            if side == "SURFB" or len(columns) != 1:
                raise ConfigError(
                    f"{src}: the binout rcforc branch has no 'side' record: cannot tell SURFA from SURFB"
                )
        else:
            wanted = 1 if side == "SURFB" else 0
            columns = [
                j
                for j, (e, s) in enumerate(zip(ids, sides.ravel(), strict=True))
                if int(e) == interface and int(s) == wanted
            ]
        if not columns:
            raise ConfigError(f"{src}: interface {interface} has no {side} record in the binout")
        label = "slave" if side == "SURFA" else "master"
        meta = rcforc_meta(interface, None, side, label, name, sign)
    else:
        columns = [j for j, e in enumerate(ids) if int(e) == interface]
        flip = ", multiplied by -1" if sign < 0 else ""
        what = (
            "magnitude sqrt(x^2 + y^2 + z^2)" if name == "resultant" else f"{name} component"
        ) + f" of the {_WHAT[branch]} as written by LS-DYNA{flip}"
        meta = {"interface": interface, "component": name, "sign": sign, "sign_convention": what}
    j = columns[0]
    column = {key: values[:, j] for key, values in parts.items()}
    meta = {"branch": branch, **meta}
    return Series(
        t=time,
        f=combine(column, name, sign),
        rows=np.arange(1, n + 1, dtype=np.int64),
        meta=meta,
        row_word="sample",
        all_zero=not any(np.any(np.nan_to_num(v)) for v in column.values()),
        zero_note=SINGLE_SURFACE_NOTE if branch == "rcforc" else f"the {_WHAT[branch]} is zero throughout",
    )


READER = Reader(
    name="binout",
    keys=("branch", "interface", "side", "component"),
    read=read,
    description="LS-DYNA binout (rcforc, rwforc or secforc branch) through lasso-python",
    no_units="LS-DYNA binout files carry no units (values are in the model's unit system)",
    binary=True,
)
