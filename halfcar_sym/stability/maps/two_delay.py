"""Exact map over two delays for ``D(s) = p0(s) + p1(s) e^{-s tau1} + p2(s) e^{-s tau2}`` (Gu, Niculescu, Chen).

K. Gu, S.-I. Niculescu, J. Chen, "On stability crossing curves for general systems with
two delays", J. Math. Anal. Appl. 311 (2005) 231-253.  A root ``s = i w`` needs the three
vectors ``p0``, ``p1 e^{-i w tau1}``, ``p2 e^{-i w tau2}`` to close a triangle, so ``w``
lies in the crossing set ``Omega`` where ``|p1| + |p2| >= |p0|``, ``|p0| + |p1| >= |p2|``
and ``|p0| + |p2| >= |p1|`` (at ``i w``): finitely many intervals below ``W``
(``frequency_bound``).  On ``Omega`` the triangle's angles give the crossing curves
``(tau1(w), tau2(w))`` (``crossing_curves``, for plotting).

The counts are read column by column, which needs the same curves only where they
meet the column: at a fixed ``tau1`` the determinant is ``P(s) + p2(s) e^{-s tau2}`` with
``P = p0 + p1 e^{-s tau1}``, so the crossing frequencies of the column are the zeros of

    F(w) = |P(i w)|^2 - |p2(i w)|^2 = |p0|^2 + |p1|^2 - |p2|^2 + 2 Re(p0 conj(p1) e^{i w tau1}),

(zero only on ``Omega``: the triangle condition), the crossing delays
``tau2 = (theta + 2 pi k) / w`` with ``e^{-i theta} = -P / p2``, and each crosses with
``sign Re(ds/dtau2) = sign F'(w)`` (Cooke and van den Driessche's argument holds for any
``P`` that does not depend on ``tau2``).  The count at ``tau2 = 0`` is that of the single-delay
system ``(p0 + p2) + p1 e^{-s tau1}`` (exact, ``crossing.count_at``).  The zeros of ``F``
are found on a grid of ``Omega`` (sign changes and Hermite dips, refined on the exact ``F``).
The same is done row by row (``tau2`` fixed, ``p1`` and ``p2`` swapped) and the two
counts must agree in every cell; where they do not the grid is refined, then
``DisagreementError``.

Conditions (else ``ModelError``; the counted method handles the rest): exactly the three
terms, ``deg p0`` not below the others (equal: strongly stable, ``|p1_n| + |p2_n| < |p0_n|``),
no common zero of ``p0, p1, p2``, ``p0(0) + p1(0) + p2(0) != 0``.  Delays in s.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Mapping

import numpy as np

from halfcar_sym.core import jit
from halfcar_sym.core.errors import DisagreementError, InputError, ModelError
from halfcar_sym.core.ranges import square_magnitude
from halfcar_sym.stability.crossing import (
    TWO_PI,
    branch_events,
    count_at,
    crossings_before,
    interval_horizon,
)
from halfcar_sym.stability.maps.common import MapResult, ascending, check_axes, polylines, unsort_columns, window
from halfcar_sym.stability.maps.gain_columns import MAX_SAMPLES, REFINE_FACTOR, REFINEMENTS, check_work
from halfcar_sym.stability.maps.kernels import SUSPECT_POINTS, push_row, sample_rows, stable_runs, suspect
from halfcar_sym.stability.maps.structure import Family, TwoDelay, two_delay_form
from halfcar_sym.stability.polynomials import horner_complex, real_roots, root_bound, trim

#: Frequencies sampled for the plotted curves, and most ``2 pi`` branches per delay drawn.
CURVE_SAMPLES = 1500
CURVE_BRANCHES = 16
REFINE_STEPS = 200
#: Relative widening of the crossing set's computed ends, and fewest grid points in one of its intervals.
OMEGA_SLACK = 1e-6
MIN_PER_INTERVAL = 64
#: Grid points over the crossing set to begin with (it is a small part of the frequencies: fewer than elsewhere).
BASE_SAMPLES = 1024


@jit.kernel
def _F(p, tau1, w):
    """``F(w)`` and ``P(i w)``, ``p2(i w)`` of a column (rows of ``p``: ``p0, p1, p2``)."""
    s = complex(0.0, w)
    a0, _ = horner_complex(p[0], s)
    a1, _ = horner_complex(p[1], s)
    a2, _ = horner_complex(p[2], s)
    big = a0 + a1 * cmath.exp(-s * tau1)
    return (big * big.conjugate()).real - (a2 * a2.conjugate()).real, big, a2


@jit.inner
def _slope(p, tau1, w):
    """``dF/dw`` at ``w`` (exact)."""
    s = complex(0.0, w)
    a0, d0 = horner_complex(p[0], s)
    a1, d1 = horner_complex(p[1], s)
    a2, d2 = horner_complex(p[2], s)
    e = cmath.exp(-s * tau1)
    big = a0 + a1 * e
    dbig = 1j * (d0 + (d1 - tau1 * a1) * e)
    return 2.0 * (big.conjugate() * dbig).real - 2.0 * (a2.conjugate() * 1j * d2).real


@jit.kernel
def _refine(p, tau1, lo, hi, flo, fhi):
    """The zero of ``F`` in ``[lo, hi]`` (opposite signs at the ends, or one zero): Illinois steps, a bisection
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
        fx, _, _ = _F(p, tau1, x)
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


