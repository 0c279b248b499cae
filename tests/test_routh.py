"""Routh-Hurwitz with symbolic gain: closed forms, SymPy Hurwitz determinants, eigenvalue scans."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from numpy.polynomial import polynomial as npoly

from halfcar_sym.stability.routh import format_polynomial, routh_analysis, routh_from_coefficients


@pytest.mark.parametrize(("zeta", "wn"), [(0.05, 1.0), (0.3, 2.5), (1.2, 0.4)])
def test_oscillator_interval_is_closed_form(oscillator, zeta, wn):
    """s^2 + 2 zeta wn s + wn^2 + g: stable iff g > -wn^2 (zeta > 0), no upper bound."""
    result = routh_analysis(oscillator, oscillator.parameters(zeta=zeta, wn=wn))
    assert len(result.intervals) == 1
    lo, hi = result.intervals[0]
    assert lo == pytest.approx(-(wn**2), rel=1e-12) and hi is None
    assert result.ends[0][0].conditions == ("a2",) and result.ends[0][0].frequency is None


def test_undamped_oscillator_is_never_stable(oscillator):
    result = routh_analysis(oscillator, oscillator.parameters(zeta=0.0))
    assert result.intervals == [] and result.degenerate == "D1"


def test_third_order_upper_bound_closed_form():
    """s^3 + s^2 + 2 s + (1 + g): stable iff -1 < g < a1 a2 - 1 = 1; the upper end a Hopf pair at w = sqrt(2)."""
    result = routh_from_coefficients(np.array([1.0, 1.0, 2.0, 1.0]), np.array([1.0]))
    assert len(result.intervals) == 1
    lo, hi = result.intervals[0]
    assert lo == pytest.approx(-1.0, rel=1e-12) and hi == pytest.approx(1.0, rel=1e-12)
    low_end, high_end = result.ends[0]
    assert low_end.conditions == ("a3",)
    assert "D2" in high_end.conditions and high_end.frequency == pytest.approx(math.sqrt(2.0), rel=1e-9)


def test_two_disjoint_intervals():
    """A quartic whose stable gains form two intervals (one unbounded): piecewise verdicts against eigenvalues."""
    P = np.array([1.0, 2.8, 2.5, 0.8, 0.1])
    Q = np.array([-0.1, -0.2, -1.9, -1.3])
    result = routh_from_coefficients(P, Q)
    assert len(result.intervals) == 2 and result.intervals[0][0] is None
    for g in np.concatenate([np.linspace(-300, 20, 6401), np.linspace(-2, 0.2, 2001)]):
        stable = np.max(np.roots(np.polyadd(P, g * Q)).real) < 0
        inside = any((lo is None or g > lo) and (hi is None or g < hi) for lo, hi in result.intervals)
        near = any(x is not None and abs(g - x) < 1e-6 for iv in result.intervals for x in iv)
        assert near or stable == inside, g


@pytest.mark.parametrize("name", ["halfcar", "halfcar-paper"])
def test_halfcar_lower_end_is_static_boundary(name, request):
    model = request.getfixturevalue(name.replace("-", "_"))
    for ke in (150000.0, 90000.0):
        p = model.parameters(ke=ke)
        P, Q = model.kernels.char_coeffs(p)
        result = routh_analysis(model, p)
        assert result.intervals[0][0] == pytest.approx(-P[-1] / Q[-1], rel=1e-12)
        assert result.intervals[0][0] == pytest.approx(-ke, rel=1e-12)
        assert result.ends[0][0].conditions == ("a6",)


@pytest.mark.parametrize("name", ["halfcar", "halfcar-paper"])
def test_halfcar_intervals_against_eigenvalue_scan(name, request):
    """Stable exactly on the Routh intervals, on a log-spaced scan of g up to 1e9 N/m."""
    model = request.getfixturevalue(name.replace("-", "_"))
    p = model.parameters()
    result = routh_analysis(model, p)
    P, Q = model.kernels.char_coeffs(p)
    mags = np.logspace(2, 9, 400)
    for g in np.concatenate([-mags, mags, [0.0]]):
        a0, a1, _ = model.kernels.first_order(g, p)
        stable = np.max(np.linalg.eigvals(a0 + a1).real) < 0
        inside = any((lo is None or g > lo) and (hi is None or g < hi) for lo, hi in result.intervals)
        assert stable == inside, g


@pytest.mark.parametrize("ke", [150000.0, 1e-300, 0.0, 1e40], ids=["table-1", "ke-1e-300", "ke-0", "ke-1e40"])
def test_first_column_numerators_are_hurwitz_determinants(halfcar, ke):
    """D_k(g) against SymPy's Hurwitz leading minors of P + g Q (exact rationals, evaluated without overflow).

    ``ke = 1e-300`` once lost every g term below 1e-12 of the constant (the gain
    scale was P(0)/Q(0) = 1e-300); ``ke = 1e40`` needs the balanced arithmetic.
    """
    p = halfcar.parameters(ke=ke)
    P, Q = halfcar.kernels.char_coeffs(p)
    result = routh_analysis(halfcar, p)
    g = sp.Symbol("g")
    n = len(P) - 1
    qa = [0.0] * (n + 1 - len(Q)) + list(Q)
    a = [sp.Rational(P[i]) + g * sp.Rational(qa[i]) for i in range(n + 1)]
    hurwitz = sp.Matrix(n, n, lambda i, j: a[2 * j - i + 1] if 0 <= 2 * j - i + 1 <= n else 0)
    by_name = {c.name: c.coefficients for c in result.conditions}
    scale = max(ke, 1.5e5)
    for k in range(1, n):
        minor = sp.Poly(sp.expand(hurwitz[:k, :k].det()), g)
        exact = [sp.Rational(c) for c in reversed(minor.all_coeffs())]
        ours = [sp.Rational(float(c)) for c in by_name[f"D{k}"]]
        assert len(ours) <= len(exact)
        for factor in (-1.7, -0.33, 0.0, 2.0, 10.0):
            gv = sp.Rational(factor) * sp.Rational(scale)
            ref = sum(c * gv**j for j, c in enumerate(exact))
            size = sum(abs(c) * abs(gv) ** j for j, c in enumerate(exact))
            got = sum(c * gv**j for j, c in enumerate(ours))
            assert abs(got - ref) <= sp.Rational(1, 10**9) * size, (k, factor)
    lo, hi = result.intervals[0]
    assert lo == pytest.approx(-P[-1] / Q[-1], rel=1e-12, abs=1e-300) and hi is None


def test_balancing_changes_no_rounding(any_model, monkeypatch):
    """Powers of two: the balanced analysis equals the unbalanced one bit for bit."""
    from halfcar_sym.stability import routh

    rng = np.random.default_rng(8)
    for _ in range(5):
        p = any_model.defaults * rng.uniform(0.5, 2.0, any_model.defaults.size)
        P, Q = any_model.kernels.char_coeffs(p)
        balanced = routh_from_coefficients(P, Q)
        monkeypatch.setattr(routh, "balance_exponents", lambda P: (0, 0))
        plain = routh_from_coefficients(P, Q)
        monkeypatch.undo()
        assert balanced.intervals == plain.intervals
        for x, y in zip(balanced.conditions, plain.conditions):
            np.testing.assert_array_equal(x.coefficients, y.coefficients)
        for row_x, row_y in zip(balanced.numerators, plain.numerators):
            for x, y in zip(row_x, row_y):
                np.testing.assert_array_equal(x, y)


def test_routh_refuses_what_overflows(halfcar):
    """ke = 1e60: the last row's numerator a6 D5 exceeds float64 (SymPy, exactly): refused naming ke.

    It once ended in an IndexError (nan coefficients).
    """
    from halfcar_sym.core.errors import InputError, ParameterError
    from halfcar_sym.stability.routh import RouthOverflow

    P, Q = halfcar.kernels.char_coeffs(halfcar.parameters(ke=1e60))
    g = sp.Symbol("g")
    n = len(P) - 1
    qa = [0.0] * (n + 1 - len(Q)) + list(Q)
    a = [sp.Rational(P[i]) + g * sp.Rational(qa[i]) for i in range(n + 1)]
    hurwitz = sp.Matrix(n, n, lambda i, j: a[2 * j - i + 1] if 0 <= 2 * j - i + 1 <= n else 0)
    d6 = sp.Poly(sp.expand(hurwitz.det()), g)
    assert max(abs(c) for c in d6.all_coeffs()) > sp.Rational(np.finfo(float).max)
    with pytest.raises(ParameterError, match=r"parameter ke = 1e\+60 out of range: the Routh array"):
        routh_analysis(halfcar, halfcar.parameters(ke=1e60))
    P, Q = halfcar.kernels.char_coeffs(halfcar.parameters(ke=1e60))
    with pytest.raises(RouthOverflow):
        routh_from_coefficients(P, Q)
    with pytest.raises(InputError, match="not finite"):
        routh_from_coefficients(np.array([1.0, np.inf, 1.0]), np.array([1.0]))


def test_rational_entries_equal_numeric_routh_array(halfcar):
    """r_k[j] = R_k[j](g) / D_{k-1}(g) equals the ordinary float Routh array at fixed g."""
    p = halfcar.parameters()
    P, Q = halfcar.kernels.char_coeffs(p)
    result = routh_analysis(halfcar, p)
    for gv in (-1.0e5, 3.0e4, 2.2e5):
        c = np.polyadd(P, gv * Q)
        n = len(c) - 1
        width = n // 2 + 1
        rows = [list(c[0::2]) + [0.0] * (width - len(c[0::2])), list(c[1::2]) + [0.0] * (width - len(c[1::2]))]
        for _ in range(2, n + 1):
            r2, r1 = rows[-2], rows[-1]
            rows.append([(r1[0] * r2[j + 1] - r2[0] * r1[j + 1]) / r1[0] for j in range(width - 1)] + [0.0])
        for k in range(n + 1):
            den = npoly.polyval(gv, result.denominators[k])
            for j in range(width):
                value = npoly.polyval(gv, result.numerators[k][j]) / den
                assert value == pytest.approx(rows[k][j], rel=1e-8, abs=1e-8 * abs(rows[k][0]))


def test_format_polynomial():
    assert format_polynomial(np.array([1.5, 0.0, -2.0])) == "1.5 - 2 g^2"
    assert format_polynomial(np.array([0.0])) == "0"


def test_routh_command_json():
    import json

    from tests.cli_helpers import run_inline

    proc = run_inline("routh", "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["intervals"] == [[-150000.0, None]]
    assert data["ends"][0]["lo"]["conditions"] == ["a6"]
    text = run_inline("routh", "--model", "oscillator", "--param", "wn=2")
    assert text.returncode == 0 and "stable for -4 < g < +inf" in text.stdout
