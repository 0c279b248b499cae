"""Stability charts by D-subdivision against the spectral abscissa, closed forms and degenerate cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from halfcar_sym import load_model
from halfcar_sym.core.errors import SizeLimitError
from halfcar_sym.stability.chart import chart, is_stable, stable_delay_intervals, unstable_count
from halfcar_sym.stability.crossing import delay_independent_gain
from halfcar_sym.stability.roots import rightmost_roots, spectral_abscissa


def _random_points(rng, n, g_range, tau_range):
    return zip(rng.uniform(*g_range, n), rng.uniform(*tau_range, n))


@pytest.mark.parametrize("name", ["halfcar", "halfcar-paper"])
def test_chart_verdict_equals_sign_of_spectral_abscissa(name, request):
    """200 random (g, tau) of the paper's window and beyond, away from boundaries (|abscissa| > 1e-3 1/s)."""
    model = request.getfixturevalue(name.replace("-", "_"))
    p = model.parameters()
    rng = np.random.default_rng(20240611)
    checked = 0
    unstable = 0
    for g, tau in _random_points(rng, 230, (-2.6e5, 2.6e5), (0.0, 0.15)):
        r = rightmost_roots(model, p, g, tau, count=12)
        if abs(r.spectral_abscissa) < 1e-3 or r.roots[-1].real >= 0:
            continue
        assert is_stable(model, p, g, tau) == (r.spectral_abscissa < 0), (g, tau, r.spectral_abscissa)
        # the count itself, not only the verdict
        assert unstable_count(model, p, g, tau) == int(np.sum(r.roots.real >= 0)), (g, tau)
        checked += 1
        unstable += r.spectral_abscissa > 0
    assert checked >= 200 and 40 < unstable < checked - 40


@pytest.mark.parametrize("margin", [0.5, 2.0])
def test_margin_verdict_equals_spectral_abscissa_below_minus_margin(halfcar, margin):
    p = halfcar.parameters()
    rng = np.random.default_rng(7)
    checked = 0
    for g, tau in _random_points(rng, 110, (-2.6e5, 2.6e5), (0.0, 0.15)):
        r = rightmost_roots(halfcar, p, g, tau, count=16)
        if abs(r.spectral_abscissa + margin) < 1e-3 or r.roots[-1].real >= -margin:
            continue
        assert unstable_count(halfcar, p, g, tau, margin) == int(np.sum(r.roots.real >= -margin)), (g, tau)
        checked += 1
    assert checked >= 100


def test_margin_search_on_the_oscillator(oscillator):
    p = oscillator.parameters()
    rng = np.random.default_rng(11)
    for g, tau in _random_points(rng, 60, (-1.5, 1.5), (0.0, 15.0)):
        r = rightmost_roots(oscillator, p, g, tau, count=16)
        if abs(r.spectral_abscissa + 0.03) < 1e-4:
            continue
        assert unstable_count(oscillator, p, g, tau, 0.03) == int(np.sum(r.roots.real >= -0.03)), (g, tau)


def test_chart_grid_equals_pointwise_counts(halfcar):
    p = halfcar.parameters()
    gains = np.linspace(-2.0e5, 2.4e5, 23)
    delays = np.array([0.11, 0.0, 0.03, 0.051, 0.02, 0.08])  # unsorted on purpose
    for margin in (0.0, 0.5):
        result = chart(halfcar, p, gains, delays, margin)
        assert result.counts.shape == (23, 6) and result.counts.min() >= 0
        for i, g in enumerate(gains):
            for j, tau in enumerate(delays):
                assert result.counts[i, j] == unstable_count(halfcar, p, g, tau, margin)
            assert result.count_at_zero[i] == unstable_count(halfcar, p, g, 0.0, margin)
        assert result.stable_fraction == pytest.approx(np.mean(result.counts == 0))


