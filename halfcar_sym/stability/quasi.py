"""The determinant of a ``DelaySystem`` as a quasi-polynomial: evaluation, Newton, bounds on its zeros.

``f(s) = sum_t c_t(s) e^{-s h_t}``, ``c_t`` a polynomial (coefficients highest degree
first), ``h_t = p_t . tau >= 0`` (s).  ``prepare`` merges equal delays, drops zero ones
and sums terms with the same powers, so the term with ``h = 0`` (the undelayed
polynomial ``P0``) is unique.  The numba kernels take the plain arrays
``(coeffs, exps)``:

* ``qp_eval``: ``f(s)`` and ``f'(s) = sum_t (c_t'(s) - h_t c_t(s)) e^{-s h_t}``;
* ``newton_refine``: Newton's method from many starts;
* ``half_winding``: the change of ``arg f`` along a polyline, with steps that
  provably miss no turn (see ``halfcar_sym.stability.argument``).

``radius`` is the Cauchy-type bound: every zero with ``Re s >= sigma`` has
``|s| <= R(sigma)``, because there ``|e^{-s h}| <= e^{-sigma h}`` and so
``|f(s)| >= lead |s|^d - sum_{i<d} a_i |s|^i`` with
``a_i = |p_i| + sum_{h_t > 0} |c_{t,i}| e^{-sigma h_t}`` and ``lead`` a lower bound of
the leading coefficient's modulus there (``|p_d| - sum_{h_t>0} |c_{t,d}| e^{-sigma h_t}``
by default; a neutral system may pass a sharper one).

Units: ``s`` in 1/s, ``h`` in s.
"""

from __future__ import annotations

import cmath
import math
from typing import NamedTuple

import numpy as np

from halfcar_sym.core import jit
from halfcar_sym.core.errors import InputError, ModelError

#: Zero-on-contour and convergence statuses of ``half_winding``.
WIND_OK, WIND_ON_CONTOUR, WIND_TOO_MANY = 0, 1, 2


class QuasiPolynomial(NamedTuple):
    """``sum_t coeffs[t](s) e^{-s exps[t]}``; term 0 is the undelayed one (``exps[0] == 0``)."""

    coeffs: np.ndarray  # (T, d + 1) float64, highest degree first, column 0 not all zero
    exps: np.ndarray  # (T,) float64, s, ascending
    powers: np.ndarray  # (T, K) int64, power of e^{-s delays[k]}
    delays: np.ndarray  # (K,) float64, s, distinct and > 0

    @property
    def degree(self) -> int:
        return self.coeffs.shape[1] - 1

    @property
    def delayed_lead(self) -> np.ndarray:
        """Leading coefficients of the delayed terms (all zero for a retarded equation)."""
        return self.coeffs[1:, 0]


def distinct_delays(delays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distinct positive delays ascending, index of each input delay among them or -1 for a zero delay)."""
    d = np.asarray(delays, dtype=np.float64)
    if d.size and (not np.all(np.isfinite(d)) or np.any(d < 0)):
        raise InputError(f"delays must be finite and >= 0, got {d.tolist()}")
    positive = np.unique(d[d > 0.0])
    where = np.full(d.shape[0], -1, dtype=np.int64)
    for k, v in enumerate(d):
        if v > 0.0:
            where[k] = int(np.searchsorted(positive, v))
    return positive, where


def prepare(system) -> QuasiPolynomial:
    """The determinant's terms of ``system`` (a ``DelaySystem``) merged and trimmed (module docstring)."""
    coeffs = np.asarray(system.term_coeffs, dtype=np.float64)
    if coeffs.size == 0 or not np.all(np.isfinite(coeffs)):
        raise ModelError("delay system: the determinant's terms are empty or not finite")
    delays, where = distinct_delays(system.delays)
    powers = np.zeros((coeffs.shape[0], delays.shape[0]), dtype=np.int64)
    for k, j in enumerate(where):
        if j >= 0:
            powers[:, j] += system.term_powers[:, k]
    keys, inverse = np.unique(powers, axis=0, return_inverse=True)
    merged = np.zeros((keys.shape[0], coeffs.shape[1]))
    np.add.at(merged, inverse.ravel(), coeffs)
    used = np.any(merged != 0.0, axis=0)
    if not np.any(used):
        raise ModelError("delay system: the determinant is identically zero")
    merged = merged[:, int(np.argmax(used)):]
    exps = keys.astype(np.float64) @ delays
    order = np.argsort(exps, kind="stable")
    merged, exps, keys = merged[order], exps[order], keys[order]
    if exps[0] != 0.0:  # no undelayed term: add a zero one, so term 0 is always P0
        merged = np.vstack([np.zeros((1, merged.shape[1])), merged])
        exps = np.concatenate(([0.0], exps))
        keys = np.vstack([np.zeros((1, keys.shape[1]), dtype=np.int64), keys])
    keep = np.any(merged != 0.0, axis=1)
    keep[0] = True
    return QuasiPolynomial(np.ascontiguousarray(merged[keep]), np.ascontiguousarray(exps[keep]),
                           keys[keep], delays)


