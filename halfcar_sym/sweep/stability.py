"""The sweep's ``stability`` analysis of a whole chunk in one compiled pass.

Per sample (coefficients ``P``, ``Q`` from the model's ``char_coeffs``) one
compiled loop computes the exact count at ``(g, tau)`` and the crossing events
of ``g`` up to ``delay_max`` (``count_and_events``), the delay-independent gain bound
and the spectral abscissa verified by exact counts
(``abscissa.verified_abscissa``).  The results are those of
``sweep.stability_row`` (the same kernels for counts, bounds and intervals; the
abscissa the same root to rounding); a sample whose abscissa cannot be
verified this way is computed by ``stability_row`` itself (collocation).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit

from halfcar_sym.core.loader import Model
from halfcar_sym.stability.abscissa import verified_abscissa
from halfcar_sym.stability.chart import intervals_from_events
from halfcar_sym.stability.crossing import count_and_events, delay_independent_bound


@njit(cache=True)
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
            new_t[:n_ev], new_c[:n_ev] = ev_t[:n_ev], ev_c[:n_ev]
            ev_t, ev_c = new_t, new_c
        ev_t[n_ev : n_ev + m] = taus
        ev_c[n_ev : n_ev + m] = changes
        n_ev += m
        starts[i + 1] = n_ev
        ok[i], abscissa[i], frequency[i] = verified_abscissa(P, Q, g, tau, count[i])
    return ev_t, ev_c


def holding_interval(intervals: list[tuple[float, float]], tau: float, delay_max: float) -> tuple[float, float]:
    """The stable delay interval (s) that holds ``tau``, ``(nan, nan)`` if none.

    Interval ends are open at crossing delays (a root on the axis) and closed at 0 and ``delay_max``.
    """
    for a, b in intervals:
        if (a < tau or a == tau == 0.0) and (tau < b or tau == b == delay_max):
            return a, b
    return math.nan, math.nan


def stability_rows(
    model: Model, rows: np.ndarray, g: float, tau: float, delay_max: float, fallback: Callable[[np.ndarray], dict]
) -> list[dict]:
    """The ``stability`` results of every parameter row; ``fallback(p)`` gives a row the fast pass cannot verify."""
    n = rows.shape[0]
    coeffs = [model.kernels.char_coeffs(np.ascontiguousarray(r)) for r in rows]
    if n == 0:
        return []
    Ps = np.array([c[0] for c in coeffs])
    Qs = np.array([c[1] for c in coeffs])
    ok = np.zeros(n, dtype=np.bool_)
    abscissa, frequency, bound = np.empty(n), np.empty(n), np.empty(n)
    count, n0 = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    starts = np.zeros(n + 1, dtype=np.int64)
    try:
        ev_t, ev_c = _chunk(
            Ps, Qs, float(g), float(tau), float(delay_max), ok, abscissa, frequency, count, bound, n0, starts,
            np.empty(4 * n + 16), np.empty(4 * n + 16, dtype=np.int64),
        )
    except ArithmeticError:  # a sample the compiled pass cannot take (e.g. a division by zero): all go one by one
        return [fallback(np.ascontiguousarray(r)) for r in rows]
    out = []
    for i in range(n):
        if not ok[i]:
            out.append(fallback(np.ascontiguousarray(rows[i])))
            continue
        a, b = starts[i], starts[i + 1]
        intervals = [(float(x), float(y)) for x, y in intervals_from_events(n0[i], ev_t[a:b], ev_c[a:b], 0.0,
                                                                             float(delay_max))]
        lo, hi = holding_interval(intervals, tau, delay_max)
        out.append({
            "spectral_abscissa": float(abscissa[i]),
            "rightmost_frequency": float(frequency[i]),
            "stable": bool(count[i] == 0),
            "unstable_roots": int(count[i]),
            "gain_bound": float(bound[i]),
            "delay_interval_lo": lo,
            "delay_interval_hi": hi,
            "stable_delay_intervals": intervals,
        })
    return out
