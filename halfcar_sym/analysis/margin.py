"""Crossings of the line ``Re s = -alpha`` (stability margin ``alpha > 0``, 1/s) by a 1-D search in ``w``.

With ``s = -alpha + i w`` the characteristic equation reads
``e^{-i w tau} e^{alpha tau} = R(w) = -P(s) / (g Q(s))``, so a crossing at ``(w, tau)`` needs

* ``tau = ln|R(w)| / alpha`` (the gain is effectively ``g e^{alpha tau}``: the modulus
  condition now depends on ``tau``), restricting ``w`` to where ``1 <= |R| <= e^{alpha tau_max}``;
* ``H(w) = w ln|R(w)| / alpha + arg R(w)`` a multiple of ``2 pi`` (``arg`` followed continuously).

The admissible ``w`` intervals have exact ends (positive roots of
``|P(s)|^2 - g^2 e^{2 alpha t} |Q(s)|^2`` in ``z = w^2`` for ``t = 0, tau_max``); on each,
``H`` is followed with steps that keep its change below ``STEP`` (from a bound on
``|dH/dw|``), each level crossing is bisected to machine precision, and the count
change is ``2 sign Re(ds/dtau)`` from the implicit derivative.  A real root crosses
at ``s = -alpha`` (``w = 0``) when ``R(0) >= 1``, with change ``sign Re(ds/dtau)``.
"""

from __future__ import annotations

import cmath
import math

import numpy as np
from numba import njit

from halfcar_sym.analysis.crossing import crossing_polynomials, sorted_events
from halfcar_sym.analysis.polynomials import (
    horner,
    horner_complex,
    linear_combination,
    real_roots,
    root_bound,
    routh_count,
    shift,
)
from halfcar_sym.analysis.sorting import sort_in_place

TWO_PI = 2.0 * math.pi
#: Largest change of H (rad) allowed between two samples of the trace.
STEP = 0.25


@njit(cache=True)
def _ratio(Ps, Qs, g, w):
    """``R(w) = -P(s)/(g Q(s))`` at ``s = -alpha + i w`` (``Ps``, ``Qs`` shifted by ``alpha``) and ``d log R / dw``."""
    pv, dp = horner_complex(Ps, 1j * w)
    qv, dq = horner_complex(Qs, 1j * w)
    return -pv / (g * qv), 1j * (dp / pv - dq / qv)


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
def margin_events(P, Q, g, alpha, tau_max):
    """Roots with ``Re s >= -alpha`` at ``tau = 0``, and the crossing events ``(tau, w, change)`` up to ``tau_max``.

    Events are sorted by delay; ``change`` is +-2 for a complex pair, +-1 for a real root.
    """
    Ps = shift(P, -alpha)
    Qs = shift(Q, -alpha)
    n0 = routh_count(linear_combination(Ps, Qs, g))
    buf_t = np.empty(16)
    buf_w = np.empty(16)
    buf_c = np.empty(16, dtype=np.int64)
    n = np.int64(0)  # not the literal 0: one compiled _push, not two
    if g == 0.0 or tau_max <= 0.0:
        return n0, buf_t[:0], buf_w[:0], buf_c[:0]
    # real root through s = -alpha
    p0, q0 = Ps[-1], Qs[-1]
    if p0 != 0.0 and q0 != 0.0:
        r0 = -p0 / (g * q0)
        if r0 >= 1.0:
            t = math.log(r0) / alpha
            if t <= tau_max:
                ch = _direction(Ps, Qs, g, 0.0, t, alpha)
                if ch != 0:
                    buf_t, buf_w, buf_c, n = _push(buf_t, buf_w, buf_c, n, t, 0.0, ch)
    # complex pairs: admissible w where 1 <= |R| <= e^{alpha tau_max}
    pp, qq = crossing_polynomials(Ps, Qs)
    top2 = math.exp(2.0 * alpha * tau_max)
    c_lo = linear_combination(pp, qq, -g * g)
    c_hi = linear_combination(pp, qq, -g * g * top2)
    z_top = root_bound(c_hi) * 1.0000001 + 1e-300
    z_lo, _ = real_roots(c_lo, 0.0, z_top)
    z_hi, _ = real_roots(c_hi, 0.0, z_top)
    brk = np.empty(z_lo.shape[0] + z_hi.shape[0] + 2)
    brk[0] = 0.0
    for k in range(z_lo.shape[0]):
        brk[1 + k] = z_lo[k]
    for k in range(z_hi.shape[0]):
        brk[1 + z_lo.shape[0] + k] = z_hi[k]
    brk[-1] = z_top
    sort_in_place(brk)
    for i in range(brk.shape[0] - 1):
        za, zb = brk[i], brk[i + 1]
        if zb <= za:
            continue
        zm = 0.5 * (za + zb)
        q = g * g * horner(qq, zm)
        ratio = horner(pp, zm) / q if q > 0.0 else math.inf
        if not (1.0 <= ratio <= top2):
            continue
        # follow H from sqrt(za) to sqrt(zb)
        wa, wb = math.sqrt(za), math.sqrt(zb)
        w = wa
        r, dlog = _ratio(Ps, Qs, g, w)
        arg = cmath.phase(r)
        h_val = w * math.log(abs(r)) / alpha + arg
        # H is odd in w: starting at w = 0 on the level 0 (R(0) > 0), its side is that of H'(0)
        h_side = h_val
        if w == 0.0 and h_val == 0.0:
            h_side = 1e-300 if math.log(abs(r)) / alpha + dlog.imag > 0.0 else -1e-300
        while w < wb:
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
            k_a = math.floor(h_side / TWO_PI)
            k_b = math.floor(h_new / TWO_PI)
            if k_b != k_a:
                lo_k = min(k_a, k_b) + 1
                hi_k = max(k_a, k_b)
                for k in range(lo_k, hi_k + 1):
                    level = TWO_PI * k
                    wc = _level_root(Ps, Qs, g, alpha, w, w_new, r, arg, level, h_side > level)
                    rc, _ = _ratio(Ps, Qs, g, wc)
                    tc = min(max(math.log(abs(rc)) / alpha, 0.0), tau_max)
                    ch = _direction(Ps, Qs, g, wc, tc, alpha)
                    if ch != 0 and wc > 0.0:
                        buf_t, buf_w, buf_c, n = _push(buf_t, buf_w, buf_c, n, tc, wc, 2 * ch)
            w, r, dlog, arg, h_side = w_new, r_new, dlog_new, arg_new, h_new
    taus, ws, chs = sorted_events(buf_t[:n], buf_w[:n], buf_c[:n])
    return n0, taus, ws, chs


@njit(cache=True)
def count_from_events(n0, taus, changes, tau):
    """Unstable count at ``tau`` from the ``tau = 0`` count and sorted events (destabilising ones count at equality)."""
    total = n0
    for i in range(taus.shape[0]):
        t = taus[i]
        if t < tau or (t == tau and changes[i] > 0):
            total += changes[i]
        elif t > tau:
            break
    return total


@njit(cache=True)
def margin_count_at(P, Q, g, alpha, tau):
    """Roots with ``Re s >= -alpha`` of ``P + g e^{-s tau} Q`` at one point."""
    n0, taus, _, changes = margin_events(P, Q, g, alpha, tau)
    return count_from_events(n0, taus, changes, tau)
