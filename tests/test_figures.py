"""Figures keep their data visible: legends outside the axes, titles inside the figure, readable ticks.

Geometry is checked in display coordinates after an Agg draw, so no image is
compared: every legend's box must miss every axes' data area, every title and
legend must lie inside the figure, and neighbouring x tick labels must not
touch.  The numbers drawn are compared with an independent source: the
``frf.csv`` the command writes (phase), and the chart's own root-crossing
events (the real-root boundary of a margin chart).
"""

from __future__ import annotations

import csv

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402

from halfcar_sym.cli import frf as frf_command  # noqa: E402
from halfcar_sym.cli import main  # noqa: E402
from halfcar_sym.plotting.chart import chart_figure  # noqa: E402
from halfcar_sym.plotting.simulation import history_figure  # noqa: E402
from halfcar_sym.report.figures import HISTORY_PANELS, histories_figure, objective_figure  # noqa: E402
from halfcar_sym.stability.chart import chart  # noqa: E402
from halfcar_sym.sweep.summary import histogram_figure  # noqa: E402
from halfcar_sym.timedomain.simulate import TimeHistory  # noqa: E402

#: Display pixels a box may poke past an edge (antialiasing, rounding).
SLACK = 1.0


def _draw(fig):
    """Lay out and draw ``fig`` with Agg at the dpi ``save_figure`` uses; its renderer."""
    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    fig.set_dpi(120)
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def _legends(fig) -> list:
    return list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]


def _overlap(a, b) -> float:
    """Area (px^2) shared by two display boxes."""
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0.0) * max(h, 0.0)


def _inside(box, outer) -> bool:
    return (box.x0 >= outer.x0 - SLACK and box.x1 <= outer.x1 + SLACK
            and box.y0 >= outer.y0 - SLACK and box.y1 <= outer.y1 + SLACK)


def assert_nothing_hidden(fig) -> None:
    """Legends off every axes, and legends, titles and axis labels inside the figure."""
    renderer = _draw(fig)
    page = fig.bbox
    for legend in _legends(fig):
        box = legend.get_window_extent(renderer)
        assert _inside(box, page), f"legend {box} leaves the figure {page}"
        for ax in fig.axes:
            assert _overlap(box, ax.get_window_extent(renderer)) == 0.0, "a legend covers an axes' data area"
    texts = [t for ax in fig.axes for t in (ax.title, ax.xaxis.label, ax.yaxis.label)]
    if fig._suptitle is not None:
        texts.append(fig._suptitle)
    for text in texts:
        if text.get_text():
            box = text.get_window_extent(renderer)
            assert _inside(box, page), f"{text.get_text()!r} is cut at the figure's edge ({box} vs {page})"


def assert_xticks_apart(ax) -> None:
    """Visible x tick labels of ``ax`` do not overlap each other."""
    renderer = _draw(ax.figure)
    boxes = sorted((t.get_window_extent(renderer) for t in ax.get_xticklabels() if t.get_visible() and t.get_text()),
                   key=lambda b: b.x0)
    assert len(boxes) >= 2
    for left, right in zip(boxes, boxes[1:]):
        assert left.x1 < right.x0, "x tick labels overlap"


def _labels(fig) -> list[str]:
    return [t.get_text() for legend in _legends(fig) for t in legend.get_texts()]


# --- the stability chart -------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_chart(halfcar):
    p = halfcar.parameters()
    result = chart(halfcar, p, np.linspace(-2.5e5, 2.5e5, 41), np.linspace(0.0, 0.12, 31), 0.0)
    return halfcar, p, result


def test_chart_legend_leaves_the_stable_region_visible(paper_chart):
    """Fig. 2: the legend used to sit on the stable region near g = 1e5 N/m, tau = 0.10-0.12 s."""
    model, p, result = paper_chart
    fig = chart_figure(model, p, result, (-155000.0, 0.02))
    assert_nothing_hidden(fig)
    assert any("-P(0)/Q(0) = -150000" in label for label in _labels(fig))


def test_chart_of_a_long_delay_window_draws_no_curve_it_cannot_show(halfcar):
    """Over 0..1e6 s a branch has millions of crossing curves (k up to tau w / 2 pi): none drawn, and said so."""
    import tracemalloc

    p = halfcar.parameters()
    result = chart(halfcar, p, np.linspace(-2e5, 2e5, 20), np.linspace(0.0, 1e6, 20))
    tracemalloc.start()
    fig = chart_figure(halfcar, p, result)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    black = [ln for ln in fig.axes[0].lines if ln.get_color() == "black" and len(ln.get_xdata()) > 0]
    assert black == []
    assert any("not drawn" in label for label in _labels(fig))
    assert peak < 200e6  # bytes: drawing 400 curves of 40 001 points took over 1 GB


