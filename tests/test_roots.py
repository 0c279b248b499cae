"""Characteristic roots: pseudospectral collocation + Newton, against closed forms and eigenvalues."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import lambertw

from halfcar_sym.analysis.roots import (
    chebyshev_differentiation,
    generator_matrix,
    low_rank_factors,
    rightmost_roots,
    spectral_abscissa,
)


def _match(found: np.ndarray, expected: np.ndarray, tol: float) -> None:
    """Every found root is within ``tol`` (relative) of a distinct expected root."""
    expected = list(expected)
    for z in found:
        dist = [abs(z - e) / max(1.0, abs(e)) for e in expected]
        i = int(np.argmin(dist))
        assert dist[i] < tol, (z, expected[i])
        expected.pop(i)


@pytest.mark.parametrize("g_scale", [-0.5, 0.0, 0.3, 1.0])
def test_roots_at_zero_delay_are_eigenvalues(any_model, g_scale):
    p = any_model.parameters()
    P, Q = any_model.kernels.char_coeffs(p)
    g = g_scale * P[-1] / Q[-1]
    a0, a1, _ = any_model.kernels.first_order(g, p)
    eig = np.linalg.eigvals(a0 + a1)
    result = rightmost_roots(any_model, p, g, 0.0, count=eig.size)
    assert result.roots.size == eig.size
    _match(result.roots, eig, 1e-9)
    assert result.spectral_abscissa == pytest.approx(eig.real.max(), rel=1e-9, abs=1e-12)
    # and those are the roots of P + g Q (a second route to the same numbers)
    _match(result.roots, np.roots(np.polyadd(P, g * Q)), 1e-7)


def test_chebyshev_matrix_differentiates_polynomials_exactly():
    x, d = chebyshev_differentiation(9)
    for deg in range(10):
        assert np.allclose(d @ x**deg, deg * x ** max(deg - 1, 0) if deg else 0.0, atol=1e-11)


@pytest.mark.parametrize(("a", "b", "tau"), [(-1.0, -2.0, 1.0), (0.5, -1.5, 0.8), (-0.2, 0.7, 2.0)])
def test_collocation_eigenvalues_converge_to_lambert_w(a, b, tau):
    """Scalar y' = a y + b y(t - tau): roots a + W_k(b tau e^{-a tau}) / tau (no Newton here)."""
    lam = np.array([a + lambertw(b * tau * np.exp(-a * tau), k) / tau for k in range(-3, 4)])
    lam = lam[np.argsort(-lam.real)][:3]
    b1, c1 = low_rank_factors(np.array([[b]]))
    eig = np.linalg.eigvals(generator_matrix(np.array([[a]]), b1, c1, tau, 40))
    for z in lam:
        assert np.min(np.abs(eig - z)) < 1e-9 * max(1.0, abs(z))


@pytest.mark.parametrize(("g", "tau"), [(0.8, 1.3), (-0.6, 0.7), (2.5, 0.4), (0.3, 3.0)])
def test_critically_damped_oscillator_matches_lambert_w(oscillator, g, tau):
    """zeta = 1: (s + wn)^2 = -g e^{-s tau}, so s = -wn + (2 / tau) W_k(+-i (tau / 2) sqrt(g) e^{wn tau / 2})."""
    wn = 1.7
    p = oscillator.parameters(zeta=1.0, wn=wn)
    arg = 0.5 * tau * np.sqrt(complex(g)) * np.exp(0.5 * wn * tau)
    exact = np.array(
        [-wn + 2.0 / tau * lambertw(sign * 1j * arg, k) for sign in (1, -1) for k in range(-6, 7)]
    )
    exact = exact[np.lexsort((-exact.imag, -exact.real))]
    result = rightmost_roots(oscillator, p, g, tau, count=8)
    _match(result.roots, exact[:12], 1e-9)
    assert result.spectral_abscissa == pytest.approx(exact[0].real, abs=1e-9)


