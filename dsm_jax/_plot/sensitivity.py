"""Figures of local sensitivities: tornado plots and elasticities along a velocity sweep."""

import numpy as np

from .._errors import ConfigError
from .figure import new_figure, save


def _plotted(result, outputs) -> list[int]:
    """Indices of the outputs to plot: those asked for that have an elasticity somewhere."""
    chosen = result.outputs if outputs is None else outputs
    return [
        k
        for k, o in enumerate(result.outputs)
        if o in chosen and np.any(np.isfinite(result.elasticities[..., k, :]))
    ]


def plot_tornado(result, path, outputs=None, title: str = "") -> None:
    """Tornado plot of the elasticities of a [`LocalSensitivity`][] at the nominal case: one panel
    per output, bars sorted by size."""
    e = result.elasticities if result.velocity.ndim == 0 else result.elasticities[0]
    panels = _plotted(result, outputs)
    if not panels:
        raise ConfigError(f"outputs = {outputs!r}: no output with a defined elasticity to plot")
    cols = min(3, len(panels))
    rows = -(-len(panels) // cols)
    fig = new_figure(figsize=(4.2 * cols, 0.35 * len(result.inputs) * rows + 1.4 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    for ax, k in zip(axes.flat, panels, strict=False):
        values = np.nan_to_num(e[k], nan=0.0)
        order = np.argsort(np.abs(values))
        labels = [result.inputs[j] + ("" if np.isfinite(e[k, j]) else " (n/a)") for j in order]
        ax.barh(labels, values[order], color=np.where(values[order] >= 0, "C0", "C3"))
        ax.axvline(0.0, color="0.3", lw=0.8)
        ax.set_title(result.outputs[k], fontsize=9)
        ax.set_xlabel("elasticity (p/y) dy/dp")
        ax.grid(axis="x", alpha=0.3)
    fig.suptitle(
        title or f"local sensitivities at {float(np.atleast_1d(result.velocity)[0]):.4g} m/s", fontsize=10
    )
    save(fig, path, dpi=120)


def plot_velocity_sensitivity(result, path, outputs=None, title: str = "") -> None:
    """Elasticities of a velocity sweep ([`velocity_sensitivity`][]) against impact velocity: one
    panel per output, one line per input."""
    if result.velocity.ndim != 1:
        raise ConfigError("result: needs a velocity sweep (velocity_sensitivity)")
    panels = _plotted(result, outputs)
    cols = min(3, len(panels))
    rows = -(-len(panels) // cols)
    fig = new_figure(figsize=(4.4 * cols, 3.2 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    for ax, k in zip(axes.flat, panels, strict=False):
        for j, name in enumerate(result.inputs):
            ax.plot(result.velocity, result.elasticities[:, k, j], lw=1.2, label=name)
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_title(result.outputs[k], fontsize=9)
        ax.set_xlabel("impact velocity [m/s]")
        ax.set_ylabel("elasticity")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(title or "elasticities along the velocity sweep", fontsize=10)
    save(fig, path, dpi=120)