def _oscillator_closed_form_count(zeta, wn, g, tau):
    """Unstable roots of s^2 + 2 zeta wn s + wn^2 + g e^{-s tau} by explicit crossing formulas."""
    n0 = 0 if g > -(wn**2) else 1  # tau = 0: s^2 + 2 zeta wn s + (wn^2 + g)
    if g == 0:
        return n0
    a = wn**2 * (1 - 2 * zeta**2)
    disc = a * a - (wn**4 - g * g)
    count = n0
    if disc < 0:
        return count
    for sign in (1.0, -1.0):
        z = a + sign * math.sqrt(disc)
        if z <= 0:
            continue
        w = math.sqrt(z)
        # e^{-i w tau} = -(wn^2 - w^2 + 2 i zeta wn w) / g
        phase = math.atan2(-2 * zeta * wn * w / g, -(wn**2 - w**2) / g)
        theta = (-phase) % (2 * math.pi)
        k_passed = math.floor((w * tau - theta) / (2 * math.pi)) + 1 if w * tau > theta else 0
        count += (2 if sign > 0 else -2) * k_passed
    return count


def test_oscillator_chart_equals_closed_form(oscillator):
    zeta, wn = 0.05, 1.0
    p = oscillator.parameters(zeta=zeta, wn=wn)
    gains = np.linspace(-1.5, 1.5, 301)
    delays = np.linspace(0.0, 20.0, 401)
    result = chart(oscillator, p, gains, delays)
    expected = np.array([[_oscillator_closed_form_count(zeta, wn, g, t) for t in delays] for g in gains])
    assert np.array_equal(result.counts, expected)
    assert 0.05 < result.stable_fraction < 0.5
    # delay-independent gain of the oscillator: min |P(i w)| = 2 zeta wn^2 sqrt(1 - zeta^2)
    assert result.delay_independent_gain == pytest.approx(2 * zeta * wn**2 * math.sqrt(1 - zeta**2), rel=1e-12)
    assert result.delay_independent_frequency == pytest.approx(wn * math.sqrt(1 - 2 * zeta**2), rel=1e-8)


def test_stable_interval_ends_are_exact_crossings(halfcar):
    """At an interior interval end the spectral abscissa is 0 (or -margin), to 1e-7."""
    p = halfcar.parameters()
    for g in (-1.2e5, 1.0e5, 1.2e5, 2.0e5):
        for margin in (0.0, 0.5):
            intervals = stable_delay_intervals(halfcar, p, g, 0.12, margin)
            assert intervals
            ends = [t for iv in intervals for t in iv if 0.0 < t < 0.12]
            assert ends
            for t in ends:
                assert spectral_abscissa(halfcar, p, g, t) == pytest.approx(-margin, abs=1e-7)
            for lo, hi in intervals:
                assert spectral_abscissa(halfcar, p, g, 0.5 * (lo + hi)) < -margin


def test_chart_column_intervals_match_function(halfcar):
    p = halfcar.parameters()
    gains = np.array([-1.0e5, 1.0e5, 1.6e5])
    result = chart(halfcar, p, gains, np.linspace(0.0, 0.11, 12))
    for i, g in enumerate(gains):
        assert result.stable_delay_intervals(i) == stable_delay_intervals(halfcar, p, g, 0.11)


def test_zero_gain_is_the_passive_system(halfcar, oscillator):
    p = halfcar.parameters()
    result = chart(halfcar, p, np.array([0.0]), np.linspace(0.0, 1.0, 50))
    assert np.all(result.counts == 0) and result.event_delay.size == 0
    # undamped oscillator at g = 0: roots +-i wn on the axis for every delay, counted as not stable
    p0 = oscillator.parameters(zeta=0.0)
    assert all(unstable_count(oscillator, p0, 0.0, t) == 2 for t in (0.0, 0.3, 5.0))
    assert spectral_abscissa(oscillator, p0, 0.0, 0.3) == pytest.approx(0.0, abs=1e-12)


def test_static_boundary_is_delay_independent(halfcar):
    """s = 0 is a root at g = -P(0)/Q(0) = -ke for every tau; below it a real root s > 0 at every tau."""
    p = halfcar.parameters()
    ke = halfcar.as_dict(p)["ke"]
    for tau in (0.0, 0.01, 0.05, 0.11):
        assert unstable_count(halfcar, p, -ke, tau) >= 1
        assert unstable_count(halfcar, p, -1.001 * ke, tau) >= 1
        r = rightmost_roots(halfcar, p, -1.001 * ke, tau, count=6)
        assert any(z.imag == 0 and z.real > 0 for z in r.roots)
    assert is_stable(halfcar, p, -0.999 * ke, 0.0) and is_stable(halfcar, p, -0.999 * ke, 0.01)
    assert stable_delay_intervals(halfcar, p, -1.001 * ke, 0.11) == []


