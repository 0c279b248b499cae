"""Real-coefficient polynomial kernels (numba, arrays only), coefficients highest degree first.

Used on the hot path of the stability chart: Horner evaluation, Taylor
shift, ``|c(i w)|^2`` as a polynomial in ``z = w^2``, isolation of the real
roots in an interval by the derivative chain (each root bracketed between
two roots of the derivative, then found to machine precision by safeguarded
regula falsi), and the Routh count of roots in the closed right half plane.
"""

from __future__ import annotations

import math

import numpy as np

from halfcar_sym.core import jit
from halfcar_sym.core.errors import ConvergenceError
from halfcar_sym.runtime import horner as horner  # the one Horner loop, shared with the generated modules

#: |value| at a critical point below this times the sum of |terms| counts as a double root.
DOUBLE_ROOT = 1e-12
#: A Routh first-column entry below this (relative to the terms it is the difference of) has cancelled.
ROUTH_CANCEL = 1e-9
#: A singular Routh array is taken again for ``c(s - eps)``, ``eps = AXIS_SHIFT (1 + root bound)``, raised
#: tenfold up to ``SHIFT_TRIES`` times: roots within about 1e-8 (relative) of the axis count as on it.
AXIS_SHIFT = 1e-8
SHIFT_TRIES = 4




@jit.kernel
def horner_abs(c, x):
    """``sum |c_k| |x|^k``: the size of the terms of ``c(x)`` (for rounding-error scales)."""
    acc = 0.0
    ax = abs(x)
    for k in range(c.shape[0]):
        acc = acc * ax + abs(c[k])
    return acc


@jit.kernel
def horner_complex(c, s):
    """``c(s)`` and ``c'(s)`` for complex ``s``."""
    value = 0j
    deriv = 0j
    for k in range(c.shape[0]):
        deriv = deriv * s + value
        value = value * s + c[k]
    return value, deriv


@jit.kernel
def derivative(c):
    """Coefficients of ``c'``."""
    n = c.shape[0] - 1
    if n == 0:
        return np.zeros(1)
    d = np.empty(n)
    for k in range(n):
        d[k] = c[k] * (n - k)
    return d


@jit.kernel
def trim(c):
    """``c`` without leading zero coefficients (at least one coefficient kept)."""
    k = 0
    while k < c.shape[0] - 1 and c[k] == 0.0:
        k += 1
    return c[k:].copy()


@jit.kernel
def shift(c, a):
    """Coefficients of ``c(z + a)`` (repeated synthetic division)."""
    out = c.copy()
    n = out.shape[0]
    for i in range(n - 1):
        for j in range(1, n - i):
            out[j] += a * out[j - 1]
    return out


@jit.kernel
def square_magnitude(c):
    """Coefficients in ``z = w^2`` of ``|c(i w)|^2 = c(i w) c(-i w)`` (degree ``deg c``)."""
    n = c.shape[0] - 1
    # product c(s) c(-s), ascending powers
    asc = c[::-1]
    prod = np.zeros(2 * n + 1)
    for j in range(n + 1):
        for k in range(n + 1):
            sign = -1.0 if k % 2 == 1 else 1.0
            prod[j + k] += asc[j] * asc[k] * sign
    # even powers s^(2m) -> (-z)^m
    out = np.empty(n + 1)
    for m in range(n + 1):
        out[n - m] = prod[2 * m] * (-1.0 if m % 2 == 1 else 1.0)
    return out


@jit.kernel
def linear_combination(a, b, beta):
    """Coefficients of ``a + beta b`` (``b`` of degree <= ``deg a``, aligned at the constant term)."""
    out = a.copy()
    off = a.shape[0] - b.shape[0]
    for k in range(b.shape[0]):
        out[off + k] += beta * b[k]
    return out


