"""Limits on every size a user can ask for, checked before the work starts.

Each check estimates what a request needs (bytes of memory, seconds, or a count)
from per-unit costs measured on the reference machine (24 GiB, 2 cores shared
with other work; docs/limits.md lists them) and raises ``SizeLimitError`` (exit 2)
with the estimate and the limit when it is beyond it.  The checks allocate
nothing and take microseconds.  ``name`` is how the caller names the argument
(the library: ``points``; the command line: ``--points``).
"""

from __future__ import annotations

from halfcar_sym.core.errors import SizeLimitError

#: Memory one request may use (bytes).
MEMORY_LIMIT = 2_000_000_000
#: Time one request may take (s); a sweep is resumable and is bounded by memory only.
TIME_LIMIT = 600.0

#: ``halfcar frf``: bytes per frequency (two responses, every output, the CSV, the JSON, the figure).
FRF_BYTES_PER_POINT = 2000
#: The objective: seconds per frequency and evaluation, and evaluations of one search (the most seen, doubled).
OBJECTIVE_SECONDS_PER_POINT = 4.0e-7
OBJECTIVE_SECONDS_PER_EVALUATION = 1.0e-4  # the stability count beside each evaluation
#: ``halfcar scan``: bytes per cell (counts, chart.csv, chart.npz) and per kept crossing row or interval.
CHART_BYTES_PER_CELL = 150
CHART_BYTES_PER_ROW = 350
#: Margin charts: seconds per step of the crossing trace below the tail frequency.
SECONDS_PER_TRACE_STEP = 3.0e-7
#: Counts are held exactly up to this: the tail's level count comes from a float ``H`` whose rounding
#: (1e-15 relative) stays far below a level's 2 pi (larger counts only arise with a margin and a long window).
MAX_COUNT = 1e12
#: ``halfcar simulate``: bytes per stored sample of one run (every output and state, the CSV), seconds per RK4 step.
SIMULATION_BYTES_PER_SAMPLE = 350
SIMULATION_SECONDS_PER_STEP = 3.0e-7
#: ``halfcar sweep``: bytes per sample (samples, result table, ranking) per column, and columns besides the varied.
SWEEP_BYTES_PER_VALUE = 48
SWEEP_RESULT_COLUMNS = 12
#: ``halfcar roots``: most roots one call returns (the collocation sizes converge for that many).
MAX_ROOTS = 200


def _bytes(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def _seconds(t: float) -> str:
    if t >= 86400:
        return f"{t / 86400:.3g} days"
    if t >= 3600:
        return f"{t / 3600:.3g} h"
    if t >= 60:
        return f"{t / 60:.3g} min"
    return f"{t:.3g} s"


def check_memory(request: str, nbytes: float) -> None:
    """``SizeLimitError`` if ``nbytes`` is beyond ``MEMORY_LIMIT``; ``request`` says what was asked."""
    if nbytes > MEMORY_LIMIT:
        raise SizeLimitError(f"{request}: about {_bytes(nbytes)} of memory; the limit is {_bytes(MEMORY_LIMIT)}")


def check_time(request: str, seconds: float) -> None:
    """``SizeLimitError`` if ``seconds`` is beyond ``TIME_LIMIT``."""
    if seconds > TIME_LIMIT:
        raise SizeLimitError(f"{request}: about {_seconds(seconds)} of computing; the limit is {_seconds(TIME_LIMIT)}")


def frf_points(points: int, name: str = "points") -> None:
    """A frequency response on ``points`` frequencies."""
    check_memory(f"{name} {points}", float(points) * FRF_BYTES_PER_POINT)


def search_time(points: int, evaluations: int, name: str = "points") -> None:
    """A search of ``evaluations`` objective evaluations on ``points`` frequencies each."""
    per = float(points) * OBJECTIVE_SECONDS_PER_POINT + OBJECTIVE_SECONDS_PER_EVALUATION
    check_time(f"{name} {points} ({evaluations} objective evaluations)", evaluations * per)
    frf_points(points, name)


def chart_cells(n_gains: int, n_delays: int, request: str) -> None:
    """A chart of ``n_gains x n_delays`` cells (counts and their files), before any crossing is computed."""
    check_memory(request, float(n_gains) * float(n_delays) * CHART_BYTES_PER_CELL)


def chart_work(n_gains: int, n_delays: int, rows: float, trace_steps: float, request: str) -> None:
    """A chart's cells plus ``rows`` crossing rows and intervals and ``trace_steps`` steps of the margin trace."""
    cells = float(n_gains) * float(n_delays)
    check_memory(request, cells * CHART_BYTES_PER_CELL + rows * CHART_BYTES_PER_ROW)
    check_time(request, trace_steps * SECONDS_PER_TRACE_STEP)


def chart_count(count: float, margin: float, tau: float) -> None:
    """A count of roots with ``Re s >= -margin`` that must be held exactly (``inf``: too large to estimate)."""
    if count >= MAX_COUNT:
        about = f"about {count:.3g}" if count < float("inf") else f"e^{margin * tau / 2:.4g} or so"
        raise SizeLimitError(
            f"margin {margin:g} 1/s up to delay {tau:g} s: {about} roots with Re s >= -{margin:g}, and a count "
            f"holds at most {MAX_COUNT:.3g} exactly; use a shorter delay window or a smaller margin"
        )


def simulation(samples: int, steps: int, runs: int = 1, name: str = "t_end and rate") -> None:
    """``runs`` runs of ``steps`` RK4 steps storing ``samples`` samples each."""
    check_memory(f"{name}: {samples} samples per run", float(samples) * runs * SIMULATION_BYTES_PER_SAMPLE)
    check_time(f"{name}: {steps} steps per run", float(steps) * runs * SIMULATION_SECONDS_PER_STEP)


def sweep(samples: int, varied: int, name: str = "samples") -> None:
    """A sweep of ``samples`` samples of ``varied`` parameters (memory only: it runs in resumable chunks).

    A chunk holds at most every sample, so this bounds the chunk size too.
    """
    columns = varied + SWEEP_RESULT_COLUMNS
    check_memory(f"{name} {samples}", float(samples) * columns * SWEEP_BYTES_PER_VALUE)


def roots_count(count: int, name: str = "count") -> None:
    """How many rightmost roots one call returns."""
    if count > MAX_ROOTS:
        raise SizeLimitError(f"{name} {count}: at most {MAX_ROOTS} roots")
