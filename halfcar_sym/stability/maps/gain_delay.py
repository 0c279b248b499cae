"""Exact map over a gain and a delay: ``D = (P0 + g P2)(s) + (Q0 + g Q2)(s) e^{-s tau}``, either axis order.

The determinant must be affine in one exponential ``E = e^{-s tau}`` with the gain
entering linearly (PD laws, velocity feedback, other gains held fixed); the form is
read from the family and checked (``structure.gain_delay_form``).  At a fixed gain it is
today's single-loop structure with ``P_g = P0 + g P2`` and ``Q_g = Q0 + g Q2``, so the
crossing polynomial generalises ``|P|^2 - g^2 |Q|^2`` to

    F_g(z) = |P_g(i w)|^2 - |Q_g(i w)|^2 = F0(z) + g F1(z) + g^2 F2(z),   z = w^2,

and everything of ``halfcar_sym.stability.crossing`` applies column by column: the
crossing delays ``(theta + 2 pi k) / w`` at each positive root, the direction
``sign F_g'(z)``, the count at ``tau = 0`` by the Routh array of ``P_g + Q_g``.

* Gain first (columns are gains): the counts and the stable delay intervals of each
  column in closed form (``_delay_block``).
* Delay first (columns are delays): the counts are the same closed forms read across;
  the stable gain intervals of each delay come from the crossing gains of
  ``halfcar_sym.stability.maps.gain_columns`` (a search in ``w`` checked by exact counts),
  and the two sets of counts must agree cell by cell.

Gains in the model's gain unit, delays in s, frequencies in rad/s.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from halfcar_sym.core import jit
from halfcar_sym.core.errors import DisagreementError, InputError
from halfcar_sym.core.interpret import compile_for, runner
from halfcar_sym.core.ranges import square_magnitude
from halfcar_sym.stability.chart import interpreted_seconds
from halfcar_sym.stability.crossing import (
    TWO_PI,
    branch_events,
    crossing_polynomials,
    crossing_table,
    crossings_before,
    interval_horizon,
)
from halfcar_sym.stability.maps.common import (
    MapResult,
    ascending,
    check_axes,
    polylines,
    unsort_columns,
    window,
)
from halfcar_sym.stability.maps.gain_columns import GAP_RTOL, frequency_bound, frequency_grid, run_columns
from halfcar_sym.stability.maps.kernels import push_row, stable_runs, zero_root_passes
from halfcar_sym.stability.maps.structure import Family, SingleExponential, gain_delay_form
from halfcar_sym.stability.polynomials import linear_combination, routh_count, trim

#: Frequencies sampled for the plotted crossing curves, and most delay branches drawn per gain branch.
CURVE_SAMPLES = 1500
CURVE_BRANCHES = 40


@jit.kernel
def _delay_block(P0, P2, Q0, Q2, gains, delays, counts, ivs, iv_start, evs, ev_start):
    """Columns of gains over the ascending ``delays``: counts in closed form, stable intervals, decisive crossings.

    Column ``i``'s intervals are ``ivs[iv_start[i]:iv_start[i+1], :2]``, its crossings (up to the interval
    horizon) ``evs[ev_start[i]:ev_start[i+1]]`` as ``(tau, w, change)``.  Returns ``(ivs, n_iv, evs, n_ev)``.
    """
    lo, hi = delays[0], delays[delays.shape[0] - 1]
    n_iv = 0
    n_ev = 0
    for i in range(gains.shape[0]):
        P = trim(P0 + gains[i] * P2)
        Q = trim(Q0 + gains[i] * Q2)
        pp, qq = crossing_polynomials(P, Q)
        omega, theta, change, m = crossing_table(P, Q, pp, qq, 1.0)
        n0 = routh_count(linear_combination(P, Q, 1.0))
        for j in range(delays.shape[0]):
            total = n0 + zero_root_passes(P, Q, delays[j])
            for b in range(m):
                if change[b] != 0:
                    total += change[b] * crossings_before(omega[b], theta[b], change[b], delays[j])
            counts[i, j] = total
        top = min(hi, interval_horizon(n0, omega, theta, change, m))
        taus, ws, chs = branch_events(omega, theta, change, m, top)
        ivs, n_iv = stable_runs(n0, taus, chs, 0.0, lo, hi, ivs, n_iv)
        iv_start[i + 1] = n_iv
        for e in range(taus.shape[0]):
            evs, n_ev = push_row(evs, n_ev, taus[e], ws[e], chs[e])
        ev_start[i + 1] = n_ev
    return ivs, n_iv, evs, n_ev


def delay_columns(form: SingleExponential, gains: np.ndarray, delays: np.ndarray, compiled: bool | None = None
                  ) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Counts ``(n_gains, n_delays)``, stable delay intervals and crossings per gain; ``delays`` ascending.

    ``compiled=None``: the columns run interpreted when the chart's estimate of the same work
    (``chart.interpreted_seconds``) is at most ``core.interpret.INTERPRET_SECONDS``, less than compiling
    them takes; ``True``/``False`` chooses.
    """
    n = gains.size
    counts = np.zeros((n, delays.size), dtype=np.int64)
    iv_start = np.zeros(n + 1, dtype=np.int64)
    ev_start = np.zeros(n + 1, dtype=np.int64)
    lead = np.flatnonzero(np.any(form.P != 0.0, axis=0))  # the highest power any gain gives P
    degree = form.P.shape[1] - 1 - int(lead[0]) if lead.size else 0
    block = runner(compile_for(interpreted_seconds(n, delays.size, degree=degree), compiled))(_delay_block)
    ivs, _, evs, _ = block(form.P[0], form.P[2], form.Q[0], form.Q[2], gains, delays, counts,
                                  np.empty((2 * n + 16, 3)), iv_start, np.empty((4 * n + 16, 3)), ev_start)
    return (counts, [ivs[iv_start[i]:iv_start[i + 1], :2].copy() for i in range(n)],
            [evs[ev_start[i]:ev_start[i + 1]].copy() for i in range(n)])


