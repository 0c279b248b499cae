"""Crossings of the line ``Re s = -alpha`` (stability margin ``alpha > 0``, 1/s) by a 1-D search in ``w``.

With ``s = -alpha + i w`` the characteristic equation reads
``e^{-i w tau} e^{alpha tau} = R(w) = -P(s) / (g Q(s))``, so a crossing at ``(w, tau)`` needs

* ``tau = ln|R(w)| / alpha`` (the gain is effectively ``g e^{alpha tau}``: the modulus
  condition now depends on ``tau``), restricting ``w`` to where ``1 <= |R| <= e^{alpha tau_max}``;
* ``H(w) = w ln|R(w)| / alpha + arg R(w)`` a multiple of ``2 pi`` (``arg`` followed continuously).

From the implicit derivative, ``sign Re(ds/dtau) = sign H'(w)`` at a crossing: the count
changes by ``2 sign H'`` (a pair), and a real root crosses at ``s = -alpha`` (``w = 0``)
when ``R(0) >= 1``, with change ``sign Re(ds/dtau)``.

The ``w`` axis is cut at a frequency ``W`` (``tail_start``) known from the roots of
``P`` and ``Q``: beyond it ``|R|`` grows, ``H' > 0`` wherever ``|R| >= 1`` and ``arg R``
turns by less than ``pi / 2`` in all (bounds below).  So

* the **head** ``w <= W`` is traced: on each admissible interval (exact ends: positive
  roots of ``|P(s)|^2 - g^2 e^{2 alpha t} |Q(s)|^2`` in ``z = w^2`` for ``t = 0, tau_max``)
  ``H`` is followed with steps that keep its change below ``STEP``, each level crossing
  is bisected, and the change comes from the implicit derivative;
* the **tail** ``w > W`` is one increasing branch: every crossing there destabilises (+2),
  crossing ``k`` sits where ``H = 2 pi (k_0 + k)``, and the number of them below a delay
  ``tau`` is ``floor(H(w(tau)) / 2 pi) - k_0`` with ``|R(w(tau))| = e^{alpha tau}``.

The work per gain is the head's (fixed by the model, the gain and ``alpha``, not by the
delay window) plus a few Newton steps per delay asked for.

Bounds behind ``W`` (``u = D / w`` with ``D`` the largest ``|alpha + Re r|`` or ``|Im r|``
over the roots ``r`` of ``P`` and ``Q``; ``n = deg P``, ``m = deg Q``): each root of ``P``
adds at least ``(1 - u) / (1 + 2u + 2u^2)`` to ``w d ln|R|/dw``, each root of ``Q``
removes at most ``1 / (1 - u)``, and each adds at most ``D / (w - D)^2`` to
``|d arg R / dw|`` and at most ``D / (w - D)`` to the turn of ``arg R`` beyond ``w``;
with ``alpha H' = ln|R| + w d ln|R|/dw + alpha d arg R/dw`` and ``ln|R| >= 0`` this gives
``alpha H' >= n (1 - u) / (1 + 2u + 2u^2) - m / (1 - u) - alpha (n + m) D / (w - D)^2``.
"""

from __future__ import annotations

import cmath
import math

import numpy as np

from halfcar_sym.core import jit
from halfcar_sym.stability.crossing import crossing_polynomials, sorted_events
from halfcar_sym.stability.intervals import keep_interval
from halfcar_sym.stability.polynomials import (
    horner,
    horner_complex,
    linear_combination,
    real_roots,
    routh_count,
    shift,
)
from halfcar_sym.stability.sorting import sort_in_place

TWO_PI = 2.0 * math.pi
#: Largest change of H (rad) allowed between two samples of the trace.
STEP = 0.25
#: Largest ``2 alpha tau`` for which ``e^{2 alpha tau}`` is formed (beyond it: infinite).
EXP_TOP = 700.0
#: Fields of the tail record: start frequency, its delay, level offset k_0, arg R and R there.
TAIL_W, TAIL_TAU, TAIL_K, TAIL_ARG, TAIL_RE, TAIL_IM = range(6)


