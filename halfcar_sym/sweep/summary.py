"""Summary statistics and histograms of a finished sweep.

Probability of stability: ``k / n`` with the Clopper-Pearson ("exact")
two-sided 95 % interval, ``[B(0.025; k, n - k + 1), B(0.975; k + 1, n - k)]``
from Beta quantiles (``0`` and ``1`` at ``k = 0`` and ``k = n``).  It treats
the samples as independent draws; Sobol and Latin hypercube points are more
even than that, so for them the interval is conservative.

Sensitivity: Spearman rank correlations (``halfcar_sym.sweep.sensitivity``)
of every varied parameter with one output (the spectral abscissa for
``stability``, the re-optimised objective for ``optimise``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from scipy.stats import beta

from halfcar_sym.sweep import sensitivity

CI_METHOD = "clopper-pearson"


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Two-sided Clopper-Pearson interval of a binomial proportion ``k / n`` at ``level``."""
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n and n >= 1, got k={k}, n={n}")
    alpha = 1.0 - level
    lo = 0.0 if k == 0 else float(beta.ppf(alpha / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - alpha / 2, k + 1, n - k))
    return lo, hi


def spread(values: np.ndarray) -> dict[str, float | None]:
    """``{"min", "median", "max"}`` of the finite values (``None`` when there are none)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"min": None, "median": None, "max": None}
    return {"min": float(v.min()), "median": float(np.median(v)), "max": float(v.max())}


def summarise(table: Mapping[str, np.ndarray], varied: Sequence[str], sensitivity_output: str) -> dict:
    """The summary of a sweep's full table (every chunk): probability, CI, spreads of the abscissa and (if the
    analysis has it) the gain bound, sensitivity."""
    stable = np.asarray(table["stable"], dtype=bool)
    n = int(stable.size)
    k = int(stable.sum())
    lo, hi = clopper_pearson(k, n)
    x = np.column_stack([table[name] for name in varied])
    rho = sensitivity.spearman(x, table[sensitivity_output])
    ranked = sensitivity.ranking(varied, rho)
    failed = int(np.count_nonzero(~np.isfinite(np.asarray(table["spectral_abscissa"], dtype=float))))
    spreads = {name: spread(table[name]) for name in ("spectral_abscissa", "gain_bound") if name in table}
    return {
        "samples": n,
        "stable_samples": k,
        "stable_probability": k / n,
        "ci95": [lo, hi],
        "ci_method": CI_METHOD,
        **spreads,
        "sensitivity": {name: value for name, value in ranked},
        "sensitivity_method": f"{sensitivity.METHOD} with {sensitivity_output}",
        "failed_samples": failed,
    }


class ColumnStore:
    """Columns of every sample of a sweep, filled chunk by chunk in any order (preallocated: 8 bytes per float).

    What the driver keeps for the summary (``SweepConfig.summary_columns``): the
    median, the ranks for Spearman's rho and the histograms need every value.
    """

    def __init__(self, samples: int, kinds: Mapping[str, str]) -> None:
        dtypes = {"float": np.float64, "int": np.int64, "bool": np.bool_}
        self.samples = samples
        self.columns = {name: np.empty(samples, dtype=dtypes[kind]) for name, kind in kinds.items()}
        self.filled = 0

    def add(self, start: int, table: Mapping[str, np.ndarray]) -> None:
        """Store the rows ``start ..`` of every column from ``table`` (a chunk's columns)."""
        n = -1
        for name, column in self.columns.items():
            values = np.asarray(table[name])
            n = values.shape[0]
            column[start : start + n] = values
        self.filled += n

    def table(self) -> dict[str, np.ndarray]:
        """The full columns; ``ValueError`` unless every sample was stored."""
        if self.filled != self.samples:
            raise ValueError(f"{self.filled} of {self.samples} samples stored")
        return self.columns


def histogram_bins(n: int, most: int = 50) -> int:
    """Rice's rule ``ceil(2 n^(1/3))`` bins for ``n`` values, between 5 and ``most``."""
    return int(min(most, max(5, math.ceil(2.0 * max(n, 1) ** (1.0 / 3.0)))))


def histogram_figure(values: np.ndarray, label: str, split: np.ndarray | None = None, bins: int | None = None):
    """A histogram figure of the finite ``values``; with ``split`` (bool) stable/unstable stacked.

    Counts are whole samples (integer ticks); the x ticks are few and in
    scientific notation past 1e4, so they never run into each other.  Only the
    groups that have samples get a legend entry (below the axes); the title
    says how many samples are drawn and how many are not finite.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    from halfcar_sym.plotting.layout import legend_outside

    v = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(v)
    n_finite = int(finite.sum())
    fig = Figure(figsize=(6.0, 3.8), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    if n_finite:
        lo, hi = float(v[finite].min()), float(v[finite].max())
        if hi <= lo:  # every value the same (e.g. a zero-width sweep): one narrow bin around it
            half = max(abs(lo) * 1e-3, 1e-12)
            lo, hi = lo - half, hi + half
        edges = np.linspace(lo, hi, (bins or histogram_bins(n_finite)) + 1)
        if split is None:
            ax.hist(v[finite], bins=edges, color="tab:blue", edgecolor="white", linewidth=0.5)
        else:
            s = np.asarray(split, dtype=bool)
            groups = [(name, color, v[finite & mask]) for name, color, mask in
                      (("stable", "tab:green", s), ("unstable", "tab:red", ~s))]
            groups = [(name, color, x) for name, color, x in groups if x.size]
            ax.hist([x for _, _, x in groups], bins=edges, stacked=True, color=[c for _, c, _ in groups],
                    edgecolor="white", linewidth=0.5,
                    label=[f"{name} ({x.size} samples)" for name, _, x in groups])
            legend_outside(fig, *ax.get_legend_handles_labels(), max_ncol=2)
    ax.xaxis.set_major_locator(MaxNLocator(nbins=6))
    ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useMathText=True)
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel(label)
    ax.set_ylabel("samples per bin")
    missing = v.size - n_finite
    ax.set_title(f"{n_finite} of {v.size} samples" + (f" ({missing} not finite, not drawn)" if missing else ""),
                 fontsize=9)
    ax.grid(alpha=0.3)
    return fig


def write_histograms(table: Mapping[str, np.ndarray], out: Path, columns: Mapping[str, str]) -> list[Path]:
    """PNG histograms ``hist_<column>.png`` of each ``columns`` entry (``{column: axis label}``)."""
    from halfcar_sym.core.io import save_figure

    files = []
    for column, label in columns.items():
        split = table["stable"] if column == "spectral_abscissa" else None
        fig = histogram_figure(table[column], label, split)
        files.append(save_figure(fig, Path(out) / f"hist_{column}.png"))
    return files


__all__ = [
    "CI_METHOD", "ColumnStore", "clopper_pearson", "histogram_bins", "histogram_figure", "spread", "summarise",
    "write_histograms",
]
