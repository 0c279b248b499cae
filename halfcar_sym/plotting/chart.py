"""The stability chart as a figure: stable cells shaded, crossing curves drawn (matplotlib, Agg backend)."""

from __future__ import annotations

import numpy as np

from halfcar_sym.core.loader import Model
from halfcar_sym.stability.chart import ChartResult
from halfcar_sym.stability.crossing import crossing_curves

#: Crossing curves per gain branch beyond which the figure could not tell them apart (a long delay window).
MAX_CURVES = 60


def _curve_segments(gains: np.ndarray, delays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """NaN-separated polyline through ``(gains, delays)``, broken where the phase wraps (a jump in delay)."""
    g = np.array(gains, dtype=float)
    t = np.array(delays, dtype=float)
    jump = np.abs(np.diff(t)) > 0.25 * (np.nanmax(t) - np.nanmin(t) + 1e-300) if t.size > 1 else np.zeros(0, bool)
    cut = np.nonzero(jump)[0] + 1
    return np.insert(g, cut, np.nan), np.insert(t, cut, np.nan)


def _uniform(x: np.ndarray) -> bool:
    if x.size < 3:
        return x.size == 2 and x[1] > x[0]
    d = np.diff(x)
    return bool(np.all(d > 0) and np.ptp(d) <= 1e-9 * abs(d.mean()))


def real_root_gain(model: Model, p: np.ndarray, margin: float, delays: np.ndarray) -> np.ndarray | None:
    """Gain (model's unit) at which ``s = -margin`` is a root, for each delay in s; ``None`` if ``Q(-margin) = 0``.

    ``P(-A) + g e^(A tau) Q(-A) = 0`` gives ``g = -e^(-A tau) P(-A) / Q(-A)``: for ``A = 0`` the
    vertical line ``g = -P(0)/Q(0)`` (every delay), for ``A > 0`` a curve the real root crosses.
    """
    P, Q = model.kernels.char_coeffs(p)
    q = float(np.polyval(Q, -margin))
    if q == 0.0:
        return None
    return -float(np.polyval(P, -margin)) / q * np.exp(-margin * np.asarray(delays, dtype=float))


def _draw_real_root_boundary(ax, model: Model, p: np.ndarray, margin: float, t_lo: float, t_hi: float, window,
                             unit: str) -> None:
    """The curve where a real root sits on ``Re s = -margin``, labelled with what it is."""
    ts = np.linspace(t_lo, t_hi, 201)
    g = real_root_gain(model, p, margin, ts)
    if g is None or not np.any((g >= window[0]) & (g <= window[1])):
        return
    if margin == 0.0:
        label = f"real root at s = 0 (every tau): g = -P(0)/Q(0) = {g[0]:.6g} {unit}"
    else:
        a = f"{margin:g}"
        label = (f"real root at s = -{a}: g = -e^(-{a} tau) P(-{a})/Q(-{a}), "
                 f"{g[0]:.6g} {unit} at tau = {t_lo:g} s")
    ax.plot(g, ts, color="tab:red", linewidth=1.2, label=label)


def _shade_stable(ax, result: ChartResult) -> None:
    """The stable cells, shaded (an image on a uniform grid, a mesh otherwise), with their legend entry."""
    from matplotlib.colors import ListedColormap

    g, t = result.gains, result.delays
    order_t = np.argsort(t)
    stable = (result.counts[:, order_t] == 0).T.astype(float)
    shade = "#a6dba0"
    mask = np.where(stable > 0, 1.0, np.nan)
    cmap = ListedColormap([shade])
    ts = t[order_t]
    if _uniform(g) and _uniform(ts):
        dg = (g.max() - g.min()) / (g.size - 1)
        dt = (ts[-1] - ts[0]) / (ts.size - 1)
        extent = (float(g.min()) - dg / 2, float(g.max()) + dg / 2, float(ts[0]) - dt / 2, float(ts[-1]) + dt / 2)
        ax.imshow(mask, origin="lower", extent=extent, aspect="auto", cmap=cmap, vmin=0, vmax=1, interpolation="none")
    else:
        ax.pcolormesh(g, ts, mask, cmap=cmap, vmin=0.0, vmax=1.0, shading="nearest", rasterized=True)
    line = f"-{result.margin:g} 1/s" if result.margin else "0"
    ax.plot([], [], color=shade, linewidth=8, label=f"stable: every root has Re s < {line}")


def _draw_crossing_curves(ax, model: Model, p: np.ndarray, result: ChartResult, unit: str) -> None:
    """Margin 0: the crossing curves ``T_k(w)`` on both gain branches inside the window, and the
    delay-independent bound."""
    g_lo, g_hi = float(result.gains.min()), float(result.gains.max())
    t_lo, t_hi = float(result.delays.min()), float(result.delays.max())
    top = max(abs(g_lo), abs(g_hi)) * 1.02
    w = np.geomspace(1e-3, 1e4, 40001)
    gain_only = crossing_curves(model, p, w, n_k=1).gain
    w_top = float(w[gain_only <= top].max()) if np.any(gain_only <= top) else 0.0
    n_k = int(np.ceil(t_hi * w_top / (2 * np.pi))) + 1
    drawn = n_k <= MAX_CURVES
    curves = crossing_curves(model, p, w, n_k=n_k if drawn else 0)
    keep = curves.gain <= top
    labelled = False
    if not drawn:
        ax.plot([], [], color="black", linewidth=0.8,
                label=f"crossing curves T_k(w) not drawn: {n_k} per branch, denser than the figure shows")
    for sign, branch in ((1.0, curves.delay_positive), (-1.0, curves.delay_negative)):
        for k in range(branch.shape[0]):
            tk = np.where(keep & (branch[k] >= t_lo) & (branch[k] <= t_hi), branch[k], np.nan)
            if np.all(np.isnan(tk)):
                continue
            xs, ys = _curve_segments(sign * curves.gain, tk)
            ax.plot(xs, ys, color="black", linewidth=0.8, label=None if labelled else "crossing curves T_k(w)")
            labelled = True
    if result.delay_independent_gain is not None:
        gd = result.delay_independent_gain
        for x in (-gd, gd):
            if g_lo <= x <= g_hi:
                ax.axvline(x, color="tab:blue", linestyle=":", linewidth=1.0)
        ax.plot([], [], color="tab:blue", linestyle=":", label=f"|g| = {gd:.4g} {unit} (delay-independent bound)")


def chart_figure(
    model, p: np.ndarray, result: ChartResult, mark: tuple[float, float] | None = None, mark_label: str = "marked point"
):
    """Figure of ``result``: shaded stable region, crossing curves (margin 0) or crossing points, boundaries.

    ``mark``: a ``(g, tau)`` drawn as a star, labelled ``mark_label (g, tau)`` (if inside the window).
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from halfcar_sym.plotting.layout import fit_text, legend_outside

    unit = model.kernels.GAIN_UNIT
    g, t = result.gains, result.delays
    g_lo, g_hi, t_lo, t_hi = float(g.min()), float(g.max()), float(t.min()), float(t.max())
    fig = Figure(figsize=(8.0, 6.2), layout="constrained")
    ax = fig.add_subplot()
    _shade_stable(ax, result)
    if result.margin == 0.0:
        _draw_crossing_curves(ax, model, p, result, unit)
    else:
        ev_g = np.repeat(g, np.diff(result.event_start))
        ax.plot(ev_g, result.event_delay, ".", color="black", markersize=1.5,
                label=f"delays at which a root crosses Re s = -{result.margin:g} (per grid gain)")
    _draw_real_root_boundary(ax, model, p, result.margin, t_lo, t_hi, (g_lo, g_hi), unit)
    if mark is not None and g_lo <= mark[0] <= g_hi and t_lo <= mark[1] <= t_hi:
        ax.plot(*mark, marker="*", color="tab:orange", markersize=13, markeredgecolor="black", linestyle="none",
                label=f"{mark_label} ({mark[0]:.6g} {unit}, {mark[1]:g} s)")
    ax.set_xlim(g_lo, g_hi)
    ax.set_ylim(t_lo, t_hi)
    ax.set_xlabel(f"gain g ({unit})")
    ax.set_ylabel("delay tau (s)")
    title = f"{model.name}: stability chart"
    if result.margin:
        title += f", margin {result.margin:g} 1/s"
    title += f" (stable fraction of the cells {result.stable_fraction:.3f})"
    ax.set_title(fit_text(fig, title, 12, margin_in=1.2), fontsize=12)
    legend_outside(fig, *ax.get_legend_handles_labels(), max_ncol=2)
    return fig
