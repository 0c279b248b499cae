"""The paper's 3-DOF half-car at idle, derived by Lagrange's equations.

Coordinates: engine bounce ``x_e``, body bounce ``x_c`` (up), body pitch
``theta`` (small, positive when the rear rises).  Front and rear suspension
points are ``x_c - Lf theta`` and ``x_c + Lr theta``; the engine mount sits
at ``x_m = x_c - Le theta``.  The engine force ``f_d`` pushes the engine up.
The actuator works between engine and mount point with force
``f = g x_e(t - tau)`` resisting their separation, so at ``tau = 0`` a
positive ``g`` adds to the engine's stiffness (the paper's sign).
"""

from __future__ import annotations

import sympy as sp

from halfcar_sym.definitions.base import Excitation, Feedback, LagrangianModel
from halfcar_sym.definitions.halfcar_params import TABLE_1, coordinates, ride_outputs, symbols


def build() -> LagrangianModel:
    """Declare the Lagrangian half-car."""
    x_e, x_c, theta = coordinates()
    Lf, Lr, Le, mc, Ic, me, ke, ksf, ksr, ce, csf, csr = symbols()

    def front(q: sp.Expr, th: sp.Expr) -> sp.Expr:
        return q - Lf * th

    def rear(q: sp.Expr, th: sp.Expr) -> sp.Expr:
        return q + Lr * th

    def mount(q: sp.Expr, th: sp.Expr) -> sp.Expr:
        return q - Le * th

    e, c, t = x_e.symbol, x_c.symbol, theta.symbol
    ed, cd, td = x_e.velocity, x_c.velocity, theta.velocity
    half = sp.Rational(1, 2)
    kinetic = half * (me * ed**2 + mc * cd**2 + Ic * td**2)
    potential = half * (ke * (e - mount(c, t)) ** 2 + ksf * front(c, t) ** 2 + ksr * rear(c, t) ** 2)
    dissipation = half * (ce * (ed - mount(cd, td)) ** 2 + csf * front(cd, td) ** 2 + csr * rear(cd, td) ** 2)
    return LagrangianModel(
        name="halfcar",
        description="3-DOF half-car at idle (engine, body bounce, pitch), Lagrange derivation",
        coordinates=(x_e, x_c, theta),
        kinetic=kinetic,
        potential=potential,
        dissipation=dissipation,
        excitation=Excitation("f_d", "N", e, "engine vertical force, pushing the engine up"),
        feedback=Feedback(e, e - mount(c, t), "N/m", "actuator between engine and mount: f = g x_e(t - tau)"),
        outputs=ride_outputs(x_e, x_c, theta),
        parameters=TABLE_1,
    )
