"""Compiled helpers the exact maps share (numba, arrays only).

Stable runs along an axis from a start count and sorted count changes, growing row
buffers, polynomial samples on the imaginary axis, the zero crossings of a sampled
real function (sign changes, and pairs of close zeros hidden between two samples
that a cubic Hermite model of the samples reveals), and a bracketed root refinement
(Illinois steps with bisection fallback).  Element loops throughout: slice
assignment compiles numba's string formatting.
"""

from __future__ import annotations

import math

import numpy as np

from halfcar_sym.core import jit
from halfcar_sym.stability.polynomials import horner_complex

#: ``|D(0)|`` below this times the size of its terms is zero (a root at ``s = 0``).
STATIC_RTOL = 1e-12
#: Sub-points at which a suspect interval (no sign change, but a dip towards zero) is re-sampled.
SUSPECT_POINTS = 16


@jit.kernel
def push_row(buf, n, a, b, c):
    """``buf`` (rows x 3) with row ``n`` set to ``(a, b, c)``, grown if full; returns ``(buf, n + 1)``."""
    if n >= buf.shape[0]:
        new = np.empty((2 * buf.shape[0] + 16, 3))
        for i in range(n):
            for k in range(3):
                new[i, k] = buf[i, k]
        buf = new
    buf[n, 0] = a
    buf[n, 1] = b
    buf[n, 2] = c
    return buf, n + 1


@jit.kernel
def stable_runs(n0, values, changes, start, lo, hi, buf, n):
    """Append to ``buf`` the runs inside ``[lo, hi]`` where the count is 0; returns ``(buf, n)``.

    The count is ``n0`` from ``start`` up to the first of the sorted ``values``, then changes by
    ``changes`` at each (all the changes at one value together).  A run is ``(a, b, 0)``; its
    ends are event values (exact) or the window's ends.  A one-point window keeps a point.
    """
    count = n0
    seg = start
    i = 0
    m = values.shape[0]
    while True:
        end = values[i] if i < m else math.inf
        if count == 0:
            a, b = max(seg, lo), min(end, hi)
            if a < b or (a == b and lo == hi):
                buf, n = push_row(buf, n, a, b, 0.0)
        if end >= hi:
            break
        while i < m and values[i] == end:
            count += changes[i]
            i += 1
        seg = end
    return buf, n


@jit.kernel
def sample_rows(rows, w):
    """``rows[r](i w_j)`` and their ``s``-derivatives, complex ``(R, N)`` each, for polynomials ``rows`` (R, width)."""
    n_r = rows.shape[0]
    values = np.empty((n_r, w.shape[0]), dtype=np.complex128)
    derivs = np.empty((n_r, w.shape[0]), dtype=np.complex128)
    for r in range(n_r):
        c = rows[r]
        for j in range(w.shape[0]):
            v, d = horner_complex(c, 1j * w[j])
            values[r, j] = v
            derivs[r, j] = d
    return values, derivs


@jit.kernel
def suspect(fa, da, fb, db, h):
    """Whether the cubic Hermite model of ``f`` on an interval of length ``h`` (values ``fa``, ``fb``, slopes
    ``da``, ``db``, same sign of ``fa`` and ``fb``) dips to the other side of zero."""
    if not (fa * da < 0.0 and fb * db > 0.0):
        return False
    for q in range(1, SUSPECT_POINTS):
        t = q / SUSPECT_POINTS
        h00 = (1.0 + 2.0 * t) * (1.0 - t) ** 2
        h10 = t * (1.0 - t) ** 2
        h01 = t * t * (3.0 - 2.0 * t)
        h11 = t * t * (t - 1.0)
        v = h00 * fa + h10 * h * da + h01 * fb + h11 * h * db
        if (v > 0.0) != (fa > 0.0):
            return True
    return False


#: Kinds of a bracket row from ``brackets``.
SIGN_CHANGE, SUSPECT = 1.0, 2.0


@jit.kernel
def brackets(f, df, w, out, n_out):
    """Append to ``out`` rows ``(j, kind, 0)`` for the grid intervals ``[w_j, w_{j+1}]`` where the samples ``f``
    change sign (``SIGN_CHANGE``; a zero sample opens one on its right) and those where they do not but the cubic
    Hermite model with slopes ``df`` dips across zero (``SUSPECT``: the caller re-samples them).  Returns
    ``(out, n)``."""
    for j in range(w.shape[0] - 1):
        fa, fb = f[j], f[j + 1]
        if fa == 0.0 or (fb != 0.0 and (fa > 0.0) != (fb > 0.0)):
            out, n_out = push_row(out, n_out, j, SIGN_CHANGE, 0.0)
        elif fa * df[j] < 0.0 and fb * df[j + 1] > 0.0 and suspect(fa, df[j], fb, df[j + 1], w[j + 1] - w[j]):
            out, n_out = push_row(out, n_out, j, SUSPECT, 0.0)
    return out, n_out


@jit.kernel
def taylor_at_zero(p, q, tau):
    """``D(0), D'(0), D''(0)`` of ``D = p(s) + q(s) e^{-s tau}`` and the size ``|p(0)| + |q(0)|`` of its terms."""
    n, m = p.shape[0], q.shape[0]
    p0, p1, p2 = p[n - 1], p[n - 2] if n > 1 else 0.0, 2.0 * p[n - 3] if n > 2 else 0.0
    q0, q1, q2 = q[m - 1], q[m - 2] if m > 1 else 0.0, 2.0 * q[m - 3] if m > 2 else 0.0
    return p0 + q0, p1 + q1 - tau * q0, p2 + q2 - 2.0 * tau * q1 + tau * tau * q0, abs(p0) + abs(q0)


@jit.kernel
def zero_root_passes(P, Q, tau):
    """The count's change on ``(0, tau]`` from a real root passing ``s = 0`` when ``s = 0`` is a root of
    ``P + Q e^{-s tau}`` at every delay (``P(0) + Q(0) = 0``); 0 otherwise.

    The crossing polynomial sees pairs ``s = +-i w``, ``w > 0``, only.  With ``D(0) = 0`` the second real root
    near 0 is ``s ~ -2 D'(0) / D''(0)`` and ``D'(0) = P'(0) + Q'(0) - tau Q(0)`` vanishes at
    ``tau* = (P'(0) + Q'(0)) / Q(0)``; there ``ds/dtau = 2 Q(0) / D''(0)``.  A root on the axis counts as
    unstable: moving right it counts from ``tau*`` on, moving left only after it (also from ``tau* = 0``).
    """
    d0, d1, _, size = taylor_at_zero(P, Q, 0.0)
    q0 = Q[Q.shape[0] - 1]
    if abs(d0) > STATIC_RTOL * size or q0 == 0.0:
        return 0
    slopes = abs(P[P.shape[0] - 2] if P.shape[0] > 1 else 0.0) + abs(Q[Q.shape[0] - 2] if Q.shape[0] > 1 else 0.0)
    t_star = 0.0 if abs(d1) <= STATIC_RTOL * slopes else d1 / q0  # a double root at tau = 0, to rounding
    if not t_star >= 0.0:
        return 0
    _, _, curve, _ = taylor_at_zero(P, Q, t_star)
    slope = 2.0 * q0 / curve if curve != 0.0 else 0.0
    if slope > 0.0 and 0.0 < t_star <= tau:
        return 1  # (at tau* = 0 the double root is in the tau = 0 count already)
    if slope < 0.0 and t_star < tau:
        return -1
    return 0
