"""Sweep speed: per-sample cost, the driver's share, 1 -> 2 dask workers, and a sweep of a million cars.

Targets (issue 15): the ``stability`` analysis under 0.06 ms per sample on one
core; 100 000 samples at least 1.8x faster on 2 workers than on 1 (idle
machine), with the driver's CPU under 5 % of the workers'; ``halfcar sweep``
of 1 000 000 samples over 4 parameters on 2 workers in under 2 minutes, memory
bounded.  The machine's 2 cores are shared, so every line carries the load
average (1 min) seen during the measurement, and CPU times beside wall times.

``python bench/bench_sweep.py`` runs everything; ``python bench/bench_sweep.py
million 1`` runs only the million-car sweep on 1 worker (any worker counts),
``python bench/bench_sweep.py client`` only the hand-started cluster.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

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
#: The million-car sweep of issue 15 item 4.
MILLION = ["--vary", "ke=+-10%", "--vary", "me=+-10%", "--vary", "mc=+-10%", "--vary", "ce=+-20%",
           "--gain", "-120000", "--delay", "0.02"]


def _config(samples: int, chunk: int | None = None) -> SweepConfig:
    return SweepConfig("halfcar", tuple(P0), parse_vary(VARY, MODEL, P0), samples, GAIN, DELAY, chunk=chunk)


def _rows(n: int) -> np.ndarray:
    cfg = _config(n)
    return parameter_rows(P0, [s.index for s in cfg.vary], draw_samples(cfg.vary, n, seed=1))


def _load() -> float:
    return os.getloadavg()[0]


def per_sample_cost(n: int = 10_000) -> None:
    """CPU per sample of ``run_chunk`` (one core, in this process), and of its parts."""
    rows = _rows(n)
    run_chunk("halfcar", rows[:4], GAIN, DELAY)
    parts = {
        "rightmost_roots (spectral abscissa, collocation)": lambda p: roots.rightmost_roots(MODEL, p, GAIN, DELAY,
                                                                                             count=2),
        "unstable_count (D-subdivision)": lambda p: chart.unstable_count(MODEL, p, GAIN, DELAY),
        "delay_independent_gain": lambda p: crossing.delay_independent_gain(MODEL, p),
        "stable_delay_intervals": lambda p: chart.stable_delay_intervals(MODEL, p, GAIN, 0.2),
    }
    for fn in parts.values():
        fn(rows[0])
    load = _load()
    c0, t0 = time.process_time(), time.perf_counter()
    run_chunk("halfcar", rows, GAIN, DELAY)
    cpu, wall = (time.process_time() - c0) / n, (time.perf_counter() - t0) / n
    print(f"stability analysis, one core: {cpu * 1e3:.4f} ms CPU per sample ({wall * 1e3:.4f} ms wall; "
          f"target < 0.06 ms) over {n} samples; load {max(load, _load()):.2f}")
    print("  the same quantities one sample at a time through the public functions (for comparison):")
    for name, fn in parts.items():
        c0 = time.process_time()
        for p in rows[:500]:
            fn(p)
        print(f"    {name}: {(time.process_time() - c0) / 500 * 1e3:.3f} ms CPU")


@dataclass(frozen=True)
class Timing:
    """One measured sweep: seconds of wall time and CPU time (s), and the highest load average seen."""

    samples: int
    workers: int
    wall: float
    workers_cpu: float
    driver_cpu: float
    load: float

    def line(self) -> str:
        share = self.driver_cpu / self.workers_cpu
        return (f"{self.samples} samples, {self.workers} worker(s): {self.wall:.2f} s wall "
                f"({self.wall / self.samples * 1e6:.1f} us/sample); CPU workers {self.workers_cpu:.2f} s "
                f"({self.workers_cpu / self.samples * 1e6:.1f} us/sample), driver {self.driver_cpu:.2f} s "
                f"({self.driver_cpu / self.samples * 1e6:.2f} us/sample, {share * 100:.1f} % of the workers'; "
                f"target < 5 %); load average up to {self.load:.2f} on {os.cpu_count()} cores")


def timed_sweep(workers: int, samples: int) -> Timing:
    """A warm ``samples``-sample sweep on a LocalCluster of ``workers`` (the workers write the chunk files)."""
    from halfcar_sym.sweep.cluster import connect

    with connect(workers=workers) as client:
        run_sweep(_config(4 * workers * 50, chunk=50), None, client, shared_folder=True)  # warm the workers
        cpu0 = sum(client.run(time.process_time).values())
        load0 = _load()
        own0, t0 = time.process_time(), time.perf_counter()
        res = run_sweep(_config(samples), None, client, shared_folder=True)
        wall, own = time.perf_counter() - t0, time.process_time() - own0
        cpu = sum(client.run(time.process_time).values()) - cpu0
        assert res.summary["samples"] == samples
    return Timing(samples, workers, wall, cpu, own, max(load0, _load()))


def speed_up(samples: int = SAMPLES) -> None:
    """Wall and CPU times of a warm ``samples``-sample sweep on 1 and on 2 LocalCluster workers."""
    results = {k: timed_sweep(k, samples) for k in (1, 2)}
    for timing in results.values():
        print(timing.line())
    chunk = _config(samples).chunk
    print(f"  speed-up 1 -> 2 workers: {results[1].wall / results[2].wall:.2f}x (target >= 1.8x on an idle "
          f"machine); chunks of {chunk} samples; the driver's CPU includes the scheduler and the nannies, "
          "which a LocalCluster runs in the driver's process")


#: Environment of the hand-started workers below, as docs/sweep-cluster.md tells a cluster to set it.
CLUSTER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
               "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False", "DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL": "1s"}


@contextlib.contextmanager
def hand_started_cluster(workers: int) -> Iterator[str]:
    """``dask scheduler`` and ``dask worker ADDRESS --nthreads 1 --nworkers K`` as processes; their address."""
    dask_cli = str(Path(sys.executable).with_name("dask"))
    env = {**os.environ, **CLUSTER_ENV}
    with tempfile.TemporaryDirectory(prefix="halfcar-bench-") as tmp:
        address_file = Path(tmp) / "scheduler.json"
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env, "cwd": tmp}
        scheduler = subprocess.Popen([dask_cli, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                      "--scheduler-file", str(address_file)], **quiet)
        try:
            deadline = time.monotonic() + 60
            while not address_file.exists() or not address_file.read_text().strip():
                if time.monotonic() > deadline or scheduler.poll() is not None:
                    raise RuntimeError("dask scheduler did not start")
                time.sleep(0.1)
            time.sleep(0.2)  # the file is written in one go, but give it a moment
            address = json.loads(address_file.read_text())["address"]
            worker = subprocess.Popen([dask_cli, "worker", address, "--nthreads", "1", "--nworkers", str(workers),
                                       "--no-dashboard"], **quiet)
            try:
                yield address
            finally:
                worker.terminate()
                worker.wait(60)
        finally:
            scheduler.terminate()
            scheduler.wait(60)


def client_only_sweep(samples: int = SAMPLES, workers: int = 2) -> None:
    """The driver's CPU when the scheduler and the workers are processes of their own (as on a real cluster)."""
    from distributed import Client

    with hand_started_cluster(workers) as address, Client(address, set_as_default=False) as client:
        client.wait_for_workers(workers, timeout=120)
        run_sweep(_config(4 * workers * 50, chunk=50), None, client)  # warm the workers
        cpu0 = sum(client.run(time.process_time).values())
        load0 = _load()
        own0, t0 = time.process_time(), time.perf_counter()
        run_sweep(_config(samples), None, client)  # the workers send their files' bytes; this process writes them
        timing = Timing(samples, workers, time.perf_counter() - t0, sum(client.run(time.process_time).values()) - cpu0,
                        time.process_time() - own0, max(load0, _load()))
    print("hand-started cluster (dask scheduler, dask worker; the driver is only the client):")
    print("  " + timing.line())


