"""The sweep's ``stability`` and ``abscissa`` analyses of a whole chunk in one compiled pass.

Per sample (coefficients ``P``, ``Q`` from the model's ``char_coeffs``) one
compiled loop computes the exact count at ``(g, tau)`` and the crossing events
of ``g`` up to ``delay_max`` (``count_and_events``), the delay-independent gain bound
and the spectral abscissa verified by exact counts
(``abscissa.verified_abscissa``); a second one turns the events into stable
delay intervals (``chart``'s own interval kernel) and picks the one that holds
``tau``.  The results are those of ``sweep.chunk.stability_row`` (the same
kernels for counts, bounds and intervals; the abscissa the same root to
rounding); a sample whose abscissa cannot be verified this way is computed by
``stability_row`` itself (collocation).  The chunk's results come back as
columns (a ``files.Table``), never as one Python object per sample.

The ``abscissa`` analysis is the first part alone: the exact count at ``(g, tau)``
(``crossing.count_at``) and the abscissa it verifies (``abscissa_rows``), without
the crossing events, the gain bound and the intervals, so fewer kernels to
compile (about 4 s of CPU less from an empty numba cache when this was measured
against the full pass).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from halfcar_sym.core import jit
from halfcar_sym.core.interpret import runner
from halfcar_sym.core.loader import Model
from halfcar_sym.stability.abscissa import verified_abscissa
from halfcar_sym.stability.chart import _intervals  # the kernel behind chart.intervals_from_events
from halfcar_sym.stability.crossing import count_and_events, count_at, delay_independent_bound
from halfcar_sym.sweep.files import Table, flat_intervals, split_intervals


@jit.kernel
def _chunk(Ps, Qs, g, tau, delay_max, ok, abscissa, frequency, count, bound, n0, starts, ev_t, ev_c):
    """Fill the per-sample outputs; crossing events of sample ``i`` are ``ev_*[starts[i]:starts[i+1]]``.

    Returns the (possibly grown) event buffers.
    """
    n_ev = 0
    for i in range(Ps.shape[0]):
        P, Q = Ps[i], Qs[i]
        count[i], n0[i], taus, _, changes = count_and_events(P, Q, g, tau, delay_max)
        bound[i] = delay_independent_bound(P, Q)[0]
        m = taus.shape[0]
        if n_ev + m > ev_t.shape[0]:
            size = max(2 * ev_t.shape[0], n_ev + m)
            new_t, new_c = np.empty(size), np.empty(size, dtype=np.int64)
            for k in range(n_ev):  # element by element: a slice assignment compiles numba's shape-error message
                new_t[k], new_c[k] = ev_t[k], ev_c[k]
            ev_t, ev_c = new_t, new_c
        for k in range(m):
            ev_t[n_ev + k], ev_c[n_ev + k] = taus[k], changes[k]
        n_ev += m
        starts[i + 1] = n_ev
        ok[i], abscissa[i], frequency[i] = verified_abscissa(P, Q, g, tau, count[i])
    return ev_t, ev_c


@jit.kernel
def _abscissa_chunk(Ps, Qs, g, tau, ok, abscissa, frequency, count):
    """Fill the per-sample count at ``(g, tau)`` and the abscissa it verifies (``ok`` False: not verified)."""
    for i in range(Ps.shape[0]):
        P, Q = Ps[i], Qs[i]
        count[i] = count_at(P, Q, g, tau)
        ok[i], abscissa[i], frequency[i] = verified_abscissa(P, Q, g, tau, count[i])


@jit.kernel
def _holding(intervals, tau, delay_max):
    """``(lo, hi)`` of the row of ``intervals`` (``(k, 2)``, s) that holds ``tau``; ``(nan, nan)`` if none."""
    for j in range(intervals.shape[0]):
        a, b = intervals[j, 0], intervals[j, 1]
        if (a < tau or a == tau == 0.0) and (tau < b or tau == b == delay_max):
            return a, b
    return math.nan, math.nan


def holding_interval(intervals: list[tuple[float, float]], tau: float, delay_max: float) -> tuple[float, float]:
    """The stable delay interval (s) that holds ``tau``, ``(nan, nan)`` if none.

    Interval ends are open at crossing delays (a root on the axis) and closed at 0 and ``delay_max``.
    """
    lo, hi = _holding(np.asarray(intervals, dtype=np.float64).reshape(-1, 2), float(tau), float(delay_max))
    return float(lo), float(hi)


@jit.kernel
def _chunk_intervals(n0, starts, ev_t, ev_c, tau, delay_max, lo, hi):
    """Stable delay intervals of every sample in ``[0, delay_max]`` from its events, as ``(values, offsets)``.

    Fills ``lo``, ``hi`` with the interval that holds ``tau`` (``nan`` if none).
    """
    n = n0.shape[0]
    offsets = np.zeros(n + 1, dtype=np.int64)
    values = np.empty((ev_t.shape[0] + n, 2))  # at most one interval per event, plus one
    for i in range(n):
        rows = _intervals(n0[i], ev_t[starts[i] : starts[i + 1]], ev_c[starts[i] : starts[i + 1]], 0.0, delay_max)
        k = rows.shape[0]
        for r in range(k):  # element by element (no shape-error message to compile)
            values[offsets[i] + r, 0], values[offsets[i] + r, 1] = rows[r, 0], rows[r, 1]
        offsets[i + 1] = offsets[i] + k
        lo[i], hi[i] = _holding(rows, tau, delay_max)
    return values[: offsets[n]], offsets


#: The columns of a ``stability`` chunk: name -> dtype (the intervals column is an object array).
_DTYPES = {"spectral_abscissa": np.float64, "rightmost_frequency": np.float64, "stable": np.bool_,
           "unstable_roots": np.int64, "gain_bound": np.float64, "delay_interval_lo": np.float64,
           "delay_interval_hi": np.float64}


def _from_rows(out: list[dict]) -> Table:
    """The columns of per-sample result dicts (the order of ``_DTYPES``, then the intervals)."""
    table: Table = {name: np.array([o[name] for o in out], dtype=dtype) for name, dtype in _DTYPES.items()}
    table["stable_delay_intervals"] = split_intervals(*flat_intervals([o["stable_delay_intervals"] for o in out]))
    return table


#: One sample's pass run interpreted, per analysis (s; 4.1 ms and 2.8 ms measured on the half-car): a sweep of
#: a few hundred samples is done before its kernels (about 10 s) would have compiled.
INTERPRETED_SAMPLE_SECONDS = {"stability": 5.0e-3, "abscissa": 3.5e-3}


def _pairs(model: Model, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The characteristic coefficients ``P``, ``Q`` of every parameter row, one row each."""
    coeffs = [model.kernels.char_coeffs(np.ascontiguousarray(r)) for r in rows]
    return np.array([c[0] for c in coeffs]), np.array([c[1] for c in coeffs])


