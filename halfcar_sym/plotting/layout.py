"""Layout helpers shared by the figures: legends outside the data, titles that fit, phase lines unwrapped.

Figures are built with ``layout="constrained"``, which makes room for a figure
legend placed ``"outside ..."`` and keeps it inside the saved PNG.
"""

from __future__ import annotations

import textwrap

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.legend import Legend


def _renderer(fig: Figure):
    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)  # a renderer to measure text with (PNG output uses Agg anyway)
    return fig.canvas.get_renderer()


def fit_text(fig: Figure, text: str, fontsize: float, margin_in: float = 0.3) -> str:
    """``text`` broken into lines (at spaces) so that none is wider than the figure less ``margin_in`` inches.

    Measured with the figure's renderer, so a title wraps instead of being cut at
    the figure's edges.  For an axes title pass a ``margin_in`` that leaves room
    for the y labels beside the axes.
    """
    renderer = _renderer(fig)
    limit = (fig.get_figwidth() - margin_in) * fig.dpi
    probe = fig.text(0.0, 0.0, text, fontsize=fontsize)
    try:
        def width(candidate: str) -> float:
            probe.set_text(candidate)
            return probe.get_window_extent(renderer).width

        full = width(text)
        if full <= limit:
            return text
        chars = max(8, int(len(text) * limit / full))
        while True:
            wrapped = textwrap.fill(text, chars, break_long_words=False)
            if chars <= 8 or width(wrapped) <= limit:
                return wrapped
            chars -= 1
    finally:
        probe.remove()


def legend_outside(fig: Figure, handles: list, labels: list[str], where: str = "lower center",
                   max_ncol: int = 3, fontsize: float = 8) -> Legend | None:
    """A figure legend outside every axes (``where``: e.g. ``"lower center"``), in as many columns as fit.

    Starts from ``min(max_ncol, len(labels))`` columns and drops one at a time
    while the legend is wider than the figure.  Entries read row by row (matplotlib
    fills columns first, so they are reordered).  ``None`` when there is nothing to show.
    """
    if not labels:
        return None
    renderer = _renderer(fig)
    width = fig.bbox.width
    ncol = max(1, min(max_ncol, len(labels)))
    while True:
        order = sorted(range(len(labels)), key=lambda k: (k % ncol, k // ncol))
        legend = fig.legend([handles[k] for k in order], [labels[k] for k in order], loc=f"outside {where}",
                            ncol=ncol, fontsize=fontsize)
        if ncol == 1 or legend.get_window_extent(renderer).width <= 0.98 * width:
            return legend
        legend.remove()
        ncol -= 1


def break_at_wraps(x: np.ndarray, phase_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(x, phase)`` with a NaN inserted wherever the phase jumps by more than 180 deg (a wrap, not a change).

    The finite values are the input's, unchanged; the NaN only stops the line
    from being drawn across the plot at each wrap of the principal value.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(phase_deg, dtype=float)
    cut = np.nonzero(np.abs(np.diff(y)) > 180.0)[0] + 1
    return np.insert(x, cut, np.nan), np.insert(y, cut, np.nan)