def test_tangency_at_the_delay_independent_gain(halfcar):
    """At g = min G(w) the crossing polynomial has a double root: no net change; just above, a thin gap."""
    p = halfcar.parameters()
    g_min, w_min = delay_independent_gain(halfcar, p)
    delays = np.linspace(0.0, 0.3, 601)
    below = chart(halfcar, p, np.array([g_min * (1 - 1e-9)]), delays)
    at = chart(halfcar, p, np.array([g_min]), delays)
    above = chart(halfcar, p, np.array([g_min * (1 + 1e-3)]), delays)
    assert below.event_delay.size == 0 and np.all(below.counts == 0)
    assert np.all(at.counts == 0)  # a touching pair never enters the right half plane
    taus, ws, changes = above.column_events(0)
    assert taus.size >= 2 and set(changes.tolist()) == {2, -2}
    assert np.allclose(ws, w_min, rtol=0.05)
    # above the bound, unstable only in thin windows around the tangency delays
    assert 0 < np.sum(above.counts > 0) < 0.1 * delays.size


def test_undamped_body_makes_q_vanish_on_the_axis(halfcar):
    """csf = csr = 0: Q(i w) has real zeros; no crossing there, and the chart still matches the roots."""
    p = halfcar.parameters(csf=0.0, csr=0.0)
    _, Q = halfcar.kernels.char_coeffs(p)
    zq = [z for z in np.roots(Q) if abs(z.real) < 1e-9 * abs(z)]
    assert zq  # Q has imaginary roots
    rng = np.random.default_rng(3)
    checked = 0
    for g, tau in _random_points(rng, 40, (-1.4e5, 2.5e5), (0.0, 0.12)):
        r = rightmost_roots(halfcar, p, g, tau, count=12)
        if abs(r.spectral_abscissa) < 1e-3:
            continue
        assert unstable_count(halfcar, p, g, tau) == int(np.sum(r.roots.real >= 0)), (g, tau)
        checked += 1
    assert checked >= 30


def test_bad_input_raises(halfcar):
    p = halfcar.parameters()
    with pytest.raises(ValueError):
        unstable_count(halfcar, p, 1.0, -0.1)
    with pytest.raises(ValueError):
        is_stable(halfcar, p, math.nan, 0.1)
    with pytest.raises(ValueError):
        chart(halfcar, p, np.array([1.0]), np.array([0.1]), margin=-1.0)


def test_scan_command_writes_files_and_json(tmp_path):
    import json

    from tests.cli_helpers import run_inline

    out = tmp_path / "scan"
    proc = run_inline(
        "scan", "--gain", "-2.4e5", "2.4e5", "--delay", "0", "0.11", "--grid", "41", "23", "--out", str(out), "--json"
    )
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["delay_independent_gain"] == pytest.approx(71636.95, rel=1e-6)
    assert len(data["columns"]) == 41 and 0 < data["stable_fraction"] < 1
    names = sorted(p.name for p in out.iterdir())
    assert names == [".halfcar-output.json", "chart.csv", "chart.npz", "crossings.csv", "intervals.csv", "scan.png"]
    grid = np.load(out / "chart.npz")
    assert grid["counts"].shape == (41, 23)
    column = data["columns"][30]
    assert column["stable_delay_intervals"] == [
        list(iv) for iv in stable_delay_intervals(_halfcar(), _halfcar().parameters(), column["gain"], 0.11)
    ]
    bad = run_inline("scan", "--gain", "1", "-1", "--delay", "0", "0.1", "--out", str(tmp_path / "bad"))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and not (tmp_path / "bad").exists()


def _halfcar():
    from halfcar_sym import load_model

    return load_model("halfcar")


def test_gain_whose_crossing_polynomial_overflows_is_refused(halfcar):
    """g^2 |Q(i w)|^2 at g = 1e150 is about 1e319: refused, not a chart of wrong counts."""
    from halfcar_sym.core.errors import InputError

    p = halfcar.parameters()
    _, Q = halfcar.kernels.char_coeffs(p)
    assert 1e300 * float(Q[-1]) ** 2 > np.finfo(float).max  # the constant term of g^2 |Q|^2 alone
    delays = np.array([0.0, 0.1])
    with pytest.raises(InputError, match=r"gain 1e\+150: the crossing polynomial"):
        chart(halfcar, p, np.array([-1e150, 1e150]), delays)
    with pytest.raises(InputError, match="overflows"):
        unstable_count(halfcar, p, 1e200, 0.05)