def _tree_usage(proc: subprocess.Popen, every: float = 0.25) -> tuple[dict[int, float], dict[int, float], dict]:
    """Poll the process tree of ``proc`` until it ends: peak RSS (bytes) and CPU (s) per process, and its kind."""
    import psutil

    root = psutil.Process(proc.pid)
    peak: dict[int, float] = {}
    cpu: dict[int, float] = {}
    kind: dict[int, str] = {}
    while proc.poll() is None:
        try:
            procs = [root, *root.children(recursive=True)]
        except psutil.NoSuchProcess:
            break
        for p in procs:
            try:
                with p.oneshot():
                    rss, times, cmd = p.memory_info().rss, p.cpu_times(), " ".join(p.cmdline())
            except psutil.Error:
                continue
            peak[p.pid] = max(peak.get(p.pid, 0), rss)
            cpu[p.pid] = times.user + times.system
            kind[p.pid] = "driver" if p.pid == root.pid else "worker" if "spawn_main" in cmd else "other"
        time.sleep(every)
    return peak, cpu, kind


@dataclass(frozen=True)
class CliRun:
    """One ``halfcar sweep`` process: wall (s), CPU (s) of the command and its workers, peak RSS (bytes)."""

    samples: int
    workers: int
    wall: float
    sweep_seconds: float
    driver_cpu: float
    workers_cpu: float
    driver_rss: float
    worker_rss: float
    chunks: int
    size: int
    load: tuple[float, float]


