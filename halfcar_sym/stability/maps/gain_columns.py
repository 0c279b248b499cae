"""Crossing gains along a column of ``D = A(s) + k B(s)``, one exponential, by a search in ``w``; exact counts check it.

The family is ``D(s) = P(s) + Q(s) e^{-s tau}`` with ``P = P0 + c P1 + k P2`` and
``Q = Q0 + c Q1 + k Q2`` (``structure.SingleExponential``).  A column holds ``c`` and
``tau`` and varies ``k``: ``D = A + k B`` with ``A = P0 + c P1 + (Q0 + c Q1) E``,
``B = P2 + Q2 E``, ``E = e^{-s tau}``.  A root ``s = i w`` (``w > 0``) needs ``k`` real:

    f(w) = Im(A(i w) conj B(i w)) = 0,   k = -Re(A conj B) / |B|^2,

and crosses as ``k`` increases with ``sign Re(ds/dk) = sign Re(-B / D'(s))``: a count
change of ``+-2``.  ``s = 0`` is a root at ``k = -A(0)/B(0)`` (the static line), a real
root crossing with change ``sign(-B(0)/D'(0))``; a column lying on the static line has
``s = 0`` as a root throughout and a second real root passing it where ``D'(0) = 0``
(``_static_event``).  ``w`` is bounded by ``W`` (Fujiwara's
bound over the whole window: beyond it ``|D(i w)| > 0``, see ``frequency_bound``), so
the zeros of ``f`` on ``(0, W]`` are all the crossings: they are found on a grid
(sign changes, and dips that a cubic Hermite model of the samples shows; both refined
by Illinois steps on the exact ``f``).

The count of a column comes from one exact count at its bottom (``crossing.count_at``:
the single-delay D-subdivision in ``tau`` at fixed gains) plus the changes; the exact
count is taken again in every gap between consecutive crossings and at the top, and a
column whose walk disagrees is reported (the caller refines the grid).
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from halfcar_sym.core import jit, limits
from halfcar_sym.core.errors import DisagreementError, ModelError
from halfcar_sym.stability.crossing import count_at, sorted_events
from halfcar_sym.stability.maps.kernels import (
    SIGN_CHANGE,
    STATIC_RTOL,
    SUSPECT_POINTS,
    brackets,
    push_row,
    sample_rows,
    stable_runs,
    taylor_at_zero,
    zero_root_passes,
)
from halfcar_sym.stability.maps.structure import SingleExponential
from halfcar_sym.stability.polynomials import horner_complex, trim

#: Relative width below which a gap between two crossings is not re-counted (rounding decides there).
GAP_RTOL = 1e-9
#: Illinois iterations of one root refinement.
REFINE_STEPS = 200


@jit.kernel
def _values(Pr, Qr, c, tau, s):
    """``A, dA/ds, B, dB/ds`` at ``s`` for column gain ``c`` and delay ``tau``."""
    e = cmath.exp(-s * tau)
    p0, dp0 = horner_complex(Pr[0], s)
    p1, dp1 = horner_complex(Pr[1], s)
    p2, dp2 = horner_complex(Pr[2], s)
    q0, dq0 = horner_complex(Qr[0], s)
    q1, dq1 = horner_complex(Qr[1], s)
    q2, dq2 = horner_complex(Qr[2], s)
    qa = q0 + c * q1
    a = p0 + c * p1 + qa * e
    da = dp0 + c * dp1 + (dq0 + c * dq1 - tau * qa) * e
    b = p2 + q2 * e
    db = dp2 + (dq2 - tau * q2) * e
    return a, da, b, db


@jit.inner
def _f(Pr, Qr, c, tau, w):
    a, _, b, _ = _values(Pr, Qr, c, tau, 1j * w)
    return (a * b.conjugate()).imag


@jit.kernel
def _refine(Pr, Qr, c, tau, lo, hi, flo, fhi):
    """The zero of ``f`` in ``[lo, hi]`` (``flo``, ``fhi`` of opposite signs or one zero): Illinois steps, a bisection
    whenever the bracket failed to halve."""
    if flo == 0.0:
        return lo
    if fhi == 0.0:
        return hi
    side = 0
    bisect = False
    for _ in range(REFINE_STEPS):
        width = hi - lo
        x = 0.5 * (lo + hi) if bisect else (lo * fhi - hi * flo) / (fhi - flo)
        if not (lo < x < hi):
            x = 0.5 * (lo + hi)
            if not (lo < x < hi):
                break
        fx = _f(Pr, Qr, c, tau, x)
        if fx == 0.0:
            return x
        if (fx > 0.0) == (fhi > 0.0):
            hi, fhi = x, fx
            if side == -1:
                flo *= 0.5
            side = -1
        else:
            lo, flo = x, fx
            if side == 1:
                fhi *= 0.5
            side = 1
        bisect = hi - lo > 0.5 * width
        if hi - lo <= 4e-16 * hi:
            break
    return 0.5 * (lo + hi)


@jit.kernel
def delay_samples(Pv, dPv, Qv, dQv, w, tau, uv):
    """Rows ``(u, v, du/dw, dv/dw)`` of ``uv`` on the grid at delay ``tau``: ``f = u + c v`` for column gain ``c``.

    ``u = Im(D0 conj D2)``, ``v = Im(D1 conj D2)`` with ``D_r = P_r + Q_r e^{-s tau}`` at ``s = i w_j``, from the
    polynomial samples ``Pv[r, j] = P_r(i w_j)`` (``dPv``, ``dQv``: their ``s``-derivatives).
    """
    for j in range(w.shape[0]):
        e = cmath.exp(-1j * w[j] * tau)
        d0 = Pv[0, j] + Qv[0, j] * e
        d1 = Pv[1, j] + Qv[1, j] * e
        d2 = Pv[2, j] + Qv[2, j] * e
        w0 = 1j * (dPv[0, j] + (dQv[0, j] - tau * Qv[0, j]) * e)  # d/dw of D_r(i w)
        w1 = 1j * (dPv[1, j] + (dQv[1, j] - tau * Qv[1, j]) * e)
        w2 = 1j * (dPv[2, j] + (dQv[2, j] - tau * Qv[2, j]) * e)
        c2 = d2.conjugate()
        uv[0, j] = (d0 * c2).imag
        uv[1, j] = (d1 * c2).imag
        uv[2, j] = (w0 * c2 + d0 * w2.conjugate()).imag
        uv[3, j] = (w1 * c2 + d1 * w2.conjugate()).imag


@jit.inner
def _add_event(Pr, Qr, c, tau, w, klo, khi, ev, n_ev):
    """Append ``(k, w, change)`` of the root ``s = i w`` (``w > 0``) if its gain lies in the window."""
    a, da, b, db = _values(Pr, Qr, c, tau, complex(0.0, w))
    bb = (b * b.conjugate()).real
    if bb == 0.0 or not math.isfinite(bb):
        return ev, n_ev
    k = -(a * b.conjugate()).real / bb
    if not (klo <= k <= khi):
        return ev, n_ev
    ds = -b / (da + k * db)
    ch = 2.0 if ds.real > 0.0 else -2.0 if ds.real < 0.0 else 0.0
    if k == klo and ch > 0.0:
        return ev, n_ev  # on the axis at the bottom already: in the bottom count
    return push_row(ev, n_ev, k, w, ch)


@jit.inner
def _static_event(Pr, Qr, c, tau, klo, khi, ev, n_ev):
    """Append the real-root crossing at ``s = 0`` (``w = 0``, change ``+-1``) if its gain lies in the window.

    The static line ``A(0) + k B(0) = 0``.  Where it runs along the column (``B(0) = 0``, a gain on ``s``) and
    the column lies on it (``A(0) = 0``: a root at 0 for every ``k``), a second real root passes 0 where
    ``D'(0) = A'(0) + k B'(0) = 0``, moving as ``s ~ -2 D'(0) / D''(0)``.
    """
    a0, a1, a2, sa = taylor_at_zero(Pr[0] + c * Pr[1], Qr[0] + c * Qr[1], tau)
    b0, b1, b2, sb = taylor_at_zero(Pr[2], Qr[2], tau)
    if abs(b0) > STATIC_RTOL * sb:
        k = -a0 / b0
        slope = -b0 / (a1 + k * b1) if a1 + k * b1 != 0.0 else 0.0
    elif abs(a0) <= STATIC_RTOL * sa and b1 != 0.0:
        k = -a1 / b1
        curve = a2 + k * b2
        slope = -2.0 * b1 / curve if curve != 0.0 else 0.0
    else:
        return ev, n_ev
    if not (klo <= k <= khi):
        return ev, n_ev
    ch = 1.0 if slope > 0.0 else -1.0 if slope < 0.0 else 0.0
    if k == klo and ch > 0.0:
        return ev, n_ev
    return push_row(ev, n_ev, k, 0.0, ch)


@jit.kernel
def column_events(Pr, Qr, uv, w, c, tau, klo, khi):
    """The crossings ``(k, w, change)`` of one column with ``klo <= k <= khi``, sorted by ``k`` (``uv`` from
    ``delay_samples`` at ``tau``)."""
    n = w.shape[0]
    f = np.empty(n)
    df = np.empty(n)
    for j in range(n):
        f[j] = uv[0, j] + c * uv[1, j]
        df[j] = uv[2, j] + c * uv[3, j]
    br, nb = brackets(f, df, w, np.empty((16, 3)), 0)
    ev = np.empty((16, 3))
    n_ev = 0
    sub = np.empty(SUSPECT_POINTS + 1)
    for i in range(nb):
        j = int(br[i, 0])
        a, b = w[j], w[j + 1]
        if br[i, 1] == SIGN_CHANGE:
            root = _refine(Pr, Qr, c, tau, a, b, f[j], f[j + 1])
            ev, n_ev = _add_event(Pr, Qr, c, tau, root, klo, khi, ev, n_ev)
            continue
        for q in range(SUSPECT_POINTS + 1):
            sub[q] = _f(Pr, Qr, c, tau, a + (b - a) * q / SUSPECT_POINTS)
        for q in range(SUSPECT_POINTS):
            if sub[q] != 0.0 and (sub[q] > 0.0) == (sub[q + 1] > 0.0):
                continue
            x0 = a + (b - a) * q / SUSPECT_POINTS
            x1 = a + (b - a) * (q + 1) / SUSPECT_POINTS
            root = _refine(Pr, Qr, c, tau, x0, x1, sub[q], sub[q + 1])
            ev, n_ev = _add_event(Pr, Qr, c, tau, root, klo, khi, ev, n_ev)
    ev, n_ev = _static_event(Pr, Qr, c, tau, klo, khi, ev, n_ev)
    ks, ws, chs = sorted_events(ev[:n_ev, 0].copy(), ev[:n_ev, 1].copy(), ev[:n_ev, 2].astype(np.int64))
    return ks, ws, chs


@jit.kernel
def exact_count(Pr, Qr, c, k, tau):
    """Roots with ``Re s >= 0`` at gains ``c``, ``k`` and delay ``tau``, by the single-delay D-subdivision (and
    the real root that passes ``s = 0`` when that is a root at every delay, ``kernels.zero_root_passes``)."""
    P = trim(Pr[0] + c * Pr[1] + k * Pr[2])
    Q = trim(Qr[0] + c * Qr[1] + k * Qr[2])
    return count_at(P, Q, 1.0, tau) + zero_root_passes(P, Q, tau)


@jit.kernel
def column_walk(Pr, Qr, c, tau, ks, kev, chs, counts_row):
    """Counts at the ascending grid gains ``ks`` from the exact bottom count and the crossings, checked.

    Returns ``(base, ok, k, walked, exact)``: the bottom count, whether the exact count agreed in every
    gap between consecutive crossings and at the top, and the first disagreement's gain and both counts.
    A crossing exactly at a grid gain counts there if it destabilises, after it if it stabilises.
    """
    klo, khi = ks[0], ks[ks.shape[0] - 1]
    base = exact_count(Pr, Qr, c, klo, tau)
    m = kev.shape[0]
    e = 0
    total = base
    for j in range(ks.shape[0]):
        kj = ks[j]
        while e < m and (kev[e] < kj or (kev[e] == kj and chs[e] > 0)):
            total += chs[e]
            e += 1
        counts_row[j] = total
    scale = max(khi - klo, abs(klo), abs(khi))
    walked = base
    left = klo
    e = 0
    while True:
        right = kev[e] if e < m else khi
        if right - left > GAP_RTOL * scale or (e >= m and right > left):
            mid = 0.5 * (left + right) if e < m else right
            exact = exact_count(Pr, Qr, c, mid, tau)
            if exact != walked:
                return base, False, mid, walked, exact
        if e >= m:
            break
        while e < m and kev[e] == right:
            walked += chs[e]
            e += 1
        left = right
    return base, True, 0.0, 0, 0


@jit.kernel
def gain_block(Pr, Qr, cs, taus, ks, w, counts, ok, bad, ivs, iv_start, evs, ev_start):
    """Columns ``(cs[i], taus[i])`` over the grid gains ``ks``: counts, checks, stable intervals and crossings.

    ``ok[i]``: the walk agreed with the exact counts (``bad[i]``: gain, walked and exact count where it did
    not).  Column ``i``'s intervals are ``ivs[iv_start[i]:iv_start[i + 1], :2]``, its crossings
    ``evs[ev_start[i]:ev_start[i + 1]]`` as ``(k, w, change)``.  Returns ``(ivs, n_iv, evs, n_ev)``.
    """
    Pv, dPv = sample_rows(Pr, w)
    Qv, dQv = sample_rows(Qr, w)
    uv = np.empty((4, w.shape[0]))
    klo, khi = ks[0], ks[ks.shape[0] - 1]
    n_iv = 0
    n_ev = 0
    for i in range(cs.shape[0]):
        if i == 0 or taus[i] != taus[i - 1]:
            delay_samples(Pv, dPv, Qv, dQv, w, taus[i], uv)
        kev, wev, chs = column_events(Pr, Qr, uv, w, cs[i], taus[i], klo, khi)
        base, good, bk, walked, exact = column_walk(Pr, Qr, cs[i], taus[i], ks, kev, chs, counts[i])
        ok[i] = good
        bad[i, 0] = bk
        bad[i, 1] = walked
        bad[i, 2] = exact
        ivs, n_iv = stable_runs(base, kev, chs, klo, klo, khi, ivs, n_iv)
        iv_start[i + 1] = n_iv
        for e in range(kev.shape[0]):
            evs, n_ev = push_row(evs, n_ev, kev[e], wev[e], chs[e])
        ev_start[i + 1] = n_ev
    return ivs, n_iv, evs, n_ev


# ----------------------------------------------------------------------------------------------
# The driver: frequency bound, grid, refinement of the columns whose walk disagreed

#: Grid points on ``(0, W]`` to begin with, the refinement factor and how often it is applied.
BASE_SAMPLES = 4096
REFINE_FACTOR = 4
REFINEMENTS = 2
#: Most grid points (the samples take 200 bytes each).
MAX_SAMPLES = 1 << 19
BYTES_PER_SAMPLE = 200
#: Seconds per grid frequency and column, and per cell (measured, with room), for the time limit.
SECONDS_PER_SAMPLE = 1e-7
SECONDS_PER_CELL = 2e-8


def check_work(n_columns: int, n_cells: int, n_w: int) -> None:
    """``SizeLimitError`` if a map's search over ``n_w`` frequencies in ``n_columns`` columns would take too long."""
    request = f"a map of {n_cells} cells on {n_w} frequencies per column"
    limits.check_memory(request, float(n_w * REFINE_FACTOR**REFINEMENTS) * BYTES_PER_SAMPLE)
    limits.check_time(request, float(n_columns) * n_w * SECONDS_PER_SAMPLE + n_cells * SECONDS_PER_CELL)


