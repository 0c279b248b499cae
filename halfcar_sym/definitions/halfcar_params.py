"""The paper's parameter table (Table 1), shared by both half-car models."""

from __future__ import annotations

from halfcar_sym.definitions.base import Parameter, parameter

#: Table 1 of the paper, in the array order of the generated kernels.
TABLE_1: tuple[Parameter, ...] = (
    parameter("Lf", "m", 1.3, ">= 0", "body centroid to front axle"),
    parameter("Lr", "m", 1.5, ">= 0", "body centroid to rear axle"),
    parameter("Le", "m", 1.4, ">= 0", "body centroid to engine mount (forward)"),
    parameter("mc", "kg", 690.0, "> 0", "body mass"),
    parameter("Ic", "kg m^2", 1222.0, "> 0", "body pitch moment of inertia"),
    parameter("me", "kg", 60.0, "> 0", "engine mass"),
    parameter("ke", "N/m", 150000.0, ">= 0", "engine mount stiffness"),
    parameter("ksf", "N/m", 17000.0, ">= 0", "front suspension stiffness"),
    parameter("ksr", "N/m", 22000.0, ">= 0", "rear suspension stiffness"),
    parameter("ce", "N s/m", 1100.0, ">= 0", "engine mount damping"),
    parameter("csf", "N s/m", 1500.0, ">= 0", "front suspension damping"),
    parameter("csr", "N s/m", 1500.0, ">= 0", "rear suspension damping"),
)


def symbols() -> tuple:
    """The Table 1 symbols in table order: Lf, Lr, Le, mc, Ic, me, ke, ksf, ksr, ce, csf, csr."""
    return tuple(par.symbol for par in TABLE_1)
