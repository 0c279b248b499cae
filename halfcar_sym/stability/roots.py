"""Rightmost characteristic roots of ``y' = A0 y + A1 y(t - tau)`` by pseudospectral collocation.

Method (Breda, Maset, Vermiglio; the one behind TRACE-DDE and DDE-BIFTOOL):
the infinitesimal generator of the delay equation is collocated on the
Chebyshev extremal points of ``[-tau, 0]`` and the eigenvalues of the
resulting matrix approximate the rightmost roots.  Because ``A1`` has rank 1
here (only ``x_e`` is delayed), the delay acts only through ``w = C y`` with
``A1 = B C``; the history of ``w`` is all the generator needs, so the matrix
has size ``n + N`` instead of ``n (N + 1)``.  Every candidate is refined by
Newton's method on the generated determinant ``char_det_ds``.

Size and check:

* Every root with ``Re s >= sigma`` has ``|P(s)| <= |g| e^{-sigma tau} |Q(s)|``,
  so ``|s| <= R(sigma)`` (Cauchy's bound, ``modulus_bound``).  Its eigenvector
  ``e^{s theta}`` turns through ``|s| tau / 2`` radians per unit of the Chebyshev
  variable, and about one point per radian resolves it; the size is
  ``N = ceil(RESOLUTION R tau / 2) + SIZE_MIN`` (``collocation_size``).
* The number of roots found with ``Re s >= -margin`` must equal the exact
  D-subdivision count (``chart.unstable_count``); the size is raised by
  ``GROWTH`` until it does, up to ``SIZE_MAX``, else ``DisagreementError``.
* When the ``count`` rightmost reach left of ``-margin`` the count cannot
  vouch for them; the size must then also meet the rule at the last one.
* A delay too small to matter (``|s| tau <= SMALL_PHASE`` for every root right
  of a line far to the left): the ``n`` roots of the delay-free limit,
  refined at ``tau``; every other root lies left of that line
  (``small_delay_line``).  The collocation matrix would be dominated by
  ``1/tau`` and lose the finite roots to rounding there.

Units: roots in 1/s, ``g`` in the model's gain unit, ``tau`` in s, ``margin`` in 1/s.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from halfcar_sym.core import jit
from halfcar_sym.core.errors import ConvergenceError, DisagreementError, InputError, ModelError
from halfcar_sym.core.interpret import InterpretedKernels, interpreted
from halfcar_sym.core.loader import Model
from halfcar_sym.stability import chart

#: Smallest Chebyshev size, added to what the delay and the frequencies need.
SIZE_MIN = 12
#: Chebyshev points per radian of ``|s| tau / 2`` (about 1.0 is the least that works).
RESOLUTION = 1.2
#: Factor by which the size grows when the count disagrees; the largest size tried.
GROWTH = 1.5
SIZE_MAX = 1000
#: ``|s| tau`` below which ``e^{-s tau}`` is ``1 - s tau`` to 1e-6 relative: the small-delay limit.
SMALL_PHASE = 1e-3
#: Newton: iterations and the relative step that counts as converged.
NEWTON_ITERATIONS = 40
NEWTON_STEP = 1e-13
#: Two refined roots closer than this (relative) are the same root.
SAME_ROOT = 1e-7
#: A root this close (relative to ``max(1, |s|)``) to the counting line may count on either side.
ON_LINE = 1e-9
#: Eigenvalues this far (relative) left of the counting line are still refined.
SLACK = 0.02


@dataclass(frozen=True)
class RootsResult:
    """Rightmost characteristic roots (1/s), rightmost first, and how they were had.

    ``method``: ``"eigenvalues"`` (no delay), ``"collocation"`` (Chebyshev size
    ``discretisation``) or ``"small-delay limit"``.  Every root not listed has
    ``Re s <= rest_below`` (``-inf``: the list is the whole spectrum).
    ``counted`` is the exact number of roots with ``Re s >= -margin`` that the
    roots were checked against.
    """

    roots: np.ndarray
    spectral_abscissa: float
    stable: bool
    discretisation: int
    method: str
    rest_below: float
    counted: int
    margin: float

    @property
    def rightmost(self) -> complex:
        """The rightmost root (the one with positive imaginary part if a pair)."""
        return complex(self.roots[0])


@lru_cache(maxsize=64)
def _chebyshev(n: int) -> tuple[np.ndarray, np.ndarray]:
    j = np.arange(n + 1)
    x = np.cos(np.pi * j / n)
    c = np.where((j == 0) | (j == n), 2.0, 1.0) * (-1.0) ** j
    dx = x[:, None] - x[None, :] + np.eye(n + 1)
    d = np.outer(c, 1.0 / c) / dx
    d -= np.diag(d.sum(axis=1))
    x.flags.writeable = False
    d.flags.writeable = False
    return x, d


def chebyshev_differentiation(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev extremal points ``x_j = cos(pi j / n)`` (j = 0..n) and the differentiation matrix on them."""
    return _chebyshev(int(n))