def _roots(c: np.ndarray) -> np.ndarray:
    """Complex roots of ``c`` (companion eigenvalues; none for a constant)."""
    c = np.trim_zeros(np.asarray(c, dtype=np.float64), "f")
    n = c.shape[0] - 1
    if n < 1:
        return np.empty(0, dtype=np.complex128)
    comp = np.zeros((n, n), dtype=np.complex128)
    comp[0] = -c[1:] / c[0]
    comp[np.arange(1, n), np.arange(n - 1)] = 1.0
    return np.linalg.eigvals(comp)


def tail_start(P: np.ndarray, Q: np.ndarray, alpha: float) -> float:
    """``W`` (rad/s): for ``w >= W`` on ``s = -alpha + i w``, ``|R|`` grows, ``H' > 0`` where ``|R| >= 1``,
    and ``arg R`` turns by less than ``pi / 2`` in all.  Depends on ``P``, ``Q`` and ``alpha`` only.

    Plain numpy: it runs once per polynomial pair (``chart._tail_start`` keeps it), not per gain."""
    rp = _roots(P)
    rq = _roots(Q)
    n = rp.shape[0]
    m = rq.shape[0]
    d = 0.0
    for r in rp:
        d = max(d, abs(alpha + r.real), abs(r.imag))
    for r in rq:
        d = max(d, abs(alpha + r.real), abs(r.imag))
    d = d * (1.0 + 1e-6) + 1e-9  # room for the rounding of the computed roots
    w = 2.0 * d
    for _ in range(1000):
        u = d / w
        lead = n * (1.0 - u) / (1.0 + 2.0 * u + 2.0 * u * u) - m / (1.0 - u) - alpha * (n + m) * d / (w - d) ** 2
        if lead > 0.0 and (n + m) * d / (w - d) < 0.5 * math.pi:
            return w
        w *= 1.25
    return w  # not reached for deg Q < deg P: the bound tends to n - m >= 1


@jit.inner
def _ratio(Ps, Qs, g, w):
    """``R(w) = -P(s)/(g Q(s))`` at ``s = -alpha + i w`` (``Ps``, ``Qs`` shifted by ``alpha``) and ``d log R / dw``."""
    pv, dp = horner_complex(Ps, 1j * w)
    qv, dq = horner_complex(Qs, 1j * w)
    return -pv / (g * qv), 1j * (dp / pv - dq / qv)


@jit.inner
def _direction(Ps, Qs, g, w, tau, alpha):
    """``sign Re(ds/dtau)`` at the root ``s = -alpha + i w`` of ``P + g e^{-s tau} Q`` (-1, 0, 1)."""
    pv, dp = horner_complex(Ps, 1j * w)
    qv, dq = horner_complex(Qs, 1j * w)
    s = complex(-alpha, w)
    e = g * cmath.exp(-s * tau)
    ds = s * e * qv / (dp + e * (dq - tau * qv))
    if ds.real > 0.0:
        return 1
    if ds.real < 0.0:
        return -1
    return 0


@jit.inner
def _push(buf_t, buf_w, buf_c, n, t, w, c):
    if n >= buf_t.shape[0]:
        new_t = np.empty(2 * buf_t.shape[0])
        new_w = np.empty(2 * buf_t.shape[0])
        new_c = np.empty(2 * buf_t.shape[0], dtype=np.int64)
        for k in range(n):  # element copies: slice assignment compiles numba's string formatting
            new_t[k] = buf_t[k]
            new_w[k] = buf_w[k]
            new_c[k] = buf_c[k]
        buf_t, buf_w, buf_c = new_t, new_w, new_c
    buf_t[n] = t
    buf_w[n] = w
    buf_c[n] = c
    return buf_t, buf_w, buf_c, n + 1