def cli_sweep(workers: int, samples: int = 1_000_000) -> CliRun:
    """``halfcar sweep`` of ``samples`` samples over 4 parameters on ``workers`` workers, as a user runs it."""
    with tempfile.TemporaryDirectory(prefix="halfcar-bench-") as tmp:
        out = Path(tmp) / "million"
        argv = [sys.executable, "-m", "halfcar_sym.cli", "sweep", *MILLION, "--samples", str(samples),
                "--workers", str(workers), "--out", str(out), "--json"]
        load0 = _load()
        t0 = time.perf_counter()
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp)
        peak, cpu, kind = _tree_usage(proc)
        stdout, stderr = proc.communicate()
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"halfcar sweep failed ({proc.returncode}): {stderr.strip()}")
        summary = json.loads(stdout)
        size = sum(f.stat().st_size for f in out.iterdir())
    return CliRun(
        samples=summary["samples"], workers=workers, wall=wall, sweep_seconds=summary["seconds"],
        driver_cpu=sum(c for p, c in cpu.items() if kind[p] == "driver"),
        workers_cpu=sum(c for p, c in cpu.items() if kind[p] == "worker"),
        driver_rss=max(v for p, v in peak.items() if kind[p] == "driver"),
        worker_rss=max((v for p, v in peak.items() if kind[p] == "worker"), default=0.0),
        chunks=summary["chunks"], size=size, load=(load0, _load()),
    )


def million_cars(workers: int) -> None:
    """The million-car sweep of issue 15, and the same command on 1000 samples (its fixed costs)."""
    small, big = cli_sweep(workers, 1000), cli_sweep(workers)
    n = big.samples
    per_sample = (big.driver_cpu - small.driver_cpu) / (n - small.samples)
    print(f"halfcar sweep, {n} samples x 4 parameters, --workers {workers}: {big.wall:.1f} s wall (target < 120 s "
          f"on 2 workers; the sweep itself {big.sweep_seconds:.1f} s); CPU workers {big.workers_cpu:.1f} s "
          f"({big.workers_cpu / n * 1e6:.1f} us/sample), driver {big.driver_cpu:.1f} s "
          f"({big.driver_cpu / big.workers_cpu * 100:.1f} % of the workers'); peak RSS driver "
          f"{big.driver_rss / 1e6:.0f} MB, worker {big.worker_rss / 1e6:.0f} MB; {big.chunks} chunk files, "
          f"{big.size / 1e6:.0f} MB; load average {big.load[0]:.2f} -> {big.load[1]:.2f}")
    print(f"  the same command on {small.samples} samples: {small.wall:.1f} s wall, driver {small.driver_cpu:.1f} s "
          f"CPU (imports, cluster start and stop, summary, histograms), peak RSS driver {small.driver_rss / 1e6:.0f} "
          f"MB; so per sample the driver adds {per_sample * 1e6:.2f} us "
          f"({per_sample / (big.workers_cpu / n) * 100:.1f} % of a worker's CPU per sample)")


def main(argv: list[str] | None = None) -> None:
    """Everything (no arguments), or ``million K ...``: the million-car sweep on K workers."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["million"]:
        for k in argv[1:] or ["2"]:
            million_cars(int(k))
        return
    if argv[:1] == ["client"]:
        client_only_sweep()
        return
    per_sample_cost()
    speed_up()
    client_only_sweep()
    million_cars(2)


if __name__ == "__main__":
    main()