def crossing_polynomial(form: SingleExponential) -> np.ndarray:
    """Rows ``(F0, F1, F2)`` in ``z = w^2`` (highest first) of ``F_g = |P_g(i w)|^2 - |Q_g(i w)|^2``."""
    width = form.P.shape[1]

    def mag(a: np.ndarray) -> np.ndarray:
        nz = np.flatnonzero(a)
        out = np.zeros(width)
        if nz.size:
            m = square_magnitude(a[nz[0]:])
            out[width - m.size:] = m
        return out

    P0, P2, Q0, Q2 = form.P[0], form.P[2], form.Q[0], form.Q[2]
    F0 = mag(P0) - mag(Q0)
    F2 = mag(P2) - mag(Q2)
    F1 = mag(P0 + P2) - mag(P0) - mag(P2) - (mag(Q0 + Q2) - mag(Q0) - mag(Q2))
    return np.stack([F0, F1, F2])


def _check_range(form: SingleExponential, gains: tuple[float, float]) -> None:
    """``InputError`` if the crossing polynomial overflows float64 at the window's gains."""
    F = crossing_polynomial(form)
    g = max(abs(gains[0]), abs(gains[1]))
    with np.errstate(over="ignore", invalid="ignore"):
        c = np.abs(F[0]) + g * np.abs(F[1]) + g * g * np.abs(F[2])
    if not np.all(np.isfinite(c)):
        raise InputError(f"gain {g:g}: the crossing polynomial |P_g|^2 - |Q_g|^2 overflows float64")


def static_gain(form: SingleExponential) -> float | None:
    """The gain at which ``s = 0`` is a root at every delay (``P_g(0) + Q_g(0) = 0``), or ``None``."""
    a = form.P[0][-1] + form.Q[0][-1]
    b = form.P[2][-1] + form.Q[2][-1]
    return -float(a) / float(b) if b != 0.0 else None


