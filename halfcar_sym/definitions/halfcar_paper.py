"""The half-car exactly as the paper prints its characteristic matrix (eq. 2).

Rows 1-2 attach the engine mount at the front suspension point (lever
``Lf``) while row 3 uses ``Le``, so stiffness and damping are not
symmetric; with ``Le = Lf`` this model and ``halfcar`` coincide.  The signs
are the reading of the garbled print that agrees with the paper's own
Routh-Hurwitz bound (feedback acts as extra mount stiffness at ``tau = 0``).
"""

from __future__ import annotations

import sympy as sp

from halfcar_sym.definitions.base import Excitation, Feedback, MatrixModel
from halfcar_sym.definitions.halfcar_params import TABLE_1, coordinates, ride_outputs, symbols


def build() -> MatrixModel:
    """Declare the printed matrix ``A(s, E)`` with ``E = g e^{-s tau}``."""
    x_e, x_c, theta = coordinates()
    Lf, Lr, Le, mc, Ic, me, ke, ksf, ksr, ce, csf, csr = symbols()
    s = sp.Symbol("s")
    E = sp.Symbol("E")
    a11 = me * s**2 + ce * s + ke + E
    a12 = -(ke + ce * s)
    a13 = Lf * ke + Lf * ce * s
    a21 = -(ce * s + ke + E)
    a22 = mc * s**2 + (ksf + ksr + ke) + s * (csf + csr + ce)
    a23 = (Lr * ksr - Lf * ksf - Lf * ke) + s * (Lr * csr - Lf * csf - Lf * ce)
    a31 = Le * (ce * s + ke + E)
    a32 = (Lr * ksr - Lf * ksf - Le * ke) + s * (Lr * csr - Lf * csf - Le * ce)
    a33 = Ic * s**2 + Lf * (Lf * ksf + Le * ke) + Lr**2 * ksr + s * (Lf * (Lf * csf + Le * ce) + Lr**2 * csr)
    e = x_e.symbol
    return MatrixModel(
        name="halfcar-paper",
        description="3-DOF half-car with the characteristic matrix entries exactly as printed (eq. 2)",
        coordinates=(x_e, x_c, theta),
        matrix=sp.Matrix([[a11, a12, a13], [a21, a22, a23], [a31, a32, a33]]),
        s=s,
        delayed_gain=E,
        input_vector=sp.Matrix([1, 0, 0]),
        excitation=Excitation("f_d", "N", e, "engine vertical force (first equation's right-hand side)"),
        feedback=Feedback(e, e, "N/m", "f = g x_e(t - tau), entering column 1 as printed"),
        outputs=ride_outputs(x_e, x_c, theta),
        parameters=TABLE_1,
    )
