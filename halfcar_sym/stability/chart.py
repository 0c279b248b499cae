"""Exact stability charts in the ``(g, tau)`` plane by root counting (D-subdivision).

For each gain: the number of roots with ``Re s >= -margin`` at ``tau = 0`` (Routh
array of ``P + g Q``, shifted by ``margin``), then ``+-2`` (a complex pair) or
``+-1`` (a real root, margin > 0 only) at every crossing delay up to the window's
top.  With ``margin = 0`` the crossings come from the positive roots of the crossing
polynomial (``halfcar_sym.stability.crossing``); with ``margin > 0`` from a 1-D search
in ``w`` (``halfcar_sym.stability.margin``).  A root exactly on the line counts as
unstable.

The work per gain column scales with the grid, not with the delay window: the count
in a cell comes in closed form (margin 0: how many crossing delays
``(theta + 2 pi k) / w`` lie below it; margin > 0: the traced crossings below the
tail frequency plus the tail's level count), the stable intervals need only the
crossings up to a delay beyond which the count stays positive, and the crossings
kept for the output are merged per gap between consecutive grid delays: within one
gap, crossings with the same count change become one row that says how many it
stands for (its delay and frequency are the first one's).  Sizes are estimated and
checked (``halfcar_sym.core.limits``) before the work starts.

Gains in the model's gain unit, delays in s, margin in 1/s.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from halfcar_sym.core import jit, limits
from halfcar_sym.core.errors import InputError, SizeLimitError
from halfcar_sym.core.interpret import compile_for, interpreted, runner
from halfcar_sym.core.loader import Model
from halfcar_sym.stability.crossing import (
    TWO_PI,
    branch_events,
    characteristic_polynomials,
    check_gain_range,
    column_crossings,
    count_at,
    crossing_polynomials,
    crossing_table,
    crossings_before,
    crossings_up_to,
    decisive_events,
    delay_independent_bound,
    interval_horizon,
)
from halfcar_sym.stability.intervals import keep_interval
from halfcar_sym.stability.margin import (
    EXP_TOP,
    TAIL_TAU,
    count_at_zero,
    count_from_events,
    head_events,
    head_intervals,
    head_steps,
    margin_intervals,
    shifted,
    tail_data,
    tail_event,
    tail_levels,
    tail_start,
)
from halfcar_sym.stability.polynomials import linear_combination, routh_count

#: Gain columns per compiled call between progress updates.
BLOCK = 64
#: The margin trace may take this many times its estimated steps (plus ``TRACE_SLACK``) before it is stopped:
#: a backstop for a pathological column; the estimate itself is what the limits check.
TRACE_FACTOR = 100.0
TRACE_SLACK = 1_000_000


#: Planned margin-trace steps above which interpreted stable intervals run their trace compiled (20 us a step).
INTERPRETED_TRACE_STEPS = 5_000
#: One interpreted count at the reference degree (s; 0.5 ms measured, with a margin the same after the shift), and
#: one interpreted call of ``stable_delay_intervals`` (0.5 ms; with a margin, plan and trace, 2-5 ms).
INTERPRETED_COUNT_SECONDS = 0.6e-3
INTERPRETED_INTERVALS_SECONDS = 0.6e-3
INTERPRETED_MARGIN_INTERVALS_SECONDS = 5.0e-3


#: A chart's interpreted time, to choose how it runs (``core.interpret.compile_for``), measured on 2 cores for a
#: characteristic polynomial of degree ``REFERENCE_DEGREE`` (the half-car; 400 x 400: 0.78 s, with margin 0.5 1/s:
#: 1.7 s): per gain column, per margin plan of a gain, per margin-trace step, per cell (s).  A column's root
#: isolation grows as the degree squared (degree 2: 0.09 s, 6: 0.24 s, 8: 0.40 s for 200 x 200), a cell's and a
#: step's work as the degree.
REFERENCE_DEGREE = 6
INTERPRETED_COLUMN_SECONDS = 1.6e-3
INTERPRETED_PLAN_SECONDS = 2.5e-3
INTERPRETED_STEP_SECONDS = 2.0e-5
INTERPRETED_CELL_SECONDS = 1.6e-6


def interpreted_seconds(n_gains: int, n_delays: int, margin: float = 0.0, steps: float = 0.0,
                        degree: int = REFERENCE_DEGREE) -> float:
    """Estimated time (s) of an ``n_gains x n_delays`` chart's columns run interpreted, for a characteristic
    polynomial of ``degree`` (``steps``: the margin's planned trace steps; a margin's plan, ``n_gains`` times
    ``plan_seconds(degree)``, not included)."""
    r = max(degree, 1) / REFERENCE_DEGREE
    per_column = INTERPRETED_COLUMN_SECONDS * r * r + n_delays * INTERPRETED_CELL_SECONDS * r
    return n_gains * per_column + (steps * INTERPRETED_STEP_SECONDS * r if margin > 0.0 else 0.0)


def count_seconds(degree: int = REFERENCE_DEGREE) -> float:
    """Estimated time (s) of one ``unstable_count`` run interpreted (root isolation: as the degree squared)."""
    r = max(degree, 1) / REFERENCE_DEGREE
    return INTERPRETED_COUNT_SECONDS * r * r


def intervals_seconds(degree: int = REFERENCE_DEGREE, margin: float = 0.0) -> float:
    """Estimated time (s) of one ``stable_delay_intervals`` run interpreted."""
    r = max(degree, 1) / REFERENCE_DEGREE
    return (INTERPRETED_MARGIN_INTERVALS_SECONDS if margin > 0.0 else INTERPRETED_INTERVALS_SECONDS) * r * r


def plan_seconds(degree: int = REFERENCE_DEGREE) -> float:
    """Estimated time (s) of a margin's plan of one gain run interpreted."""
    r = max(degree, 1) / REFERENCE_DEGREE
    return INTERPRETED_PLAN_SECONDS * r * r


