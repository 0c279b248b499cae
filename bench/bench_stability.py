"""Stability analysis speed: exact chart against the per-point spectral method, roots, hot-path checks, CLI overhead."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.timing import best
from halfcar_sym import load_model
from halfcar_sym.core.interpret import INTERPRET_SECONDS
from halfcar_sym.stability.chart import chart, interpreted_seconds, is_stable, stable_delay_intervals
from halfcar_sym.stability.roots import rightmost_roots, spectral_abscissa

MODEL = load_model("halfcar")
P = MODEL.parameters()
GAINS = np.linspace(-2.5e5, 2.5e5, 1000)
DELAYS = np.linspace(0.0, 0.12, 1000)


def _per_call(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def _spectral_sample(n: int = 300) -> tuple[float, int]:
    """Mean time of one spectral-abscissa verdict on random cells of the grid, and disagreements with the chart."""
    rng = np.random.default_rng(0)
    cells = rng.integers(0, 1000, size=(n, 2))
    result = chart(MODEL, P, GAINS, DELAYS)
    t0 = time.perf_counter()
    verdicts = [spectral_abscissa(MODEL, P, GAINS[i], DELAYS[j]) < 0 for i, j in cells]
    mean = (time.perf_counter() - t0) / n
    wrong = sum(v != (result.counts[i, j] == 0) for v, (i, j) in zip(verdicts, cells))
    return mean, wrong


def _cli(args: list[str], env: dict[str, str]) -> tuple[float, str]:
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "halfcar_sym.cli", *args], capture_output=True, text=True, env=env)
    if res.returncode != 0:
        raise RuntimeError(res.stderr)
    return time.perf_counter() - t0, res.stdout + res.stderr


def main() -> None:
    """Print the measurements."""
    chart(MODEL, P, GAINS[:10], DELAYS, compiled=True)  # compile / load the caches
    chart(MODEL, P, GAINS[:10], DELAYS, 0.5, compiled=True)
    t_chart = best(lambda: chart(MODEL, P, GAINS, DELAYS, compiled=True))
    t_margin = best(lambda: chart(MODEL, P, GAINS, DELAYS, 0.5, compiled=True), repeat=3)
    small = GAINS[::25], DELAYS[::25]  # 40 x 40: what a chart of this size takes either way
    t_small = best(lambda: chart(MODEL, P, *small, compiled=True))
    t_small_interpreted = best(lambda: chart(MODEL, P, *small, compiled=False), repeat=3)
    print(f"chart 1000 x 1000, margin 0:    {t_chart * 1e3:8.2f} ms  (target < 50 ms, one core)")
    print(f"chart 1000 x 1000, margin 0.5:  {t_margin * 1e3:8.2f} ms  (1-D search per gain column)")
    print(f"chart 40 x 40, margin 0:        {t_small * 1e3:8.2f} ms compiled, {t_small_interpreted * 1e3:.1f} ms "
          f"interpreted (estimate {interpreted_seconds(40, 40) * 1e3:.1f} ms; a chart runs interpreted up to "
          f"{INTERPRET_SECONDS:g} s estimated)")
    per_point, wrong = _spectral_sample()
    extrapolated = per_point * GAINS.size * DELAYS.size
    print(
        f"spectral method per cell:       {per_point * 1e3:8.3f} ms on 300 random cells, extrapolated to the grid "
        f"{extrapolated:.0f} s; ratio {extrapolated / t_chart:,.0f}x (target >= 10 000x); "
        f"verdict disagreements in the sample: {wrong}"
    )
    rng = np.random.default_rng(1)
    times = []
    for g, tau in zip(rng.uniform(-2.5e5, 2.5e5, 200), rng.uniform(0.0, 0.12, 200)):
        t0 = time.perf_counter()
        rightmost_roots(MODEL, P, g, tau, count=8)
        times.append(time.perf_counter() - t0)
    times = np.array(times) * 1e3
    print(
        f"roots (8 rightmost, to 1e-8):   median {np.median(times):.3f} ms, max {times.max():.3f} ms "
        f"over 200 random points (target < 20 ms)"
    )
    for margin in (0.0, 0.5):
        t_stable = _per_call(lambda m=margin: is_stable(MODEL, P, 1.2e5, 0.05, m), 3000)
        t_int = _per_call(lambda m=margin: stable_delay_intervals(MODEL, P, 1.2e5, 0.12, m), 3000)
        print(
            f"is_stable margin {margin:g}:           {t_stable * 1e6:8.1f} us per call; "
            f"stable_delay_intervals {t_int * 1e6:.1f} us"
        )
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_DEBUG_CACHE="1")
        out = str(Path(tmp) / "scan")
        scan = ["scan", "--gain", "-2.5e5", "2.5e5", "--delay", "0", "0.12", "--grid", "1000", "1000", "--out", out]
        _cli(scan, env)  # make sure every cache exists
        t_scan, log = _cli(scan, env)
        saved = log.count("data saved")
        t_start, _ = _cli(["models"], env)
        t_roots, _ = _cli(["roots", "--gain", "1e5", "--delay", "0.05"], env)
        from halfcar_sym.cli.scan import write_outputs

        result = chart(MODEL, P, GAINS, DELAYS)
        t0 = time.perf_counter()
        write_outputs(MODEL, P, result, Path(tmp) / "direct")
        t_write = time.perf_counter() - t0
    print(
        f"CLI, warm caches: `halfcar models` {t_start:.2f} s (interpreter + imports), `halfcar roots` {t_roots:.2f} s, "
        f"`halfcar scan` 1000 x 1000 {t_scan:.2f} s of which writing CSV/NPZ/PNG {t_write:.2f} s "
        f"and the chart {t_chart:.3f} s; numba cache entries saved on the second scan: {saved}"
    )
