"""Spectral abscissa without collocation: compiled root following, verified by exact counts.

For one sample (coefficients ``P``, ``Q`` of ``P(s) + g e^{-s tau} Q(s)``,
the exact count ``n`` of roots with ``Re s >= 0`` given):

1. the roots of ``P + g Q`` (the delay-free limit) by Aberth's iteration;
2. each taken to ``tau``: Newton from its first-order prediction, else along its
   branch (``follow``: Euler predictor on ``ds/dtau``, Newton corrector, step
   control); a pair that may have met on the real axis also gives the two real
   roots near it; a branch that cannot be followed is left out;
3. the roots found are accepted only if the exact D-subdivision counts agree:
   as many with ``Re s >= 0`` as ``n`` (so every unstable root is among them),
   and, when ``n`` is zero, as many with ``Re s >= c`` as ``count_right_of``
   says, ``c`` halfway from the rightmost root found to the next, so that no
   root lies unseen between the line and the abscissa.

If the checks fail, roots that came in from the left as the delay grew are
added (from each crossing ``i w`` of the axis at its crossing delays up to the
first one past ``tau``, followed to ``tau``) and the checks are made again.
A sample that still fails them is for ``roots.rightmost_roots`` (collocation,
itself checked by the count); an accepted abscissa is the same root as that
path's, to rounding.  Kernels take arrays only (no functions), so numba's cache
holds.  Roots in 1/s, delays in s, gains in the model's gain unit.
"""

from __future__ import annotations

import math

import numpy as np

from halfcar_sym.core import jit
from halfcar_sym.stability import roots
from halfcar_sym.stability.crossing import TWO_PI, count_at, crossing_polynomials, crossing_table
from halfcar_sym.stability.polynomials import horner_complex, linear_combination, shift

#: First delay step of the continuation from ``tau = 0``, as a fraction of ``tau``.
STEPS = 2
#: A corrector that lands within this fraction of the predicted move is accepted (else the step halves).
ACCEPT = 0.5
#: Aberth iterations; Newton iterations from a start, and as the corrector of a continuation step (passed
#: to kernels as ``np.int64``: numba compiles a kernel anew for each literal integer argument).
ITERATIONS = 60
NEWTON_ITERATIONS = 20
CORRECTOR_ITERATIONS = 6
#: Relative step at which Aberth's iteration (only the starts of Newton) and Newton's have converged.
ABERTH_TOL = 1e-8
STEP_TOL = 1e-13
#: Relative distance below which two roots are one, and within which a root sits on a counting line.
SAME_ROOT = roots.SAME_ROOT
ON_LINE = roots.ON_LINE


@jit.kernel
def polynomial_roots(c):
    """All roots of the real polynomial ``c`` (highest degree first, ``c[0] != 0``) by Aberth's iteration.

    Returns ``(roots, converged)``.
    """
    n = c.shape[0] - 1
    z = np.empty(n, dtype=np.complex128)
    radius = 0.0
    for k in range(1, n + 1):
        radius = max(radius, abs(c[k] / c[0]) ** (1.0 / k))
    radius = max(radius, 1e-300)
    for k in range(n):
        z[k] = radius * complex(math.cos(2 * math.pi * k / n + 0.4), math.sin(2 * math.pi * k / n + 0.4))
    done = False
    for _ in range(ITERATIONS):
        largest = 0.0
        for k in range(n):
            v, d = horner_complex(c, z[k])
            if v == 0:
                continue
            ratio = v / d if d != 0 else v
            rep = 0j
            for j in range(n):
                if j != k and z[k] != z[j]:
                    rep += 1.0 / (z[k] - z[j])
            denominator = 1.0 - ratio * rep
            step = ratio / denominator if denominator != 0 else ratio
            z[k] -= step
            largest = max(largest, abs(step) / max(1.0, abs(z[k])))
        if largest <= ABERTH_TOL:
            done = True
            break
    return z, done


@jit.kernel
def newton(P, Q, g, tau, s, iterations):
    """A root of ``P(s) + g e^{-s tau} Q(s)`` by Newton's method from ``s``; ``(root, converged)``."""
    for _ in range(iterations):
        pv, dp = horner_complex(P, s)
        qv, dq = horner_complex(Q, s)
        e = g * np.exp(-s * tau)
        d = dp + e * (dq - tau * qv)
        if d == 0:
            return s, False
        step = (pv + e * qv) / d
        s = s - step
        if not (math.isfinite(s.real) and math.isfinite(s.imag)):
            return s, False
        if abs(step) <= STEP_TOL * max(1.0, abs(s)):
            return s, True
    return s, False