def test_scan_text_when_s_zero_is_always_a_root(tmp_path):
    """ksf = 0: P(0) = Q(0) = ke ksf ksr (Lf + Lr)^2 (times ke for P) = 0, so s = 0 is a root for every g.

    The summary once said "s = 0 is a root for every delay at g = inf N/m".
    """
    from tests.cli_helpers import run_inline

    res = run_inline("scan", "--gain", "-2e5", "2e5", "--delay", "0", "0.1", "--grid", "3", "3", "--param", "ksf=0",
                  "--out", str(tmp_path / "o"))
    assert res.returncode == 0, res.stderr
    assert "g = inf" not in res.stdout
    assert "s = 0 is a root for every gain and delay (P(0) = Q(0) = 0)" in res.stdout
    assert "stable fraction of the cells: 0.0000" in res.stdout


@pytest.mark.parametrize(
    ("gains", "needle"),
    [
        (("-1e30", "1e30"), "a count holds at most"),  # about 2e12 crossings below 0.1 s
        (("1e49", "1e50"), "beyond what float64 can evaluate"),  # crossings near 1e24 rad/s
        (("1e99", "1e100"), "beyond what float64 can evaluate"),  # once reported as stable: no crossing found
    ],
)
def test_scan_refuses_gains_whose_crossings_cannot_be_counted(gains, needle, tmp_path, capsys):
    """At huge ``|g| tau`` the counts overflowed int64 (stable_fraction 1.0) or no crossing was found at all."""
    from halfcar_sym.cli import main

    code = main(["scan", "--gain", *gains, "--delay", "0", "0.1", "--grid", "5", "5", "--out", str(tmp_path / "s")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and needle in err
    assert not (tmp_path / "s").exists()


_WINDOWS = {"halfcar": (3e5, 0.3), "halfcar-paper": (3e5, 0.3), "oscillator": (3.0, 20.0),
            "delayed-resonator": (3e4, 0.2)}


@settings(max_examples=150, deadline=None)
@given(name=st.sampled_from(sorted(_WINDOWS)), u=st.floats(-1.0, 1.0), v=st.floats(0.0, 1.0),
       log_margin=st.floats(-2.0, 2.0))
def test_a_count_with_a_margin_equals_the_charts_trace(name: str, u: float, v: float, log_margin: float) -> None:
    """Two methods for one count of roots with Re s >= -alpha: ``unstable_count`` shifts s = z - alpha and counts
    the margin-0 crossings at the gain g e^{alpha tau}; the chart traces the crossings of Re s = -alpha along the
    delay (``stability.margin``).  Margins 0.01-100 1/s, counts of 0 to 1e12 (beyond: both refuse)."""
    model = load_model(name)
    p = model.parameters()
    G, T = _WINDOWS[name]
    g, tau, alpha = u * G, v * T, 10.0 ** log_margin
    try:
        traced = int(chart(model, p, np.array([g]), np.array([tau]), alpha, compiled=True).counts[0, 0])
    except SizeLimitError:
        with pytest.raises(SizeLimitError):
            unstable_count(model, p, g, tau, alpha)
        return
    assert unstable_count(model, p, g, tau, alpha) == traced


def test_a_margin_count_beyond_an_int64_is_refused_not_wrapped(oscillator) -> None:
    """x'' + 0.1 x' + x + g x(t - tau): with a margin alpha the roots of the chain e^{-s tau} ~ -s^2 / g have
    Re s >= -alpha up to |s| ~ sqrt(g) e^{alpha tau / 2}: about 1e50 of them at alpha 12.67 1/s, tau 17.94 s.
    The chart's tail took the floor of that number as an int64, which wrapped, and counted 8."""
    p = oscillator.parameters()
    g, tau, alpha = 0.750573, 17.9443, 12.67
    with pytest.raises(SizeLimitError):
        chart(oscillator, p, np.array([g]), np.array([tau]), alpha, compiled=True)
    with pytest.raises(SizeLimitError):
        unstable_count(oscillator, p, g, tau, alpha)
    # at 5 s the same chain has about 7.9e13 roots there: still too many to hold, and said so
    with pytest.raises(SizeLimitError, match="7.87e"):
        chart(oscillator, p, np.array([g]), np.array([5.0]), alpha, compiled=True)
