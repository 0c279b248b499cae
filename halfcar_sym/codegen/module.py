"""Write the kernel module of one model (``generated/<model>.py``).

The module describes itself (parameter order, units, defaults, constraints,
coordinates, outputs, degrees) and holds the numeric kernels every analysis
uses.  It imports ``cmath``, ``numpy`` and ``numba`` only.  Nothing in it
depends on the date, the machine or library versions, so generation is
reproducible byte for byte.
"""

from __future__ import annotations

import sympy as sp

from halfcar_sym.codegen.kernel import Kernel
from halfcar_sym.codegen.printer import KernelPrinter
from halfcar_sym.definitions.base import ModelDefinition
from halfcar_sym.symbolic.characteristic import (
    Characteristic,
    E,
    characteristic,
    cos_sin,
    crossing_polynomial,
    horner,
    on_imaginary_axis,
    s,
)
from halfcar_sym.symbolic.first_order import FirstOrder, first_order
from halfcar_sym.symbolic.matrices import LinearSystem, linear_system


def module_name(model_name: str) -> str:
    """Python module name of a model (``halfcar-paper`` -> ``halfcar_paper``)."""
    return model_name.replace("-", "_")


def _coefficient_symbols(prefix: str, n: int) -> list[sp.Symbol]:
    return [sp.Symbol(f"{prefix}{k}") for k in range(n)]


def _coefficient_lines(names: list[sp.Symbol], exprs: list[sp.Expr]) -> list[tuple[str, sp.Expr]]:
    return [(str(n), e) for n, e in zip(names, exprs)]


def _array_fill(target: str, exprs: list[sp.Expr]) -> list[tuple[str, sp.Expr]]:
    return [(f"{target}[{k}]", e) for k, e in enumerate(exprs)]


def _matrix_fill(target: str, mat: sp.Matrix) -> list[tuple[str, sp.Expr]]:
    return [(f"{target}[{i}, {j}]", mat[i, j]) for i in range(mat.rows) for j in range(mat.cols) if mat[i, j] != 0]


def _pad(coeffs: list[sp.Expr], n: int) -> list[sp.Expr]:
    return [sp.Integer(0)] * (n - len(coeffs)) + list(coeffs)


