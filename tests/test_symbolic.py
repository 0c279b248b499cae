"""The derivation: matrices, determinant split, degrees, and the two half-car models."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.signal import convolve2d

from tests.reference import random_params, reference


def _poly_det(entries: list[list[np.ndarray]]) -> np.ndarray:
    """Determinant of a matrix of bivariate polynomials by cofactor expansion.

    Each entry is a 2-D array ``c[i, j]`` of the coefficient of ``s^i E^j``;
    products are 2-D convolutions.
    """
    n = len(entries)
    if n == 1:
        return entries[0][0]
    total = np.zeros((1, 1))
    for j in range(n):
        minor = [row[:j] + row[j + 1 :] for row in entries[1:]]
        term = convolve2d(entries[0][j], _poly_det(minor))
        sign = 1.0 if j % 2 == 0 else -1.0
        shape = np.maximum(total.shape, term.shape)
        grown = np.zeros(shape)
        grown[: total.shape[0], : total.shape[1]] += total
        grown[: term.shape[0], : term.shape[1]] += sign * term
        total = grown
    return total


def _numeric_split(M, C, K, Kd) -> tuple[np.ndarray, np.ndarray]:
    """P, Q (highest first) of det(M s^2 + C s + K + E Kd), built with numpy from the matrices."""
    n = M.shape[0]
    entries = [[np.array([[K[i, j], Kd[i, j]], [C[i, j], 0.0], [M[i, j], 0.0]]) for j in range(n)] for i in range(n)]
    det = _poly_det(entries)
    assert np.all(det[:, 2:] == 0), "det A must be affine in E"
    return np.trim_zeros(det[:, 0][::-1], "f"), np.trim_zeros(det[:, 1][::-1], "f")


def _halfcar_by_hand(p: np.ndarray) -> tuple[np.ndarray, ...]:
    """M, C, K, Kd of the half-car written out from Newton's laws (mount at x_c - Le theta)."""
    Lf, Lr, Le, mc, Ic, me, ke, ksf, ksr, ce, csf, csr = p

    def pair(k_e: float, k_f: float, k_r: float) -> np.ndarray:
        return np.array(
            [
                [k_e, -k_e, Le * k_e],
                [-k_e, k_e + k_f + k_r, -Le * k_e - Lf * k_f + Lr * k_r],
                [Le * k_e, -Le * k_e - Lf * k_f + Lr * k_r, Le**2 * k_e + Lf**2 * k_f + Lr**2 * k_r],
            ]
        )

    M = np.diag([me, mc, Ic])
    Kd = np.array([[1.0, 0, 0], [-1.0, 0, 0], [Le, 0, 0]])
    return M, pair(ce, csf, csr), pair(ke, ksf, ksr), Kd


def test_char_coeffs_equal_numeric_determinant(any_model):
    rng = np.random.default_rng(1)
    k = any_model.kernels
    for _ in range(5):
        p = random_params(any_model, rng)
        M, C, K, Kd, _ = k.matrices(p)
        P_ref, Q_ref = _numeric_split(M, C, K, Kd)
        P, Q = k.char_coeffs(p)
        np.testing.assert_allclose(P, P_ref, rtol=1e-12)
        np.testing.assert_allclose(Q, Q_ref, rtol=1e-12, atol=1e-12 * np.abs(Q_ref).max())


def test_halfcar_matrices_equal_newtons_laws(halfcar):
    rng = np.random.default_rng(2)
    for _ in range(5):
        p = random_params(halfcar, rng)
        for got, want in zip(halfcar.kernels.matrices(p)[:4], _halfcar_by_hand(p)):
            np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-9)
        np.testing.assert_array_equal(halfcar.kernels.matrices(p)[4], [1.0, 0.0, 0.0])


def test_lagrange_matrices_symmetric_paper_matrices_not():
    for name, symmetric in (("halfcar", True), ("halfcar-paper", False), ("oscillator", True)):
        system = reference(name).system
        assert system.M == system.M.T
        assert (system.C == system.C.T) is symmetric
        assert (system.K == system.K.T) is symmetric


def test_models_coincide_when_le_equals_lf(halfcar, halfcar_paper):
    rng = np.random.default_rng(3)
    p = random_params(halfcar, rng)
    p[2] = p[0]  # Le = Lf
    for a, b in zip(halfcar.kernels.char_coeffs(p), halfcar_paper.kernels.char_coeffs(p)):
        np.testing.assert_allclose(a, b, rtol=1e-13)
    w = np.linspace(0.5, 60.0, 7)
    np.testing.assert_allclose(
        halfcar.kernels.frf(w, -1.2e5, 0.03, p), halfcar_paper.kernels.frf(w, -1.2e5, 0.03, p), rtol=1e-12
    )
    # ...and differ when Le != Lf, so the comparison above can fail.
    p[2] = p[0] + 0.2
    assert not np.allclose(halfcar.kernels.char_coeffs(p)[0], halfcar_paper.kernels.char_coeffs(p)[0], rtol=1e-6)


def test_paper_matrix_entries_as_printed(halfcar_paper):
    """The split of the printed A(s) back into A(s) reproduces NOTES.md's entries at a point."""
    rng = np.random.default_rng(4)
    p = random_params(halfcar_paper, rng)
    Lf, Lr, Le, mc, Ic, me, ke, ksf, ksr, ce, csf, csr = p
    sv, ev = 0.3 + 2.1j, 0.7 - 0.2j
    printed = np.array(
        [
            [me * sv**2 + ce * sv + ke + ev, -(ke + ce * sv), Lf * ke + Lf * ce * sv],
            [
                -(ce * sv + ke + ev),
                mc * sv**2 + (ksf + ksr + ke) + sv * (csf + csr + ce),
                (Lr * ksr - Lf * ksf - Lf * ke) + sv * (Lr * csr - Lf * csf - Lf * ce),
            ],
            [
                Le * (ce * sv + ke + ev),
                (Lr * ksr - Lf * ksf - Le * ke) + sv * (Lr * csr - Lf * csf - Le * ce),
                Ic * sv**2 + Lf * (Lf * ksf + Le * ke) + Lr**2 * ksr + sv * (Lf * (Lf * csf + Le * ce) + Lr**2 * csr),
            ],
        ]
    )
    M, C, K, Kd, _ = halfcar_paper.kernels.matrices(p)
    np.testing.assert_allclose(M * sv**2 + C * sv + K + ev * Kd, printed, rtol=1e-13)


@pytest.mark.parametrize(("name", "deg_p", "deg_q"), [("halfcar", 6, 4), ("halfcar-paper", 6, 4), ("oscillator", 2, 0)])
def test_degrees(name, deg_p, deg_q):
    from halfcar_sym import load_model

    k = load_model(name).kernels
    assert (k.DEGREE_P, k.DEGREE_Q) == (deg_p, deg_q)
    P, Q = k.char_coeffs(load_model(name).defaults)
    assert (len(P) - 1, len(Q) - 1) == (deg_p, deg_q)
    assert P[0] != 0 and Q[0] != 0


def test_halfcar_static_boundary_is_minus_ke(halfcar):
    """P(0)/Q(0) = ke symbolically: the s = 0 root appears at g = -ke."""
    from tests.reference import characteristic_of

    ch = characteristic_of("halfcar")
    ke = [sym for sym in reference("halfcar").params if str(sym) == "ke"][0]
    assert sp.simplify(ch.P[-1] / ch.Q[-1] - ke) == 0
