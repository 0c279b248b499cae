"""Rightmost characteristic roots of ``y' = A0 y + A1 y(t - tau)`` by pseudospectral collocation.

Method (Breda, Maset, Vermiglio; the one behind TRACE-DDE and DDE-BIFTOOL):
the infinitesimal generator of the delay equation is collocated on the
Chebyshev extremal points of ``[-tau, 0]`` and the eigenvalues of the
resulting matrix approximate the rightmost roots.  Because ``A1`` has low
rank ``r`` (rank 1 here: only ``x_e`` is delayed), the delay acts only through
``w = C y`` with ``A1 = B C``; the history of ``w`` (r components) is all the
generator needs, so the matrix has size ``n + r N`` instead of ``n (N + 1)``.
Its spectrum converges to the same roots.  Every candidate is then refined by
Newton's method on the generated determinant ``char_det_ds``, and ``N`` is
raised until the refined rightmost roots agree between two sizes to ``tol``.

Units: roots in 1/s, ``g`` in the model's gain unit, ``tau`` in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from halfcar_sym.errors import ConvergenceError, InputError

#: Chebyshev sizes tried in turn (the first two that agree are accepted).
SIZES = (12, 18, 26, 36, 50, 70, 96, 132, 180, 250, 340)
#: Newton: iterations and the relative step that counts as converged.
NEWTON_ITERATIONS = 40
NEWTON_STEP = 1e-13
#: Two refined roots closer than this (relative) are the same root.
SAME_ROOT = 1e-7


@dataclass(frozen=True)
class RootsResult:
    """Rightmost characteristic roots (1/s), rightmost first; the Chebyshev size that gave them."""

    roots: np.ndarray
    spectral_abscissa: float
    stable: bool
    discretisation: int

    @property
    def rightmost(self) -> complex:
        """The rightmost root (the one with positive imaginary part if a pair)."""
        return complex(self.roots[0])


def chebyshev_differentiation(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev extremal points ``x_j = cos(pi j / n)`` (j = 0..n) and the differentiation matrix on them."""
    j = np.arange(n + 1)
    x = np.cos(np.pi * j / n)
    c = np.where((j == 0) | (j == n), 2.0, 1.0) * (-1.0) ** j
    dx = x[:, None] - x[None, :] + np.eye(n + 1)
    d = np.outer(c, 1.0 / c) / dx
    d -= np.diag(d.sum(axis=1))
    return x, d


def low_rank_factors(a1: np.ndarray, rtol: float = 1e-13) -> tuple[np.ndarray, np.ndarray]:
    """``B`` (n x r), ``C`` (r x n) with ``A1 = B C``, r the numerical rank of ``A1`` (may be 0)."""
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
    eye = np.eye(r)
    # rows of w'(theta_j), j = 1..N: D[j, 0] C y(0) + sum_l D[j, l] w_l
    m[n:, :n] = np.kron(d[1:, :1], c)
    m[n:, n:] = np.kron(d[1:, 1:], eye)
    return m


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


def _refine(kernels, candidates: np.ndarray, g: float, tau: float, p: np.ndarray, real_tol: float) -> list[complex]:
    """Newton-refine candidates (Im >= 0 half), drop failures and duplicates."""
    found: list[complex] = []
    for z0 in candidates:
        z, ok = newton(kernels, complex(z0), g, tau, p)
        if not ok:
            continue
        if abs(z.imag) <= real_tol * max(1.0, abs(z)):
            z = complex(z.real, 0.0)
        if z.imag < 0:
            z = z.conjugate()
        if all(abs(z - f) > SAME_ROOT * max(1.0, abs(z)) for f in found):
            found.append(z)
    return found


def _finite_spectrum(kernels, a: np.ndarray, g: float, tau: float, p: np.ndarray, count: int) -> np.ndarray:
    """All roots of a delay-free system (eigenvalues of ``a``), polished by Newton, rightmost first."""
    eig = np.linalg.eigvals(a)
    upper = []
    for z0 in eig[eig.imag >= -1e-12 * np.maximum(1.0, np.abs(eig))]:
        z, ok = newton(kernels, complex(z0), g, tau, p)
        z = z if ok and abs(z - z0) <= 1e-6 * max(1.0, abs(z0)) else complex(z0)
        upper.append(complex(z.real, 0.0) if abs(z.imag) <= 1e-12 * max(1.0, abs(z)) else z)
    roots = _sorted_with_conjugates(upper)
    if roots.size != eig.size:  # pairing failed (defective eigenvalues): keep LAPACK's values
        roots = eig[np.lexsort((-eig.imag, -eig.real))]
    return roots[:count]


def rightmost_roots(model, p: np.ndarray, g: float, tau: float, count: int = 8, tol: float = 1e-8) -> RootsResult:
    """The ``count`` rightmost characteristic roots at gain ``g`` and delay ``tau`` (s).

    ``tau == 0`` (or ``g == 0``) gives the eigenvalues of ``A0 + A1`` (``A0``),
    at most ``n`` roots.  Otherwise Chebyshev sizes from ``SIZES`` are tried
    until the Newton-refined rightmost ``count`` roots of two consecutive sizes
    agree to ``tol`` (relative to ``max(1, |s|)``); ``ConvergenceError`` if none do.
    """
    if count < 1:
        raise InputError("count must be >= 1")
    if not (math.isfinite(g) and math.isfinite(tau)) or tau < 0:
        raise InputError(f"need finite g and tau >= 0, got g={g!r}, tau={tau!r}")
    k = model.kernels
    a0, a1, _ = k.first_order(float(g), p)
    b, c = low_rank_factors(a1)
    if tau == 0.0 or c.shape[0] == 0:
        roots = _finite_spectrum(k, a0 + a1 if tau == 0.0 else a0, float(g), float(tau), p, count)
        return _result(roots, 0)
    previous: np.ndarray | None = None
    n_want = count // 2 + 2  # upper-half-plane roots needed, with spares
    for n_cheb in SIZES:
        eig = np.linalg.eigvals(generator_matrix(a0, b, c, tau, n_cheb))
        upper = eig[eig.imag >= -1e-9 * np.maximum(1.0, np.abs(eig))]
        order = np.argsort(-upper.real)
        candidates = upper[order[: 2 * n_want + 4]]
        roots = _sorted_with_conjugates(_refine(k, candidates, float(g), float(tau), p, 1e-10))[:count]
        if previous is not None and roots.size == count and previous.size == count:
            scale = np.maximum(1.0, np.abs(roots))
            if np.all(np.abs(roots - previous) <= tol * scale):
                return _result(roots, n_cheb)
        previous = roots
    raise ConvergenceError(f"rightmost roots did not converge up to Chebyshev size {SIZES[-1]} (g={g}, tau={tau})")


def _result(roots: np.ndarray, n_cheb: int) -> RootsResult:
    abscissa = float(roots[0].real)
    return RootsResult(roots=roots, spectral_abscissa=abscissa, stable=abscissa < 0.0, discretisation=n_cheb)


def spectral_abscissa(model, p: np.ndarray, g: float, tau: float) -> float:
    """Largest real part of the characteristic roots (1/s) at gain ``g`` and delay ``tau``."""
    return rightmost_roots(model, p, g, tau, count=2).spectral_abscissa
