"""A figure like the paper's Fig. 3: amplitude (dB) of the objective, delayed feedback against passive.

dB is ``20 log10`` of the amplitude in SI units per N (1 m/N or 1 rad/N is 0 dB).
The lower panel shows each displacement output the same way.  Drawing only;
the caller saves it (``halfcar_sym.io.save_figure``).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from halfcar_sym.analysis.frf import FrequencyResponse, amplitude_db

OUTPUT_LABELS = {
    "body_displacement": "body centroid $X_c/F_d$",
    "pitch_angle": r"pitch $\Theta/F_d$",
    "engine_displacement": "engine $X_e/F_d$",
}


def frf_figure(
    closed: FrequencyResponse,
    passive: FrequencyResponse,
    outputs: tuple[str, ...],
    objective: np.ndarray | None,
    passive_objective: np.ndarray | None,
    weights: tuple[float, float],
    stable: bool,
    gain_unit: str = "N/m",
) -> Figure:
    """Objective (top, if given) and each output in ``outputs`` (bottom), in dB against frequency in Hz."""
    panels = 2 if objective is not None else 1
    fig = Figure(figsize=(7.5, 3.2 * panels + 0.6), layout="constrained")
    axes = fig.subplots(panels, 1, sharex=True, squeeze=False)[:, 0]
    f = closed.frequency_hz
    label = f"delayed feedback g = {closed.gain:g} {gain_unit}, tau = {closed.delay:g} s"
    if not stable:
        label += " (unstable: formal only)"
    if objective is not None:
        ax = axes[0]
        ax.plot(f, amplitude_db(passive_objective), color="0.35", ls="--", label="passive (g = 0)")
        ax.plot(f, amplitude_db(objective), color="C3", label=label)
        c1, c2 = weights
        ax.set_ylabel(f"J = {c1:g}|H_Xc| + {c2:g}|H_theta| (dB)")
        ax.set_title("Objective amplitude, dB re 1 SI unit per N")
        ax.legend(loc="best", fontsize=8)
        ax.grid(True, alpha=0.3)
    ax = axes[-1]
    for i, name in enumerate(outputs):
        text = OUTPUT_LABELS.get(name, name)
        ax.plot(f, amplitude_db(passive.amplitude(name)), color=f"C{i}", ls="--", lw=1.0, label=f"{text}, passive")
        ax.plot(f, amplitude_db(closed.amplitude(name)), color=f"C{i}", lw=1.4, label=f"{text}, feedback")
    ax.set_ylabel("amplitude (dB re 1 m/N or 1 rad/N)")
    ax.set_xlabel("frequency (Hz)")
    ax.set_xlim(f[0], f[-1])
    ax.legend(loc="best", fontsize=7, ncol=2)
    ax.grid(True, alpha=0.3)
    if not stable:
        fig.suptitle("closed loop unstable at this (g, tau): its response is only formal", color="C3", fontsize=10)
    return fig