@jit.inner
def _add(p, tau1, w, rows, n):
    """Append ``(w, theta, change)`` of the zero ``w`` of ``F``: ``e^{-i theta} = -P / p2``, ``theta`` in
    ``(0, 2 pi]`` for a destabilising crossing (``2 pi``: on the axis at ``tau2 = 0``, in that count)."""
    _, big, a2 = _F(p, tau1, w)
    if a2 == 0.0:
        return rows, n
    th = -cmath.phase(-big / a2)
    if th < 0.0:
        th += TWO_PI
    d = _slope(p, tau1, w)
    ch = 2.0 if d > 0.0 else -2.0 if d < 0.0 else 0.0
    if th == 0.0 and ch > 0.0:
        th = TWO_PI
    return push_row(rows, n, w, th, ch)


@jit.kernel
def column_crossings(p, V, dV, w, active, tau1):
    """Crossing frequencies of the column ``tau1``: ``(omega, theta, change, m)`` as ``crossing.crossing_table``.

    ``active[j]``: the grid interval ``[w_j, w_{j+1}]`` touches ``Omega``; only those are searched.
    """
    n = w.shape[0]
    f = np.zeros(n)
    df = np.zeros(n)
    for j in range(n):
        if active[j] or (j > 0 and active[j - 1]):
            e = cmath.exp(-1j * w[j] * tau1)
            big = V[0, j] + V[1, j] * e
            dbig = 1j * (dV[0, j] + (dV[1, j] - tau1 * V[1, j]) * e)
            f[j] = (big * big.conjugate()).real - (V[2, j] * V[2, j].conjugate()).real
            df[j] = 2.0 * (big.conjugate() * dbig).real - 2.0 * (V[2, j].conjugate() * 1j * dV[2, j]).real
    rows = np.empty((16, 3))
    m = 0
    sub = np.empty(SUSPECT_POINTS + 1)
    for j in range(n - 1):
        if not active[j]:
            continue
        fa, fb = f[j], f[j + 1]
        if fa == 0.0 or (fb != 0.0 and (fa > 0.0) != (fb > 0.0)):
            rows, m = _add(p, tau1, _refine(p, tau1, w[j], w[j + 1], fa, fb), rows, m)
        elif fb != 0.0 and suspect(fa, df[j], fb, df[j + 1], w[j + 1] - w[j]):
            h = (w[j + 1] - w[j]) / SUSPECT_POINTS
            for q in range(SUSPECT_POINTS + 1):
                sub[q], _, _ = _F(p, tau1, w[j] + h * q)
            for q in range(SUSPECT_POINTS):
                if sub[q] == 0.0 or (sub[q + 1] != 0.0 and (sub[q] > 0.0) != (sub[q + 1] > 0.0)):
                    x = _refine(p, tau1, w[j] + h * q, w[j] + h * (q + 1), sub[q], sub[q + 1])
                    rows, m = _add(p, tau1, x, rows, m)
    return rows[:m, 0].copy(), rows[:m, 1].copy(), rows[:m, 2].astype(np.int64), m


