"""Model definitions: the declarative input of the symbolic pipeline.

A model is declared once, in SymPy, either by its energies (``LagrangianModel``:
kinetic energy, potential energy, Rayleigh dissipation, the excitation and the
delayed feedback) or, to reproduce a published matrix, by the entries of its
characteristic matrix (``MatrixModel``).  Everything else (matrices,
determinant, transfer functions, kernels) is derived from it.

This module is used at generation time only; nothing at run time imports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp

from halfcar_sym.core.errors import ModelError, ParameterError
from halfcar_sym.core.params import check_constraint

#: Constraints a parameter may carry, checked at run time on user input.
CONSTRAINTS = ("> 0", ">= 0", "real")


@dataclass(frozen=True)
class Parameter:
    """A model parameter: SymPy symbol, unit, default value and constraint."""

    symbol: sp.Symbol
    unit: str
    default: float
    constraint: str
    description: str

    def __post_init__(self) -> None:
        if self.constraint not in CONSTRAINTS:
            raise ModelError(f"parameter {self.symbol}: unknown constraint {self.constraint!r} (known: {CONSTRAINTS})")
        value = self.default
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise ModelError(f"parameter {self.symbol}: the default {value!r} is not a finite number")
        try:
            check_constraint(str(self.symbol), float(value), self.constraint)
        except ParameterError:
            raise ModelError(
                f"parameter {self.symbol}: the default {value:g} breaks its constraint {self.symbol} {self.constraint}"
            ) from None
        object.__setattr__(self, "default", float(value))


@dataclass(frozen=True)
class Coordinate:
    """A generalised coordinate ``q`` with its velocity symbol ``q_dot``."""

    symbol: sp.Symbol
    velocity: sp.Symbol
    unit: str
    description: str


@dataclass(frozen=True)
class Output:
    """A response quantity: ``d^order/dt^order`` of a linear expression in ``q``."""

    name: str
    unit: str
    expression: sp.Expr
    order: int
    description: str


@dataclass(frozen=True)
class Feedback:
    """Delayed feedback ``f = g * signal(t - tau)``.

    The actuator force ``f`` acts along ``acts_along`` (a linear expression in
    ``q`` whose increase the force resists), so its generalised force is
    ``-f * d(acts_along)/dq``.
    """

    signal: sp.Expr
    acts_along: sp.Expr
    gain_unit: str
    description: str


@dataclass(frozen=True)
class Excitation:
    """External force ``u(t)`` pushing along ``acts_along`` (generalised force ``u * d/dq``)."""

    name: str
    unit: str
    acts_along: sp.Expr
    description: str


@dataclass(frozen=True)
class LagrangianModel:
    """A linear model declared by its energies (small motions about equilibrium)."""

    name: str
    description: str
    coordinates: tuple[Coordinate, ...]
    kinetic: sp.Expr
    potential: sp.Expr
    dissipation: sp.Expr
    excitation: Excitation
    feedback: Feedback
    outputs: tuple[Output, ...]
    parameters: tuple[Parameter, ...]


@dataclass(frozen=True)
class MatrixModel:
    """A model declared by its characteristic matrix ``A(s, E)``, ``E = g e^{-s tau}``.

    Row ``i`` is equation ``i``; ``A`` must be quadratic in ``s`` and affine in
    ``E``.  ``input_vector`` is the column ``b`` of ``A(s) X = b U``.
    """

    name: str
    description: str
    coordinates: tuple[Coordinate, ...]
    matrix: sp.Matrix
    s: sp.Symbol
    delayed_gain: sp.Symbol
    input_vector: sp.Matrix
    excitation: Excitation
    feedback: Feedback
    outputs: tuple[Output, ...]
    parameters: tuple[Parameter, ...]


#: A model definition of either kind (``halfcar_sym.core.loader.Model`` is the loaded, generated model).
ModelDefinition = LagrangianModel | MatrixModel


def coordinate(name: str, unit: str, description: str) -> Coordinate:
    """Make a coordinate and its velocity symbol (``name`` and ``name_dot``)."""
    return Coordinate(sp.Symbol(name, real=True), sp.Symbol(f"{name}_dot", real=True), unit, description)


def parameter(name: str, unit: str, default: float, constraint: str, description: str) -> Parameter:
    """Make a parameter with a real SymPy symbol (the default is checked against the constraint here)."""
    return Parameter(sp.Symbol(name, real=True), unit, default, constraint, description)
