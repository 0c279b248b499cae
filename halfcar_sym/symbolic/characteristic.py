"""Characteristic function, its split on ``s = i w``, crossings and transfers.

With ``E = g e^{-s tau}``, ``A(s) = M s^2 + C s + K + E Kd`` and, because the
delayed feedback is a single scalar loop (``Kd`` has rank one),
``det A(s) = P(s) + E Q(s)`` with polynomials ``P`` (degree ``2n``) and
``Q``.  Coefficient lists are highest degree first, as ``numpy.polyval``.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from halfcar_sym.core.errors import ModelError
from halfcar_sym.symbolic.matrices import LinearSystem

s = sp.Symbol("s")
E = sp.Symbol("E")
w = sp.Symbol("w", real=True)
z = sp.Symbol("z", real=True)  # z = w^2
g = sp.Symbol("g", real=True)


@dataclass(frozen=True)
class Characteristic:
    """``det A = P + E Q`` and each output's transfer ``(NP + E NQ) / (P + E Q)``."""

    matrix: sp.Matrix
    P: list[sp.Expr]
    Q: list[sp.Expr]
    numerators_P: list[list[sp.Expr]]
    numerators_Q: list[list[sp.Expr]]


def _split_affine(expr: sp.Expr, what: str) -> tuple[list[sp.Expr], list[sp.Expr]]:
    """Coefficients in ``s`` (highest first) of the ``E^0`` and ``E^1`` parts."""
    poly = sp.Poly(sp.expand(expr), E)
    if poly.degree() > 1:
        raise ModelError(f"{what} is not affine in g e^(-s tau): the delayed loop must be scalar")
    part0 = poly.coeff_monomial(1)
    part1 = poly.coeff_monomial(E)
    return _coeffs(part0), _coeffs(part1)


def _coeffs(expr: sp.Expr) -> list[sp.Expr]:
    coeffs = sp.Poly(sp.expand(expr), s).all_coeffs()
    return [sp.expand(c) for c in coeffs]


def characteristic(system: LinearSystem) -> Characteristic:
    """Determinant split and output transfer numerators (cofactors of ``A``)."""
    A = system.M * s**2 + system.C * s + system.K + E * system.Kd
    P, Q = _split_affine(A.det(method="berkowitz"), "det A")
    adj = A.adjugate(method="berkowitz")
    num_p, num_q = [], []
    for k, order in enumerate(system.orders):
        numerator = (system.outputs[k, :] * adj * system.b)[0] * s**order
        np_k, nq_k = _split_affine(numerator, "a transfer numerator")
        num_p.append(np_k)
        num_q.append(nq_k)
    return Characteristic(A, P, Q, num_p, num_q)


def horner(coeffs: list[sp.Expr], x: sp.Symbol) -> sp.Expr:
    """``sum c_k x^k`` in Horner form for coefficients given highest first."""
    poly = sum(c * x**k for k, c in enumerate(reversed(coeffs)))
    return sp.horner(poly, wrt=x) if len(coeffs) > 1 else coeffs[0]


def on_imaginary_axis(coeffs: list[sp.Expr]) -> tuple[sp.Expr, sp.Expr]:
    """Real and imaginary parts of ``sum c_k (i w)^k`` for real ``c_k``, as polynomials in ``w``."""
    re = sp.Integer(0)
    im = sp.Integer(0)
    for k, c in enumerate(reversed(coeffs)):
        unit = sp.I**k
        re += sp.re(unit) * c * w**k
        im += sp.im(unit) * c * w**k
    return re, im


def squared_modulus_in_z(coeffs: list[sp.Expr]) -> list[sp.Expr]:
    """Coefficients in ``z = w^2`` (highest first) of ``|sum c_k (i w)^k|^2``."""
    re, im = on_imaginary_axis(coeffs)
    modulus = sp.expand(re**2 + im**2)
    poly = sp.Poly(modulus, w)
    n = poly.degree() // 2
    return [sp.expand(poly.coeff_monomial(w ** (2 * j))) for j in range(n, -1, -1)]


def crossing_polynomial(P: list[sp.Expr], Q: list[sp.Expr]) -> list[sp.Expr]:
    """Coefficients in ``z = w^2`` of ``|P(i w)|^2 - g^2 |Q(i w)|^2``, highest first."""
    pz = squared_modulus_in_z(P)
    qz = squared_modulus_in_z(Q)
    qz = [sp.Integer(0)] * (len(pz) - len(qz)) + qz
    return [sp.expand(a - g**2 * b) for a, b in zip(pz, qz)]


def cos_sin(P: list[sp.Expr], Q: list[sp.Expr]) -> tuple[sp.Expr, sp.Expr]:
    """``F1, F2`` of the paper's eq. (5): ``cos(w tau) = F1``, ``sin(w tau) = F2`` on a crossing.

    From ``P(i w) + g e^{-i w tau} Q(i w) = 0``:
    ``cos(w tau) = -(PR QR + PI QI) / (g |Q|^2)``,
    ``sin(w tau) = (PI QR - PR QI) / (g |Q|^2)``.
    """
    pr, pi = on_imaginary_axis(P)
    qr, qi = on_imaginary_axis(Q)
    q2 = qr**2 + qi**2
    return -(pr * qr + pi * qi) / (g * q2), (pi * qr - pr * qi) / (g * q2)
