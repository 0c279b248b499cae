"""What both half-car models share: the paper's parameter table (Table 1), the coordinates, the ride outputs."""

from __future__ import annotations

from halfcar_sym.definitions.base import Coordinate, Output, Parameter, coordinate, parameter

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


def coordinates() -> tuple[Coordinate, Coordinate, Coordinate]:
    """Engine bounce ``x_e``, body bounce ``x_c``, body pitch ``theta``."""
    return (coordinate("x_e", "m", "engine vertical displacement"),
            coordinate("x_c", "m", "body centroid vertical displacement"),
            coordinate("theta", "rad", "body pitch angle"))


def ride_outputs(x_e: Coordinate, x_c: Coordinate, theta: Coordinate) -> tuple[Output, ...]:
    """The paper's five ride indicators (Table 2, Figs. 4-8), in the order of the generated kernels."""
    e, c, t = x_e.symbol, x_c.symbol, theta.symbol
    return (
        Output("body_displacement", "m", c, 0, "body centroid vertical displacement"),
        Output("pitch_angle", "rad", t, 0, "body pitch angle"),
        Output("engine_displacement", "m", e, 0, "engine vertical displacement"),
        Output("body_acceleration", "m/s^2", c, 2, "body centroid vertical acceleration"),
        Output("pitch_acceleration", "rad/s^2", t, 2, "body pitch angular acceleration"),
    )