@jit.kernel
def qp_eval(coeffs, exps, s):
    """``f(s)`` and ``f'(s)`` of the quasi-polynomial ``(coeffs, exps)`` at complex ``s``."""
    f = 0j
    df = 0j
    for t in range(coeffs.shape[0]):
        p = 0j
        dp = 0j
        for i in range(coeffs.shape[1]):
            dp = dp * s + p
            p = p * s + coeffs[t, i]
        e = np.exp(-s * exps[t])
        f += p * e
        df += (dp - exps[t] * p) * e
    return f, df


@jit.kernel
def newton_refine(coeffs, exps, starts, iterations, step_tol):
    """Newton's method on ``f`` from each start; (ends, converged: relative step below ``step_tol``)."""
    n = starts.shape[0]
    out = starts.copy()
    ok = np.zeros(n, dtype=np.bool_)
    for j in range(n):
        s = starts[j]
        for _ in range(iterations):
            f, df = qp_eval(coeffs, exps, s)
            if df == 0:
                break
            step = f / df
            s = s - step
            if not (math.isfinite(s.real) and math.isfinite(s.imag)):
                break
            if abs(step) <= step_tol * max(1.0, abs(s)):
                ok[j] = True
                break
        out[j] = s
    return out, ok


@jit.kernel
def half_winding(coeffs, exps, vertices, max_evaluations, min_step):
    """Change of ``arg f`` along the polyline ``vertices``; (radians, evaluations, status).

    Each piece ``[a, b]`` (midpoint ``m``, half-length ``r``) is accepted when
    ``|f'(m)| r + M2 r^2 / 2 < |f(m)|`` with ``M2`` a majorant of ``|f''|`` on the disc
    ``|z - m| <= r`` (Taylor: ``f`` stays in a disc about ``f(m)`` not holding 0, so the
    argument moves by less than ``pi/2`` each side of ``m``), ``|f(m)|`` is above the
    rounding of its evaluation and the phase step is at most ``pi/4``; otherwise it is
    halved.  A piece shorter than ``min_step`` (relative) that still fails means a zero on
    or next to the contour (status ``WIND_ON_CONTOUR``); more than ``max_evaluations``
    evaluations stop with ``WIND_TOO_MANY``.
    """
    absc = np.abs(coeffs)
    w = coeffs.shape[1]
    total = 0.0
    evaluations = 0
    stack_t = np.empty((200, 2))
    stack_f = np.empty((200, 2), dtype=np.complex128)
    for edge in range(vertices.shape[0] - 1):
        a = vertices[edge]
        b = vertices[edge + 1]
        fa, _ = qp_eval(coeffs, exps, a)
        fb, _ = qp_eval(coeffs, exps, b)
        evaluations += 2
        top = 0
        stack_t[0, 0], stack_t[0, 1] = 0.0, 1.0
        stack_f[0, 0], stack_f[0, 1] = fa, fb
        while top >= 0:
            t0, t1 = stack_t[top, 0], stack_t[top, 1]
            f0, f1 = stack_f[top, 0], stack_f[top, 1]
            top -= 1
            m = a + (b - a) * (0.5 * (t0 + t1))
            r = 0.5 * abs(b - a) * (t1 - t0)
            fm, dfm = qp_eval(coeffs, exps, m)
            evaluations += 1
            rad = abs(m) + r
            low = m.real - r
            m0 = 0.0
            m2 = 0.0
            for t in range(coeffs.shape[0]):
                p0 = 0.0
                p1 = 0.0
                p2 = 0.0
                for i in range(w):
                    p2 = p2 * rad + 2.0 * p1
                    p1 = p1 * rad + p0
                    p0 = p0 * rad + absc[t, i]
                h = exps[t]
                e = math.exp(-low * h)
                m0 += p0 * math.exp(-m.real * h)
                m2 += (p2 + 2.0 * h * p1 + h * h * p0) * e
            afm = abs(fm)
            step = 0.0
            good = afm > 1e-12 * m0 and abs(dfm) * r + 0.5 * m2 * r * r < afm
            if good:
                step = cmath.phase(f1 / fm) + cmath.phase(fm / f0)
                good = abs(step) <= 0.25 * np.pi
            if good:
                total += step
                continue
            if r <= min_step * max(1.0, abs(m)):
                return total, evaluations, WIND_ON_CONTOUR
            if evaluations > max_evaluations or top + 2 >= stack_t.shape[0]:
                return total, evaluations, WIND_TOO_MANY
            tm = 0.5 * (t0 + t1)
            top += 1
            stack_t[top, 0], stack_t[top, 1] = tm, t1
            stack_f[top, 0], stack_f[top, 1] = fm, f1
            top += 1
            stack_t[top, 0], stack_t[top, 1] = t0, tm
            stack_f[top, 0], stack_f[top, 1] = f0, fm
    return total, evaluations, WIND_OK