@jit.inner
def _level_root(Ps, Qs, g, alpha, wa, wb, ra, arg_a, level, above):
    """``w`` in ``[wa, wb]`` where ``H(w) = level`` (``arg R`` continued from ``arg_a`` at ``wa``), by bisection.

    ``above``: whether ``H > level`` just right of ``wa``.
    """
    fa = 1.0 if above else -1.0
    lo, hi = wa, wb
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        r, _ = _ratio(Ps, Qs, g, mid)
        f = mid * math.log(abs(r)) / alpha + arg_a + cmath.phase(r / ra) - level
        if f == 0.0:
            return mid
        if (f > 0.0) == (fa > 0.0):
            lo, fa = mid, f
        else:
            hi = mid
    return 0.5 * (lo + hi)


@jit.inner
def _top2(alpha, tau_max):
    """``e^{2 alpha tau_max}`` (``inf`` beyond ``EXP_TOP``)."""
    x = 2.0 * alpha * tau_max
    return math.exp(x) if x <= EXP_TOP else math.inf


@jit.inlined
def head_intervals(Ps, Qs, g, alpha, tau_max, w_top):
    """Admissible ``w`` (``1 <= |R| <= e^{alpha tau_max}``) inside ``[0, w_top]``: rows ``(wa, wb)``."""
    pp, qq = crossing_polynomials(Ps, Qs)
    top2 = _top2(alpha, tau_max)
    z_top = w_top * w_top
    c_lo = linear_combination(pp, qq, -g * g)
    z_lo, _ = real_roots(c_lo, 0.0, z_top)
    if top2 < math.inf:
        z_hi, _ = real_roots(linear_combination(pp, qq, -g * g * top2), 0.0, z_top)
    else:
        z_hi = np.empty(0)
    brk = np.empty(z_lo.shape[0] + z_hi.shape[0] + 2)
    brk[0] = 0.0
    for k in range(z_lo.shape[0]):  # element copies: slice assignment compiles numba's string formatting
        brk[1 + k] = z_lo[k]
    for k in range(z_hi.shape[0]):
        brk[1 + z_lo.shape[0] + k] = z_hi[k]
    brk[-1] = z_top
    sort_in_place(brk)
    out = np.empty((brk.shape[0], 2))
    count = 0
    for i in range(brk.shape[0] - 1):
        za, zb = brk[i], brk[i + 1]
        if zb <= za:
            continue
        zm = 0.5 * (za + zb)
        q = g * g * horner(qq, zm)
        ratio = horner(pp, zm) / q if q > 0.0 else math.inf
        if not (1.0 <= ratio <= top2):
            continue
        out[count, 0] = math.sqrt(za)
        out[count, 1] = math.sqrt(zb)
        count += 1
    return out[:count]


@jit.inner
def _rate(Ps, Qs, g, alpha, w):
    """The bound on ``|dH/dw|`` that sets the trace's step."""
    r, dlog = _ratio(Ps, Qs, g, w)
    return abs(math.log(abs(r))) / alpha + (w / alpha + 1.0) * abs(dlog)


@jit.kernel
def head_steps(Ps, Qs, g, alpha, iv):
    """Estimated steps of the head trace on the intervals ``iv`` (``int |dH/dw|`` bound / ``STEP``, trapezoid
    on 9 points per interval)."""
    total = 0.0
    for i in range(iv.shape[0]):
        wa, wb = iv[i, 0], iv[i, 1]
        h = (wb - wa) / 8.0
        acc = 0.0
        for k in range(9):
            f = _rate(Ps, Qs, g, alpha, wa + k * h)
            if not math.isfinite(f):
                f = 0.0  # a pole of d log R sits exactly on a sample: the trace halves its step there
            acc += f if 0 < k < 8 else 0.5 * f
        total += acc * h / STEP + 1.0
    return total


@jit.inner
def _real_root_event(Ps, Qs, g, alpha, tau_max):
    """``(tau, change)`` of the real root through ``s = -alpha`` (``w = 0``) up to ``tau_max``; change 0: none."""
    p0, q0 = Ps[-1], Qs[-1]
    if p0 != 0.0 and q0 != 0.0:
        r0 = -p0 / (g * q0)
        if r0 >= 1.0:
            t = math.log(r0) / alpha
            if t <= tau_max:
                return t, _direction(Ps, Qs, g, 0.0, t, alpha)
    return 0.0, 0


