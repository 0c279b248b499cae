"""Sizes a user can ask for: refused before any work (exit 2, one line); margins and windows that cost no more
than the grid; a margin nothing can have answered quickly (exit 3)."""

from __future__ import annotations

import contextlib
import io
import json
import math
import multiprocessing
import subprocess
import sys
import tempfile
import time
import traceback
import tracemalloc

import numpy as np
import pytest

from halfcar_sym.core import limits
from halfcar_sym.core.errors import SizeLimitError
from halfcar_sym.stability.chart import chart, stable_delay_intervals, unstable_count
from halfcar_sym.stability.crossing import crossings
from halfcar_sym.stability.roots import rightmost_roots, spectral_abscissa
from tests.cli_helpers import ROOT, run_main
from tests.test_chart import _oscillator_closed_form_count

#: Seconds a command that used to hang or run for minutes gets (start-up and numba cache loading included).
CLI_TIMEOUT = 120


def _child(conn, fn, args) -> None:
    try:
        conn.send(("ok", fn(*args)))
    except BaseException:  # noqa: BLE001 - everything goes back to the parent as text
        conn.send(("error", traceback.format_exc()))
    finally:
        conn.close()


def bounded(fn, *args, timeout: float = 60.0):
    """``fn(*args)`` in a forked process: its value, or the test fails if it raises or runs past ``timeout`` s
    (compiled loops cannot be interrupted in-process, so a regression to a hang must not stall the suite)."""
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(child, fn, args))
    proc.start()
    child.close()
    if not parent.poll(timeout):
        proc.kill()
        proc.join()
        pytest.fail(f"{fn.__name__} ran past {timeout:g} s")
    status, value = parent.recv()
    proc.join()
    if status != "ok":
        pytest.fail(value, pytrace=False)
    return value


