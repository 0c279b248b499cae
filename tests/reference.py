"""SymPy references for the generated kernels (test-time only).

Each model is derived again from its definition, and the expressions the
kernels were printed from are evaluated by SymPy itself (``lambdify`` with
``mpmath`` for exact-enough complex arithmetic), so a kernel is compared with
the expression, not with its own code.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from halfcar_sym.codegen.module import module_name
from halfcar_sym.definitions import definitions
from halfcar_sym.symbolic.characteristic import E, characteristic, g, s
from halfcar_sym.symbolic.first_order import first_order
from halfcar_sym.symbolic.matrices import LinearSystem, linear_system

tau = sp.Symbol("tau", real=True)


@dataclass(frozen=True)
class Reference:
    """A model's symbolic system and its parameter symbols in kernel order."""

    system: LinearSystem
    params: tuple[sp.Symbol, ...]
    matrix: sp.Matrix  # A(s, E)

    def subs(self, p: np.ndarray) -> dict:
        return {sym: sp.Float(float(v), 30) for sym, v in zip(self.params, p)}

    def det(self, sval: complex, gval: float, tval: float, p: np.ndarray) -> complex:
        """det A(s) evaluated by SymPy from the symbolic matrix (30 digits)."""
        ev = sp.Float(gval, 30) * sp.exp(-sp.sympify(complex(sval)) * sp.Float(tval, 30))
        mat = self.matrix.subs(self.subs(p)).subs({s: sp.sympify(complex(sval)), E: ev})
        return complex(sp.N(mat.det(method="berkowitz"), 30))

    def transfer(self, sval: complex, gval: float, tval: float, p: np.ndarray) -> np.ndarray:
        """Each output's transfer function: s^order * O A(s)^-1 b, solved by SymPy."""
        ev = sp.Float(gval, 30) * sp.exp(-sp.sympify(complex(sval)) * sp.Float(tval, 30))
        sub = self.subs(p)
        mat = self.matrix.subs(sub).subs({s: sp.sympify(complex(sval)), E: ev}).evalf(30)
        x = mat.LUsolve(self.system.b.subs(sub))
        out = []
        for k, order in enumerate(self.system.orders):
            val = (self.system.outputs[k, :].subs(sub) * x)[0] * sp.sympify(complex(sval)) ** order
            out.append(complex(sp.N(val, 30)))
        return np.array(out)


@cache
def reference(name: str) -> Reference:
    """The SymPy reference of the model called ``name``."""
    for model in definitions():
        if model.name == name:
            system = linear_system(model)
            matrix = system.M * s**2 + system.C * s + system.K + E * system.Kd
            return Reference(system, tuple(par.symbol for par in model.parameters), matrix)
    raise KeyError(name)


@cache
def characteristic_of(name: str):
    """Symbolic ``Characteristic`` of a model."""
    return characteristic(reference(name).system)


@cache
def first_order_of(name: str):
    """Symbolic ``FirstOrder`` of a model."""
    return first_order(reference(name).system)


def random_params(model, rng: np.random.Generator) -> np.ndarray:
    """Defaults scaled by random factors in [0.5, 1.5] (constraints kept)."""
    return model.defaults * rng.uniform(0.5, 1.5, size=model.defaults.size)


__all__ = ["Reference", "characteristic_of", "first_order_of", "g", "module_name", "random_params", "reference", "tau"]