@jit.kernel
def deflated_newton(P, Q, g, tau, s, known, iterations):
    """A root other than ``known`` by Newton's method on ``(P + g e^{-s tau} Q) / (s - known)``; ``(root, ok)``."""
    for _ in range(iterations):
        pv, dp = horner_complex(P, s)
        qv, dq = horner_complex(Q, s)
        e = g * np.exp(-s * tau)
        if s == known:
            return s, False
        f = pv + e * qv
        d = dp + e * (dq - tau * qv) - f / (s - known)
        if d == 0:
            return s, False
        step = f / d
        s = s - step
        if not (math.isfinite(s.real) and math.isfinite(s.imag)):
            return s, False
        if abs(step) <= STEP_TOL * max(1.0, abs(s)):
            return s, True
    return s, False


@jit.inner
def _slope(P, Q, g, tau, s):
    """``ds/dtau`` along the root branch through ``s`` (implicit derivative of ``P + g e^{-s tau} Q = 0``)."""
    pv, dp = horner_complex(P, s)
    qv, dq = horner_complex(Q, s)
    e = g * np.exp(-s * tau)
    d = dp + e * (dq - tau * qv)
    return s * e * qv / d if d != 0 else complex(math.nan, math.nan)


@jit.kernel
def follow(P, Q, g, t0, t1, s):
    """Carry the root ``s`` at delay ``t0`` along its branch to ``t1`` (either way): Euler predictor, Newton
    corrector, the step halved whenever the corrector lands far from the prediction.  ``(root, ok)``.
    """
    span = t1 - t0
    if span == 0.0:
        return newton(P, Q, g, t1, s, np.int64(NEWTON_ITERATIONS))
    t = t0
    h = span / STEPS
    done = 0.0
    while done < 1.0:
        if abs(h) < abs(span) * 1e-4:
            return s, False
        if abs(h) > abs(span) * (1.0 - done):
            h = span * (1.0 - done)
        v = _slope(P, Q, g, t, s)
        guess = s + h * v
        new, ok = newton(P, Q, g, t + h, guess, np.int64(CORRECTOR_ITERATIONS))
        if ok and abs(new - guess) <= ACCEPT * abs(h * v) + 1e-9 * max(1.0, abs(new)):
            s = new
            done = min(1.0, done + h / span)
            t = t0 + done * span
            h *= 2.0
        else:
            h *= 0.5
    return s, True


@jit.inner
def _weights(found, k):
    """``(re, im, multiplicity)`` of the first ``k`` roots found (upper half plane; 2 for a pair)."""
    out = np.empty((k, 3))
    for i in range(k):
        out[i, 0] = found[i].real
        out[i, 1] = found[i].imag
        out[i, 2] = 2.0 if found[i].imag > 0.0 else 1.0
    return out


@jit.kernel
def _agrees(w, line, exact):
    """Whether the roots ``w`` with ``Re s >= line`` can number ``exact`` (a root on the line counts either way)."""
    surely = 0
    possibly = 0
    for i in range(w.shape[0]):
        edge = ON_LINE * max(1.0, math.hypot(w[i, 0], w[i, 1]))
        if w[i, 0] >= line + edge:
            surely += int(w[i, 2])
        if w[i, 0] >= line - edge:
            possibly += int(w[i, 2])
    return surely <= exact <= possibly


@jit.inlined
def count_right_of(P, Q, g, tau, line):
    """Exact number of roots of ``P + g e^{-s tau} Q`` with ``Re s >= line`` (D-subdivision).

    With ``s = line + z`` the equation is ``P(z + line) + g e^{-line tau} e^{-z tau} Q(z + line)``, of the
    same kind with the gain ``g e^{-line tau}``: its count of roots with ``Re z >= 0`` (``count_at``).
    """
    return count_at(shift(P, line), shift(Q, line), g * math.exp(-line * tau), tau)


@jit.inner
def _add(found, k, s):
    """Append ``s`` (folded into the upper half plane) to ``found[:k]`` unless already there; the new ``k``."""
    if abs(s.imag) <= 1e-10 * max(1.0, abs(s)):
        s = complex(s.real, 0.0)
    if s.imag < 0.0:
        s = s.conjugate()
    for j in range(k):
        if abs(s - found[j]) <= SAME_ROOT * max(1.0, abs(s)):
            return k
    found[k] = s
    return k + 1


