"""Figures of the report that set several scenarios side by side (matplotlib, Agg)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from halfcar_sym.plotting.layout import fit_text, legend_outside  # noqa: E402
from halfcar_sym.timedomain.simulate import TimeHistory  # noqa: E402

#: Indicator order and axis labels of the paper's Figs. 4-8.
HISTORY_PANELS = (
    ("body_acceleration", "Fig. 4 body centroid acceleration"),
    ("pitch_acceleration", "Fig. 5 body pitch acceleration"),
    ("body_displacement", "Fig. 6 body centroid displacement"),
    ("pitch_angle", "Fig. 7 body pitch angle"),
    ("engine_displacement", "Fig. 8 engine displacement"),
)


def objective_figure(frequency_hz: np.ndarray, curves: list[tuple[str, np.ndarray, str]], title: str,
                     split_hz: float | None = None) -> Figure:
    """The objective ``J`` in dB (20 log10 of m/N) against frequency in Hz; ``curves`` = (label, J, style).

    ``split_hz``: a dotted line where the paper splits low from high frequencies.
    The legend sits below the axes.
    """
    fig = Figure(figsize=(7.5, 4.2), layout="constrained")
    ax = fig.subplots()
    for label, values, style in curves:
        with np.errstate(divide="ignore"):
            ax.plot(frequency_hz, 20.0 * np.log10(values), style, lw=1.0, label=label)
    if split_hz is not None:
        ax.axvline(split_hz, color="0.6", lw=0.8, ls=":", label=f"{split_hz:g} Hz, the paper's low/high split")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("J = 0.3 |H_Xc| + 0.7 |H_theta|  (dB re 1 m/N)")
    ax.set_xlim(float(frequency_hz[0]), float(frequency_hz[-1]))
    ax.set_title(fit_text(fig, title, 9, margin_in=1.2), fontsize=9)
    ax.grid(True, alpha=0.3)
    legend_outside(fig, *ax.get_legend_handles_labels(), max_ncol=2)
    return fig


def histories_figure(runs: list[tuple[str, TimeHistory, str]], title: str) -> Figure:
    """Five panels (the paper's Figs. 4-8) with every run of ``runs`` = (label, history, style) overlaid.

    The legend sits below the panels; a long title wraps.
    """
    fig = Figure(figsize=(8.0, 11.0), layout="constrained")
    axes = fig.subplots(len(HISTORY_PANELS), 1, sharex=True)
    for ax, (name, label) in zip(axes, HISTORY_PANELS):
        for run_label, run, style in runs:
            j = run.output_names.index(name)
            ax.plot(run.t, run.outputs[:, j], style, lw=0.7, label=run_label)
        unit = runs[0][1].output_units[runs[0][1].output_names.index(name)]
        ax.set_ylabel(unit)
        ax.set_title(label, fontsize=9)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(fit_text(fig, title, 10), fontsize=10)
    legend_outside(fig, *axes[0].get_legend_handles_labels(), max_ncol=2)
    return fig