def low_rank_factors(a1: np.ndarray, rtol: float = 1e-13) -> tuple[np.ndarray, np.ndarray]:
    """``B`` (n x r), ``C`` (r x n) with ``A1 = B C``, r the numerical rank of ``A1`` (may be 0).

    Rank 1 (one delayed coordinate) directly: a column and a row through the largest entry;
    otherwise from the singular value decomposition.
    """
    i, j = np.unravel_index(np.argmax(np.abs(a1)), a1.shape)
    if a1[i, j] == 0.0:
        return np.zeros((a1.shape[0], 0)), np.zeros((0, a1.shape[1]))
    b, c = a1[:, j : j + 1].copy(), a1[i : i + 1, :] / a1[i, j]
    if np.max(np.abs(a1 - b @ c)) <= rtol * abs(a1[i, j]):
        return b, c
    u, sv, vt = np.linalg.svd(a1)
    if sv.size == 0 or sv[0] == 0.0:
        return np.zeros((a1.shape[0], 0)), np.zeros((0, a1.shape[1]))
    r = int(np.sum(sv > rtol * sv[0]))
    return u[:, :r] * sv[:r], vt[:r]


def generator_matrix(a0: np.ndarray, b: np.ndarray, c: np.ndarray, tau: float, n_cheb: int) -> np.ndarray:
    """Collocated generator of ``y' = A0 y + B w(t - tau)``, ``w = C y``, on ``n_cheb + 1`` Chebyshev points.

    State: ``y(0)`` (n values) and ``w`` at ``theta_1..theta_N`` (r values each);
    ``theta_j = tau (x_j - 1) / 2``, so ``theta_N = -tau``; ``w(theta_0) = C y(0)``.
    """
    n, r = a0.shape[0], c.shape[0]
    _, d = chebyshev_differentiation(n_cheb)
    d = d * (2.0 / tau)
    size = n + r * n_cheb
    m = np.zeros((size, size))
    m[:n, :n] = a0
    m[:n, n + r * (n_cheb - 1) :] = b
    # rows of w'(theta_j), j = 1..N: D[j, 0] C y(0) + sum_l D[j, l] w_l
    if r == 1:
        m[n:, :n] = np.outer(d[1:, 0], c[0])
        m[n:, n:] = d[1:, 1:]
    else:
        m[n:, :n] = np.kron(d[1:, :1], c)
        m[n:, n:] = np.kron(d[1:, 1:], np.eye(r))
    return m


@jit.inner
def _bound_terms(P, Q, G):
    """``|p_n|`` and ``c_k = |p_k| + G |q_k|`` by degree (index 0 highest) of Cauchy's polynomial."""
    n = P.shape[0] - 1
    c = np.abs(P)
    off = P.shape[0] - Q.shape[0]
    for k in range(Q.shape[0]):
        c[off + k] += G * abs(Q[k])
    return abs(P[0]), c, n


@jit.kernel
def modulus_bound(P, Q, G):
    """``R`` with ``|P(s)| > G |Q(s)|`` for every ``|s| > R`` (Cauchy's bound; ``deg Q < deg P``).

    ``R`` is the positive root of ``|p_n| x^n - sum_{k<n} (|p_k| + G |q_k|) x^k``, found by
    Newton's method on ``h(x) = |p_n| - sum c_k x^(k-n)`` (increasing, concave) from the left.
    """
    lead, c, n = _bound_terms(P, Q, G)
    x = 0.0
    for i in range(1, n + 1):
        if c[i] > 0.0:
            x = max(x, (c[i] / lead) ** (1.0 / i))  # one term alone equals |p_n| there: h <= 0
    if x == 0.0 or not math.isfinite(x):
        return x
    for _ in range(100):
        h = lead
        dh = 0.0
        for i in range(1, n + 1):
            t = c[i] * x ** (-i)
            h -= t
            dh += i * t / x
        step = -h / dh
        x += step
        if step <= 1e-12 * x:
            break
    return x