def frequency_bound(form: SingleExponential, c_values: tuple[float, ...], k_values: tuple[float, ...]) -> float:
    """``W`` (rad/s): no root ``s = i w`` with ``w > W`` anywhere on the box of gains spanned by the values.

    ``|D(i w)| >= L w^n - sum_{j<n} C_j w^j`` with ``L = min (|P_n| - |Q_n|)`` and ``C_j = max (|P_j| + |Q_j|)``
    over the box's corners (``P_n`` affine of one sign: ``L`` concave, ``C_j`` convex, extremes at corners), and
    Fujiwara's ``W = 2 max_j (C_j / L)^(1/(n-j))`` makes the right side positive.  ``ModelError`` when ``P``'s
    leading coefficient changes sign or vanishes on the box, or ``|Q_n| >= |P_n|`` somewhere (``Q`` of ``P``'s
    degree: a neutral system that is not strongly stable; of higher degree: advanced).
    """
    corners = [form.at(c, k) for c in (min(c_values), max(c_values)) for k in (min(k_values), max(k_values))]
    P = np.array([p for p, _ in corners])
    Q = np.array([q for _, q in corners])
    nz = np.flatnonzero(np.any(P != 0.0, axis=0))
    if nz.size == 0:
        raise ModelError("the determinant's undelayed part vanishes")
    lead = int(nz[0])
    if np.any(Q[:, :lead] != 0.0):
        raise ModelError("a delayed term has a higher degree in s than the undelayed part: not a retarded system")
    if not (np.all(P[:, lead] > 0.0) or np.all(P[:, lead] < 0.0)):
        raise ModelError("the leading coefficient of the determinant changes sign over the window: roots escape "
                         "to infinity there, which the exact methods do not follow")
    L = float(np.min(np.abs(P[:, lead]) - np.abs(Q[:, lead])))
    if L <= 0.0:
        raise ModelError("a delayed term has the undelayed part's degree and |Q_n| >= |P_n| somewhere on the "
                         "window: a neutral system that is not strongly stable")
    C = np.max(np.abs(P[:, lead + 1:]) + np.abs(Q[:, lead + 1:]), axis=0)
    n = C.size
    if n == 0:
        return 1.0
    with np.errstate(divide="ignore"):
        r = (C / L) ** (1.0 / np.arange(1, n + 1))
    return float(max(2.0 * np.max(r), 1e-6))