@jit.inlined
def _level_events(Ps, Qs, g, alpha, tau_max, w, w_new, r, arg, h_side, h_new, buf_t, buf_w, buf_c, n):
    """Push the crossings where ``H`` passes a level ``2 pi k`` between ``w`` (``H = h_side``) and ``w_new``."""
    k_a = math.floor(h_side / TWO_PI)
    k_b = math.floor(h_new / TWO_PI)
    for k in range(min(k_a, k_b) + 1, max(k_a, k_b) + 1):
        level = TWO_PI * k
        wc = _level_root(Ps, Qs, g, alpha, w, w_new, r, arg, level, h_side > level)
        rc, _ = _ratio(Ps, Qs, g, wc)
        tc = min(max(math.log(abs(rc)) / alpha, 0.0), tau_max)
        ch = _direction(Ps, Qs, g, wc, tc, alpha)
        if ch != 0 and wc > 0.0:
            buf_t, buf_w, buf_c, n = _push(buf_t, buf_w, buf_c, n, tc, wc, 2 * ch)
    return buf_t, buf_w, buf_c, n


@jit.inlined
def _trace(Ps, Qs, g, alpha, tau_max, wa, wb, steps, max_steps, buf_t, buf_w, buf_c, n):
    """Follow ``H`` over ``[wa, wb]`` and push its level crossings; returns the buffers, their count and the
    steps taken so far (-1 once they exceed ``max_steps``)."""
    w = wa
    r, dlog = _ratio(Ps, Qs, g, w)
    arg = cmath.phase(r)
    h_val = w * math.log(abs(r)) / alpha + arg
    # H is odd in w: starting at w = 0 on the level 0 (R(0) > 0), its side is that of H'(0)
    h_side = h_val
    if w == 0.0 and h_val == 0.0:
        h_side = 1e-300 if math.log(abs(r)) / alpha + dlog.imag > 0.0 else -1e-300
    while w < wb:
        steps += 1
        if steps > max_steps:
            return buf_t, buf_w, buf_c, n, -1
        # the next sample: H changes by about STEP at most, the step halved until the rate at its end agrees
        rate = abs(math.log(abs(r))) / alpha + (w / alpha + 1.0) * abs(dlog) + 1e-300
        step = min(STEP / rate, wb - w)
        while True:
            w_new = w + step if step < wb - w else wb
            r_new, dlog_new = _ratio(Ps, Qs, g, w_new)
            rate_new = abs(math.log(abs(r_new))) / alpha + (w_new / alpha + 1.0) * abs(dlog_new)
            if rate_new * step <= 2.0 * STEP or step < 1e-12 * (1.0 + w):
                break
            step *= 0.5
        arg_new = arg + cmath.phase(r_new / r)
        h_new = w_new * math.log(abs(r_new)) / alpha + arg_new
        if math.floor(h_side / TWO_PI) != math.floor(h_new / TWO_PI):
            buf_t, buf_w, buf_c, n = _level_events(Ps, Qs, g, alpha, tau_max, w, w_new, r, arg, h_side, h_new,
                                                   buf_t, buf_w, buf_c, n)
        w, r, dlog, arg, h_side = w_new, r_new, dlog_new, arg_new, h_new
    return buf_t, buf_w, buf_c, n, steps