def _check(g: float, tau: float, margin: float) -> None:
    if not (math.isfinite(g) and math.isfinite(tau) and math.isfinite(margin)):
        raise InputError(f"gain, delay and margin must be finite (g={g!r}, tau={tau!r}, margin={margin!r})")
    if tau < 0 or margin < 0:
        raise InputError(f"need tau >= 0 and margin >= 0 (tau={tau!r}, margin={margin!r})")


# ----------------------------------------------------------------------------------------------
# Planning: what a margin computation will take, before it is done


@jit.kernel
def _plan_margin(P, Q, gains, alpha, tau_max, w_top):
    """Per gain: the head's admissible intervals (padded, with their number), estimated trace steps, and the
    tail's crossing count up to ``tau_max``."""
    Ps, Qs = shifted(P, Q, alpha)
    n_g = gains.shape[0]
    intervals = np.zeros((n_g, 2 * Ps.shape[0] + 1, 2))
    n_iv = np.zeros(n_g, dtype=np.int64)
    steps = np.zeros(n_g)
    tail_total = np.zeros(n_g)
    for i in range(n_g):
        g = gains[i]
        if g == 0.0 or tau_max <= 0.0:
            continue
        iv = head_intervals(Ps, Qs, g, alpha, tau_max, w_top)
        n_iv[i] = iv.shape[0]
        for r in range(iv.shape[0]):  # element by element: a slice assignment compiles numba's shape-error message
            intervals[i, r, 0], intervals[i, r, 1] = iv[r, 0], iv[r, 1]
        steps[i] = head_steps(Ps, Qs, g, alpha, iv)
        tail_total[i] = tail_levels(Ps, Qs, g, alpha, tail_data(Ps, Qs, g, alpha, w_top), tau_max)
    return intervals, n_iv, steps, tail_total


@functools.lru_cache(maxsize=256)
def _tail_start(P: bytes, Q: bytes, margin: float) -> float:
    """``tail_start`` of the float64 coefficient bytes ``P``, ``Q`` (memoised: one car, thousands of counts)."""
    return float(tail_start(np.frombuffer(P), np.frombuffer(Q), margin))


def _margin_plan(P: np.ndarray, Q: np.ndarray, gains: np.ndarray, margin: float, tau_max: float,
                 compiled: bool = True):
    """``(w_top, intervals, n_intervals, steps, tail crossings)`` per gain; ``SizeLimitError`` if a count
    cannot be held exactly.  ``compiled=False``: the plan runs interpreted."""
    if 2.0 * margin * tau_max > EXP_TOP:  # e^{alpha tau} beyond a float: the count is astronomic
        limits.chart_count(math.inf, margin, tau_max)
    w_top = _tail_start(np.ascontiguousarray(P, dtype=np.float64).tobytes(),
                        np.ascontiguousarray(Q, dtype=np.float64).tobytes(), float(margin))
    plan = runner(compiled)(_plan_margin)
    intervals, n_iv, steps, tail_total = plan(P, Q, gains, float(margin), float(tau_max), w_top)
    if gains.size:
        limits.chart_count(2.0 * float(tail_total.max()), margin, tau_max)
    return w_top, intervals, n_iv, steps, tail_total