@jit.kernel
def column_block(p, w, active, taus1, taus2, counts, ivs, iv_start, evs, ev_start):
    """Columns ``taus1`` over the ascending ``taus2``: counts, stable intervals and decisive crossings.

    Rows of ``p``: ``p0``, the column's ``p1`` (delay ``tau1``), the row's ``p2``.  Column ``i``'s intervals
    are ``ivs[iv_start[i]:iv_start[i+1], :2]``, its crossings ``evs[ev_start[i]:ev_start[i+1]]`` as
    ``(tau2, w, change)``.  Returns ``(ivs, n_iv, evs, n_ev)``.
    """
    V, dV = sample_rows(p, w)
    base_P = trim(p[0] + p[2])
    base_Q = trim(p[1])
    lo, hi = taus2[0], taus2[taus2.shape[0] - 1]
    n_iv = 0
    n_ev = 0
    for i in range(taus1.shape[0]):
        omega, theta, change, m = column_crossings(p, V, dV, w, active, taus1[i])
        n0 = count_at(base_P, base_Q, 1.0, taus1[i])
        for j in range(taus2.shape[0]):
            total = n0
            for b in range(m):
                if change[b] != 0:
                    total += change[b] * crossings_before(omega[b], theta[b], change[b], taus2[j])
            counts[i, j] = total
        top = min(hi, interval_horizon(n0, omega, theta, change, m))
        t_ev, w_ev, c_ev = branch_events(omega, theta, change, m, top)
        ivs, n_iv = stable_runs(n0, t_ev, c_ev, 0.0, lo, hi, ivs, n_iv)
        iv_start[i + 1] = n_iv
        for e in range(t_ev.shape[0]):
            evs, n_ev = push_row(evs, n_ev, t_ev[e], w_ev[e], c_ev[e])
        ev_start[i + 1] = n_ev
    return ivs, n_iv, evs, n_ev


# ----------------------------------------------------------------------------------------------
# Conditions, the crossing set, the two passes


def _degree(c: np.ndarray) -> int:
    nz = np.flatnonzero(c)
    return c.size - 1 - int(nz[0]) if nz.size else -1


def check_conditions(p: np.ndarray) -> None:
    """``ModelError`` unless ``p0 + p1 e^{-s tau1} + p2 e^{-s tau2}`` meets the conditions of the method."""
    d = [_degree(r) for r in p]
    if d[1] < 0 or d[2] < 0:
        missing = "tau1" if d[1] < 0 else "tau2"
        raise ModelError(f"the determinant has no term in e^(-s {missing}): not p0 + p1 e^(-s tau1) + p2 e^(-s tau2)")
    if d[0] < max(d[1], d[2]):
        raise ModelError("a delayed term has a higher degree than p0: the system is advanced (unstable at any delays)")
    top = p[:, p.shape[1] - 1 - d[0]]
    if max(d[1], d[2]) == d[0] and abs(top[1]) + abs(top[2]) >= abs(top[0]):
        raise ModelError("neutral with |p1_n| + |p2_n| >= |p0_n|: not strongly stable, not handled here")
    if p[0, -1] + p[1, -1] + p[2, -1] == 0.0:
        raise ModelError("p0(0) + p1(0) + p2(0) = 0: s = 0 is a root at every delay")
    for r in np.roots(trim_np(p[0])):
        size = [float(np.polyval(np.abs(c), abs(r))) for c in p]
        if all(abs(np.polyval(c, r)) <= 1e-9 * max(sz, 1e-300) for c, sz in zip(p, size)):
            raise ModelError(f"p0, p1 and p2 share the zero s = {r:.6g}: a root at every delay")


def trim_np(c: np.ndarray) -> np.ndarray:
    nz = np.flatnonzero(c)
    return c[nz[0]:] if nz.size else c[-1:]


def frequency_bound(p: np.ndarray) -> float:
    """``W`` (rad/s): ``|p0(i w)| > |p1(i w)| + |p2(i w)|`` for ``w > W`` (Fujiwara's bound): ``Omega`` lies below."""
    n = _degree(p[0])
    lead = p.shape[1] - 1 - n
    L = abs(p[0, lead]) - abs(p[1, lead]) - abs(p[2, lead])
    C = np.sum(np.abs(p[:, lead + 1:]), axis=0)
    if C.size == 0:
        return 1.0
    return float(max(2.0 * np.max((C / L) ** (1.0 / np.arange(1, C.size + 1))), 1e-6))