@jit.inlined
def _from_limit(P, Q, g, tau, found, k):
    """Roots at ``tau`` reached from the roots of ``P + g Q``: by Newton from the first-order prediction,
    else along the branch."""
    z0, done = polynomial_roots(linear_combination(P, Q, g))
    if not done:
        return k
    for i in range(z0.shape[0]):
        start = z0[i]
        if start.imag < -1e-9 * max(1.0, abs(start)):
            continue
        s, ok = newton(P, Q, g, tau, start + tau * _slope(P, Q, g, 0.0, start), np.int64(NEWTON_ITERATIONS))
        before = k
        if ok:
            k = _add(found, k, s)
        if k == before:
            s, ok = follow(P, Q, g, 0.0, tau, start)
            if ok:  # a branch that cannot be followed is left out: if it mattered, a count disagrees
                k = _add(found, k, s)
        if start.imag > 0.0 and (k == before or found[k - 1].imag == 0.0 or abs(s - start) > start.imag):
            # the pair may have met on the real axis (it went further than its distance to it)
            k = _real_pair(P, Q, g, tau, start.real, found, k)
    return k


@jit.inlined
def _real_pair(P, Q, g, tau, x, found, k):
    """The two real roots that a pair meeting on the real axis near ``x`` split into: Newton from ``x``,
    then Newton deflated by the first from ``x`` again."""
    first, ok = newton(P, Q, g, tau, complex(x, 0.0), np.int64(NEWTON_ITERATIONS))
    if not ok:
        return k
    k = _add(found, k, first)
    s, ok = deflated_newton(P, Q, g, tau, complex(x, 0.0), first, np.int64(NEWTON_ITERATIONS))
    return _add(found, k, s) if ok else k


@jit.inlined
def _from_crossings(P, Q, g, tau, found, k):
    """Roots at ``tau`` reached from the axis: each crossing ``i w`` at its delays ``(theta + 2 pi j) / w``
    up to the first one past ``tau`` (roots that came in from the left as the delay grew), followed to ``tau``.
    """
    pp, qq = crossing_polynomials(P, Q)
    omega, theta, change, m = crossing_table(P, Q, pp, qq, g)
    for i in range(m):
        j = 0
        while True:
            t = (theta[i] + TWO_PI * j) / omega[i]
            if k >= found.shape[0] or j > 50:
                return k
            s, ok = follow(P, Q, g, t, tau, complex(0.0, omega[i]))
            if ok:
                k = _add(found, k, s)
            if t > tau:
                break
            j += 1
    return k


@jit.inlined
def _checked(P, Q, g, tau, exact, found, k):
    """``(ok, abscissa, frequency)`` from the roots ``found[:k]``, if the exact counts vouch for them."""
    if k == 0:
        return False, math.nan, math.nan
    w = _weights(found, k)
    if not _agrees(w, 0.0, exact):
        return False, math.nan, math.nan
    best = 0
    for i in range(1, k):
        if w[i, 0] > w[best, 0] or (w[i, 0] == w[best, 0] and w[i, 1] > w[best, 1]):
            best = i
    top = w[best, 0]
    if exact == 0:
        # a line halfway to the next root found (or 1/s further): nothing unseen may lie right of it
        below = -math.inf
        for i in range(k):
            if w[i, 0] < top - SAME_ROOT * max(1.0, abs(top)):
                below = max(below, w[i, 0])
        line = 0.5 * (top + below) if math.isfinite(below) else top - 1.0
        if not (line < 0.0 and -line * tau < 700.0 and _agrees(w, line, count_right_of(P, Q, g, tau, line))):
            return False, math.nan, math.nan
    return True, top, abs(w[best, 1])


@jit.inlined
def verified_abscissa(P, Q, g, tau, exact):
    """``(ok, abscissa, frequency)`` of one sample whose exact count with ``Re s >= 0`` is ``exact``.

    ``ok`` is False when no set of roots found passes the checks (the caller then
    uses the collocation); ``frequency`` is the rightmost root's ``|Im s|`` (rad/s).
    """
    found = np.empty(4 * P.shape[0] + 64, dtype=np.complex128)
    k = _from_limit(P, Q, g, tau, found, np.int64(0))
    ok, top, freq = _checked(P, Q, g, tau, exact, found, k)
    if ok or tau == 0.0 or g == 0.0:
        return ok, top, freq
    k = _from_crossings(P, Q, g, tau, found, k)
    return _checked(P, Q, g, tau, exact, found, k)
