"""Exact stability charts in the ``(g, tau)`` plane by root counting (D-subdivision).

For each gain: the number of roots with ``Re s >= -margin`` at ``tau = 0`` (Routh
array of ``P + g Q``, shifted by ``margin``), then ``+-2`` (a complex pair) or
``+-1`` (a real root, margin > 0 only) at every crossing delay up to the window's
top.  With ``margin = 0`` the crossings come from the positive roots of the crossing
polynomial (``halfcar_sym.analysis.crossing``); with ``margin > 0`` from a 1-D search
in ``w`` (``halfcar_sym.analysis.margin``).  A root exactly on the line counts as
unstable.  The cost is one small polynomial solve per gain column.

Gains in the model's gain unit, delays in s, margin in 1/s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from halfcar_sym.analysis.crossing import (
    column_events_pq,
    count_at,
    crossing_polynomials,
    delay_independent_bound,
)
from halfcar_sym.analysis.margin import count_from_events, margin_events
from halfcar_sym.errors import InputError, ModelError

#: Gain columns per compiled call between progress updates.
BLOCK = 64


def _pq(model, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    P, Q = model.kernels.char_coeffs(p)
    if Q.shape[0] >= P.shape[0]:
        raise ModelError(f"model {model.name}: deg Q >= deg P is a neutral delay equation, not handled here")
    return P, Q


def _check(g: float, tau: float, margin: float) -> None:
    if not (math.isfinite(g) and math.isfinite(tau) and math.isfinite(margin)):
        raise InputError(f"gain, delay and margin must be finite (g={g!r}, tau={tau!r}, margin={margin!r})")
    if tau < 0 or margin < 0:
        raise InputError(f"need tau >= 0 and margin >= 0 (tau={tau!r}, margin={margin!r})")


def unstable_count(model, p: np.ndarray, g: float, tau: float, margin: float = 0.0) -> int:
    """Number of characteristic roots with ``Re s >= -margin`` at gain ``g``, delay ``tau`` (s), by D-subdivision."""
    _check(g, tau, margin)
    P, Q = _pq(model, p)
    if margin == 0.0:
        return int(count_at(P, Q, float(g), float(tau)))
    # margin_events then count_from_events, as margin_count_at does, from Python: the kernels a margin chart
    # compiles anyway serve, and margin_count_at (a second entry point to the same code) is never compiled.
    n0, taus, _, changes = margin_events(P, Q, float(g), float(margin), float(tau))
    return int(count_from_events(n0, taus, changes, float(tau)))


def is_stable(model, p: np.ndarray, g: float, tau: float, margin: float = 0.0) -> bool:
    """Whether every characteristic root has ``Re s < -margin`` (margin in 1/s)."""
    return unstable_count(model, p, g, tau, margin) == 0


def _events(P, Q, g: float, tau_max: float, margin: float):
    if margin == 0.0:  # column_events, composed here from the kernels the chart compiles
        pp, qq = crossing_polynomials(P, Q)
        return column_events_pq(P, Q, pp, qq, g, tau_max)
    return margin_events(P, Q, g, margin, tau_max)


def intervals_from_events(
    n0: int, taus: np.ndarray, changes: np.ndarray, lo: float, hi: float
) -> list[tuple[float, float]]:
    """Delay intervals inside ``[lo, hi]`` where the count is 0, from the ``tau = 0`` count and sorted events.

    Interval ends are event delays (exact) or the window's ends.  A point where a
    root sits on the line is unstable, so intervals are open at event ends.
    """
    out: list[tuple[float, float]] = []
    count = int(n0)
    start = 0.0
    i = 0
    n = len(taus)
    while True:
        end = float(taus[i]) if i < n else math.inf
        if count == 0:
            a, b = max(start, lo), min(end, hi)
            if a < b or (a == b and lo == hi):
                out.append((a, b))
        if end >= hi:
            break
        while i < n and taus[i] == end:
            count += int(changes[i])
            i += 1
        start = end
    return out


def stable_delay_intervals(
    model, p: np.ndarray, g: float, tau_max: float, margin: float = 0.0
) -> list[tuple[float, float]]:
    """Delay intervals in ``[0, tau_max]`` (s) on which every root has ``Re s < -margin``; exact crossing ends."""
    _check(g, tau_max, margin)
    P, Q = _pq(model, p)
    n0, taus, _, changes = _events(P, Q, float(g), float(tau_max), float(margin))
    return intervals_from_events(int(n0), taus, changes, 0.0, float(tau_max))


@njit(cache=True)
def _fill_column(n0, taus, changes, delays, row):
    """Counts at ascending ``delays`` from the ``tau = 0`` count and sorted events (merge, one pass)."""
    total = n0
    e = 0
    n_ev = taus.shape[0]
    for j in range(delays.shape[0]):
        t = delays[j]
        while e < n_ev and taus[e] < t:
            total += changes[e]
            e += 1
        extra = 0
        k = e
        while k < n_ev and taus[k] == t:
            if changes[k] > 0:
                extra += changes[k]
            k += 1
        row[j] = total + extra


@njit(cache=True)
def _chart_block(P, Q, gains, delays, tau_max, counts, n0, starts, ev_t, ev_w, ev_c, n_ev):
    """Counts and events of a block of gain columns (margin 0); delays ascending.  Returns the event buffers, fill."""
    pp, qq = crossing_polynomials(P, Q)
    for i in range(gains.shape[0]):
        base, taus, ws, chs = column_events_pq(P, Q, pp, qq, gains[i], tau_max)
        ev_t, ev_w, ev_c, n_ev = _store_column(
            i, base, taus, ws, chs, delays, counts, n0, starts, ev_t, ev_w, ev_c, n_ev
        )
    return ev_t, ev_w, ev_c, n_ev


@njit(cache=True)
def _chart_block_margin(P, Q, gains, delays, tau_max, alpha, counts, n0, starts, ev_t, ev_w, ev_c, n_ev):
    """``_chart_block`` with a margin ``alpha > 0`` (a separate kernel: a margin-0 chart never compiles this path)."""
    for i in range(gains.shape[0]):
        base, taus, ws, chs = margin_events(P, Q, gains[i], alpha, tau_max)
        ev_t, ev_w, ev_c, n_ev = _store_column(
            i, base, taus, ws, chs, delays, counts, n0, starts, ev_t, ev_w, ev_c, n_ev
        )
    return ev_t, ev_w, ev_c, n_ev


@njit(cache=True)
def _store_column(i, base, taus, ws, chs, delays, counts, n0, starts, ev_t, ev_w, ev_c, n_ev):
    """Column ``i``'s counts from its events, and the events appended to the buffers (grown when full)."""
    n0[i] = base
    _fill_column(base, taus, chs, delays, counts[i])
    m = taus.shape[0]
    if n_ev + m > ev_t.shape[0]:
        size = max(2 * ev_t.shape[0], n_ev + m)
        new_t, new_w, new_c = np.empty(size), np.empty(size), np.empty(size, dtype=np.int64)
        for k in range(n_ev):  # element copies: slice assignment compiles numba's string formatting
            new_t[k], new_w[k], new_c[k] = ev_t[k], ev_w[k], ev_c[k]
        ev_t, ev_w, ev_c = new_t, new_w, new_c
    for k in range(m):
        ev_t[n_ev + k], ev_w[n_ev + k], ev_c[n_ev + k] = taus[k], ws[k], chs[k]
    n_ev += m
    starts[i + 1] = n_ev
    return ev_t, ev_w, ev_c, n_ev