def _budget(steps: float) -> int:
    return int(TRACE_FACTOR * steps) + TRACE_SLACK


def _trace_too_long(g: float, margin: float, budget: int) -> SizeLimitError:
    return SizeLimitError(
        f"margin {margin:g} 1/s at gain {g:g}: the crossing trace needed more than {budget} steps "
        f"(about {budget * limits.SECONDS_PER_TRACE_STEP:.3g} s)"
    )


def unstable_count(
    model: Model, p: np.ndarray, g: float, tau: float, margin: float = 0.0, *, compiled: bool = True
) -> int:
    """Number of characteristic roots with ``Re s >= -margin`` at gain ``g``, delay ``tau`` (s), by D-subdivision.

    With a margin ``alpha`` the roots ``s = z - alpha`` with ``Re z >= 0`` are those of
    ``P(z - alpha) + g e^{alpha tau} e^{-z tau} Q(z - alpha)``: the margin-0 count of the shifted pair at the
    gain ``g e^{alpha tau}`` (a chart's column, where that gain moves with the delay, traces its
    crossings instead: ``stability.margin``; the two agree, ``tests/test_chart.py``).
    ``compiled=False`` runs the count in the interpreter (``core.interpret``): about 0.5 ms instead of
    5 us, and nothing to compile, for a command that counts once.
    """
    _check(g, tau, margin)
    P, Q = characteristic_polynomials(model, p)
    check_gain_range(P, Q, g, tau if margin == 0.0 else 0.0)
    run = runner(compiled)
    if margin == 0.0:
        return int(run(count_at)(P, Q, float(g), float(tau)))
    if 2.0 * margin * tau > EXP_TOP:  # e^{alpha tau} beyond a float: the count is astronomic
        limits.chart_count(math.inf, margin, tau)
    Ps, Qs = run(shifted)(P, Q, float(margin))
    gs = float(g) * math.exp(margin * tau)
    try:
        check_gain_range(Ps, Qs, gs, tau)
    except InputError:  # the shifted gain overflows, or its bound on the crossings (loose) is beyond a count:
        cell = chart(model, p, np.array([float(g)]), np.array([float(tau)]), margin, compiled=compiled)
        return int(cell.counts[0, 0])  # the chart's trace counts (or refuses) exactly
    return int(run(count_at)(Ps, Qs, gs, float(tau)))


def is_stable(model: Model, p: np.ndarray, g: float, tau: float, margin: float = 0.0) -> bool:
    """Whether every characteristic root has ``Re s < -margin`` (margin in 1/s)."""
    return unstable_count(model, p, g, tau, margin) == 0


# ----------------------------------------------------------------------------------------------
# Stable intervals from crossing events


@jit.kernel
def _intervals(n0, taus, changes, lo, hi):
    """Rows ``(a, b)``: delay intervals inside ``[lo, hi]`` where the count is 0 (see ``intervals_from_events``)."""
    out = np.empty((taus.shape[0] + 1, 2))
    n_out = np.int64(0)
    count = n0
    start = 0.0
    i = 0
    n = taus.shape[0]
    while True:
        end = taus[i] if i < n else math.inf
        if count == 0:
            n_out = keep_interval(out, n_out, start, end, lo, hi)
        if end >= hi:
            break
        while i < n and taus[i] == end:
            count += changes[i]
            i += 1
        start = end
    return out[:n_out]


def intervals_from_events(
    n0: int, taus: np.ndarray, changes: np.ndarray, lo: float, hi: float
) -> list[tuple[float, float]]:
    """Delay intervals inside ``[lo, hi]`` where the count is 0, from the ``tau = 0`` count and sorted events.

    Interval ends are event delays (exact) or the window's ends.  A point where a
    root sits on the line is unstable, so intervals are open at event ends.
    """
    taus = np.ascontiguousarray(taus, dtype=np.float64)
    changes = np.ascontiguousarray(changes, dtype=np.int64)
    rows = _intervals(np.int64(n0), taus, changes, float(lo), float(hi))
    return [(float(a), float(b)) for a, b in rows]


@jit.kernel
def _axis_intervals(P, Q, pp, qq, g, lo, hi):
    """Stable intervals in ``[lo, hi]`` of one gain, margin 0, from the crossings up to the horizon."""
    n0, taus, _, changes = decisive_events(P, Q, pp, qq, g, hi)
    return _intervals(n0, taus, changes, lo, hi)


