"""First-order delay system ``y' = A0 y + A1 y(t - tau) + B u`` with ``y = [q, q']``."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from halfcar_sym.symbolic.characteristic import g
from halfcar_sym.symbolic.matrices import LinearSystem


@dataclass(frozen=True)
class FirstOrder:
    """``A0`` (2n x 2n), ``A1`` (2n x 2n, proportional to ``g``) and ``B`` (2n)."""

    A0: sp.Matrix
    A1: sp.Matrix
    B: sp.Matrix


def first_order(system: LinearSystem) -> FirstOrder:
    """State-space form of ``M q'' + C q' + K q + g Kd q(t - tau) = b u``."""
    n = system.M.shape[0]
    Minv = system.M.inv()
    zero, eye = sp.zeros(n, n), sp.eye(n)
    A0 = sp.BlockMatrix([[zero, eye], [-Minv * system.K, -Minv * system.C]]).as_explicit()
    A1 = sp.BlockMatrix([[zero, zero], [-g * Minv * system.Kd, zero]]).as_explicit()
    B = sp.BlockMatrix([[sp.zeros(n, 1)], [Minv * system.b]]).as_explicit()
    simplify = sp.simplify
    return FirstOrder(A0.applyfunc(simplify), A1.applyfunc(simplify), B.applyfunc(simplify))