@jit.inlined
def head_events(Ps, Qs, g, alpha, tau_max, iv, max_steps):
    """Crossing events ``(tau, w, change)`` with ``w`` in the intervals ``iv`` (``head_intervals``), by delay.

    ``change`` is +-2 for a pair, +-1 for the real root at ``w = 0``.  The last value is the
    number of trace steps taken, or -1 if the trace would exceed ``max_steps`` (events then partial).
    """
    buf_t = np.empty(16)
    buf_w = np.empty(16)
    buf_c = np.empty(16, dtype=np.int64)
    n = np.int64(0)
    steps = np.int64(0)
    if g == 0.0 or tau_max <= 0.0:
        return buf_t[:0], buf_w[:0], buf_c[:0], steps
    t, ch = _real_root_event(Ps, Qs, g, alpha, tau_max)
    if ch != 0:
        buf_t, buf_w, buf_c, n = _push(buf_t, buf_w, buf_c, n, t, 0.0, ch)
    for i in range(iv.shape[0]):
        buf_t, buf_w, buf_c, n, steps = _trace(Ps, Qs, g, alpha, tau_max, iv[i, 0], iv[i, 1], steps, max_steps,
                                               buf_t, buf_w, buf_c, n)
        if steps < 0:
            return buf_t[:0], buf_w[:0], buf_c[:0], -1
    taus, ws, chs = sorted_events(buf_t[:n], buf_w[:n], buf_c[:n])
    return taus, ws, chs, steps


@jit.inner
def _log_ratio_root(Ps, Qs, g, lo, target):
    """``w >= lo`` with ``ln|R(w)| = target`` on the tail (``ln|R|`` increasing there): safeguarded Newton."""
    r, dlog = _ratio(Ps, Qs, g, lo)
    if math.log(abs(r)) >= target:
        return lo
    hi = 2.0 * lo
    for _ in range(2000):
        r, _ = _ratio(Ps, Qs, g, hi)
        if math.log(abs(r)) >= target:
            break
        lo, hi = hi, 2.0 * hi
    w = 0.5 * (lo + hi)
    for _ in range(200):
        r, dlog = _ratio(Ps, Qs, g, w)
        f = math.log(abs(r)) - target
        if f == 0.0:
            return w
        if f > 0.0:
            hi = w
        else:
            lo = w
        slope = dlog.real
        nxt = w - f / slope if slope > 0.0 else 0.5 * (lo + hi)
        if not (lo < nxt < hi):
            nxt = 0.5 * (lo + hi)
        if nxt == w or hi - lo <= 4e-16 * hi:
            return nxt
        w = nxt
    return w


@jit.kernel
def tail_data(Ps, Qs, g, alpha, w_top):
    """The tail record (``TAIL_*`` fields): where the tail's crossings start (``|R| >= 1``, ``w >= w_top``)."""
    out = np.empty(6)
    if g == 0.0:  # the passive system: no crossing at all
        out[:] = 0.0
        out[TAIL_W] = w_top
        out[TAIL_TAU] = math.inf
        out[TAIL_RE] = 1.0
        return out
    w = _log_ratio_root(Ps, Qs, g, w_top, 0.0)
    r, _ = _ratio(Ps, Qs, g, w)
    arg = cmath.phase(r)
    out[TAIL_W] = w
    out[TAIL_TAU] = max(math.log(abs(r)) / alpha, 0.0)
    out[TAIL_K] = np.floor((w * math.log(abs(r)) / alpha + arg) / TWO_PI)  # np.floor: a float, as large as H
    out[TAIL_ARG] = arg
    out[TAIL_RE] = r.real
    out[TAIL_IM] = r.imag
    return out


@jit.inner
def _tail_h(Ps, Qs, g, alpha, tail, w):
    """``H(w)`` on the tail (``arg R`` continued from the tail's start) and ``H'(w)``."""
    r, dlog = _ratio(Ps, Qs, g, w)
    r0 = complex(tail[TAIL_RE], tail[TAIL_IM])
    lr = math.log(abs(r))
    return w * lr / alpha + tail[TAIL_ARG] + cmath.phase(r / r0), lr / alpha + (w / alpha) * dlog.real + dlog.imag


@jit.kernel
def tail_levels(Ps, Qs, g, alpha, tail, tau):
    """How many tail crossings have delay ``<= tau`` (s), as a float (exact below ``limits.MAX_COUNT``)."""
    if g == 0.0 or tau < tail[TAIL_TAU]:
        return 0.0
    w = _log_ratio_root(Ps, Qs, g, tail[TAIL_W], alpha * tau)
    h, _ = _tail_h(Ps, Qs, g, alpha, tail, w)
    # np.floor, not math.floor: compiled, math.floor gives an int64, which wraps beyond 9.2e18 levels (a margin
    # of 12.7 1/s at 18 s on the oscillator has about 4e49) and the count came out small (8)
    return max(np.floor(h / TWO_PI) - tail[TAIL_K], 0.0)