@jit.kernel
def _margin_column_intervals(P, Q, g, alpha, lo, hi, w_top, iv, max_steps):
    """Stable intervals in ``[lo, hi]`` of one gain with a margin, and the trace's steps (-1: it ran out).

    ``iv``: the gain's admissible intervals up to ``hi`` from its plan (``_plan_margin``), not computed again.
    """
    Ps, Qs = shifted(P, Q, alpha)
    n0 = count_at_zero(Ps, Qs, g)
    taus, _, changes, steps = head_events(Ps, Qs, g, alpha, hi, iv, max_steps)
    tail = tail_data(Ps, Qs, g, alpha, w_top)
    return margin_intervals(Ps, Qs, g, alpha, n0, taus, changes, tail, lo, hi), steps


def stable_delay_intervals(
    model: Model, p: np.ndarray, g: float, tau_max: float, margin: float = 0.0, *, compiled: bool = True
) -> list[tuple[float, float]]:
    """Delay intervals in ``[0, tau_max]`` (s) on which every root has ``Re s < -margin``; exact crossing ends.

    ``compiled=False`` runs the kernels interpreted (about 0.5 ms, with a margin 2-5 ms); a margin trace of
    more than ``INTERPRETED_TRACE_STEPS`` steps runs compiled either way.
    """
    _check(g, tau_max, margin)
    P, Q = characteristic_polynomials(model, p)
    check_gain_range(P, Q, g)
    run = runner(compiled)
    if margin == 0.0:
        pp, qq = run(crossing_polynomials)(P, Q)
        rows = run(_axis_intervals)(P, Q, pp, qq, float(g), 0.0, float(tau_max))
        return [(float(a), float(b)) for a, b in rows]
    w_top, head, n_head, plan_steps, _ = _margin_plan(P, Q, np.array([float(g)]), float(margin), float(tau_max),
                                                      compiled)
    steps = float(plan_steps[0])
    limits.check_time(f"margin {margin:g} 1/s at gain {g:g}", steps * limits.SECONDS_PER_TRACE_STEP)
    trace = runner(compiled or steps > INTERPRETED_TRACE_STEPS)(_margin_column_intervals)
    iv = np.ascontiguousarray(head[0, : n_head[0]])
    rows, used = trace(P, Q, float(g), float(margin), 0.0, float(tau_max), w_top, iv, _budget(steps))
    if used < 0:
        raise _trace_too_long(g, margin, _budget(steps))
    return [(float(a), float(b)) for a, b in rows]


# ----------------------------------------------------------------------------------------------
# Chart columns


@jit.inner
def _copy_rows(dst, src, n):
    """``dst[:n] = src[:n]`` element by element (slice assignment compiles numba's string formatting)."""
    for i in range(n):
        for k in range(src.shape[1]):
            dst[i, k] = src[i, k]


@jit.inner
def _append(buf, n, values):
    """``buf`` (rows x k, float) with room for one more row, the row written at ``n``."""
    if n >= buf.shape[0]:
        new = np.empty((2 * buf.shape[0] + 16, buf.shape[1]))
        _copy_rows(new, buf, n)
        buf = new
    for k in range(buf.shape[1]):
        buf[n, k] = values[k]
    return buf, n + 1


@jit.inner
def _change_of(slot):
    return (2, -2, 1, -1)[slot]


@jit.inner
def _emit_gap(rows, n_rows, first_t, first_w, counts):
    """Append the merged rows ``(delay, frequency, change, events)`` of one gap, by delay."""
    left = 0
    for k in range(4):
        if counts[k] > 0.0:
            left += 1
    while left > 0:
        best = -1
        for k in range(4):
            if counts[k] > 0.0 and (best < 0 or first_t[k] < first_t[best]):
                best = k
        if n_rows >= rows.shape[0]:
            new = np.empty((2 * rows.shape[0] + 16, 4))
            _copy_rows(new, rows, n_rows)
            rows = new
        rows[n_rows, 0] = first_t[best]
        rows[n_rows, 1] = first_w[best]
        rows[n_rows, 2] = _change_of(best)
        rows[n_rows, 3] = counts[best]
        n_rows += 1
        counts[best] = 0.0
        left -= 1
    return rows, n_rows


@jit.inner
def _slot(change):
    if change == 2:
        return 0
    if change == -2:
        return 1
    return 2 if change == 1 else 3