def _kernels(ls: LinearSystem, ch: Characteristic, fo: FirstOrder) -> list[Kernel]:
    n = ls.M.shape[0]
    n_out = len(ls.orders)
    nP, nQ = len(ch.P), len(ch.Q)
    Pc, Qc = _coefficient_symbols("P", nP), _coefficient_symbols("Q", nQ)
    coeff_lines = _coefficient_lines(Pc, ch.P) + _coefficient_lines(Qc, ch.Q)
    P_s, Q_s = horner(Pc, s), horner(Qc, s)
    dP_s = horner([c * (nP - 1 - k) for k, c in enumerate(Pc[:-1])], s) if nP > 1 else sp.Integer(0)
    dQ_s = horner([c * (nQ - 1 - k) for k, c in enumerate(Qc[:-1])], s) if nQ > 1 else sp.Integer(0)
    pr, pi = on_imaginary_axis(Pc)
    qr, qi = on_imaginary_axis(Qc)
    f1, f2 = cos_sin(Pc, Qc)
    crossing = crossing_polynomial(Pc, Qc)
    n_num = max(max(len(c) for c in ch.numerators_P), max(len(c) for c in ch.numerators_Q))
    NP = [_pad(c, n_num) for c in ch.numerators_P]
    NQ = [_pad(c, n_num) for c in ch.numerators_Q]
    ysym = sp.Matrix([sp.Symbol(f"_y{i}") for i in range(2 * n)])
    ydsym = sp.Matrix([sp.Symbol(f"_yd{i}") for i in range(2 * n)])
    u = sp.Symbol("u")
    rhs = fo.A0 * ysym + fo.A1 * ydsym + fo.B * u
    return [
        Kernel(
            "char_coeffs",
            ("p",),
            "Coefficients of P(s) and Q(s), highest degree first: det A = P + g e^{-s tau} Q.",
            [_array_fill("P", ch.P) + _array_fill("Q", ch.Q)],
            before=[f"P = np.zeros({nP})", f"Q = np.zeros({nQ})"],
            after=["return P, Q"],
        ),
        Kernel(
            "char_det",
            ("s", "g", "tau", "p"),
            "Characteristic function det A(s) = P(s) + g e^{-s tau} Q(s) at complex s.",
            [coeff_lines, [("D", P_s + E * Q_s)]],
            before=["E = g * cmath.exp(-s * tau)"],
            after=["return D"],
        ),
        Kernel(
            "char_det_ds",
            ("s", "g", "tau", "p"),
            "det A(s) and its derivative d/ds at complex s (for Newton's method).",
            [coeff_lines, [("D", P_s + E * Q_s), ("dD", dP_s + E * (dQ_s - sp.Symbol("tau") * Q_s))]],
            before=["E = g * cmath.exp(-s * tau)"],
            after=["return D, dD"],
        ),
        Kernel(
            "re_im",
            ("w", "p"),
            "Real polynomials PR, PI, QR, QI of P(i w) = PR + i PI and Q(i w) = QR + i QI, w in rad/s.",
            [coeff_lines, [("PR", pr), ("PI", pi), ("QR", qr), ("QI", qi)]],
            after=["return PR, PI, QR, QI"],
        ),
        Kernel(
            "cos_sin",
            ("g", "w", "p"),
            "F1, F2 of the paper's eq. (5): on a crossing, cos(w tau) = F1 and sin(w tau) = F2.",
            [coeff_lines, [("F1", f1), ("F2", f2)]],
            after=["return F1, F2"],
        ),
        Kernel(
            "crossing_coeffs",
            ("g", "p"),
            "Coefficients in z = w^2 of |P(i w)|^2 - g^2 |Q(i w)|^2, highest degree first.",
            [coeff_lines, _array_fill("c", crossing)],
            before=[f"c = np.zeros({len(crossing)})"],
            after=["return c"],
        ),
        Kernel(
            "matrices",
            ("p",),
            "M, C, K, Kd and b of M q'' + C q' + K q + g Kd q(t - tau) = b u.",
            [
                _matrix_fill("M", ls.M)
                + _matrix_fill("C", ls.C)
                + _matrix_fill("K", ls.K)
                + _matrix_fill("Kd", ls.Kd)
                + _array_fill("b", list(ls.b))
            ],
            before=[f"{m} = np.zeros(({n}, {n}))" for m in ("M", "C", "K", "Kd")] + [f"b = np.zeros({n})"],
            after=["return M, C, K, Kd, b"],
        ),
        Kernel(
            "first_order",
            ("g", "p"),
            "A0, A1, B of y' = A0 y + A1 y(t - tau) + B u, y = [q, q'] (A1 includes g).",
            [_matrix_fill("A0", fo.A0) + _matrix_fill("A1", fo.A1) + _array_fill("B", list(fo.B))],
            before=[f"A0 = np.zeros(({2 * n}, {2 * n}))", f"A1 = np.zeros(({2 * n}, {2 * n}))"]
            + [f"B = np.zeros({2 * n})"],
            after=["return A0, A1, B"],
        ),
        Kernel(
            "rhs",
            ("y", "yd", "u", "g", "p", "out"),
            "Write y' = A0 y + A1 y(t - tau) + B u into out; yd is the delayed state y(t - tau).",
            [_array_fill("out", list(rhs))],
            after=["return out"],
        ),
        Kernel(
            "output_matrix",
            ("p",),
            "Output k is d^ORDER[k]/dt^ORDER[k] of (row k of this matrix) . q.",
            [_matrix_fill("O", ls.outputs)],
            before=[f"O = np.zeros(({n_out}, {n}))"],
            after=["return O"],
        ),
        Kernel(
            "transfer_coeffs",
            ("p",),
            "Numerator coefficients (highest first) of each output's transfer (NP + E NQ) / (P + E Q).",
            [
                [(f"NP[{k}, {j}]", c) for k, row in enumerate(NP) for j, c in enumerate(row) if c != 0]
                + [(f"NQ[{k}, {j}]", c) for k, row in enumerate(NQ) for j, c in enumerate(row) if c != 0]
            ],
            before=[f"NP = np.zeros(({n_out}, {n_num}))", f"NQ = np.zeros(({n_out}, {n_num}))"],
            after=["return NP, NQ"],
        ),
    ]


_TEMPLATE_KERNELS = '''
@njit(cache=True)
def polyval(c, x):
    """Horner evaluation of sum c[k] x^(n-1-k) (coefficients highest first) at real or complex x."""
    acc = 0.0 * x
    for k in range(c.shape[0]):
        acc = acc * x + c[k]
    return acc


@njit(cache=True)
def ratio(n, d):
    """n / d for complex values; nan + nan i where d is exactly 0 (a pole), never an error."""
    if d == 0:
        return complex(np.nan, np.nan)
    return n / d


@njit(cache=True)
def transfer(s, g, tau, p, out):
    """Write every output's transfer function to the excitation at complex s into out (complex).

    At a root of det A (a pole) the values are nan, not an error.
    """
    P, Q = char_coeffs(p)
    NP, NQ = transfer_coeffs(p)
    E = g * cmath.exp(-s * tau)
    D = polyval(P, s) + E * polyval(Q, s)
    for k in range(NP.shape[0]):
        out[k] = ratio(polyval(NP[k], s) + E * polyval(NQ[k], s), D)
    return out


@njit(cache=True)
def frf(w, g, tau, p):
    """Frequency response H[k, j] of output k at s = i w[j] (w in rad/s), complex array.

    At a pole on the axis (e.g. s = 0 when g = -P(0)/Q(0)) the values are nan, not an error.
    """
    P, Q = char_coeffs(p)
    NP, NQ = transfer_coeffs(p)
    H = np.empty((NP.shape[0], w.shape[0]), dtype=np.complex128)
    for j in range(w.shape[0]):
        s = 1j * w[j]
        E = g * cmath.exp(-s * tau)
        D = polyval(P, s) + E * polyval(Q, s)
        for k in range(NP.shape[0]):
            H[k, j] = ratio(polyval(NP[k], s) + E * polyval(NQ[k], s), D)
    return H
'''