def bound_terms(qp: QuasiPolynomial, sigma: float) -> tuple[float, np.ndarray]:
    """(``|p_d| - sum_{h>0} |c_{t,d}| e^{-sigma h}``, ``a_i`` highest degree first, ``i < d``) at the line ``sigma``."""
    with np.errstate(over="ignore"):
        weight = np.exp(-sigma * qp.exps[1:])
    a = np.abs(qp.coeffs[0]) + weight @ np.abs(qp.coeffs[1:]) if qp.coeffs.shape[0] > 1 else np.abs(qp.coeffs[0])
    lead = abs(qp.coeffs[0, 0]) - (weight @ np.abs(qp.coeffs[1:, 0]) if qp.coeffs.shape[0] > 1 else 0.0)
    return float(lead), a[1:]


def positive_root(lead: float, a: np.ndarray) -> float:
    """Positive root of ``lead x^d - sum_{i<d} a_i x^i`` (``a`` highest degree first; 0 if all ``a_i`` vanish).

    Newton's method on ``h(x) = lead - sum a_i x^(i-d)`` (increasing and concave) from the left.
    """
    if not (lead > 0.0) or not np.all(np.isfinite(a)):
        return math.inf
    d = a.shape[0]
    gaps = np.arange(1, d + 1, dtype=np.float64)  # d - i for a[0] (i = d-1) ... a[-1] (i = 0)
    nz = a > 0.0
    if not np.any(nz):
        return 0.0
    x = float(np.max((a[nz] / lead) ** (1.0 / gaps[nz])))
    for _ in range(200):
        terms = a * x ** (-gaps)
        h = lead - float(terms.sum())
        dh = float((gaps * terms).sum()) / x
        step = -h / dh
        x += step
        if step <= 1e-13 * x:
            break
    return x


def radius(qp: QuasiPolynomial, sigma: float, lead: float | None = None) -> float:
    """Bound on ``|s|`` for every zero with ``Re s >= sigma`` (``inf``: none to be had; module docstring)."""
    trivial, a = bound_terms(qp, sigma)
    return positive_root(trivial if lead is None else max(lead, trivial), a)