@jit.inner
def _axis_column(P, Q, pp, qq, g, delays, counts_row, rows, n_rows):
    """Margin 0, one gain: counts at ``delays`` (ascending) in closed form, merged rows and stable intervals.

    Returns ``(n0, events, rows, n_rows, intervals)``; the intervals need only the crossings
    up to ``interval_horizon``.

    A frequency's closed forms are evaluated again only at a cell that reached its next
    crossing delay (or sat on one), so a cell costs a comparison per frequency.
    """
    omega, theta, change, m = crossing_table(P, Q, pp, qq, g)
    n0 = routh_count(linear_combination(P, Q, g))
    done = np.zeros(m)  # crossings with delay <= the current grid delay
    passed = np.zeros(m)  # crossings the count has passed there (a stabilising one only after it)
    next_t = theta[:m] / omega[:m]
    first_t = np.empty(4)
    first_w = np.empty(4)
    counts = np.zeros(4)
    for j in range(delays.shape[0]):
        t = delays[j]
        total = n0
        any_new = False
        for b in range(m):
            if change[b] == 0:
                continue
            if t >= next_t[b] or passed[b] != done[b]:
                k = crossings_up_to(omega[b], theta[b], t)
                if k > done[b]:
                    s = _slot(change[b])
                    if not any_new:
                        first_t[:] = math.inf
                        any_new = True
                    counts[s] += k - done[b]
                    tk = (theta[b] + TWO_PI * done[b]) / omega[b]
                    if tk < first_t[s]:
                        first_t[s] = tk
                        first_w[s] = omega[b]
                    done[b] = k
                next_t[b] = (theta[b] + TWO_PI * done[b]) / omega[b]
                passed[b] = crossings_before(omega[b], theta[b], change[b], t)
            total += change[b] * np.int64(passed[b])
        counts_row[j] = total
        if any_new:
            rows, n_rows = _emit_gap(rows, n_rows, first_t, first_w, counts)
    lo, hi = delays[0], delays[delays.shape[0] - 1]
    top = min(hi, interval_horizon(n0, omega, theta, change, m))
    taus, _, chs = branch_events(omega, theta, change, m, top)
    return n0, done.sum(), rows, n_rows, _intervals(n0, taus, chs, lo, hi)


@jit.inner
def _margin_column(P, Q, Ps, Qs, g, alpha, delays, w_top, iv, max_steps, counts_row, rows, n_rows):
    """Margin > 0, one gain: counts at ``delays`` (ascending), merged rows and stable intervals.

    Returns ``(n0, events, steps, rows, n_rows, intervals)``; ``steps < 0``: the trace ran out.
    """
    n0 = count_at_zero(Ps, Qs, g)
    nd = delays.shape[0]
    lo, hi = delays[0], delays[nd - 1]
    taus, ws, chs, steps = head_events(Ps, Qs, g, alpha, hi, iv, max_steps)
    if steps < 0:
        return n0, 0.0, steps, rows, n_rows, np.empty((0, 2))
    tail = tail_data(Ps, Qs, g, alpha, w_top)
    first_t = np.empty(4)
    first_w = np.empty(4)
    counts = np.empty(4)
    e = 0
    n_ev = taus.shape[0]
    head_sum = 0  # changes of the head crossings with delay <= the current grid delay
    done = 0.0
    for j in range(nd):
        t = delays[j]
        levels = tail_levels(Ps, Qs, g, alpha, tail, t) if t >= tail[TAIL_TAU] else 0.0
        if (e < n_ev and taus[e] <= t) or levels > done:
            first_t[:] = math.inf
            counts[:] = 0.0
            while e < n_ev and taus[e] <= t:
                s = _slot(chs[e])
                counts[s] += 1.0
                if taus[e] < first_t[s]:
                    first_t[s] = taus[e]
                    first_w[s] = ws[e]
                head_sum += chs[e]
                e += 1
            if levels > done:
                tk, wk = tail_event(Ps, Qs, g, alpha, tail, done + 1.0)
                counts[0] += levels - done
                if tk < first_t[0]:
                    first_t[0] = tk
                    first_w[0] = wk
                done = levels
            rows, n_rows = _emit_gap(rows, n_rows, first_t, first_w, counts)
        at_t = 0  # a stabilising crossing exactly at t counts only after it
        k = e - 1
        while k >= 0 and taus[k] == t:
            if chs[k] < 0:
                at_t += chs[k]
            k -= 1
        counts_row[j] = n0 + head_sum - at_t + 2 * np.int64(levels)
    found = margin_intervals(Ps, Qs, g, alpha, n0, taus, chs, tail, lo, hi)
    return n0, n_ev + done, steps, rows, n_rows, found