def _pretty(expr: sp.Expr) -> str:
    return sp.pretty(expr, use_unicode=False, wrap_line=False)


def _metadata(model: ModelDefinition, ls: LinearSystem, ch: Characteristic) -> str:
    def tup(items: list) -> str:
        return repr(tuple(items))

    pars = model.parameters
    lines = [
        f"MODEL_NAME = {model.name!r}",
        f"DESCRIPTION = {model.description!r}",
        f"PARAM_NAMES = {tup([str(x.symbol) for x in pars])}",
        f"PARAM_UNITS = {tup([x.unit for x in pars])}",
        f"PARAM_DEFAULTS = {tup([x.default for x in pars])}",
        f"PARAM_CONSTRAINTS = {tup([x.constraint for x in pars])}",
        f"PARAM_DESCRIPTIONS = {tup([x.description for x in pars])}",
        f"COORDINATES = {tup([str(c.symbol) for c in model.coordinates])}",
        f"COORDINATE_UNITS = {tup([c.unit for c in model.coordinates])}",
        f"OUTPUT_NAMES = {tup([o.name for o in model.outputs])}",
        f"OUTPUT_UNITS = {tup([o.unit for o in model.outputs])}",
        f"OUTPUT_ORDERS = {tup([o.order for o in model.outputs])}",
        f"OUTPUT_DESCRIPTIONS = {tup([o.description for o in model.outputs])}",
        f"EXCITATION = {model.excitation.name!r}",
        f"EXCITATION_UNIT = {model.excitation.unit!r}",
        f"GAIN_UNIT = {model.feedback.gain_unit!r}",
        f"FEEDBACK = {model.feedback.description!r}",
        f"N_DOF = {len(model.coordinates)}",
        f"DEGREE_P = {len(ch.P) - 1}",
        f"DEGREE_Q = {len(ch.Q) - 1}",
        f"P_SYMBOLIC = {tup([sp.sstr(c) for c in ch.P])}",
        f"Q_SYMBOLIC = {tup([sp.sstr(c) for c in ch.Q])}",
        f"P_LATEX = {tup([sp.latex(c) for c in ch.P])}",
        f"Q_LATEX = {tup([sp.latex(c) for c in ch.Q])}",
        f"P_PRETTY = {tup([_pretty(c) for c in ch.P])}",
        f"Q_PRETTY = {tup([_pretty(c) for c in ch.Q])}",
    ]
    return "\n".join(lines) + "\n"


def render(model: ModelDefinition, source: str) -> str:
    """The complete text of ``generated/<model>.py``."""
    ls = linear_system(model)
    ch = characteristic(ls)
    fo = first_order(ls)
    names: dict[sp.Symbol, str] = {par.symbol: f"p[{i}]" for i, par in enumerate(model.parameters)}
    n2 = 2 * len(model.coordinates)
    names.update({sp.Symbol(f"_y{i}"): f"y[{i}]" for i in range(n2)})
    names.update({sp.Symbol(f"_yd{i}"): f"yd[{i}]" for i in range(n2)})
    printer = KernelPrinter(names)
    table = "\n".join(
        f"    p[{i:<2}] {str(par.symbol):<6} {par.unit:<8} default {par.default:<10g} "
        f"{par.constraint:<5} {par.description}"
        for i, par in enumerate(model.parameters)
    )
    header = (
        f'"""Numeric kernels of model {model.name!r}: {model.description}.\n\n'
        f"Generated by `make generate` (halfcar_sym.codegen) from {source}.\n"
        "Do not edit by hand.\n\n"
        "Parameter array p (float64), in this order:\n"
        f"{table}\n"
        f"Gain g in {model.feedback.gain_unit}, delay tau in s, complex s in 1/s, w in rad/s.\n"
        '"""\n\n'
        "import cmath\n\n"
        "import numpy as np\n"
        "from numba import njit\n\n"
    )
    body = "\n\n".join(k.render(printer) for k in _kernels(ls, ch, fo))
    return header + _metadata(model, ls, ch) + "\n\n" + body + "\n" + _TEMPLATE_KERNELS