@jit.kernel
def root_bound(c):
    """Fujiwara's bound on the moduli of the roots of ``c`` (leading coefficient non-zero)."""
    n = c.shape[0] - 1
    bound = 0.0
    for k in range(1, n + 1):
        ratio = abs(c[k] / c[0])
        if k == n:
            ratio *= 0.5
        r = ratio ** (1.0 / k)
        if r > bound:
            bound = r
    return 2.0 * bound


#: Steps in a row whose bracket failed to halve before ``_bracketed_root`` bisects.
STALLED_STEPS = 3


@jit.inner
def _bracketed_root(c, lo, hi, flo, fhi):
    """The root of ``c`` in ``[lo, hi]`` where ``c(lo) = flo`` and ``c(hi) = fhi`` differ in sign.

    Regula falsi with Anderson and Bjorck's scaling of a retained end, and a bisection once the
    bracket has failed to halve ``STALLED_STEPS`` times in a row (at the geometric mean while the
    bracket spans more than a factor of 2 on one side of 0: brackets here span decades).  About 15
    evaluations a root on the half-car's crossing polynomials (plain Illinois with a bisection
    after every slow step: 30).
    """
    x = 0.5 * (lo + hi)
    side = 0
    stalled = 0
    for _ in range(400):
        width = hi - lo
        if stalled >= STALLED_STEPS:
            stalled = 0
            if lo > 0.0 and hi > 2.0 * lo:
                x = math.sqrt(lo) * math.sqrt(hi)
            elif hi < 0.0 and lo < 2.0 * hi:
                x = -math.sqrt(-lo) * math.sqrt(-hi)
            else:
                x = 0.5 * (lo + hi)
        else:
            x = (lo * fhi - hi * flo) / (fhi - flo)
            if not (lo < x < hi):
                x = 0.5 * (lo + hi)
        if x <= lo or x >= hi:
            break
        fx = horner(c, x)
        if fx == 0.0:
            return x
        if (fx > 0.0) == (fhi > 0.0):
            if side == -1:  # lo retained again: scale its value
                m = 1.0 - fx / fhi
                flo *= m if m > 0.0 else 0.5
            hi, fhi = x, fx
            side = -1
        else:
            if side == 1:
                m = 1.0 - fx / flo
                fhi *= m if m > 0.0 else 0.5
            lo, flo = x, fx
            side = 1
        stalled = stalled + 1 if hi - lo > 0.5 * width else 0
        if hi - lo <= 4e-16 * max(abs(lo), abs(hi)):
            break
    return x


@jit.inner
def _roots_between(c, points, n_points, roots, mult):
    """Roots of ``c`` (monotone between consecutive ``points``); returns how many, multiplicity 1 or 2."""
    count = 0
    scale_lo = horner_abs(c, points[0])
    f_lo = horner(c, points[0])
    zero_lo = abs(f_lo) <= DOUBLE_ROOT * scale_lo
    for i in range(n_points - 1):
        a, b = points[i], points[i + 1]
        f_b = horner(c, b)
        zero_b = abs(f_b) <= DOUBLE_ROOT * horner_abs(c, b)
        if not zero_lo and not zero_b and (f_lo > 0.0) != (f_b > 0.0):
            roots[count] = _bracketed_root(c, a, b, f_lo, f_b)
            mult[count] = 1
            count += 1
        if zero_b and i < n_points - 2:
            # an interior critical point where c vanishes: a double (touching) root
            roots[count] = b
            mult[count] = 2
            count += 1
        f_lo, zero_lo = f_b, zero_b
    return count