@jit.kernel
def _axis_block(P, Q, gains, delays, counts, n0, totals, starts, rows, n_rows, iv_starts, ivs, n_ivs):
    """Margin 0: a block of gain columns (delays ascending); the row and interval buffers grow as needed."""
    pp, qq = crossing_polynomials(P, Q)
    for i in range(gains.shape[0]):
        n0[i], totals[i], rows, n_rows, found = _axis_column(P, Q, pp, qq, gains[i], delays, counts[i], rows, n_rows)
        starts[i + 1] = n_rows
        for row in found:
            ivs, n_ivs = _append(ivs, n_ivs, row)
        iv_starts[i + 1] = n_ivs
    return rows, n_rows, ivs, n_ivs


@jit.kernel
def _margin_block(P, Q, gains, delays, alpha, w_top, head, n_head, budgets, counts, n0, totals, starts, rows,
                  n_rows, iv_starts, ivs, n_ivs):
    """Margin > 0: a block of gain columns (``head``, ``n_head``: their admissible intervals from the plan);
    returns the index of a column whose trace ran out (-1: none)."""
    Ps, Qs = shifted(P, Q, alpha)
    for i in range(gains.shape[0]):
        base, total, steps, rows, n_rows, found = _margin_column(
            P, Q, Ps, Qs, gains[i], alpha, delays, w_top, head[i, : n_head[i]], budgets[i], counts[i], rows, n_rows
        )
        if steps < 0:
            return i, rows, n_rows, ivs, n_ivs
        n0[i], totals[i] = base, total
        starts[i + 1] = n_rows
        for row in found:
            ivs, n_ivs = _append(ivs, n_ivs, row)
        iv_starts[i + 1] = n_ivs
    return -1, rows, n_rows, ivs, n_ivs


@jit.kernel
def _plan_axis(P, Q, gains, lo, hi, n_delays):
    """Margin 0, per gain: crossings up to ``hi`` (what the rows merge) and those the intervals need."""
    pp, qq = crossing_polynomials(P, Q)
    n = pp.shape[0]
    omega = np.empty(n)
    theta = np.empty(n)
    change = np.empty(n, dtype=np.int64)
    rows = np.zeros(gains.shape[0])
    needed = np.zeros(gains.shape[0])
    for i in range(gains.shape[0]):
        m = column_crossings(P, Q, pp, qq, gains[i], omega, theta, change)
        n0 = routh_count(linear_combination(P, Q, gains[i]))
        top = min(hi, interval_horizon(n0, omega, theta, change, m))
        total = 0.0
        for b in range(m):
            if change[b] != 0:
                total += crossings_up_to(omega[b], theta[b], hi)
                needed[i] += crossings_up_to(omega[b], theta[b], top)
        rows[i] = min(total, 2.0 * n_delays)
    return rows, needed


@dataclass(frozen=True)
class ChartResult:
    """Unstable-root counts per ``(gain, delay)`` cell, the crossings the grid resolves, the exact stable intervals.

    Column ``i``'s crossing rows are ``event_delay[event_start[i]:event_start[i+1]]`` (sorted, s),
    with frequencies (rad/s), count changes (+-2 pair, +-1 real root) and ``event_count``: how
    many crossings of that change inside one gap between consecutive grid delays the row
    stands for (1: one exact crossing; its delay and frequency are the first one's).
    ``events_total[i]`` is the number of crossings of column ``i`` up to the window's top.
    Column ``i``'s stable intervals are ``interval_lo/hi[interval_start[i]:interval_start[i+1]]``
    (s, exact crossing ends or the window's ends).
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
    event_count: np.ndarray
    events_total: np.ndarray
    interval_start: np.ndarray
    interval_lo: np.ndarray
    interval_hi: np.ndarray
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

    @property
    def merged_events(self) -> int:
        """Crossings not listed one by one (merged into a row with others of its gap)."""
        return int(np.sum(self.event_count) - self.event_count.size)

    def column_events(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(delays, frequencies, changes)`` of the crossing rows of gain column ``i``."""
        a, b = self.event_start[i], self.event_start[i + 1]
        return self.event_delay[a:b], self.event_frequency[a:b], self.event_change[a:b]

    def stable_delay_intervals(self, i: int) -> list[tuple[float, float]]:
        """Stable delay intervals of gain column ``i`` inside the window ``[min(delays), max(delays)]``."""
        a, b = self.interval_start[i], self.interval_start[i + 1]
        return [(float(lo), float(hi)) for lo, hi in zip(self.interval_lo[a:b], self.interval_hi[a:b])]