def test_chart_marks_the_callers_point_with_the_callers_label(oscillator):
    """The marked point used to be labelled "paper's optimum" for any model; the label is the caller's now."""
    p = oscillator.parameters()
    result = chart(oscillator, p, np.linspace(-0.5, 0.5, 11), np.linspace(0.0, 2.0, 11), 0.0)
    fig = chart_figure(oscillator, p, result, (0.1, 0.4), "design point")
    assert_nothing_hidden(fig)
    assert "design point (0.1 1/s^2, 0.4 s)" in _labels(fig)
    assert not any("paper" in label for label in _labels(fig))


def test_margin_chart_names_its_real_root_boundary(halfcar):
    """With margin A the real root crosses Re s = -A on g = -e^(-A tau) P(-A)/Q(-A), not at g = -P(0)/Q(0).

    The red curve is checked against the chart's own w = 0 crossing events (a 1-D
    search with bisection in ``margin.py``): each lies on it.
    """
    p = halfcar.parameters()
    margin = 0.5
    result = chart(halfcar, p, np.linspace(-1.6e5, -1.3e5, 31), np.linspace(0.0, 0.12, 13), margin)
    fig = chart_figure(halfcar, p, result)
    assert_nothing_hidden(fig)
    labels = _labels(fig)
    assert not any("s = 0" in label for label in labels)
    assert any(label.startswith("real root at s = -0.5: g = -e^(-0.5 tau) P(-0.5)/Q(-0.5)") for label in labels)
    (line,) = [ln for ln in fig.axes[0].get_lines() if str(ln.get_label()).startswith("real root")]
    g_line, t_line = (np.asarray(a, dtype=float) for a in line.get_data())
    ev_g = np.repeat(result.gains, np.diff(result.event_start))
    real = result.event_frequency == 0.0
    assert real.sum() >= 5
    for g, tau in zip(ev_g[real], result.event_delay[real]):
        assert g == pytest.approx(np.interp(tau, t_line, g_line), rel=1e-6)
    # at tau = 0 the boundary is where P(-A) + g Q(-A) vanishes, here about 388 N/m right of -ke
    P, Q = halfcar.kernels.char_coeffs(p)
    assert np.polyval(P, -margin) + g_line[0] * np.polyval(Q, -margin) == pytest.approx(0.0, abs=1e-6 * np.polyval(
        P, -margin))
    assert g_line[0] != pytest.approx(-150000.0, abs=100.0)


# --- frequency response ------------------------------------------------------------------------------------


