"""Sweep speed: per-sample cost of the ``stability`` analysis, and the speed-up from 1 to 2 dask workers.

Targets (issue): under 1 ms per sample; at least 1.7x from 1 to 2 workers on 100 000 samples.
Wall times are measured after the workers are warm (kernels loaded); the load
average is printed beside them because other processes on the machine share
its cores.
"""

from __future__ import annotations

import os
import time

import numpy as np

from halfcar_sym import load_model
from halfcar_sym.stability import chart, crossing, roots
from halfcar_sym.sweep.run import SweepConfig, run_chunk, run_sweep
from halfcar_sym.sweep.sampling import draw_samples, parameter_rows, parse_vary

MODEL = load_model("halfcar")
P0 = MODEL.defaults
GAIN, DELAY = -140000.0, 0.01
VARY = ["ke=+-20%", "me=+-20%", "mc=+-10%", "ce=+-20%", "csf=+-20%", "csr=+-20%"]
SAMPLES = 100_000
CHUNK = 1000


def _config(samples: int) -> SweepConfig:
    return SweepConfig("halfcar", tuple(P0), parse_vary(VARY, MODEL, P0), samples, GAIN, DELAY, chunk=CHUNK)


def _rows(n: int) -> np.ndarray:
    cfg = _config(n)
    return parameter_rows(P0, [s.index for s in cfg.vary], draw_samples(cfg.vary, n, seed=1))


def per_sample_cost(n: int = 2000) -> None:
    """ms per sample of ``run_chunk`` (one core), and of each of its parts."""
    rows = _rows(n)
    run_chunk("halfcar", rows[:4], GAIN, DELAY)
    t0 = time.perf_counter()
    run_chunk("halfcar", rows, GAIN, DELAY)
    total = (time.perf_counter() - t0) / n
    parts = {
        "rightmost_roots (spectral abscissa)": lambda p: roots.rightmost_roots(MODEL, p, GAIN, DELAY, count=2),
        "unstable_count (D-subdivision)": lambda p: chart.unstable_count(MODEL, p, GAIN, DELAY),
        "delay_independent_gain": lambda p: crossing.delay_independent_gain(MODEL, p),
        "stable_delay_intervals": lambda p: chart.stable_delay_intervals(MODEL, p, GAIN, 0.2),
    }
    print(f"stability analysis, one core: {total * 1e3:.3f} ms per sample (target < 1 ms) over {n} samples")
    for name, fn in parts.items():
        t0 = time.perf_counter()
        for p in rows[:500]:
            fn(p)
        print(f"  {name}: {(time.perf_counter() - t0) / 500 * 1e3:.3f} ms")


def _timed_sweep(workers: int, samples: int) -> tuple[float, float, float, float]:
    from halfcar_sym.sweep.cluster import connect

    with connect(workers=workers) as client:
        run_sweep(_config(4 * workers * 50), None, client)  # warm the workers (and the plugin path)
        cpu0 = sum(client.run(time.process_time).values())
        load0 = os.getloadavg()[0]
        own0 = time.process_time()
        t0 = time.perf_counter()
        res = run_sweep(_config(samples), None, client)
        wall = time.perf_counter() - t0
        own = time.process_time() - own0
        cpu = sum(client.run(time.process_time).values()) - cpu0
        assert res.summary["samples"] == samples
    return wall, cpu, own, max(load0, os.getloadavg()[0])


def speed_up(samples: int = SAMPLES) -> None:
    """Wall time of a warm ``samples``-sample sweep on 1 and on 2 LocalCluster workers."""
    results = {k: _timed_sweep(k, samples) for k in (1, 2)}
    for k, (wall, cpu, own, load) in results.items():
        print(f"{samples} samples, {k} worker(s): {wall:.2f} s wall ({wall / samples * 1e3:.3f} ms/sample), "
              f"CPU: workers {cpu:.2f} s, driver {own:.2f} s; load average up to {load:.2f} on {os.cpu_count()} cores")
    ratio = results[1][0] / results[2][0]
    print(f"  speed-up 1 -> 2 workers: {ratio:.2f}x (target >= 1.7x)")


def main() -> None:
    """Print the per-sample cost and the 1 -> 2 worker speed-up."""
    per_sample_cost()
    speed_up()


if __name__ == "__main__":
    main()