def _check_totals(gains: np.ndarray, totals: np.ndarray, margin: float, tau_max: float) -> None:
    """``SizeLimitError`` if a column crosses more often than a count can be held exactly (huge ``|g| tau``)."""
    if totals.size and not (np.all(np.isfinite(totals)) and totals.max() < limits.MAX_COUNT):
        worst = int(np.argmax(np.where(np.isfinite(totals), totals, np.inf)))
        about = f"about {totals[worst]:.3g}" if np.isfinite(totals[worst]) else "too many to count"
        raise SizeLimitError(
            f"gain {gains[worst]:g}: {about} crossings of Re s = {-margin:g} up to delay {tau_max:g} s, and a count "
            f"holds at most {limits.MAX_COUNT:.3g} exactly; use smaller gains or a shorter delay window"
        )


def _check_grid(gains: np.ndarray, delays: np.ndarray, margin: float) -> None:
    if gains.ndim != 1 or delays.ndim != 1:
        raise InputError("gains and delays must be 1-D arrays")
    if not (np.all(np.isfinite(gains)) and np.all(np.isfinite(delays)) and math.isfinite(margin)):
        raise InputError("gains, delays and margin must be finite")
    if delays.size and delays.min() < 0 or margin < 0:
        raise InputError("delays and margin must be >= 0")
    limits.chart_cells(gains.size, delays.size, f"a {gains.size} x {delays.size} chart")


@dataclass
class _Columns:
    """What the column blocks fill, delays ascending: counts, ``tau = 0`` counts, crossings per column, and the
    crossing rows and stable intervals (buffers that grow, ``n_rows`` and ``n_ivs`` of them used)."""

    counts: np.ndarray
    n0: np.ndarray
    totals: np.ndarray
    starts: np.ndarray
    iv_starts: np.ndarray
    rows: np.ndarray
    ivs: np.ndarray
    n_rows: int = 0
    n_ivs: int = 0

    @classmethod
    def empty(cls, n_g: int, n_d: int) -> _Columns:
        return cls(np.zeros((n_g, n_d), dtype=np.int64), np.zeros(n_g, dtype=np.int64), np.zeros(n_g),
                   np.zeros(n_g + 1, dtype=np.int64), np.zeros(n_g + 1, dtype=np.int64), np.empty((4 * n_g + 16, 4)),
                   np.empty((2 * n_g + 16, 2)))


def _request(n_g: int, n_d: int, hi: float, margin: float) -> str:
    return f"a {n_g} x {n_d} chart up to delay {hi:g} s" + (f" with margin {margin:g} 1/s" if margin else "")


def _axis_columns(P: np.ndarray, Q: np.ndarray, gains: np.ndarray, delays: np.ndarray, out: _Columns,
                  progress: Callable[[int], None] | None, compiled: bool | None) -> None:
    """Margin 0: check the work against the limits, then fill ``out`` block by block (delays ascending)."""
    n_g, n_d = gains.size, delays.size
    run = runner(compile_for(interpreted_seconds(n_g, n_d, degree=P.shape[0] - 1), compiled))
    row_est, needed = run(_plan_axis)(P, Q, gains, float(delays[0]), float(delays[-1]), n_d)
    limits.chart_work(n_g, n_d, float(row_est.sum() + 0.5 * needed.sum() + n_g), 0.0,
                      _request(n_g, n_d, float(delays[-1]), 0.0))
    block = run(_axis_block)
    for a in range(0, n_g, BLOCK):
        b = min(a + BLOCK, n_g)
        out.rows, out.n_rows, out.ivs, out.n_ivs = block(
            P, Q, gains[a:b], delays, out.counts[a:b], out.n0[a:b], out.totals[a:b], out.starts[a : b + 1],
            out.rows, out.n_rows, out.iv_starts[a : b + 1], out.ivs, out.n_ivs,
        )
        if progress is not None:
            progress(b)