@jit.kernel
def tail_event(Ps, Qs, g, alpha, tail, k):
    """Delay (s) and frequency (rad/s) of tail crossing ``k = 1, 2, ...`` (``H = 2 pi (k_0 + k)``)."""
    level = TWO_PI * (tail[TAIL_K] + k)
    lo = tail[TAIL_W]
    hi = 2.0 * lo
    for _ in range(2000):
        h, _ = _tail_h(Ps, Qs, g, alpha, tail, hi)
        if h >= level:
            break
        lo, hi = hi, 2.0 * hi
    w = 0.5 * (lo + hi)
    for _ in range(200):
        h, dh = _tail_h(Ps, Qs, g, alpha, tail, w)
        f = h - level
        if f == 0.0:
            break
        if f > 0.0:
            hi = w
        else:
            lo = w
        nxt = w - f / dh if dh > 0.0 else 0.5 * (lo + hi)
        if not (lo < nxt < hi):
            nxt = 0.5 * (lo + hi)
        if nxt == w or hi - lo <= 4e-16 * hi:
            w = nxt
            break
        w = nxt
    r, _ = _ratio(Ps, Qs, g, w)
    return max(math.log(abs(r)) / alpha, 0.0), w


@jit.kernel
def shifted(P, Q, alpha):
    """``P(z - alpha)`` and ``Q(z - alpha)``."""
    return shift(P, -alpha), shift(Q, -alpha)


@jit.inlined
def count_at_zero(Ps, Qs, g):
    """Roots with ``Re s >= -alpha`` at ``tau = 0`` (Routh array of the shifted ``P + g Q``)."""
    return routh_count(linear_combination(Ps, Qs, g))


@jit.kernel
def head_count(taus, changes, tau):
    """Sum of the head changes counted at ``tau`` (destabilising ones count at equality)."""
    total = 0
    for i in range(taus.shape[0]):
        t = taus[i]
        if t < tau or (t == tau and changes[i] > 0):
            total += changes[i]
        elif t > tau:
            break
    return total


@jit.kernel
def count_from_events(n0, taus, changes, tau):
    """Unstable count at ``tau`` from the ``tau = 0`` count and sorted events (destabilising ones count at equality)."""
    return n0 + head_count(taus, changes, tau)


@jit.inlined
def margin_intervals(Ps, Qs, g, alpha, n0, taus, changes, tail, lo, hi):
    """Delay intervals in ``[lo, hi]`` where no root has ``Re s >= -alpha``: rows ``(a, b)``, exact ends.

    Segments between consecutive crossing delays carry the count after every crossing at
    their start; a stable segment starts at 0 or at a head crossing (tail crossings only
    add roots), so the tail enters through its level count at head crossings and its
    next crossing after a stable start, never one by one.
    """
    out = np.empty((taus.shape[0] + 1, 2))
    n_out = np.int64(0)
    n_ev = taus.shape[0]
    i = 0
    x = 0.0
    count = n0
    tail_done = 0.0
    while True:
        h_next = taus[i] if i < n_ev else math.inf
        if count == 0:
            t_next = tail_event(Ps, Qs, g, alpha, tail, tail_done + 1.0)[0] if g != 0.0 else math.inf
            end = min(h_next, t_next)
            n_out = keep_interval(out, n_out, x, end, lo, hi)
            if end >= hi:
                break
        else:
            if i >= n_ev or h_next >= hi:
                break
            end = h_next
        while i < n_ev and taus[i] == end:
            count += changes[i]
            i += 1
        levels = tail_levels(Ps, Qs, g, alpha, tail, end)
        count += 2 * np.int64(levels - tail_done)
        tail_done = levels
        x = end
    return out[:n_out]
