"""The 1-DOF delayed oscillator ``x'' + 2 zeta wn x' + wn^2 x + g x(t - tau) = f(t)``.

Unit mass, so the gain ``g`` is in 1/s^2.  Its stability chart and roots are
known in closed form, which makes it the pipeline's independent check.
"""

from __future__ import annotations

import sympy as sp

from halfcar_sym.definitions.base import Excitation, Feedback, LagrangianModel, Output, coordinate, parameter


def build() -> LagrangianModel:
    """Declare the oscillator by its energies (unit mass)."""
    x = coordinate("x", "m", "displacement")
    zeta = parameter("zeta", "1", 0.05, ">= 0", "damping ratio")
    wn = parameter("wn", "rad/s", 1.0, "> 0", "undamped natural frequency")
    z, w = zeta.symbol, wn.symbol
    half = sp.Rational(1, 2)
    return LagrangianModel(
        name="oscillator",
        description="1-DOF delayed oscillator x'' + 2 zeta wn x' + wn^2 x + g x(t - tau) = f(t)",
        coordinates=(x,),
        kinetic=half * x.velocity**2,
        potential=half * w**2 * x.symbol**2,
        dissipation=half * 2 * z * w * x.velocity**2,
        excitation=Excitation("f", "m/s^2", x.symbol, "force per unit mass"),
        feedback=Feedback(x.symbol, x.symbol, "1/s^2", "f = g x(t - tau)"),
        outputs=(
            Output("displacement", "m", x.symbol, 0, "displacement"),
            Output("acceleration", "m/s^2", x.symbol, 2, "acceleration"),
        ),
        parameters=(zeta, wn),
    )