def _margin_columns(P: np.ndarray, Q: np.ndarray, gains: np.ndarray, delays: np.ndarray, margin: float,
                    out: _Columns, progress: Callable[[int], None] | None, compiled: bool | None) -> None:
    """Margin > 0: plan the traces, check the work against the limits, then fill ``out`` block by block."""
    n_g, n_d = gains.size, delays.size
    plan_compiled = compile_for(n_g * plan_seconds(P.shape[0] - 1), compiled)
    w_top, head, n_head, steps, tail_total = _margin_plan(P, Q, gains, margin, float(delays[-1]), plan_compiled)
    row_est = np.minimum(steps + tail_total, 3.0 * n_d + 1.0)
    limits.chart_work(n_g, n_d, float(row_est.sum() + 0.5 * np.minimum(steps, n_d).sum() + n_g),
                      float(steps.sum()), _request(n_g, n_d, float(delays[-1]), margin))
    budgets = np.array([_budget(s) for s in steps], dtype=np.int64)
    seconds = interpreted_seconds(n_g, n_d, margin, float(steps.sum()), P.shape[0] - 1)
    block = runner(compile_for(seconds, compiled))(_margin_block)
    for a in range(0, n_g, BLOCK):
        b = min(a + BLOCK, n_g)
        bad, out.rows, out.n_rows, out.ivs, out.n_ivs = block(
            P, Q, gains[a:b], delays, margin, w_top, head[a:b], n_head[a:b], budgets[a:b],
            out.counts[a:b], out.n0[a:b], out.totals[a:b], out.starts[a : b + 1], out.rows, out.n_rows,
            out.iv_starts[a : b + 1], out.ivs, out.n_ivs,
        )
        if bad >= 0:
            raise _trace_too_long(float(gains[a + bad]), margin, int(budgets[a + bad]))
        if progress is not None:
            progress(b)


def chart(
    model: Model,
    p: np.ndarray,
    gains: np.ndarray,
    delays: np.ndarray,
    margin: float = 0.0,
    *,
    progress: Callable[[int], None] | None = None,
    compiled: bool | None = None,
) -> ChartResult:
    """Unstable-root count (``Re s >= -margin``) in every cell of the ``gains x delays`` grid, and crossing data.

    The sizes are estimated first and ``SizeLimitError`` raised beyond ``halfcar_sym.core.limits``.
    ``progress(done_columns)`` is called between blocks of columns if given.  ``compiled``: run the
    columns compiled (``True``), interpreted (``False``), or by size (``None``: interpreted when
    ``interpreted_seconds`` is at most ``core.interpret.INTERPRET_SECONDS``, less than compiling takes;
    the margin's plan and its trace are chosen apart, the trace by the plan's steps).
    """
    gains = np.ascontiguousarray(gains, dtype=np.float64)
    delays = np.ascontiguousarray(delays, dtype=np.float64)
    margin = float(margin)
    _check_grid(gains, delays, margin)
    P, Q = characteristic_polynomials(model, p)
    if gains.size:
        check_gain_range(P, Q, float(np.max(np.abs(gains))))
    order = np.argsort(delays, kind="mergesort")
    sorted_delays = np.ascontiguousarray(delays[order])
    out = _Columns.empty(gains.size, delays.size)
    if delays.size and gains.size and margin == 0.0:
        _axis_columns(P, Q, gains, sorted_delays, out, progress, compiled)
    elif delays.size and gains.size:
        _margin_columns(P, Q, gains, sorted_delays, margin, out, progress, compiled)
    if np.all(order == np.arange(delays.size)):
        counts = out.counts
    else:
        counts = np.empty_like(out.counts)
        counts[:, order] = out.counts
    if margin == 0.0:
        di_gain, di_freq = (float(v) for v in interpreted(delay_independent_bound)(P, Q))  # once a chart
    else:
        di_gain = di_freq = None
    _check_totals(gains, out.totals, margin, float(sorted_delays[-1]) if delays.size else 0.0)
    rows, ivs = out.rows[: out.n_rows], out.ivs[: out.n_ivs]
    return ChartResult(
        gains=gains, delays=delays, counts=counts, margin=margin, count_at_zero=out.n0, event_start=out.starts,
        event_delay=rows[:, 0].copy(), event_frequency=rows[:, 1].copy(), event_change=rows[:, 2].astype(np.int64),
        event_count=rows[:, 3].astype(np.int64), events_total=out.totals.astype(np.int64),
        interval_start=out.iv_starts, interval_lo=ivs[:, 0].copy(), interval_hi=ivs[:, 1].copy(),
        delay_independent_gain=di_gain, delay_independent_frequency=di_freq,
    )


__all__ = [
    "ChartResult",
    "chart",
    "count_from_events",
    "count_seconds",
    "interpreted_seconds",
    "intervals_from_events",
    "intervals_seconds",
    "is_stable",
    "stable_delay_intervals",
    "unstable_count",
]