def _magnitude(c: np.ndarray) -> np.ndarray:
    """``|c(i w)|^2`` as a polynomial in ``z = w^2`` (highest first)."""
    return square_magnitude(trim_np(c))


def crossing_set(p: np.ndarray) -> np.ndarray:
    """``Omega`` as rows ``(w_lo, w_hi)`` (rad/s), exact ends widened by ``OMEGA_SLACK``.

    The three triangle inequalities hold together exactly where the triangle's squared area is not negative:
    ``H(z) = 4 |p1|^2 |p2|^2 - (|p0|^2 - |p1|^2 - |p2|^2)^2 >= 0`` (Heron), a polynomial in ``z = w^2`` whose
    positive roots are isolated exactly (``polynomials.real_roots``).
    """
    m0, m1, m2 = (_magnitude(c) for c in p)
    d = np.polysub(np.polysub(m0, m1), m2)
    H = np.polysub(4.0 * np.polymul(m1, m2), np.polymul(d, d))
    if not np.all(np.isfinite(H)):
        raise InputError("the triangle polynomial of the crossing set overflows float64")
    H = trim_np(H)
    if H.size < 2:
        return np.empty((0, 2))
    top = float(root_bound(H)) * 1.01 + 1e-300
    zs, _ = real_roots(H, 0.0, top)
    edges = np.concatenate(([0.0], zs, [top]))
    rows = []
    for a, b in zip(edges[:-1], edges[1:]):
        if b > a and np.polyval(H, 0.5 * (a + b)) >= 0.0:
            if rows and rows[-1][1] == a:
                rows[-1][1] = b
            else:
                rows.append([a, b])
    out = np.sqrt(np.array(rows)) if rows else np.empty((0, 2))
    if out.size:
        out[:, 0] *= 1.0 - OMEGA_SLACK
        out[:, 1] *= 1.0 + OMEGA_SLACK
    return out


def omega_samples(omega: np.ndarray, tau_max: float) -> int:
    """Grid size over ``omega``: ``BASE_SAMPLES``, more when ``e^{-i w tau}`` turns more than about
    ``BASE_SAMPLES / 100`` times over it (about 100 points a turn)."""
    length = float(np.sum(omega[:, 1] - omega[:, 0])) if omega.size else 0.0
    return int(min(MAX_SAMPLES, max(BASE_SAMPLES, 16.0 * length * tau_max)))