def collocation_size(radius: float, tau: float) -> float:
    """Chebyshev size that resolves ``e^{s theta}`` on ``[-tau, 0]`` for ``|s| <= radius`` (may exceed ``SIZE_MAX``)."""
    phase = radius * tau / 2.0
    return math.ceil(RESOLUTION * phase) + SIZE_MIN if math.isfinite(phase) else math.inf


def _radius(bound: Callable, P: np.ndarray, Q: np.ndarray, g: float, tau: float, sigma: float) -> float:
    """Bound on ``|s|`` for every root with ``Re s >= sigma`` (``|e^{-s tau}| <= e^{-sigma tau}`` there);
    ``bound``: ``modulus_bound``, compiled or interpreted."""
    exponent = -sigma * tau
    if exponent > 700.0:
        return math.inf
    return float(bound(P, Q, abs(g) * math.exp(exponent)))


def small_delay_line(P: np.ndarray, Q: np.ndarray, g: float, tau: float) -> float:
    """A line ``Re s = sigma`` with ``|s| tau <= SMALL_PHASE`` for every root right of it (``nan``: none left of 0).

    Roots with ``Re s >= sigma`` have ``|s| <= R(|g| e^{-sigma tau})``; ``sigma`` is where that
    radius is ``X = SMALL_PHASE / tau``: ``G = (|p_n| X^n - sum_{k<n} |p_k| X^k) / sum_k |q_k| X^k``,
    ``sigma = -ln(G / |g|) / tau``, computed in logarithms (``X`` may overflow).
    """
    log_x = math.log(SMALL_PHASE) - math.log(tau)
    n, m = P.shape[0] - 1, Q.shape[0] - 1
    if -log_x * max(n, m, 1) > 700.0:  # X so small that the lower terms dominate: no such line
        return math.nan
    ap, aq = np.abs(P), np.abs(Q)

    def scaled(coeffs: np.ndarray, degree: int) -> float:  # sum_k |c_k| X^(k - degree), k <= degree
        return float(sum(coeffs[i] * math.exp(-i * log_x) for i in range(coeffs.shape[0]) if coeffs[i] > 0.0))

    top = ap[0] - scaled(ap[1:], n - 1) * math.exp(-log_x)
    bottom = scaled(aq, m)
    if top <= 0.0 or bottom <= 0.0:
        return math.nan
    log_ratio = math.log(top) - math.log(bottom) + (n - m) * log_x - math.log(abs(g))
    if log_ratio <= 0.0:
        return math.nan
    return max(-log_ratio / tau, -sys.float_info.max)


def newton(kernels, s: complex, g: float, tau: float, p: np.ndarray) -> tuple[complex, bool]:
    """Refine a root of ``det A(s) = P + g e^{-s tau} Q`` by Newton's method; (root, converged)."""
    for _ in range(NEWTON_ITERATIONS):
        d, dd = kernels.char_det_ds(s, g, tau, p)
        if dd == 0:
            return s, False
        step = d / dd
        s = s - step
        if not (math.isfinite(s.real) and math.isfinite(s.imag)):
            return s, False
        if abs(step) <= NEWTON_STEP * max(1.0, abs(s)):
            return s, True
    return s, False


def _sorted_with_conjugates(upper: list[complex]) -> np.ndarray:
    """Roots with Im >= 0 completed by their conjugates, rightmost first (positive Im first in a pair)."""
    out: list[complex] = []
    for z in upper:
        if z.imag > 0:
            out.extend((z, z.conjugate()))
        else:
            out.append(complex(z.real, 0.0))
    out.sort(key=lambda z: (-z.real, -z.imag))
    return np.array(out, dtype=complex)


def _eigenvalues(a: np.ndarray) -> np.ndarray:
    """``np.linalg.eigvals(a)``; ``ConvergenceError`` if LAPACK's iteration fails on a finite square matrix.

    numpy raises the same ``LinAlgError`` for a non-square or non-finite matrix,
    which is a bug upstream, not a number that cannot be had: that one passes through.
    """
    try:
        return np.linalg.eigvals(a)
    except np.linalg.LinAlgError as exc:
        if a.ndim == 2 and a.shape[0] == a.shape[1] and np.all(np.isfinite(a)):
            raise ConvergenceError(f"eigenvalues of a {a.shape[0]} x {a.shape[0]} matrix: {exc}") from None
        raise