def test_frf_figure_draws_the_csv_phase(tmp_path, monkeypatch):
    """``frf.png`` has a phase panel whose lines are the phase columns of ``frf.csv``, and a legend off the data."""
    figures = []
    real_save = frf_command.save_figure

    def keep(fig, path, *args, **kwargs):
        figures.append(fig)
        return real_save(fig, path, *args, **kwargs)

    monkeypatch.setattr(frf_command, "save_figure", keep)
    out = tmp_path / "frf"
    assert main(["frf", "--gain", "-147817", "--delay", "0.02414", "--points", "121", "--out", str(out)]) == 0
    (fig,) = figures
    assert_nothing_hidden(fig)
    with open(out / "frf.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    columns = {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}
    phase_axes = [ax for ax in fig.axes if ax.get_ylabel() == "phase (deg)"]
    assert len(phase_axes) == 1
    drawn = {ln.get_gid(): ln for ln in phase_axes[0].get_lines()}
    names = [k[: -len("_phase_deg")] for k in columns if k.endswith("_phase_deg") and not k.startswith("passive_")]
    assert names == ["body_displacement", "pitch_angle", "engine_displacement"]
    for name in names:
        for kind, prefix in (("feedback", ""), ("passive", "passive_")):
            x, y = (np.asarray(a, dtype=float) for a in drawn[f"{kind}_{name}_phase_deg"].get_data())
            keep_points = np.isfinite(y)
            np.testing.assert_allclose(x[keep_points], columns["frequency_hz"], rtol=1e-9)
            np.testing.assert_allclose(y[keep_points], columns[f"{prefix}{name}_phase_deg"], rtol=1e-8, atol=1e-8)
            assert np.all(np.abs(np.diff(y)[np.isfinite(np.diff(y))]) <= 180.0), "a line drawn across a phase wrap"


# --- time histories ----------------------------------------------------------------------------------------


def _history(gain: float, scale: float, stopped_at: float | None = None) -> TimeHistory:
    t = np.linspace(0.0, 5.0, 2001)
    names = tuple(name for name, _ in HISTORY_PANELS)
    units = ("m/s^2", "rad/s^2", "m", "rad", "m")
    outputs = np.column_stack([scale * (k + 1) * np.cos(50.0 * t) for k in range(len(names))])
    return TimeHistory("halfcar", gain, 0.02, 5.0, 300.0, 50.0, t, outputs, np.zeros((t.size, 6)), names, units,
                       None, stopped_at, 1e-3, 20)


def test_histories_figure_legend_below_the_panels_and_long_title_kept():
    """Figs. 4-8: the legend covered the peaks of the top panel; the long title was cut at both ends."""
    runs = [("passive (g = 0)", _history(0.0, 1.0), "k-"),
            ("paper's point: g = -155000 N/m, tau = 0.02 s", _history(-155000.0, 0.5), "C3-")]
    title = ("halfcar-paper: paper's point (UNSTABLE, spectral abscissa 1.05 1/s); 300 cos(50 t) N on the engine, "
             "zero initial history")
    fig = histories_figure(runs, title)
    assert_nothing_hidden(fig)
    assert fig._suptitle.get_text().replace("\n", " ") == title


def test_objective_figure_legend_off_the_curves():
    f = np.linspace(0.0, 10.0, 201)
    curves = [("passive (g = 0)", 1e-4 / (1.0 + f), "k--"),
              ("paper's point (-155000 N/m, 0.02 s), unstable: formal", 5e-5 / (1.0 + f), "C3:"),
              ("our optimum, peak norm (-147817 N/m, 0.02414 s)", 6e-5 / (1.0 + f), "C0-")]
    fig = objective_figure(f, curves, "halfcar: objective amplitude (Fig. 3)", split_hz=2.0)
    assert_nothing_hidden(fig)
    assert sorted(_labels(fig)) == sorted([label for label, _, _ in curves] + ["2 Hz, the paper's low/high split"])


def test_simulation_figure_title_of_a_stopped_run_fits():
    run = _history(-155000.0, 1.0, stopped_at=3.14159)
    fig = history_figure("body_acceleration", run, _history(0.0, 1.0), stable=False)
    assert_nothing_hidden(fig)
    assert "stopped at t = 3.142 s" in fig.axes[0].get_title().replace("\n", " ")


# --- sweep histograms --------------------------------------------------------------------------------------


def test_histogram_counts_are_whole_samples():
    values = np.random.default_rng(3).uniform(-1.6e5, -1.35e5, 16)
    fig = histogram_figure(values, "re-optimised gain g (N/m)")
    _draw(fig)
    ticks = fig.axes[0].get_yticks()
    assert np.all(ticks == np.round(ticks))
    heights = [patch.get_height() for patch in fig.axes[0].patches]
    assert sum(heights) == 16


@pytest.mark.parametrize("lo, hi", [(-2.4e5, -0.9e5), (-162000.0, -98000.0), (2.6702e-5, 2.6714e-5), (0.0235, 0.0247)])
def test_histogram_x_labels_do_not_run_together(lo, hi):
    values = np.random.default_rng(5).uniform(lo, hi, 256)
    fig = histogram_figure(values, "re-optimised gain g (N/m)")
    assert_nothing_hidden(fig)
    assert_xticks_apart(fig.axes[0])


def test_histogram_legend_lists_only_groups_with_samples():
    values = np.random.default_rng(1).normal(-1.7, 0.1, 64)
    fig = histogram_figure(values, "spectral abscissa (1/s)", split=np.ones(64, dtype=bool))
    assert_nothing_hidden(fig)
    assert _labels(fig) == ["stable (64 samples)"]
    mixed = histogram_figure(values + 1.7, "spectral abscissa (1/s)", split=values + 1.7 < 0)
    k = int(np.sum(values + 1.7 < 0))
    assert _labels(mixed) == [f"stable ({k} samples)", f"unstable ({64 - k} samples)"]


def test_histogram_title_counts_samples_not_drawn():
    values = np.array([1.0, 2.0, np.nan, 3.0, np.inf])
    fig = histogram_figure(values, "delay-independent gain bound (N/m)")
    assert fig.axes[0].get_title() == "3 of 5 samples (2 not finite, not drawn)"
    assert sum(patch.get_height() for patch in fig.axes[0].patches) == 3