def omega_grid(omega: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A grid of about ``n`` frequencies over the intervals ``omega`` (at least ``MIN_PER_INTERVAL`` each) and
    ``active[j]``: ``[w_j, w_{j+1}]`` lies inside one interval."""
    if omega.size == 0:
        return np.ones(2), np.zeros(2, dtype=np.bool_)
    lengths = omega[:, 1] - omega[:, 0]
    total = float(np.sum(lengths))
    parts, flags = [], []
    for (a, b), length in zip(omega, lengths):
        k = max(MIN_PER_INTERVAL, int(n * length / total) if total > 0 else MIN_PER_INTERVAL)
        w = np.linspace(max(a, b * 1e-7), b, k)
        parts.append(w)
        flags.append(np.concatenate((np.ones(k - 1, dtype=np.bool_), [False])))
    return np.concatenate(parts), np.concatenate(flags)


def _pass(p: np.ndarray, w: np.ndarray, active: np.ndarray, taus1: np.ndarray, taus2: np.ndarray):
    n = taus1.size
    counts = np.zeros((n, taus2.size), dtype=np.int64)
    iv_start = np.zeros(n + 1, dtype=np.int64)
    ev_start = np.zeros(n + 1, dtype=np.int64)
    ivs, _, evs, _ = column_block(p, w, active, taus1, taus2, counts, np.empty((2 * n + 16, 3)),
                                  iv_start, np.empty((4 * n + 16, 3)), ev_start)
    return (counts, [ivs[iv_start[i]:iv_start[i + 1], :2].copy() for i in range(n)],
            [evs[ev_start[i]:ev_start[i + 1]].copy() for i in range(n)])


def two_passes(p: np.ndarray, taus1: np.ndarray, taus2: np.ndarray, check: bool = True):
    """Counts by columns (``tau1`` fixed) and, if ``check``, by rows, refined until they agree in every cell."""
    W = frequency_bound(p)
    omega = crossing_set(p)
    n_w = omega_samples(omega, max(float(taus1[-1]), float(taus2[-1])))
    check_work(taus1.size + (taus2.size if check else 0), taus1.size * taus2.size, n_w)
    swapped = p[[0, 2, 1]]
    for attempt in range(REFINEMENTS + 1):
        w, active = omega_grid(omega, n_w)
        counts, intervals, events = _pass(p, w, active, taus1, taus2)
        if not check:
            return counts, intervals, events, W, n_w
        rows, _, _ = _pass(swapped, w, active, taus2, taus1)
        differ = np.argwhere(counts != rows.T)
        if differ.size == 0:
            return counts, intervals, events, W, n_w
        if attempt < REFINEMENTS:
            n_w *= REFINE_FACTOR
    i, j = differ[0]
    raise DisagreementError(
        f"at tau1 = {taus1[i]:g} s, tau2 = {taus2[j]:g} s: {counts[i, j]} unstable roots along tau2 and "
        f"{rows[j, i]} along tau1 ({len(differ)} cells differ) on a grid of {n_w} frequencies up to {W:.6g} rad/s"
    )


def crossing_curves(p: np.ndarray, W: float, box: tuple[float, float, float, float]) -> list[np.ndarray]:
    """The crossing curves ``(tau1(w), tau2(w))`` on ``Omega`` for plotting: both signs of the triangle, the
    ``2 pi`` branches that reach the box ``(tau1_lo, tau1_hi, tau2_lo, tau2_hi)``."""
    w, _ = omega_grid(crossing_set(p), CURVE_SAMPLES)
    a0, a1, a2 = (np.polyval(c, 1j * w) for c in p)
    with np.errstate(divide="ignore", invalid="ignore"):
        r1, r2 = a1 / a0, a2 / a0
        cos1 = (np.abs(r2) ** 2 - 1.0 - np.abs(r1) ** 2) / (2.0 * np.abs(r1))
    inside = np.abs(cos1) <= 1.0
    out: list[np.ndarray] = []
    for sign in (1.0, -1.0):
        phi1 = sign * np.arccos(np.clip(cos1, -1.0, 1.0))
        v2 = -(1.0 + np.abs(r1) * np.exp(1j * phi1))
        base1 = np.where(inside, np.mod(np.angle(r1) - phi1, TWO_PI), np.nan)
        base2 = np.where(inside, np.mod(np.angle(r2) - np.angle(v2), TWO_PI), np.nan)
        for u in range(CURVE_BRANCHES):
            t1 = (base1 + TWO_PI * u) / w
            if np.nanmin(t1, initial=np.inf) > box[1]:
                break
            for v in range(CURVE_BRANCHES):
                t2 = (base2 + TWO_PI * v) / w
                if np.nanmin(t2, initial=np.inf) > box[3]:
                    break
                out.extend(polylines(t1, t2, box))
    return out


def two_delay_map(system_at: Family, axes: tuple[str, str], values: tuple[np.ndarray, np.ndarray],
                  fixed: Mapping[str, float] | None = None, check: bool = True) -> MapResult:
    """Exact counts over two delays, stable intervals of the second delay per column (Gu, Niculescu, Chen 2005).

    ``check``: also count by rows and require agreement in every cell (on by default).
    """
    fixed = dict(fixed or {})
    grids = check_axes(axes, ("delay", "delay"), values)
    form: TwoDelay = two_delay_form(system_at, tuple(axes), (window(grids[0]), window(grids[1])), fixed)
    check_conditions(form.p)
    (s1, o1), (s2, o2) = ascending(grids[0]), ascending(grids[1])
    counts, intervals, events, W, n_w = two_passes(form.p, s1, s2, check)
    if not math.isfinite(W):
        raise InputError("the frequency bound overflows float64")
    back = np.argsort(o1, kind="mergesort")
    box = (*window(grids[0]), *window(grids[1]))
    return MapResult(
        axes=tuple(axes), kinds=("delay", "delay"), values=grids, counts=unsort_columns(counts, o1, o2),
        intervals=[intervals[k] for k in back], events=[events[k] for k in back],
        curves=crossing_curves(form.p, W, box), structure="two-delay", controls=fixed,
        details={"frequency_bound": W, "samples": n_w, "p": form.p.tolist()},
    )