def _finite_spectrum(kernels, a: np.ndarray, g: float, tau: float, p: np.ndarray) -> np.ndarray:
    """The eigenvalues of ``a`` polished by Newton at ``(g, tau)``, rightmost first."""
    eig = _eigenvalues(a)
    upper = []
    for z0 in eig[eig.imag >= -1e-12 * np.maximum(1.0, np.abs(eig))]:
        z, ok = newton(kernels, complex(z0), g, tau, p)
        z = z if ok and abs(z - z0) <= 1e-6 * max(1.0, abs(z0)) else complex(z0)
        upper.append(complex(z.real, 0.0) if abs(z.imag) <= 1e-12 * max(1.0, abs(z)) else z)
    roots = _sorted_with_conjugates(upper)
    if roots.size != eig.size:  # pairing failed (defective eigenvalues): keep LAPACK's values
        roots = eig[np.lexsort((-eig.imag, -eig.real))]
    return roots


def _limit_spectrum(kernels, a: np.ndarray, g: float, tau: float, p: np.ndarray) -> np.ndarray | None:
    """The eigenvalues of ``a`` (the delay-free limit) each followed by Newton to the root at ``tau``.

    ``None`` if one does not converge or two end on the same root.
    """
    eig = _eigenvalues(a)
    upper: list[complex] = []
    for z0 in eig[eig.imag >= -1e-12 * np.maximum(1.0, np.abs(eig))]:
        z, ok = newton(kernels, complex(z0), g, tau, p)
        if not ok or any(abs(z - f) <= SAME_ROOT * max(1.0, abs(z)) for f in upper):
            return None
        upper.append(complex(z.real, 0.0) if abs(z.imag) <= 1e-12 * max(1.0, abs(z)) else z)
    roots = _sorted_with_conjugates(upper)
    return roots if roots.size == eig.size else None


def _collocated(kernels, eig: np.ndarray, g: float, tau: float, p: np.ndarray, count: int, line: float):
    """Newton-refined roots from the generator's eigenvalues: the ``count`` rightmost (and a spare pair),
    and every one right of ``line`` (with ``SLACK``).  Returns the roots, rightmost first.
    """
    upper = eig[eig.imag >= -1e-9 * np.maximum(1.0, np.abs(eig))]
    upper = upper[np.argsort(-upper.real)]
    found: list[complex] = []
    listed = 0
    for z0 in upper:
        z0 = complex(z0)
        if listed >= count + 2 and z0.real < line - SLACK * max(1.0, abs(z0)):
            break
        z, ok = newton(kernels, z0, g, tau, p)
        if not ok:
            continue
        if abs(z.imag) <= 1e-10 * max(1.0, abs(z)):
            z = complex(z.real, 0.0)
        if z.imag < 0:
            z = z.conjugate()
        if all(abs(z - f) > SAME_ROOT * max(1.0, abs(z)) for f in found):
            found.append(z)
            listed += 2 if z.imag > 0 else 1
    return _sorted_with_conjugates(found)


def _count_right_of(roots: np.ndarray, line: float) -> tuple[int, int]:
    """Roots with ``Re s >= line``: (surely, possibly); one within ``ON_LINE`` of the line is only possibly."""
    edge = ON_LINE * np.maximum(1.0, np.abs(roots))
    return int(np.sum(roots.real >= line + edge)), int(np.sum(roots.real >= line - edge))


def _check_request(count: int, g: float, tau: float, margin: float) -> None:
    if count < 1:
        raise InputError("count must be >= 1")
    if not (math.isfinite(g) and math.isfinite(tau) and math.isfinite(margin)) or tau < 0 or margin < 0:
        raise InputError(f"need finite g, tau >= 0 and margin >= 0, got g={g!r}, tau={tau!r}, margin={margin!r}")


