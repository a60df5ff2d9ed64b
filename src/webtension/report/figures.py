"""Matplotlib figures rendered to PNG bytes, headless and reproducible.

Examples
--------
>>> fig, ax = new_figure()
>>> _ = ax.plot([0, 1], [0, 1])
>>> png = figure_png(fig)
>>> png[:8] == b"\\x89PNG\\r\\n\\x1a\\n"
True
"""

from __future__ import annotations

import io
from typing import Any

import matplotlib

matplotlib.use("Agg", force=False)

from matplotlib.figure import Figure  # noqa: E402

__all__ = ["figure_png", "new_figure"]

#: Resolution of every report figure, dots per inch.
DPI = 110


def new_figure(nrows: int = 1, ncols: int = 1, *, width: float = 7.5, height: float = 3.6,
               **subplot_kw: Any) -> tuple[Figure, Any]:
    """A figure not attached to any GUI (safe in threads and without a display).

    Parameters
    ----------
    nrows, ncols : int
        Subplot grid.
    width, height : float
        Figure size in inches.
    **subplot_kw : Any
        Passed to :meth:`matplotlib.figure.Figure.subplots` (``sharex=True``...).

    Returns
    -------
    (Figure, axes)
        The figure and its axes (an array when the grid has more than one cell).
    """
    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(nrows, ncols, **subplot_kw)
    return fig, axes


def figure_png(fig: Figure) -> bytes:
    """Render ``fig`` to PNG bytes (no timestamps in the metadata).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.

    Returns
    -------
    bytes
        The PNG file content.
    """
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    return buffer.getvalue()