def stability_rows(
    model: Model, rows: np.ndarray, g: float, tau: float, delay_max: float, fallback: Callable[[np.ndarray], dict],
    compiled: bool = True,
) -> Table:
    """The ``stability`` columns of every parameter row; ``fallback(p)`` gives a row the fast pass cannot verify.

    ``compiled=False``: the pass runs interpreted (``core.interpret``), the same numbers to rounding.
    """
    n = rows.shape[0]
    if n == 0:
        return _from_rows([])
    Ps, Qs = _pairs(model, rows)
    ok = np.zeros(n, dtype=np.bool_)
    abscissa, frequency, bound = np.empty(n), np.empty(n), np.empty(n)
    count, n0 = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    starts = np.zeros(n + 1, dtype=np.int64)
    lo, hi = np.empty(n), np.empty(n)
    run = runner(compiled)
    try:
        ev_t, ev_c = run(_chunk)(
            Ps, Qs, float(g), float(tau), float(delay_max), ok, abscissa, frequency, count, bound, n0, starts,
            np.empty(4 * n + 16), np.empty(4 * n + 16, dtype=np.int64),
        )
        values, offsets = run(_chunk_intervals)(n0, starts, ev_t, ev_c, float(tau), float(delay_max), lo, hi)
    except ArithmeticError:  # a sample the compiled pass cannot take (e.g. a division by zero): all go one by one
        return _from_rows([fallback(np.ascontiguousarray(r)) for r in rows])
    table: Table = {
        "spectral_abscissa": abscissa,
        "rightmost_frequency": frequency,
        "stable": count == 0,
        "unstable_roots": count,
        "gain_bound": bound,
        "delay_interval_lo": lo,
        "delay_interval_hi": hi,
        "stable_delay_intervals": split_intervals(values, offsets),
    }
    for i in np.flatnonzero(~ok):  # the few samples the fast pass cannot verify
        row = fallback(np.ascontiguousarray(rows[i]))
        for name in _DTYPES:
            table[name][i] = row[name]
        table["stable_delay_intervals"][i] = np.asarray(row["stable_delay_intervals"], dtype=np.float64).reshape(-1, 2)
    return table


#: The columns of an ``abscissa`` chunk: name -> dtype.
ABSCISSA_DTYPES = {name: _DTYPES[name] for name in ("spectral_abscissa", "rightmost_frequency", "stable",
                                                    "unstable_roots")}


def abscissa_rows(
    model: Model, rows: np.ndarray, g: float, tau: float, delay_max: float, fallback: Callable[[np.ndarray], dict],
    compiled: bool = True,
) -> Table:
    """The ``abscissa`` columns of every parameter row (``stability_rows``' first four, the same numbers);
    ``fallback(p)`` gives a row the fast pass cannot verify.  ``delay_max`` is unused (``stability_rows``'
    arguments); ``compiled=False``: the pass runs interpreted."""
    n = rows.shape[0]
    if n == 0:
        return {name: np.zeros(0, dtype=dtype) for name, dtype in ABSCISSA_DTYPES.items()}
    Ps, Qs = _pairs(model, rows)
    ok = np.zeros(n, dtype=np.bool_)
    abscissa, frequency, count = np.empty(n), np.empty(n), np.empty(n, dtype=np.int64)
    try:
        runner(compiled)(_abscissa_chunk)(Ps, Qs, float(g), float(tau), ok, abscissa, frequency, count)
    except ArithmeticError:  # a sample the compiled pass cannot take: all go one by one
        ok[:] = False
    table: Table = {"spectral_abscissa": abscissa, "rightmost_frequency": frequency, "stable": count == 0,
                    "unstable_roots": count}
    for i in np.flatnonzero(~ok):
        row = fallback(np.ascontiguousarray(rows[i]))
        for name in ABSCISSA_DTYPES:
            table[name][i] = row[name]
    return table