def frequency_grid(W: float, n: int) -> np.ndarray:
    """``n`` ascending frequencies on ``(0, W]``: half uniform, half geometric from ``W 1e-6`` (low resonances)."""
    uniform = np.linspace(W / n, W, n // 2)
    geometric = np.geomspace(W * 1e-6, W, n - n // 2)
    return np.unique(np.concatenate((uniform, geometric)))


def samples_for(W: float, tau_max: float) -> int:
    """Grid size: ``BASE_SAMPLES``, more when ``e^{-i w tau}`` turns more than ``BASE_SAMPLES / 16`` times."""
    return int(min(MAX_SAMPLES, max(BASE_SAMPLES, 16.0 * W * tau_max)))


@dataclass
class Columns:
    """What ``run_columns`` returns: counts ``(n_columns, n_k)``, per column stable intervals and crossings."""

    counts: np.ndarray
    intervals: list[np.ndarray]  # (m, 2) each
    events: list[np.ndarray]  # (m, 3) each: (k, w, change)
    samples: int  # grid size of the finest pass used


def _block(form: SingleExponential, cs: np.ndarray, taus: np.ndarray, ks: np.ndarray, w: np.ndarray):
    n = cs.size
    counts = np.zeros((n, ks.size), dtype=np.int64)
    ok = np.zeros(n, dtype=np.bool_)
    bad = np.zeros((n, 3))
    iv_start = np.zeros(n + 1, dtype=np.int64)
    ev_start = np.zeros(n + 1, dtype=np.int64)
    ivs, _, evs, _ = gain_block(form.P, form.Q, cs, taus, ks, w, counts, ok, bad, np.empty((2 * n + 16, 3)),
                                iv_start, np.empty((4 * n + 16, 3)), ev_start)
    intervals = [ivs[iv_start[i]:iv_start[i + 1], :2].copy() for i in range(n)]
    events = [evs[ev_start[i]:ev_start[i + 1]].copy() for i in range(n)]
    return counts, ok, bad, intervals, events


def run_columns(form: SingleExponential, cs: np.ndarray, taus: np.ndarray, ks: np.ndarray, W: float,
                what: Callable[[int], str]) -> Columns:
    """Columns ``(cs[i], taus[i])`` along the ascending gains ``ks``; columns whose walk disagrees with the exact
    counts are redone on a grid ``REFINE_FACTOR`` times finer, up to ``REFINEMENTS`` times, then
    ``DisagreementError`` (``what(i)`` names column ``i``)."""
    n_w = samples_for(W, float(np.max(taus)) if taus.size else 0.0)
    check_work(cs.size, cs.size * ks.size, n_w)
    counts, ok, bad, intervals, events = _block(form, cs, taus, ks, frequency_grid(W, n_w))
    for _ in range(REFINEMENTS):
        redo = np.flatnonzero(~ok)
        if redo.size == 0:
            break
        n_w *= REFINE_FACTOR
        c2, ok2, bad2, iv2, ev2 = _block(form, cs[redo], taus[redo], ks, frequency_grid(W, n_w))
        for j, i in enumerate(redo):
            counts[i], ok[i], bad[i], intervals[i], events[i] = c2[j], ok2[j], bad2[j], iv2[j], ev2[j]
    if not np.all(ok):
        i = int(np.flatnonzero(~ok)[0])
        raise DisagreementError(
            f"{what(i)}: the count walked along the crossings is {int(bad[i, 1])} at gain {bad[i, 0]:.10g} and the "
            f"exact count there is {int(bad[i, 2])}, on a grid of {n_w} frequencies up to {W:.6g} rad/s"
        )
    return Columns(counts, intervals, events, n_w)