@jit.kernel
def real_roots(c, lo, hi):
    """Real roots of ``c`` in the open interval ``(lo, hi)``, ascending, and their multiplicity (1, or 2 = touching).

    Each root of ``c`` is bracketed between consecutive real roots of ``c'``
    (found the same way, recursively), so none is missed; a root where ``c``
    and ``c'`` vanish together (``|c| < DOUBLE_ROOT`` x term size) is reported
    once with multiplicity 2.  Roots of higher multiplicity are not resolved.
    """
    c = trim(c)
    n = c.shape[0] - 1
    roots = np.empty(max(n, 1))
    mult = np.zeros(max(n, 1), dtype=np.int64)
    if n < 1:
        return roots[:0], mult[:0]
    # derivative chain: chain[m] = c^(m), m = 0..n-1
    chain = np.zeros((n, n + 1))
    for k in range(n + 1):  # element loops, not slice assignment: that compiles numba's string formatting
        chain[0, k] = c[k]
    for m in range(1, n):
        for k in range(n + 1 - m):
            chain[m, k] = chain[m - 1, k] * (n + 1 - m - k)
    points = np.empty(n + 2)
    crit = np.empty(n + 1)
    n_crit = 0  # roots of c^(m+1) inside (lo, hi), ascending
    for m in range(n - 1, -1, -1):
        cm = chain[m, : n + 1 - m]
        points[0] = lo
        for i in range(n_crit):
            points[1 + i] = crit[i]
        points[1 + n_crit] = hi
        rts = np.empty(n + 1)
        mlt = np.zeros(n + 1, dtype=np.int64)
        k = _roots_between(cm, points, n_crit + 2, rts, mlt)
        if m == 0:
            for i in range(k):
                roots[i] = rts[i]
                mult[i] = mlt[i]
            return roots[:k], mult[:k]
        for i in range(k):
            crit[i] = rts[i]
        n_crit = k
    return roots[:0], mult[:0]


@jit.inner
def _routh_changes(c):
    """Sign changes in the first column of the Routh array of ``c`` (trimmed, degree >= 1, ``c[-1] != 0``);
    -1 if an entry of that column vanishes or cancels to rounding level."""
    n = c.shape[0] - 1
    width = n // 2 + 1
    prev = np.zeros(width)
    cur = np.zeros(width)
    for j in range(width):
        if 2 * j < n + 1:
            prev[j] = c[2 * j]
        if 2 * j + 1 < n + 1:
            cur[j] = c[2 * j + 1]
    changes = 0
    first_prev = prev[0]
    for _row in range(n):
        pivot = cur[0]
        if pivot == 0.0:
            return -1
        if (pivot > 0.0) != (first_prev > 0.0):
            changes += 1
        nxt = np.zeros(width)
        for j in range(width - 1):
            a = pivot * prev[j + 1]
            b = first_prev * cur[j + 1]
            value = (a - b) / pivot
            if j == 0 and _row < n - 1 and abs(value) <= ROUTH_CANCEL * (abs(a) + abs(b)) / abs(pivot):
                return -1
            nxt[j] = value
        prev = cur
        cur = nxt
        first_prev = pivot
    return changes


@jit.kernel
def routh_count(c):
    """Number of roots of ``c`` with ``Re s >= 0`` (leading coefficient non-zero).

    Sign changes in the first column of the Routh array.  If an entry of that
    column vanishes or cancels to rounding level (roots on or within rounding of
    the imaginary axis, or placed symmetrically about the origin), the array of
    ``c(s - eps)`` is used instead, ``eps = AXIS_SHIFT (1 + R)`` with ``R``
    Fujiwara's root bound (raised tenfold until its array is regular): every root
    with ``Re s > -eps``, those on the axis included, counts as unstable.
    """
    c = trim(c)
    n = c.shape[0] - 1
    if n == 0:
        return 0
    if c[-1] != 0.0:
        changes = _routh_changes(c)
        if changes >= 0:
            return changes
    eps = AXIS_SHIFT * (1.0 + root_bound(c))
    for _ in range(SHIFT_TRIES):
        changes = _routh_changes(shift(c, -eps))  # roots z + eps
        if changes >= 0:
            return changes
        eps *= 10.0
    raise ConvergenceError("Routh count: the Routh array stays singular under shifts of the imaginary axis")
