"""Characteristic roots: pseudospectral collocation + Newton, against closed forms and eigenvalues."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import lambertw

from halfcar_sym.stability.chart import unstable_count
from halfcar_sym.stability.crossing import tau_zero_count
from halfcar_sym.stability.roots import (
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


def test_low_rank_factors_of_rank_one_and_two():
    rng = np.random.default_rng(4)
    one = np.outer(rng.normal(size=5), rng.normal(size=5))
    two = one + np.outer(rng.normal(size=5), rng.normal(size=5))
    for a, rank in ((one, 1), (two, 2), (np.zeros((5, 5)), 0)):
        b, c = low_rank_factors(a)
        assert b.shape == (5, rank) and c.shape == (rank, 5)
        assert np.allclose(b @ c, a, atol=1e-13 * max(1.0, np.abs(a).max()))


def test_two_delayed_coordinates_give_both_lambert_w_families():
    """y' = diag(a) y + diag(b) y(t - tau): two scalar equations, rank-2 coupling, roots of both."""
    a, b, tau = np.array([-1.0, 0.5]), np.array([-2.0, -1.5]), 0.8
    expected = np.array([ai + lambertw(bi * tau * np.exp(-ai * tau), k) / tau for ai, bi in zip(a, b)
                         for k in range(-2, 3)])
    b2, c2 = low_rank_factors(np.diag(b))
    assert c2.shape[0] == 2
    eig = np.linalg.eigvals(generator_matrix(np.diag(a), b2, c2, tau, 40))
    for z in expected:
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

    from tests.cli_helpers import run_inline

    proc = run_inline("roots", "--gain", "-1.55e5", "--delay", "0.02", "--count", "4", "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    r = rightmost_roots(halfcar, halfcar.parameters(), -1.55e5, 0.02, count=4)
    assert data["stable"] is False and data["spectral_abscissa"] == pytest.approx(r.spectral_abscissa, rel=1e-12)
    assert data["rightmost"] == data["roots"][0] and len(data["roots"]) == 4
    bad = run_inline("roots", "--gain", "1", "--delay", "-0.1")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1


# ------------------------------------------------------------------------------------------------
# Long delays: the collocation size from the delay and the root bound, checked by the crossing count


def _pencil_det(model, p, g, tau, s):
    """det(M s^2 + C s + K + g e^{-s tau} Kd) on an array of s (from the matrices, not the determinant kernel)."""
    M, C, K, Kd, _ = model.kernels.matrices(p)
    s = np.asarray(s)[..., None, None]
    return np.linalg.det(M * s**2 + C * s + K + g * np.exp(-s * tau) * Kd)


def _roots_in_rectangle(model, p, g, tau, re_lo, re_hi, im_hi, points=20000):
    """Roots in ``re_lo < Re s < re_hi``, ``|Im s| < im_hi`` by the argument principle (winding of the det).

    The boundary is sampled until the phase moves less than 0.5 rad between neighbours
    (midpoints added where it moves more: roots close to the boundary).
    """
    corners = [complex(re_lo, -im_hi), complex(re_hi, -im_hi), complex(re_hi, im_hi), complex(re_lo, im_hi)]
    path = np.concatenate(
        [np.linspace(a, b, points, endpoint=False) for a, b in zip(corners, corners[1:] + corners[:1])]
    )
    path = np.append(path, path[0])
    f = _pencil_det(model, p, g, tau, path)
    for _ in range(40):
        jumps = np.angle(f[1:] / f[:-1])
        wide = np.flatnonzero(np.abs(jumps) > 0.5)
        if wide.size == 0:
            return int(round(np.sum(jumps) / (2 * np.pi)))
        mid = 0.5 * (path[wide] + path[wide + 1])
        path = np.insert(path, wide + 1, mid)
        f = np.insert(f, wide + 1, _pencil_det(model, p, g, tau, mid))
    raise AssertionError("a root on the contour")


def _mp_root(model, p, g, tau, start):
    """A root of the matrix pencil's determinant by mpmath's secant method at 30 digits."""
    import mpmath

    mpmath.mp.dps = 30
    mats = [mpmath.matrix(a.tolist()) for a in model.kernels.matrices(p)[:4]]
    M, C, K, Kd = mats

    lead = mpmath.det(M)

    def det(s):  # divided by its leading term det(M) s^6, so that |det| is of order 1 near the root
        return mpmath.det(M * s**2 + C * s + K + g * mpmath.exp(-s * tau) * Kd) / (lead * s ** (2 * M.rows))

    return complex(mpmath.findroot(det, mpmath.mpc(start)))


def test_long_delay_root_in_the_right_half_plane(halfcar):
    """g = -1e5, tau = 5 s: the issue's case, once reported stable at -0.0564 1/s from sizes 12 and 18."""
    p = halfcar.parameters()
    g, tau = -1.0e5, 5.0
    r = rightmost_roots(halfcar, p, g, tau, count=40)
    assert not r.stable and r.counted == 36 and r.method == "collocation"
    expected = _mp_root(halfcar, p, g, tau, 0.0654 + 52.497j)
    assert r.rightmost == pytest.approx(expected, rel=1e-10)
    assert expected.real == pytest.approx(0.06542, abs=1e-5) and expected.imag == pytest.approx(52.497, abs=1e-3)
    # every root in the right half plane is listed: as many as the argument principle counts, none right of them
    inside = _roots_in_rectangle(halfcar, p, g, tau, 0.0, 5.0, 120.0)
    assert inside == int(np.sum(r.roots.real > 0)) == 36
    assert _roots_in_rectangle(halfcar, p, g, tau, r.spectral_abscissa + 1e-6, 5.0, 120.0) == 0
    assert r.discretisation >= abs(r.rightmost) * tau / 2  # resolves e^{s theta} of the rightmost root


@pytest.mark.parametrize(
    ("g", "tau"),
    [
        (-1.0e5, 3.4),
        (1.0e5, 4.0),
        (-2.5e5, 3.4),
        pytest.param(2.5e5, 6.5, marks=pytest.mark.slow),
        pytest.param(-1.0e5, 10.0, marks=pytest.mark.slow),
        pytest.param(3.0e4, 8.0, marks=pytest.mark.slow),
    ],
)
def test_long_delays_against_the_crossing_count_and_the_argument_principle(halfcar, g, tau):
    p = halfcar.parameters()
    r = rightmost_roots(halfcar, p, g, tau, count=2)
    exact = unstable_count(halfcar, p, g, tau)
    assert r.counted == exact and r.stable == (exact == 0)
    assert r.rightmost == pytest.approx(_mp_root(halfcar, p, g, tau, r.rightmost), rel=1e-10)
    # no root right of the abscissa, and as many right of 0 as counted (|s| <= 150 holds them all)
    assert _roots_in_rectangle(halfcar, p, g, tau, r.spectral_abscissa + 1e-6, 5.0, 150.0) == 0
    assert _roots_in_rectangle(halfcar, p, g, tau, 0.0, 5.0, 150.0) == exact


def test_refuses_when_no_size_reconciles_the_count(halfcar, monkeypatch, capsys):
    """A size bound below what tau = 5 s needs: exit 3, one line naming both numbers."""
    from halfcar_sym.cli import main
    from halfcar_sym.core.errors import DisagreementError
    from halfcar_sym.stability import roots as roots_module

    p = halfcar.parameters()
    with pytest.raises(DisagreementError, match="crossing count says 36"):
        rightmost_roots(halfcar, p, -1.0e5, 5.0, size_max=40)
    monkeypatch.setattr(roots_module, "SIZE_MAX", 40)
    assert main(["roots", "--gain", "-1e5", "--delay", "5"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("halfcar roots: error:") and "crossing count says 36" in err


def test_frf_prints_the_corrected_abscissa_or_refuses(halfcar, monkeypatch, capsys, tmp_path):
    from halfcar_sym.cli import main
    from halfcar_sym.stability import roots as roots_module

    args = ["--gain", "-1e5", "--delay", "5", "--out", str(tmp_path / "out")]
    assert main(["frf", *args, "--points", "50"]) == 0
    out = capsys.readouterr()
    assert "UNSTABLE" in out.out and "spectral abscissa 0.0654" in out.out and "disagree" not in out.err
    monkeypatch.setattr(roots_module, "SIZE_MAX", 40)
    for name, extra in (("frf", ["--points", "50"]), ("simulate", [])):
        command = [name, "--gain", "-1e5", "--delay", "5", "--out", str(tmp_path / name), *extra]
        assert main(command) == 3
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "crossing count says 36" in err


def test_feasibility_without_a_reconciled_abscissa_is_not_feasible(halfcar, monkeypatch):
    """The optimiser's use: no verdict from the roots means not verified (nan), never the unreconciled one."""
    from halfcar_sym.core.errors import DisagreementError
    from halfcar_sym.stability import roots as roots_module
    from halfcar_sym.stability.feasibility import feasibility

    p = halfcar.parameters()
    monkeypatch.setattr(roots_module, "SIZE_MAX", 40)
    v = feasibility(halfcar, p, -1.0e5, 5.0)
    assert np.isnan(v.spectral_abscissa) and not v.feasible and not v.agree and v.unstable_count == 36
    with pytest.raises(DisagreementError):
        feasibility(halfcar, p, -1.0e5, 5.0, strict=True)


# ------------------------------------------------------------------------------------------------
# Delays too small to matter: the limit tau -> 0


def _first_order_in_tau(model, p, g, tau):
    """Roots of P + g e^{-s tau} Q to first order in tau: s0 + tau s0 g Q(s0) / (P' + g Q')(s0), s0 at tau = 0."""
    P, Q = model.kernels.char_coeffs(p)
    s0 = np.roots(np.polyadd(P, g * Q))
    slope = s0 * g * np.polyval(Q, s0) / np.polyval(np.polyadd(np.polyder(P), g * np.polyder(Q)), s0)
    return s0 + tau * slope


@pytest.mark.parametrize("tau", [5e-324, 1e-300, 1e-13, 1e-11, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4])
@pytest.mark.parametrize("g", [-1.0e5, 1.6e5])
def test_tiny_delays_give_the_limit(halfcar, g, tau):
    """Once 'did not converge' (1e-13..1e-8 s) or a LinAlgError (5e-324 s); now the limit's roots, moved by tau."""
    p = halfcar.parameters()
    r = rightmost_roots(halfcar, p, g, tau, count=8)
    expected = _first_order_in_tau(halfcar, p, g, tau)
    scale = np.max(np.abs(expected))
    _match(r.roots[:6], expected, 1e-9 + 10 * (scale * tau) ** 2)
    assert r.stable == (tau_zero_count(halfcar, p, g) == 0) and r.counted == tau_zero_count(halfcar, p, g)
    if r.method == "small-delay limit":
        assert r.roots.size == 6 and r.rest_below < -1e4


def test_tiny_delay_on_the_command_line(capsys):
    from halfcar_sym.cli import main

    for delay in ("5e-324", "1e-13", "1e-8"):
        assert main(["roots", "--gain", "-1e5", "--delay", delay, "--json"]) == 0
        import json

        data = json.loads(capsys.readouterr().out)
        assert data["stable"] is True and data["method"] == "small-delay limit"
        assert data["spectral_abscissa"] == pytest.approx(-1.4069518614, abs=1e-6)