def _run(*args: str, timeout: float = CLI_TIMEOUT) -> tuple[subprocess.CompletedProcess, float]:
    """``halfcar ARGS`` in a subprocess with a timeout (a hang fails the test instead of stalling it)."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "halfcar_sym.cli", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=timeout)
    return proc, time.perf_counter() - t0


# ----------------------------------------------------------------------------------------------
# Item 5: a margin beyond reach


def test_optimise_with_a_margin_beyond_reach_exits_3_quickly():
    """The margin search used to follow ~1e9 crossings per gain (margin 200 on a 0.2 s window) and never ended."""
    proc, seconds = _run("optimise", "--margin", "200")
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Re s <= -200" in proc.stderr and "fewest roots" in proc.stderr
    assert seconds < 60


def test_scan_with_a_margin_beyond_reach_exits_3_without_files(tmp_path):
    out = tmp_path / "scan"
    proc, seconds = _run("scan", "--gain", "-3e5", "3e5", "--delay", "0", "0.2", "--grid", "5", "5",
                         "--margin", "150", "--out", str(out))
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Re s < -150" in proc.stderr
    assert not out.exists()
    assert seconds < 60


def _argument_count(P: np.ndarray, Q: np.ndarray, g: float, tau: float, alpha: float) -> float:
    """Zeros of ``P(s) + g e^{-s tau} Q(s)`` with ``Re s > -alpha`` by the argument principle on that half plane.

    ``n/2 - (1/pi) * (change of arg f(-alpha + i w) for w = 0..inf)``: the arc at infinity adds
    ``n pi`` (``P`` dominates there, ``deg Q < deg P``).  Sampled finely where ``|P|`` and the
    delayed term are alike (around ``w_c``), coarsely where one of them dominates.
    """
    n = len(P) - 1
    w_c = math.sqrt(abs(g) * math.exp(alpha * tau) * abs(Q[0] / P[0]))
    coarse, fine = 0.2 / tau, 0.002 / tau
    w = np.concatenate([
        np.arange(0.0, 0.3 * w_c, coarse), np.arange(0.3 * w_c, 3 * w_c, fine),
        np.arange(3 * w_c, 10 * w_c + 1e3, coarse), np.geomspace(10 * w_c + 1e3, 1e7 * (w_c + 1e3), 4000),
    ])
    s = -alpha + 1j * w
    f = np.polyval(P, s) + g * np.exp(-s * tau) * np.polyval(Q, s)
    steps = np.angle(f[1:] / f[:-1])
    assert np.abs(steps).max() < 2.0  # sampled finely enough to follow the argument
    to_limit = np.angle(np.exp(1j * (n * np.pi / 2 + np.angle(P[0]))) / f[-1])
    return n / 2 - (steps.sum() + to_limit) / np.pi


@pytest.mark.parametrize(("alpha", "g", "tau"), [(5.0, 1.3e5, 0.11), (20.0, 3e5, 0.2), (40.0, -1e5, 0.17),
                                                 (80.0, -2.2e5, 0.13)])
def test_large_margin_counts_equal_the_argument_principle(halfcar, alpha, g, tau):
    """Counts of tens to hundreds of roots (most of them in the closed-form tail) against a second method."""
    p = halfcar.parameters()
    P, Q = halfcar.kernels.char_coeffs(p)
    expected = _argument_count(P, Q, g, tau, alpha)
    assert abs(expected - round(expected)) < 1e-6
    assert unstable_count(halfcar, p, g, tau, alpha) == round(expected)


def test_huge_margin_counts_are_quick_and_grow_with_the_window(halfcar):
    """Margin 200 up to 0.2 s: ~1e9 roots with Re s >= -200, counted without following them (was a hang)."""
    code = (
        "import time; from halfcar_sym import load_model; from halfcar_sym.stability.chart import unstable_count;"
        "m = load_model('halfcar'); p = m.parameters(); unstable_count(m, p, 1e5, 0.01, 200.0);"
        "t0 = time.perf_counter(); c = [unstable_count(m, p, 3e5, tau, 200.0) for tau in (0.1, 0.15, 0.2)];"
        "print(c[0], c[1], c[2], time.perf_counter() - t0)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=CLI_TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    c1, c2, c3, seconds = (float(v) for v in proc.stdout.split())
    assert 0 < c1 < c2 < c3 and 1e8 < c3 < 1e11 and c3 % 2 == 0
    assert seconds < 1.0


def _largest_margin(model, p) -> tuple[float, float, float]:
    """The largest margin near the best point of the default window, by minimising the spectral abscissa
    (rightmost roots, Nelder-Mead), independently of the crossing analysis."""
    from scipy.optimize import minimize

    def abscissa(x: np.ndarray) -> float:
        g, tau = 1e5 * x[0], x[1]
        return 10.0 if not 0.0 <= tau <= 0.2 else spectral_abscissa(model, p, g, tau)

    res = minimize(abscissa, [-1.33, 0.051], method="Nelder-Mead", options={"xatol": 1e-7, "fatol": 1e-10})
    return -float(res.fun), 1e5 * float(res.x[0]), float(res.x[1])


def test_a_margin_just_below_the_largest_is_still_found(halfcar):
    """About 2.478 1/s is the most the default window allows; 0.01 below it the exact intervals are not empty,
    and every root at their midpoints is left of -margin (rightmost roots); 0.01 above it the count is not 0."""
    p = halfcar.parameters()
    best, g, tau = _largest_margin(halfcar, p)
    assert 2.4 < best < 2.6
    below = best - 0.01
    intervals = stable_delay_intervals(halfcar, p, g, 0.2, below)
    assert any(lo < tau < hi for lo, hi in intervals)
    for lo, hi in intervals:
        assert spectral_abscissa(halfcar, p, g, 0.5 * (lo + hi)) < -below
    r = rightmost_roots(halfcar, p, g, tau, count=12)
    above = best + 0.01
    assert unstable_count(halfcar, p, g, tau, above) == int(np.sum(r.roots.real >= -above)) >= 1


def test_optimise_just_below_the_largest_margin_is_verified_by_the_roots(halfcar):
    from halfcar_sym.response.optimise import SearchSettings, optimise

    p = halfcar.parameters()
    res = optimise(halfcar, p, settings=SearchSettings(margin=2.4))
    r = rightmost_roots(halfcar, p, res.gain, res.delay, count=12)
    assert r.spectral_abscissa <= -2.4 + 1e-7
    assert unstable_count(halfcar, p, res.gain, res.delay, 2.4) == 0


# ----------------------------------------------------------------------------------------------
# Item 6: the work follows the grid, not the window


def test_a_long_delay_window_costs_the_grid_only(oscillator):
    """Delays up to 1e6 s: counts equal the oscillator's closed form, one row per gap and change at most,
    and the rows account for every crossing (the old chart listed ~1e7 of them)."""
    zeta, wn = 0.05, 1.0
    p = oscillator.parameters(zeta=zeta, wn=wn)
    gains = np.linspace(-1.5, 1.5, 31)
    delays = np.linspace(0.0, 1e6, 21)
    chart(oscillator, p, gains[:2], delays[:2])
    t0 = time.perf_counter()
    result = chart(oscillator, p, gains, delays)
    assert time.perf_counter() - t0 < 2.0
    expected = np.array([[_oscillator_closed_form_count(zeta, wn, g, t) for t in delays] for g in gains])
    assert np.array_equal(result.counts, expected)
    assert result.event_count.size <= 2 * result.counts.size
    for i, g in enumerate(gains):
        a, b = result.event_start[i], result.event_start[i + 1]
        assert result.event_count[a:b].sum() == result.events_total[i]
        total = sum(math.floor((c.omega * delays[-1] - c.theta) / (2 * math.pi)) + 1
                    for c in crossings(oscillator, p, g) if c.change != 0 and c.theta <= c.omega * delays[-1])
        assert result.events_total[i] == total
        # the rows of gap j carry the change of the count from delay j-1 to delay j
        changes = np.zeros(delays.size, dtype=np.int64)
        gap = np.searchsorted(delays, result.event_delay[a:b], side="left")
        np.add.at(changes, gap, result.event_change[a:b] * result.event_count[a:b])
        assert np.array_equal(np.diff(result.counts[i]), changes[1:])
    assert result.merged_events > 1_000_000


def test_a_large_margin_chart_is_quick_and_its_rows_add_up(halfcar):
    bounded(_large_margin_chart, halfcar)


def _large_margin_chart(halfcar) -> None:
    p = halfcar.parameters()
    gains = np.linspace(-3e5, 3e5, 7)
    delays = np.linspace(0.0, 0.2, 41)
    chart(halfcar, p, gains[:1], delays[:2], 150.0)
    t0 = time.perf_counter()
    result = chart(halfcar, p, gains, delays, 150.0)
    assert time.perf_counter() - t0 < 2.0
    assert result.interval_lo.size == 0 and result.counts.min() >= 1 and result.counts.max() > 1e7
    for i, g in enumerate(gains):
        assert result.counts[i, -1] == unstable_count(halfcar, p, g, 0.2, 150.0)
        a, b = result.event_start[i], result.event_start[i + 1]
        changes = np.zeros(delays.size, dtype=np.int64)
        gap = np.searchsorted(delays, result.event_delay[a:b], side="left")
        np.add.at(changes, gap, result.event_change[a:b] * result.event_count[a:b])
        assert np.array_equal(np.diff(result.counts[i]), changes[1:])
        assert changes[0] + result.count_at_zero[i] == result.counts[i, 0]


def test_scan_of_a_million_second_window_is_small(tmp_path):
    """``scan --delay 0 1e6 --grid 20 20`` ran past 2 minutes writing 517 MB."""
    out = tmp_path / "scan"
    proc, _ = _run("scan", "--gain", "-3e5", "3e5", "--delay", "0", "1e6", "--grid", "20", "20", "--out", str(out),
                   "--json")
    assert proc.returncode == 0, proc.stderr
    assert sum(f.stat().st_size for f in out.iterdir()) < 1_000_000
    data = json.loads(proc.stdout)
    rows = np.loadtxt(out / "crossings.csv", delimiter=",", skiprows=1, ndmin=2)
    assert rows.shape[0] == data["crossing_rows"] <= 2 * 20 * 20
    assert rows[:, 4].sum() == data["crossing_events"] > 1e8
    with np.load(out / "chart.npz") as npz:
        assert npz["event_count"].sum() == data["crossing_events"]


# ----------------------------------------------------------------------------------------------
# Every size a user can ask for: refused before the work, with the estimate


REFUSED = [
    (("frf", "--gain", "-1e5", "--delay", "0.02", "--points", "100000000"), "--points 100000000: about 200 GB"),
    (("scan", "--gain", "-3e5", "3e5", "--delay", "0", "0.2", "--grid", "4000", "4000"), "--grid 4000 4000: about"),
    (("scan", "--gain", "-3e5", "3e5", "--delay", "0", "1e4", "--grid", "5", "5", "--margin", "1"),
     "a count holds at most"),
    (("optimise", "--points", "1000000"), "--points 1000000"),
    (("simulate", "--gain", "-1e5", "--delay", "0.02", "--t-end", "1e6"), "samples per run: about"),
    (("simulate", "--gain", "-1e5", "--delay", "1e-9"), "steps per run: about"),
    (("roots", "--gain", "-1e5", "--delay", "0.02", "--count", "500"), "--count 500: at most 200"),
    (("sweep", "--vary", "ke=+-10%", "--samples", "100000000", "--format", "csv"), "--samples 100000000: about"),
]


def _refuse(argv: tuple[str, ...]) -> tuple[int, str, float, int]:
    """Exit code, stderr, seconds and peak traced bytes of ``halfcar ARGV`` after the imports it needs."""
    import distributed  # noqa: F401 - what the commands import on first use, loaded before the measurement
    import scipy.optimize  # noqa: F401

    from halfcar_sym import load_model
    from halfcar_sym.cli import main
    from halfcar_sym.response import optimise  # noqa: F401
    from halfcar_sym.sweep import run, sampling  # noqa: F401
    from halfcar_sym.timedomain import simulate  # noqa: F401

    load_model("halfcar")
    err = io.StringIO()
    with (
        tempfile.TemporaryDirectory() as folder,  # output folders of the commands land in a fresh place
        contextlib.chdir(folder),
        contextlib.redirect_stderr(err),
        contextlib.redirect_stdout(io.StringIO()),
    ):
        main(["roots", "--gain", "-1e5", "--delay", "0.02", "--count", "1"])  # compiled kernels loaded
        err.seek(0)
        err.truncate()
        tracemalloc.start()
        t0 = time.perf_counter()
        code = main(list(argv))
        seconds = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return code, err.getvalue(), seconds, peak


@pytest.mark.parametrize(("argv", "needle"), REFUSED)
def test_each_size_limit_is_refused_at_once_without_allocating(argv, needle):
    code, err, seconds, peak = bounded(_refuse, argv)
    assert code == 2, err
    assert err.count("\n") == 1 and needle in err and ("limit" in err or "at most" in err)
    assert seconds < 10.0
    assert peak < 20_000_000  # bytes: the estimate, not the work


def test_library_checks_the_same_limits(halfcar):
    bounded(_library_limits, halfcar)


def _library_limits(halfcar) -> None:
    from halfcar_sym.response.frf import frequency_grid
    from halfcar_sym.response.objective import ObjectiveSpec
    from halfcar_sym.response.optimise import optimise
    from halfcar_sym.sweep.run import SweepConfig
    from halfcar_sym.sweep.sampling import parse_vary
    from halfcar_sym.timedomain.simulate import sample_times

    p = halfcar.parameters()
    with pytest.raises(SizeLimitError, match="points 100000000"):
        frequency_grid((0.0, 10.0), 100_000_000)
    with pytest.raises(SizeLimitError, match="5000 x 5000 chart"):
        chart(halfcar, p, np.zeros(5000), np.zeros(5000))
    with pytest.raises(SizeLimitError, match="samples"):
        sample_times(1e6, 1e3)
    with pytest.raises(SizeLimitError, match="computing"):
        optimise(halfcar, p, ObjectiveSpec(points=1_000_000))
    with pytest.raises(SizeLimitError, match="samples 100000000"):
        SweepConfig(model="halfcar", nominal=tuple(p), vary=parse_vary(["ke=+-10%"], halfcar, p),
                    samples=100_000_000, gain=0.0, delay=0.0)
    with pytest.raises(SizeLimitError, match="a count holds at most"):
        unstable_count(halfcar, p, 1e5, 1e4, 1.0)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_count_at_an_astronomic_delay_is_refused_before_it_is_counted(halfcar, compiled: bool) -> None:
    """At tau = 1e300 s every crossing frequency passes about 1e300 times: no count holds that exactly."""
    p = halfcar.parameters()
    with pytest.raises(SizeLimitError, match="a count holds at most"):
        unstable_count(halfcar, p, -1e5, 1e300, compiled=compiled)
    assert unstable_count(halfcar, p, -1e5, 1e3, compiled=compiled) == unstable_count(halfcar, p, -1e5, 1e3)
    code, out, err = run_main(["roots", "--gain=-1e5", "--delay", "1e300", "--count", "4"])
    assert code == 2 and out == "" and err.count("\n") == 1 and "a count holds at most" in err, err


@pytest.mark.parametrize("compiled", [True, False])
def test_margin_intervals_beyond_the_limits_are_refused_before_the_trace(halfcar, compiled, monkeypatch):
    """The plan's count (about 6e44 roots with Re s >= -200 by 1 s) and its time estimate are checked before a
    trace starts, compiled as interpreted."""
    p = halfcar.parameters()
    t0 = time.perf_counter()
    with pytest.raises(SizeLimitError, match=r"up to delay 1 s: about 6\.0\de\+44 roots"):
        stable_delay_intervals(halfcar, p, 3e5, 1.0, 200.0, compiled=compiled)
    monkeypatch.setattr(limits, "TIME_LIMIT", 1e-9)
    with pytest.raises(SizeLimitError, match=r"margin 0\.5 1/s at gain -130000: about .* of computing"):
        stable_delay_intervals(halfcar, p, -1.3e5, 0.2, 0.5, compiled=compiled)
    assert time.perf_counter() - t0 < 5.0
    monkeypatch.undo()
    assert stable_delay_intervals(halfcar, p, -1.3e5, 0.2, 0.5, compiled=compiled)  # within the limits: found
