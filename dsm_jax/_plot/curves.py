"""Figures: force-time curves."""

import numpy as np

from .figure import new_figure, save


def plot_prediction(prediction, path, title: str = "") -> None:
    """Write the force-time curve(s) of a [`Prediction`][] to an image file (kN over ms)."""
    force = np.atleast_2d(prediction.force)
    velocities = np.atleast_1d(prediction.velocity)
    fig = new_figure(figsize=(7, 4))
    ax = fig.subplots()
    for v, f in zip(velocities, force, strict=True):
        ax.plot(prediction.ts * 1e3, f / 1e3, lw=1.2, label=f"{v:.4g} m/s")
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("contact force [kN]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if len(velocities) <= 12:
        ax.legend(title="impact velocity", fontsize=8)
    save(fig, path, dpi=120)


def plot_fit(curves: list[dict], path) -> None:
    """Fit against data (top) and residuals (bottom) for each calibration curve, in kN over ms."""
    n = len(curves)
    fig = new_figure(figsize=(4.5 * n, 5))
    axes = fig.subplots(2, n, squeeze=False, sharex="col", height_ratios=[3, 1])
    for j, c in enumerate(curves):
        top, bottom = axes[0, j], axes[1, j]
        t = np.asarray(c["t"]) * 1e3
        top.plot(t, np.asarray(c["data"]) / 1e3, color="0.3", lw=1.0, label="data")
        top.plot(t, np.asarray(c["model"]) / 1e3, color="C0", lw=1.3, label="DSM fit")
        top.set_title(c["label"], fontsize=9)
        top.grid(alpha=0.3)
        bottom.plot(t, (np.asarray(c["model"]) - np.asarray(c["data"])) / 1e3, color="C3", lw=0.8)
        bottom.axhline(0.0, color="0.5", lw=0.5)
        bottom.set_xlabel("time [ms]")
        bottom.grid(alpha=0.3)
    axes[0, 0].set_ylabel("force [kN]")
    axes[1, 0].set_ylabel("residual [kN]")
    axes[0, 0].legend(fontsize=8)
    save(fig, path, dpi=110)


def plot_comparison(curve, model_force, metrics: dict, path, title: str = "") -> None:
    """Model against a reference curve, with R^2 and the matched peaks, in kN over ms."""
    fig = new_figure(figsize=(7, 4))
    ax = fig.subplots()
    t = np.asarray(curve.t) * 1e3
    ax.plot(t, np.asarray(curve.force) / 1e3, color="0.3", lw=1.0, label=curve.meta.get("source", "curve"))
    ax.plot(t, np.asarray(model_force) / 1e3, color="C0", lw=1.3, label="DSM")
    for p in metrics.get("peaks", []):
        ax.plot(p["time_model_s"] * 1e3, p["model_N"] / 1e3, "v", color="C0", ms=5)
        ax.plot(p["time_data_s"] * 1e3, p["data_N"] / 1e3, "^", color="0.3", ms=5)
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("contact force [kN]")
    ax.set_title(f"{title}  R² = {metrics['r2']:.3f}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, path, dpi=120)
