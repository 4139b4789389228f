"""Posterior plots of a calibration: predictive bands on the data (matplotlib), corner and trace (arviz)."""

import warnings

import numpy as np

from .figure import new_figure, save


def _arviz():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        import arviz

    return arviz


def _parameters(idata) -> list:
    return [v for v in idata.posterior.data_vars if not v.startswith("sigma__") and v != "rho"]


def plot_band(curves: list[dict], path) -> None:
    """Data, the model's 90 % posterior band and median, and the 90 % predictive band (model plus
    the fitted noise) for each curve, in kN over ms."""
    n = len(curves)
    fig = new_figure(figsize=(4.5 * n, 3.8))
    axes = fig.subplots(1, n, squeeze=False)[0]
    for ax, c in zip(axes, curves, strict=True):
        t = np.asarray(c["t"]) * 1e3
        pred, model = np.asarray(c["predictive"]) / 1e3, np.asarray(c["model"]) / 1e3
        ax.fill_between(t, pred[0], pred[2], color="C0", alpha=0.18, lw=0, label="90 % predictive")
        ax.fill_between(t, model[0], model[2], color="C0", alpha=0.45, lw=0, label="90 % model band")
        ax.plot(t, model[1], color="C0", lw=1.2, label="posterior median")
        ax.plot(t, np.asarray(c["data"]) / 1e3, color="0.2", lw=0.9, label="data")
        ax.set_title(c["label"], fontsize=9)
        ax.set_xlabel("time [ms]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("force [kN]")
    axes[0].legend(fontsize=7)
    save(fig, path, dpi=110)


def _varying(idata, names) -> tuple[list, list]:
    """The parameters whose draws vary, and those whose draws are (to round-off) one value.

    A chain stuck at a bound, or a parameter the curves do not inform sampled over a short
    chain, can give draws without spread; a density estimate of those has no bandwidth
    (arviz raises), so they are left out of the density plots and named instead.
    """
    varying, constant = [], []
    for name in names:
        x = np.asarray(idata.posterior[name]).ravel()
        ok = x.size > 0 and np.all(np.isfinite(x))
        ok = ok and np.ptp(x) > 1e-9 * max(float(np.max(np.abs(x))), np.finfo(float).tiny)
        (varying if ok else constant).append(name)
    return varying, constant


def _note_constant(fig, constant) -> None:
    if constant:
        fig.suptitle(f"draws without spread, not shown: {', '.join(constant)}", fontsize=8)


def plot_corner(idata, path) -> None:
    """Pair plot of the parameters' draws with their marginals (arviz `plot_pair`; one parameter:
    `plot_posterior`). Parameters whose draws do not vary are named in the title instead."""
    az = _arviz()
    names, constant = _varying(idata, _parameters(idata))
    p = len(names)
    fig = new_figure(figsize=(max(3.0, 2.4 * p), max(3.0, 2.4 * p)))
    if p == 1:
        az.plot_posterior(idata, var_names=names, hdi_prob=0.9, ax=fig.subplots(), show=False)
    elif p > 1:
        axes = fig.subplots(p, p, squeeze=False)
        az.plot_pair(idata, var_names=names, kind="kde", marginals=True, ax=axes, show=False,
                     kde_kwargs={"contour": True, "fill_last": False})  # fmt: skip
    _note_constant(fig, constant)
    save(fig, path, dpi=100)


def plot_trace(idata, path) -> None:
    """Trace and per-chain density of every parameter whose draws vary (arviz `plot_trace`)."""
    az = _arviz()
    names, constant = _varying(idata, _parameters(idata))
    fig = new_figure(figsize=(8, 1.8 * max(len(names), 1) + 0.6))
    if names:
        axes = fig.subplots(len(names), 2, squeeze=False)
        az.plot_trace(idata, var_names=names, axes=axes, show=False)
    _note_constant(fig, constant)
    save(fig, path, dpi=90)
