"""Wall-clock timing shared by the benchmarks."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def timings(fn: Callable[[], object], repeat: int) -> list[float]:
    """Wall-clock seconds of ``repeat`` calls of ``fn``."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def best(fn: Callable[[], object], repeat: int = 5) -> float:
    """The fastest of ``repeat`` calls (s): the least disturbed by other load."""
    return min(timings(fn, repeat))


def best_and_median(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    """Fastest and median of ``repeat`` calls (s)."""
    values = timings(fn, repeat)
    return min(values), statistics.median(values)