def rightmost_roots(
    model: Model, p: np.ndarray, g: float, tau: float, count: int = 8, margin: float = 0.0, size_max: int | None = None,
    *, compiled: bool = True,
) -> RootsResult:
    """The ``count`` rightmost characteristic roots at gain ``g`` and delay ``tau`` (s), checked by the exact count.

    ``tau == 0`` (or ``g == 0``) gives the eigenvalues of ``A0 + A1`` (``A0``), at most
    ``n`` roots; so does a delay too small to matter (refined at ``tau``).  Otherwise the
    collocation size comes from the delay and the root bound (module docstring) and is raised
    until the roots found with ``Re s >= -margin`` are as many as the crossing count says.
    ``DisagreementError`` if no size up to ``size_max`` (default ``SIZE_MAX``) gets there,
    ``ConvergenceError`` if the listed roots left of ``-margin`` are not resolved by then.
    ``compiled=False`` runs the kernels (count, bound, Newton) in the interpreter: a few ms more,
    nothing to compile, for a command that asks once (``core.interpret``).
    """
    _check_request(count, g, tau, margin)
    g, tau, margin = float(g), float(tau), float(margin)
    top = SIZE_MAX if size_max is None else int(size_max)
    k = model.kernels if compiled else InterpretedKernels(model.kernels)
    bound = modulus_bound if compiled else interpreted(modulus_bound)
    a0, a1, _ = k.first_order(g, p)
    b, c = low_rank_factors(a1)
    if c.shape[0] > 1:
        raise ModelError(f"model {model.name}: the delayed coupling has rank {c.shape[0]}; only rank 1 is handled")
    exact = int(chart.unstable_count(model, p, g, tau, margin, compiled=compiled))
    if tau == 0.0 or c.shape[0] == 0:
        roots = _finite_spectrum(k, a0 + a1 if tau == 0.0 else a0, g, tau, p)
        return _result(roots, count, 0, "eigenvalues", -math.inf, exact, margin)
    P, Q = k.char_coeffs(p)
    line = -margin if margin else 0.0
    if exact > a0.shape[0] * (top + 1):  # more roots than any collocation up to ``top`` has eigenvalues
        raise DisagreementError(
            f"roots with Re s >= {line:g}: the crossing count says {exact}, more than collocation up to "
            f"Chebyshev size {top} can resolve (g={g:g}, tau={tau:g})"
        )
    far = small_delay_line(P, Q, g, tau)
    if far < line:
        roots = _limit_spectrum(k, a0 + a1, g, tau, p)
        if roots is not None and far < roots[-1].real and _agrees(roots, line, exact):
            return _result(roots, count, 0, "small-delay limit", far, exact, margin)
    n_cheb = min(collocation_size(_radius(bound, P, Q, g, tau, line), tau), top)
    while True:
        try:
            eig = np.linalg.eigvals(generator_matrix(a0, b, c, tau, n_cheb))
        except np.linalg.LinAlgError as exc:
            raise ConvergenceError(f"collocation at size {n_cheb} failed ({exc}) at g={g}, tau={tau}") from None
        roots = _collocated(k, eig, g, tau, p, count, line)
        agrees = _agrees(roots, line, exact)
        last = roots[min(count, roots.size) - 1].real if roots.size else line
        needed = collocation_size(_radius(bound, P, Q, g, tau, last), tau) if last < line else 0
        if agrees and roots.size >= count and n_cheb >= needed:
            return _result(roots, count, n_cheb, "collocation", roots[count - 1].real, exact, margin)
        if n_cheb >= top:
            break
        n_cheb = min(max(math.ceil(GROWTH * n_cheb), needed), top)
    raise _unresolved(roots, agrees, line, exact, count, n_cheb, needed, g, tau)


def _unresolved(roots: np.ndarray, agrees: bool, line: float, exact: int, count: int, n_cheb: int, needed: int,
                g: float, tau: float) -> DisagreementError | ConvergenceError:
    """Why the collocation stopped at its largest size: its count disagrees, or the roots asked for need more."""
    if not agrees:
        surely, _ = _count_right_of(roots, line)
        return DisagreementError(
            f"roots with Re s >= {line:g}: the collocation finds {surely} up to Chebyshev size {n_cheb}, "
            f"the crossing count says {exact} (g={g:g}, tau={tau:g})"
        )
    return ConvergenceError(
        f"the {count} rightmost roots are not resolved at Chebyshev size {n_cheb} (they need {needed}; "
        f"g={g:g}, tau={tau:g})"
    )


def _agrees(roots: np.ndarray, line: float, exact: int) -> bool:
    surely, possibly = _count_right_of(roots, line)
    return surely <= exact <= possibly


def _result(
    roots: np.ndarray, count: int, n_cheb: int, method: str, rest_below: float, exact: int, margin: float
) -> RootsResult:
    listed = roots[:count]
    if listed.size < roots.size and method != "collocation":  # the finite roots are all known: the next one
        rest_below = float(roots[listed.size].real)
    abscissa = float(listed[0].real)
    stable = exact == 0 if margin == 0.0 else abscissa < 0.0
    return RootsResult(
        roots=listed, spectral_abscissa=abscissa, stable=stable, discretisation=n_cheb, method=method,
        rest_below=float(rest_below), counted=exact, margin=margin,
    )


def spectral_abscissa(model: Model, p: np.ndarray, g: float, tau: float) -> float:
    """Largest real part of the characteristic roots (1/s) at gain ``g`` and delay ``tau``."""
    return rightmost_roots(model, p, g, tau, count=2).spectral_abscissa
