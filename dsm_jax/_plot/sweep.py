"""Load envelope figures from a sweep table: peak force against velocity, heatmaps over two inputs."""

import numpy as np

from .._quantities import COLUMN_UNITS
from .figure import new_figure, save

_SKIP = {"case_index", "case", "velocity_m_s", "impact", "valid", "force", "ts"}


def _inputs(table) -> list[str]:
    """The input columns of a table (before `peak_force_N`) other than velocity."""
    keys = list(table)
    stop = keys.index("peak_force_N")
    return [k for k in keys[:stop] if k not in _SKIP]


def _label(column: str) -> str:
    """Axis label of a column: `velocity_m_s` -> `velocity [m/s]`."""
    for suffix, unit in COLUMN_UNITS.items():
        if column.endswith("_" + suffix):
            return f"{column.removesuffix('_' + suffix).replace('_', ' ')} [{unit.replace('*', ' ')}]"
    return column.replace("_", " ")


def _edges(x: np.ndarray) -> np.ndarray:
    """Cell edges around sorted distinct points (midpoints; half a step beyond the ends)."""
    if x.size == 1:
        return np.array([x[0] - 0.5, x[0] + 0.5])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


def _runs(mask: np.ndarray):
    """`(row, first, stop)` of each run of true cells along the rows of a 2-D mask."""
    for i, row in enumerate(mask):
        padded = np.concatenate([[False], row, [False]]).astype(int)
        starts, stops = np.flatnonzero(np.diff(padded) == 1), np.flatnonzero(np.diff(padded) == -1)
        yield from ((i, a, b) for a, b in zip(starts, stops, strict=True))


def plot_envelope(table: dict, path, *, output: str = "peak_force_N", title: str = "") -> None:
    """Peak force [kN] against impact velocity, one line per case (orientation and target).

    Where other inputs vary too, the line is the envelope (maximum over them) and the band
    their range. A line is dotted where the case is outside the validity range (any row at
    that velocity invalid: below `v_ls`, above `v_50`, or hard by the criteria on a rigid
    target); velocities outside the validity range of every case are shaded.
    """
    fig = new_figure(figsize=(7, 4.2))
    ax = fig.subplots()
    others = [k for k in _inputs(table) if np.unique(table[k]).size > 1]
    everywhere = np.unique(table["velocity_m_s"])
    invalid = np.ones(everywhere.size, bool)
    for label in dict.fromkeys(table["case"].tolist()):
        rows = table["case"] == label
        v, y, valid = table["velocity_m_s"][rows], table[output][rows] / 1e3, table["valid"][rows]
        vs = np.unique(v)
        top = np.array([y[v == x].max() for x in vs])
        ok = np.array([valid[v == x].all() for x in vs])
        invalid &= ~np.isin(everywhere, vs[ok])
        (line,) = ax.plot(vs, np.where(ok, top, np.nan), lw=1.4, label=label)
        ax.plot(vs, top, ls=":", lw=1.2, color=line.get_color())
        if vs.size < 30:
            ax.plot(vs, top, ".", color=line.get_color())
        if others:
            low = np.array([y[v == x].min() for x in vs])
            ax.fill_between(vs, low, top, color=line.get_color(), alpha=0.15, lw=0)
    edges = _edges(everywhere)
    for k, i in enumerate(np.flatnonzero(invalid)):
        name = "outside the validity range" if k == 0 else None
        ax.axvspan(edges[i], edges[i + 1], color="0.5", alpha=0.15, lw=0, label=name)
    ax.set_xlabel("impact velocity [m/s]")
    ax.set_ylabel(_label(output).replace("[N]", "[kN]"))
    lines = [title] if title else []
    if others:
        lines.append(f"line: maximum, band: range over {', '.join(others)}")
    lines.append("dotted: outside the validity range")
    ax.set_title("\n".join(lines), fontsize=10)
    ax.set_ylim(bottom=0)
    ax.set_xlim(everywhere.min(), everywhere.max())
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, path, dpi=120)


def plot_heatmap(table: dict, path, x: str, y: str, *, output: str = "peak_force_N", title: str = "") -> None:
    """`output` over two input columns `x`, `y` (one panel per case; maximum over other inputs).

    On a full grid of `x` and `y` a heatmap, with the cells outside the validity range
    hatched; otherwise (a sample) a scatter plot, invalid cases as crosses.
    """
    from matplotlib.patches import Rectangle

    labels = list(dict.fromkeys(table["case"].tolist()))
    fig = new_figure(figsize=(5.2 * len(labels), 4))
    axes = fig.subplots(1, len(labels), squeeze=False)
    scale, unit = (1e3, " [kN]") if output.endswith("_N") else (1.0, "")
    for ax, label in zip(axes[0], labels, strict=True):
        rows = table["case"] == label
        xv, yv, zv, ok = table[x][rows], table[y][rows], table[output][rows] / scale, table["valid"][rows]
        xs, ys = np.unique(xv), np.unique(yv)
        cell = (np.searchsorted(ys, yv), np.searchsorted(xs, xv))
        z = np.full((ys.size, xs.size), -np.inf)
        np.maximum.at(z, cell, zv)
        bad = np.zeros(z.shape, bool)
        np.logical_or.at(bad, cell, ~ok)
        if np.isneginf(z).any():  # not a full grid: a sample
            mesh = ax.scatter(xv[ok], yv[ok], c=zv[ok], s=12, cmap="viridis", vmin=zv.min(), vmax=zv.max())
            ax.scatter(
                xv[~ok], yv[~ok], c=zv[~ok], s=16, marker="x", cmap="viridis", vmin=zv.min(), vmax=zv.max()
            )
            note = " (x: outside validity range)" if bad.any() else ""
        else:
            xe, ye = _edges(xs), _edges(ys)
            mesh = ax.pcolormesh(xe, ye, z, cmap="viridis")
            for i, j0, j1 in _runs(bad):
                box = Rectangle(
                    (xe[j0], ye[i]), xe[j1] - xe[j0], ye[i + 1] - ye[i], fill=False, hatch="//", lw=0
                )
                ax.add_patch(box)
            note = " (hatched: outside validity range)" if bad.any() else ""
        fig.colorbar(mesh, ax=ax, label=_label(output).replace(" [N]", "") + unit)
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(y))
        ax.set_title(f"{title} {label}{note}".strip(), fontsize=10)
    save(fig, path, dpi=120)