def _oscillator_roots_by_newton(zeta, wn, g, tau, left, top):
    """Roots of s^2 + 2 zeta wn s + wn^2 + g e^{-s tau} by Newton from a grid of starts (closed form)."""
    found: list[complex] = []
    for re in np.linspace(left, 3.0, 37):
        for im in np.linspace(0.0, top, 81):
            s = complex(re, im)
            for _ in range(60):
                if abs(s) > 1e3 or s.real < left - 20.0:
                    break
                e = g * np.exp(-s * tau)
                step = (s * s + 2 * zeta * wn * s + wn * wn + e) / (2 * s + 2 * zeta * wn - tau * e)
                s -= step
                if abs(step) < 1e-14 * max(1.0, abs(s)):
                    break
            if abs(s) > 1e3 or s.real < left - 20.0:
                continue
            residual = abs(s * s + 2 * zeta * wn * s + wn * wn + g * np.exp(-s * tau))
            new = all(abs(s - f) > 1e-8 for f in found)
            if residual < 1e-9 * max(1.0, abs(s) ** 2) and new and s.imag >= -1e-12:
                found.append(s)
    full = found + [z.conjugate() for z in found if abs(z.imag) > 1e-9]
    return np.array(sorted(full, key=lambda z: (-z.real, -z.imag)))


@pytest.mark.parametrize(("g", "tau", "left"), [(0.5, 2.0, -3.0), (-0.4, 1.0, -8.0), (1.5, 0.6, -8.0)])
def test_oscillator_roots_match_newton_on_closed_form(oscillator, g, tau, left):
    """Every root right of Re s = left found both ways, to 1e-9.

    Roots far up the delay chain have Re s ~ -ln(|s|^2 / |g|) / tau, below ``left`` above Im s = 60.
    """
    p = oscillator.parameters()
    reference = _oscillator_roots_by_newton(0.05, 1.0, g, tau, left=left - 6.0, top=60.0)
    reference = reference[reference.real > left]
    result = rightmost_roots(oscillator, p, g, tau, count=reference.size + 2)
    assert reference.size >= 2
    assert result.roots[reference.size].real < left
    assert np.allclose(result.roots[: reference.size], reference, rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize(("g", "tau"), [(1.2e5, 0.03), (-0.9e5, 0.08), (2.2e5, 0.11)])
def test_halfcar_roots_are_singular_points_of_the_matrix_pencil(halfcar, g, tau):
    """Each root makes M s^2 + C s + K + g e^{-s tau} Kd singular (independent of the determinant kernel)."""
    p = halfcar.parameters()
    M, C, K, Kd, _ = halfcar.kernels.matrices(p)
    result = rightmost_roots(halfcar, p, g, tau, count=8)
    for s in result.roots:
        a = M * s**2 + C * s + K + g * np.exp(-s * tau) * Kd
        sv = np.linalg.svd(a, compute_uv=False)
        assert sv[-1] < 1e-10 * sv[0]


def test_spectral_abscissa_is_the_rightmost_real_part(halfcar):
    p = halfcar.parameters()
    r = rightmost_roots(halfcar, p, 1.0e5, 0.05, count=8)
    assert spectral_abscissa(halfcar, p, 1.0e5, 0.05) == pytest.approx(r.roots[0].real, abs=1e-9)
    assert np.all(np.diff(r.roots.real) <= 1e-12)
    assert r.stable == (r.spectral_abscissa < 0)


def test_real_positive_root_below_the_static_boundary(halfcar):
    """g < -P(0)/Q(0): P(s) + g e^{-s tau} Q(s) < 0 at s = 0 and > 0 for large real s, so a real root s > 0."""
    p = halfcar.parameters()
    P, Q = halfcar.kernels.char_coeffs(p)
    g = -1.03 * P[-1] / Q[-1]
    r = rightmost_roots(halfcar, p, g, 0.02, count=2)
    assert r.roots[0].imag == 0.0 and r.roots[0].real > 0
    s = r.roots[0].real
    assert abs(np.polyval(P, s) + g * np.exp(-s * 0.02) * np.polyval(Q, s)) < 1e-9 * np.polyval(P, s)


def test_bad_arguments_raise(halfcar):
    p = halfcar.parameters()
    with pytest.raises(ValueError):
        rightmost_roots(halfcar, p, 1.0, -0.1)
    with pytest.raises(ValueError):
        rightmost_roots(halfcar, p, 1.0, 0.1, count=0)


def test_roots_command_json(halfcar):
    import json

    from tests.cli_helpers import run_cli

    proc = run_cli("roots", "--gain", "-1.55e5", "--delay", "0.02", "--count", "4", "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    r = rightmost_roots(halfcar, halfcar.parameters(), -1.55e5, 0.02, count=4)
    assert data["stable"] is False and data["spectral_abscissa"] == pytest.approx(r.spectral_abscissa, rel=1e-12)
    assert data["rightmost"] == data["roots"][0] and len(data["roots"]) == 4
    bad = run_cli("roots", "--gain", "1", "--delay", "-0.1")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