def gain_delay_curves(form: SingleExponential, gains: tuple[float, float], delays: tuple[float, float],
                      W: float, gain_first: bool) -> list[np.ndarray]:
    """Crossing curves ``(g(w), tau_k(w))`` sampled for plotting, in axis order, clipped to the window."""
    w = frequency_grid(W, CURVE_SAMPLES)
    s = 1j * w
    p0, p2, q0, q2 = (np.polyval(c, s) for c in (form.P[0], form.P[2], form.Q[0], form.Q[2]))
    a = np.abs(p2) ** 2 - np.abs(q2) ** 2
    b = 2.0 * ((p0 * np.conj(p2)).real - (q0 * np.conj(q2)).real)
    c = np.abs(p0) ** 2 - np.abs(q0) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = np.sqrt(b * b - 4.0 * a * c)
        roots = [np.where(a != 0.0, (-b + sign * disc) / (2.0 * a), -c / b) for sign in (1.0, -1.0)]
    box_g, box_t = gains, delays
    out: list[np.ndarray] = []
    for g in roots:
        with np.errstate(divide="ignore", invalid="ignore"):
            e = -(p0 + g * p2) / (q0 + g * q2)
            theta = np.mod(-np.angle(e), TWO_PI)
        for k in range(CURVE_BRANCHES):
            tau = (theta + TWO_PI * k) / w
            if np.nanmin(np.where(np.isfinite(g), tau, np.inf)) > delays[1]:
                break
            x, y = (g, tau) if gain_first else (tau, g)
            box = (*box_g, *box_t) if gain_first else (*box_t, *box_g)
            out.extend(polylines(x, y, box))
    return out


def _compare(cols, counts: np.ndarray, delays: np.ndarray, gains: np.ndarray, axes: tuple[str, str]) -> None:
    """``DisagreementError`` unless the counts walked along the gains equal the closed-form ones, but for cells
    within rounding (``GAP_RTOL`` of the window) of a crossing gain of their column, where a root sits on the
    axis to rounding and the two conventions may differ."""
    differ = np.argwhere(cols.counts != counts)
    scale = max(float(np.max(np.abs(gains))), float(gains[-1] - gains[0]), 1e-300)
    for i, j in differ:
        ev = cols.events[i][:, 0]
        if ev.size and np.min(np.abs(ev - gains[j])) <= GAP_RTOL * scale:
            continue
        raise DisagreementError(
            f"at {axes[0]} = {delays[i]:g} s, {axes[1]} = {gains[j]:g}: {cols.counts[i, j]} unstable roots along "
            f"the gain and {counts[i, j]} along the delay")


def _form(system_at: Family, axes: tuple[str, str], kinds: tuple[str, str], grids, fixed):
    if set(kinds) != {"gain", "delay"}:
        raise InputError(f"a gain-delay map takes one gain and one delay axis, not {kinds[0]} and {kinds[1]}")
    gi = kinds.index("gain")
    gain, delay = axes[gi], axes[1 - gi]
    form = gain_delay_form(system_at, gain, delay, window(grids[gi]), window(grids[1 - gi]), dict(fixed))
    W = frequency_bound(form, (0.0,), window(grids[gi]))
    _check_range(form, window(grids[gi]))
    return form, W, gi == 0


def gain_delay_map(system_at: Family, axes: tuple[str, str], kinds: tuple[str, str],
                   values: tuple[np.ndarray, np.ndarray], fixed: Mapping[str, float] | None = None) -> MapResult:
    """Exact counts over a gain and a delay axis (either order), stable intervals along the second axis.

    ``system_at(values)`` returns the ``DelaySystem`` at the controls given by name (``fixed`` plus the two
    axes).  ``ModelError`` when the determinant is not of the form this method handles.
    """
    fixed = dict(fixed or {})
    grids = check_axes(axes, kinds, values)
    form, W, gain_first = _form(system_at, axes, kinds, grids, fixed)
    (s1, o1), (s2, o2) = ascending(grids[0]), ascending(grids[1])
    if gain_first:
        counts, intervals, events = delay_columns(form, s1, s2)
    else:
        cross, _, _ = delay_columns(form, s2, s1)
        cols = run_columns(form, np.zeros(s1.size), s1, s2, W, lambda i: f"delay {axes[0]} = {s1[i]:g} s")
        _compare(cols, cross.T, s1, s2, axes)
        counts, intervals, events = cross.T.copy(), cols.intervals, cols.events
    counts = unsort_columns(counts, o1, o2)
    back = np.argsort(o1, kind="mergesort")
    box_g, box_t = (window(grids[0]), window(grids[1])) if gain_first else (window(grids[1]), window(grids[0]))
    return MapResult(
        axes=tuple(axes), kinds=tuple(kinds), values=grids, counts=counts,
        intervals=[intervals[k] for k in back], events=[events[k] for k in back],
        curves=gain_delay_curves(form, box_g, box_t, W, gain_first), structure="gain-delay", controls=fixed,
        details={"static_gain": static_gain(form), "frequency_bound": W,
                 "crossing_polynomial": crossing_polynomial(form).tolist()},
    )

