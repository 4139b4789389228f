"""Figures without pyplot: no global state, and the user's matplotlib backend is never switched."""


def new_figure(**options):
    """A `matplotlib.figure.Figure` (constrained layout) that no pyplot window manager holds."""
    from matplotlib.figure import Figure

    return Figure(layout="constrained", **options)


def save(fig, path, dpi: int) -> None:
    """Write `fig` to `path` (atomically; the format follows the suffix)."""
    from .._io.outputs import save_figure

    save_figure(fig, path, dpi=dpi)
