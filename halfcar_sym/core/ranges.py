"""Whether a parameter set's numbers fit in float64: overflow and underflow of the characteristic coefficients.

Every analysis works on the coefficients of ``P`` and ``Q`` (``det A = P + g e^{-s tau} Q``)
and on ``|P(i w)|^2`` and ``|Q(i w)|^2`` (the crossing polynomial ``|P|^2 - g^2 |Q|^2``
multiplies coefficients in pairs).  A parameter set is in range when all of these
are finite and the leading coefficients ``P_0 = det M`` and ``P_0^2`` are normal
(non-zero) numbers; otherwise the model either overflows or degenerates (its degree
drops), and ``ParameterError`` names the parameter(s) responsible.  For the
half-car this admits e.g. ``ke`` from 0 to about ``1e144`` N/m and the three
masses together down to about ``1e-50`` kg (the others at Table 1).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from halfcar_sym.core.errors import ParameterError

#: Smallest normal float64: a leading coefficient below it has underflowed.
TINY = float(np.finfo(np.float64).tiny)


def square_magnitude(c: np.ndarray) -> np.ndarray:
    """Coefficients in ``z = w^2`` of ``|c(i w)|^2`` (highest first), numpy only."""
    c = np.asarray(c, dtype=np.float64)
    n = c.size - 1
    flip = np.array([(-1.0) ** (n - k) for k in range(n + 1)])  # c(-s)
    prod = np.polymul(c, c * flip)  # c(s) c(-s): even powers only, degree 2n
    even = prod[::2]  # s^(2n), s^(2n-2), ..., s^0
    sign = np.array([(-1.0) ** (n - j) for j in range(n + 1)])  # s^(2m) = (-z)^m
    return even * sign


def coefficient_problem(P: np.ndarray, Q: np.ndarray) -> str | None:
    """Why ``P``, ``Q`` (highest first) cannot be analysed in float64, or ``None`` if they can."""
    P = np.asarray(P, dtype=np.float64)
    Q = np.asarray(Q, dtype=np.float64)
    for name, c in (("P", P), ("Q", Q)):
        bad = np.nonzero(~np.isfinite(c))[0]
        if bad.size:
            return f"the characteristic coefficient {name}[{bad[0]}] overflows to {float(c[bad[0]])!r}"
    if abs(P[0]) < TINY:
        return f"the leading coefficient P[0] = det M underflows to {float(P[0]):.3g}: the model degenerates"
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        pp, qq = square_magnitude(P), square_magnitude(Q)
    for name, c in (("|P(i w)|^2", pp), ("|Q(i w)|^2", qq)):
        if not np.all(np.isfinite(c)):
            return f"the coefficients of {name} overflow"
    if abs(pp[0]) < TINY:
        return f"the leading coefficient P[0]^2 = {float(P[0]):.3g}^2 of |P(i w)|^2 underflows: the model degenerates"
    return None


def culprits(
    names: tuple[str, ...], p: np.ndarray, defaults: np.ndarray, fails: Callable[[np.ndarray], bool]
) -> list[int]:
    """Indices of the parameters whose return to the default alone cures ``fails``.

    If no single parameter does, all those that differ from their defaults.
    """
    changed = [i for i in range(len(names)) if p[i] != defaults[i]]
    cures = []
    for i in changed:
        trial = p.copy()
        trial[i] = defaults[i]
        if not fails(trial):
            cures.append(i)
    return cures or changed


def range_error(
    names: tuple[str, ...], p: np.ndarray, defaults: np.ndarray, reason: str, fails: Callable[[np.ndarray], bool]
) -> ParameterError:
    """``ParameterError`` naming the responsible parameters (``ke = 1e+300``) and ``reason``."""
    which = culprits(names, p, defaults, fails)
    named = ", ".join(f"{names[i]} = {p[i]:g}" for i in which)
    subject = f"parameter{'s' if len(which) > 1 else ''} {named}" if which else "the default parameters"
    return ParameterError(f"{subject} out of range: {reason}")


def check_range(names: tuple[str, ...], p: np.ndarray, defaults: np.ndarray, coefficients) -> None:
    """``ParameterError`` if the characteristic coefficients of ``p`` overflow or degenerate.

    ``coefficients(p) -> (P, Q)`` is the model's ``char_coeffs`` kernel.
    """

    def problem(q: np.ndarray) -> str | None:
        return coefficient_problem(*coefficients(q))

    reason = problem(p)
    if reason is not None:
        raise range_error(names, p, defaults, reason, lambda q: problem(q) is not None)