@dataclass(frozen=True)
class ChartResult:
    """Unstable-root counts per ``(gain, delay)`` cell and the exact crossing events of each gain column.

    Column ``i``'s events are ``event_delay[event_start[i]:event_start[i+1]]`` (sorted, s),
    with frequencies (rad/s) and count changes (+-2 pair, +-1 real root).
    """

    gains: np.ndarray
    delays: np.ndarray
    counts: np.ndarray  # (n_gains, n_delays), roots with Re s >= -margin
    margin: float
    count_at_zero: np.ndarray  # (n_gains,), at tau = 0
    event_start: np.ndarray
    event_delay: np.ndarray
    event_frequency: np.ndarray
    event_change: np.ndarray
    delay_independent_gain: float | None  # margin 0: no crossing for |g| below it
    delay_independent_frequency: float | None

    @property
    def stable(self) -> np.ndarray:
        """Boolean grid: every root has ``Re s < -margin``."""
        return self.counts == 0

    @property
    def stable_fraction(self) -> float:
        """Fraction of the grid's cells that are stable."""
        return float(np.mean(self.counts == 0)) if self.counts.size else 0.0

    def column_events(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(delays, frequencies, changes)`` of the crossing events of gain column ``i``."""
        a, b = self.event_start[i], self.event_start[i + 1]
        return self.event_delay[a:b], self.event_frequency[a:b], self.event_change[a:b]

    def stable_delay_intervals(self, i: int) -> list[tuple[float, float]]:
        """Stable delay intervals of gain column ``i`` inside the window ``[min(delays), max(delays)]``."""
        taus, _, changes = self.column_events(i)
        lo = float(self.delays.min()) if self.delays.size else 0.0
        hi = float(self.delays.max()) if self.delays.size else 0.0
        return intervals_from_events(int(self.count_at_zero[i]), taus, changes, lo, hi)


def chart(
    model,
    p: np.ndarray,
    gains: np.ndarray,
    delays: np.ndarray,
    margin: float = 0.0,
    *,
    progress: Callable[[int], None] | None = None,
) -> ChartResult:
    """Unstable-root count (``Re s >= -margin``) in every cell of the ``gains x delays`` grid, and crossing data.

    ``progress(done_columns)`` is called between blocks of columns if given.
    """
    gains = np.ascontiguousarray(gains, dtype=np.float64)
    delays = np.ascontiguousarray(delays, dtype=np.float64)
    if gains.ndim != 1 or delays.ndim != 1:
        raise InputError("gains and delays must be 1-D arrays")
    if not (np.all(np.isfinite(gains)) and np.all(np.isfinite(delays)) and math.isfinite(margin)):
        raise InputError("gains, delays and margin must be finite")
    if delays.size and delays.min() < 0 or margin < 0:
        raise InputError("delays and margin must be >= 0")
    P, Q = _pq(model, p)
    order = np.argsort(delays, kind="mergesort")
    sorted_delays = delays[order]
    tau_max = float(sorted_delays[-1]) if delays.size else 0.0
    counts_sorted = np.empty((gains.size, delays.size), dtype=np.int64)
    n0 = np.empty(gains.size, dtype=np.int64)
    starts = np.zeros(gains.size + 1, dtype=np.int64)
    cap = 4 * gains.size + 16
    ev_t, ev_w, ev_c = np.empty(cap), np.empty(cap), np.empty(cap, dtype=np.int64)
    n_ev = 0
    for a in range(0, gains.size, BLOCK):
        b = min(a + BLOCK, gains.size)
        block = (gains[a:b], sorted_delays, tau_max)
        buffers = (counts_sorted[a:b], n0[a:b], starts[a : b + 1], ev_t, ev_w, ev_c, n_ev)
        if margin == 0.0:
            ev_t, ev_w, ev_c, n_ev = _chart_block(P, Q, *block, *buffers)
        else:
            ev_t, ev_w, ev_c, n_ev = _chart_block_margin(P, Q, *block, float(margin), *buffers)
        if progress is not None:
            progress(b)
    if np.all(order == np.arange(delays.size)):
        counts = counts_sorted
    else:
        counts = np.empty_like(counts_sorted)
        counts[:, order] = counts_sorted
    if margin == 0.0:
        di_gain, di_freq = (float(v) for v in delay_independent_bound(P, Q))
    else:
        di_gain = di_freq = None
    return ChartResult(
        gains=gains,
        delays=delays,
        counts=counts,
        margin=float(margin),
        count_at_zero=n0,
        event_start=starts,
        event_delay=ev_t[:n_ev].copy(),
        event_frequency=ev_w[:n_ev].copy(),
        event_change=ev_c[:n_ev].copy(),
        delay_independent_gain=di_gain,
        delay_independent_frequency=di_freq,
    )


__all__ = [
    "ChartResult",
    "chart",
    "count_from_events",
    "intervals_from_events",
    "is_stable",
    "stable_delay_intervals",
    "unstable_count",
]
