"""Crossing curves: polynomial, phases, directions and bounds against the generated kernels and sampling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from halfcar_sym.core.interpret import interpreted
from halfcar_sym.stability.crossing import (
    crossing_curves,
    crossing_direction,
    crossing_polynomials,
    crossings,
    delay_independent_gain,
    static_boundary,
    tau_zero_count,
)
from halfcar_sym.stability.polynomials import linear_combination, real_roots, routh_count, shift, square_magnitude

GAINS = (-1.4e5, -0.9e5, 0.8e5, 1.2e5, 2.4e5)


def test_crossing_polynomial_equals_generated_kernel(any_model):
    """|P|^2 - g^2 |Q|^2 in z = w^2 from the coefficients, against the SymPy-derived kernel."""
    p = any_model.parameters()
    k = any_model.kernels
    P, Q = k.char_coeffs(p)
    pp, qq = crossing_polynomials(P, Q)
    for scale in (0.0, 0.3, 1.7):
        g = scale * P[-1] / Q[-1]
        assert np.allclose(linear_combination(pp, qq, -g * g), k.crossing_coeffs(g, p), rtol=1e-12, atol=0)


@pytest.mark.parametrize("g", GAINS)
def test_crossing_phase_satisfies_the_papers_cos_sin(halfcar, g):
    """At every crossing delay cos(w tau) = F1 and sin(w tau) = F2 (the paper's eq. 5, generated kernel)."""
    p = halfcar.parameters()
    found = crossings(halfcar, p, g)
    assert found
    for c in found:
        F1, F2 = halfcar.kernels.cos_sin(g, c.omega, p)
        assert F1**2 + F2**2 == pytest.approx(1.0, rel=1e-9)
        for tau in c.delays(0.5):
            assert np.cos(c.omega * tau) == pytest.approx(F1, abs=1e-9)
            assert np.sin(c.omega * tau) == pytest.approx(F2, abs=1e-9)
            assert abs(halfcar.kernels.char_det(1j * c.omega, g, tau, p)) < 1e-9 * abs(
                np.polyval(halfcar.kernels.char_coeffs(p)[0], 1j * c.omega)
            )


@pytest.mark.parametrize("g", GAINS)
def test_direction_from_polynomial_slope_equals_implicit_derivative(halfcar, g):
    """sign c'(w^2) (Cooke-van den Driessche) against Re(ds/dtau) from the determinant kernel, at every k."""
    p = halfcar.parameters()
    for c in crossings(halfcar, p, g):
        for tau in c.delays(0.4):
            assert np.sign(crossing_direction(halfcar, p, g, c.omega, tau)) == np.sign(c.change)


def test_crossing_curves_pass_through_the_crossings(halfcar):
    p = halfcar.parameters()
    for g in GAINS:
        for c in crossings(halfcar, p, g):
            curves = crossing_curves(halfcar, p, np.array([c.omega]), n_k=3)
            assert curves.gain[0] == pytest.approx(abs(g), rel=1e-9)
            branch = curves.delay_positive if g > 0 else curves.delay_negative
            assert branch[:, 0] == pytest.approx(c.delays(branch[-1, 0] * 1.0000001), rel=1e-9)


def test_delay_independent_gain_against_dense_sampling(any_model):
    p = any_model.parameters()
    P, Q = any_model.kernels.char_coeffs(p)
    g_min, w_min = delay_independent_gain(any_model, p)
    w = np.linspace(1e-4, 30 * max(w_min, 1.0), 600001)
    sampled = np.abs(np.polyval(P, 1j * w) / np.polyval(Q, 1j * w))
    assert g_min <= sampled.min() * (1 + 1e-12)
    assert g_min == pytest.approx(sampled.min(), rel=1e-6)
    assert w_min == pytest.approx(w[np.argmin(sampled)], rel=1e-3)
    # just below the bound there is no crossing at all; just above there is
    assert crossings(any_model, p, 0.999 * g_min) == [] and crossings(any_model, p, -0.999 * g_min) == []
    assert crossings(any_model, p, 1.001 * g_min)


def test_static_boundary_is_minus_ke(halfcar, halfcar_paper):
    for model in (halfcar, halfcar_paper):
        p = model.parameters(ke=123456.0)
        assert static_boundary(model, p) == pytest.approx(-123456.0, rel=1e-14)


def test_tau_zero_count_against_eigenvalues(any_model):
    p = any_model.parameters()
    P, Q = any_model.kernels.char_coeffs(p)
    for scale in np.linspace(-3.0, 3.0, 25):
        g = scale * P[-1] / Q[-1]
        a0, a1, _ = any_model.kernels.first_order(g, p)
        eig = np.linalg.eigvals(a0 + a1)
        if np.min(np.abs(eig.real)) < 1e-6:
            continue
        assert tau_zero_count(any_model, p, g) == int(np.sum(eig.real > 0))


def test_polynomial_helpers():
    rng = np.random.default_rng(5)
    for _ in range(200):
        n = int(rng.integers(1, 8))
        r = np.sort(rng.normal(size=n) * rng.choice([1.0, 10.0, 100.0]))
        c = np.poly(r) * rng.uniform(0.1, 10)
        found, mult = real_roots(c, -1e4, 1e4)
        assert np.allclose(found, r, rtol=1e-9, atol=1e-9) and np.all(mult == 1)
        # complex roots are ignored, double roots reported once as touching
        cc = np.real(np.poly(np.concatenate([r, [1 + 2j, 1 - 2j]])))
        assert np.allclose(real_roots(cc, -1e4, 1e4)[0], r, rtol=1e-8, atol=1e-8)
        coeffs = rng.normal(size=n + 1)
        assert routh_count(coeffs) == int(np.sum(np.roots(coeffs).real >= 0))
        x = rng.normal()
        assert np.polyval(shift(coeffs, 0.7), x) == pytest.approx(np.polyval(coeffs, x + 0.7), rel=1e-9, abs=1e-9)
        w = abs(rng.normal())
        assert np.polyval(square_magnitude(coeffs), w * w) == pytest.approx(
            abs(np.polyval(coeffs, 1j * w)) ** 2, rel=1e-9, abs=1e-12
        )
    found, mult = real_roots(np.poly([1.0, 1.0, 3.0]), 0.0, 10.0)
    assert np.allclose(found, [1.0, 3.0]) and list(mult) == [2, 1]


@settings(max_examples=80, deadline=None)
@given(exponents=st.lists(st.floats(-3.0, 6.0), min_size=1, max_size=6, unique=True),
       sign=st.sampled_from([1.0, -1.0]))
def test_real_roots_spanning_decades_are_found_to_rounding(exponents: list[float], sign: float) -> None:
    """Roots spread over nine decades (crossing polynomials in ``z = w^2`` are like that: brackets of a
    factor 1e3 and more, where the regula falsi bisects geometrically), against the roots they are built from."""
    e = np.sort(np.array(exponents))
    assume(e.size == 1 or np.min(np.diff(e)) > 0.05)  # nearly double roots: conditioning would limit the digits
    r = np.sort(sign * 10.0 ** e)
    c = np.poly(r)
    found, mult = real_roots(c, -2e6, 2e6)
    assert found.size == r.size and np.all(mult == 1)
    np.testing.assert_allclose(found, r, rtol=1e-9)
    assert np.array_equal(interpreted(real_roots)(c, -2e6, 2e6)[0], found)  # the same steps interpreted


@pytest.mark.parametrize("roots, unstable", [
    ([1j, -1j], 2),  # s^2 + 1: the pair on the axis counts
    ([0.0, -1.0], 1),  # s (s + 1)
    ([0.0, 0.0, 0.0], 3),  # s^3
    ([2j, -2j, 2j, -2j, -1.0], 4),  # (s^2 + 4)^2 (s + 1): a double pair on the axis
    ([1j, -1j, -2.0], 2),
    ([1.0, -1.0], 1),  # s^2 - 1: symmetric about the origin, one root right
    ([(1 + 1j) / 2**0.5, (1 - 1j) / 2**0.5, (-1 + 1j) / 2**0.5, (-1 - 1j) / 2**0.5], 2),  # s^4 + 1
    ([1.0, -1.0, 1j, -1j], 3),  # s^4 - 1
    ([-1.0, -1.0, -1.0], 0),
])
def test_routh_count_of_singular_arrays_counts_roots_on_the_axis(roots, unstable: int) -> None:
    """Routh arrays with a vanishing first-column entry, against the roots they are built from."""
    c = np.real(np.poly(roots))
    assert routh_count(c) == unstable
    assert routh_count(-3.0 * c) == unstable  # the leading sign does not matter


def test_routh_count_with_random_pairs_on_the_axis() -> None:
    """Products of simple pairs on the axis (integer frequencies) and integer roots off it, all exact in
    float64, times a power of two: the count is the roots right of the axis plus those on it."""
    rng = np.random.default_rng(11)
    for _ in range(300):
        scale = 2.0 ** int(rng.integers(-4, 5))
        freqs = rng.choice([1, 2, 3], size=int(rng.integers(1, 3)), replace=False)  # simple pairs
        on = [w * s * scale for w in freqs for s in (1j, -1j)]
        off = []
        for _ in range(int(rng.integers(0, 3))):
            re, im = float(rng.choice([-2, -1, 1, 2])) * scale, float(rng.integers(0, 3)) * scale
            off += [complex(re, im), complex(re, -im)] if im else [complex(re, 0.0)]
        c = np.real(np.poly(on + off))
        assert routh_count(c) == len(on) + sum(z.real > 0 for z in off), (on, off)
