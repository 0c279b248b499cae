"""Routh-Hurwitz at ``tau = 0`` with the gain ``g`` kept symbolic: ``P(s) + g Q(s)``.

Each coefficient ``a_i(g) = P_i + g Q_i`` is a polynomial of degree 1 in ``g``.
The Routh array is built fraction-free: row ``k`` holds polynomials ``R_k[j](g)``
with

    R_k[j] = (R_{k-1}[0] R_{k-2}[j+1] - R_{k-2}[0] R_{k-1}[j+1]) / D_{k-3},

``D_m = R_m[0]`` (``m >= 1``), ``D_{-1} = D_0 = 1``; the divisions are exact, and the
ordinary Routh entry is the rational function ``r_k[j] = R_k[j] / D_{k-1}``.  The
first column's numerators ``D_k`` are the Hurwitz determinants, so the system
is stable exactly where ``a_0 > 0`` and ``D_1, ..., D_{n-1} > 0`` and ``a_n > 0``
(``D_n = a_n D_{n-1}``).  The sign analysis on the ``g`` line is exact up to
rounding: every real root of every condition is isolated and each piece
between them is tested at an interior point.  Numeric polynomial arithmetic
only (numpy), in a scaled gain ``u = g / g_scale``; no SymPy at run time.

``g_scale`` is the power of two nearest the median of ``|P_i / Q_i|`` (the gain at
which the two parts of a coefficient are alike), so scaling is exact and one
atypical coefficient (``ke -> 0`` makes ``P(0)`` tiny) cannot throw the others
out of balance.  If the products overflow float64 (huge stiffness: ``a6 D4`` and
the like), the analysis is repeated on coefficients balanced by exact powers of
two (a common factor and a frequency scaling ``s = 2^-t s'``, neither of which
changes the stable gains or any rounding) and reported in the original scale;
entries that do not fit in float64 even so raise ``InputError``
(``ParameterError`` naming the parameters from ``routh_analysis``).

Coefficient order.  ``P`` and ``Q`` (polynomials in ``s``) come highest degree first, as
everywhere in the package; the polynomials in ``g`` here (entries, conditions) are
ascending, ``numpy.polynomial``'s order and the order the commands print (``a + b g +
c g^2``; JSON ``"coefficient_order": "ascending powers of g"``).  They stay ascending on
purpose: forming the same products highest first sums their terms in the other order,
which changes the last bit of about one product in ten (measured on the three models at
random parameters), and with it digits that ``routh --json`` and the report print.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as npoly

from halfcar_sym.core.errors import ComputationError, InputError, ModelError
from halfcar_sym.core.interpret import interpreted
from halfcar_sym.core.loader import Model
from halfcar_sym.core.ranges import range_error
from halfcar_sym.stability.polynomials import real_roots, root_bound

#: Coefficients below this times the largest (per polynomial) are rounding noise.
NOISE = 1e-12
#: A product of non-zero entries smaller than this has lost more than noise to underflow.
UNDERFLOW = float(np.finfo(np.float64).tiny) / NOISE


@dataclass(frozen=True)
class RouthCondition:
    """One stability condition ``f(g) > 0``: a Routh first-column entry's numerator (ascending coefficients in g)."""

    name: str  # e.g. "a0", "D1", ..., "D5", "a6"
    meaning: str
    coefficients: np.ndarray  # ascending powers of g


@dataclass(frozen=True)
class IntervalEnd:
    """A finite end of a stable gain interval and the condition(s) that vanish there."""

    gain: float
    conditions: tuple[str, ...]
    meaning: str
    frequency: float | None  # rad/s of the imaginary root pair there (None for s = 0)

    def as_json(self) -> dict:
        """``{"gain", "conditions", "meaning", "frequency"}``."""
        return {"gain": self.gain, "conditions": list(self.conditions), "meaning": self.meaning,
                "frequency": self.frequency}


@dataclass(frozen=True)
class RouthResult:
    """Routh array (rational functions of ``g``), the conditions, and the exact stable ``g`` intervals."""

    degree: int
    numerators: list[list[np.ndarray]]  # R_k[j], ascending coefficients in g
    denominators: list[np.ndarray]  # D_{k-1} of row k (so r_k[j] = R_k[j] / D_{k-1})
    conditions: list[RouthCondition]
    intervals: list[tuple[float | None, float | None]]
    ends: list[tuple[IntervalEnd | None, IntervalEnd | None]]
    degenerate: str | None  # a first-column numerator vanishing for every g, if any

    def as_json(self) -> dict:
        """Intervals, their ends, the conditions and the array (coefficients in ascending powers of g)."""
        n = self.degree
        return {
            "intervals": [list(iv) for iv in self.intervals],
            "ends": [{"lo": _end_json(lo), "hi": _end_json(hi)} for lo, hi in self.ends],
            "conditions": [
                {"name": c.name, "meaning": c.meaning, "coefficients": c.coefficients.tolist()} for c in self.conditions
            ],
            "routh_array": [
                {"power": n - k, "numerators": [np.asarray(c).tolist() for c in row],
                 "denominator": np.asarray(self.denominators[k]).tolist()}
                for k, row in enumerate(self.numerators)
            ],
            "coefficient_order": "ascending powers of g",
            "degenerate": self.degenerate,
        }


def _end_json(end: IntervalEnd | None) -> dict | None:
    return None if end is None else end.as_json()


class RouthOverflow(InputError):
    """The Routh array of these coefficients leaves the float64 range (overflow or underflow)."""


def gain_exponent(P: np.ndarray, Q: np.ndarray) -> int:
    """``m`` with ``2^m`` nearest the median of ``|P_i / Q_i|`` over the aligned coefficients where both are non-zero.

    ``0`` if there is no such pair.  A power of two makes ``u = g / 2^m`` exact.
    """
    qa = np.zeros(P.size)
    qa[P.size - Q.size :] = Q
    both = (P != 0) & (qa != 0)
    if not np.any(both):
        return 0
    logs = np.log2(np.abs(P[both])) - np.log2(np.abs(qa[both]))
    return int(np.round(np.median(logs)))


def balance_exponents(P: np.ndarray) -> tuple[int, int]:
    """``(c, t)``: coefficient ``i`` of ``P`` scaled by ``2^(c + t (n - i))`` is at most about 1 in size.

    ``2^-t`` is the power of two nearest ``max_k |P_k / P_0|^(1/k)`` (a bound on the
    roots' size: the frequency scaling ``s = 2^-t s'``), and ``2^c`` nearest ``1 / |P_0|``.
    Neither changes which gains are stable, and powers of two change no rounding.
    """
    n = P.size - 1
    k = np.arange(1, n + 1)
    nz = P[1:] != 0
    if n == 0 or not np.any(nz):
        t = 0
    else:
        t = int(np.round(np.max((np.log2(np.abs(P[1:][nz])) - np.log2(abs(P[0]))) / k[nz])))
    c = -int(np.round(np.log2(abs(P[0])))) - t * n
    return c, t


def entry_exponents(n: int, n_rows: int) -> list[list[tuple[int, int]]]:
    """``(a, b)`` per fraction-free entry ``R_k[j]``: it scales by ``2^(a c + b t)``.

    That is when ``P_i`` and ``Q_i`` scale by ``2^(c + t (n - i))``.

    Row 0 holds ``a_{2j}`` (``(1, n - 2j)``), row 1 ``a_{2j+1}``; row ``k`` multiplies
    entries of rows ``k-1`` and ``k-2`` and divides by ``R_{k-3}[0]`` (from ``k = 4``).
    """
    width = n // 2 + 1
    rows = [[(1, n - 2 * j) for j in range(width + 1)], [(1, n - 1 - 2 * j) for j in range(width + 1)]]
    for k in range(2, n_rows):
        a1, b1 = rows[k - 1][0]
        div = rows[k - 3][0] if k >= 4 else (0, 0)
        rows.append([(a1 + rows[k - 2][j + 1][0] - div[0], b1 + rows[k - 2][j + 1][1] - div[1]) for j in range(width)]
                    + [(0, 0)])
    return [row[:width] for row in rows[:n_rows]]


def _ldexp(x: np.ndarray, exponent) -> np.ndarray:
    """``x 2^exponent``, exact; ``FloatingPointError`` if a value leaves the float64 range."""
    out = np.ldexp(x, exponent)
    if not np.all(np.isfinite(out)) or np.any((out == 0) & (x != 0)):
        raise FloatingPointError("overflow or underflow in scaling")
    return out


def _trim(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, dtype=float)
    if not np.all(np.isfinite(c)):  # np.convolve does not always raise on overflow
        raise FloatingPointError("overflow in the Routh array")
    if c.size == 0:
        return np.zeros(1)
    big = np.max(np.abs(c))
    if big == 0.0:
        return np.zeros(1)
    keep = np.nonzero(np.abs(c) > NOISE * big)[0]
    return c[: keep[-1] + 1].copy()


def _exact_div(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """``num / den`` for polynomials known to divide exactly (ascending coefficients)."""
    den = _trim(den)
    if den.size == 1:
        return num / den[0]
    quot, rem = npoly.polydiv(num, den)
    scale = np.max(np.abs(num)) if num.size else 1.0
    if rem.size and np.max(np.abs(rem)) > 1e-6 * scale:
        raise ComputationError("Routh fraction-free division left a remainder")
    return quot


def routh_rows(P: np.ndarray, Q: np.ndarray, g_scale: float = 1.0) -> tuple[list[list[np.ndarray]], str | None]:
    """Fraction-free Routh rows ``R_k[j]`` in ``u = g / g_scale`` (ascending coefficients), and a degeneracy note.

    ``P``, ``Q``: coefficients highest degree first, ``deg Q <= deg P``.  The note names
    the first-column numerator ``D_k`` that vanishes for every ``g`` (then no ``g`` is stable).
    """
    n = P.size - 1
    qa = np.zeros(n + 1)
    qa[n + 1 - Q.size :] = Q
    coeffs = [np.array([P[i], g_scale * qa[i]]) for i in range(n + 1)]
    width = n // 2 + 1
    zero = np.zeros(1)
    rows = [
        [_trim(coeffs[2 * j]) if 2 * j <= n else zero for j in range(width)],
        [_trim(coeffs[2 * j + 1]) if 2 * j + 1 <= n else zero for j in range(width)],
    ]
    for k in range(2, n + 1):
        prev2, prev1 = rows[k - 2], rows[k - 1]
        div = np.ones(1) if k <= 3 else rows[k - 3][0]
        new = []
        for j in range(width):
            a = prev2[j + 1] if j + 1 < width else zero
            b = prev1[j + 1] if j + 1 < width else zero
            t1, t2 = npoly.polymul(prev1[0], a), npoly.polymul(prev2[0], b)
            for x, y, prod in ((prev1[0], a, t1), (prev2[0], b, t2)):
                if np.any(x) and np.any(y) and np.max(np.abs(prod)) < UNDERFLOW:
                    raise FloatingPointError("underflow in the Routh array")  # np.convolve sets no flag
            num = npoly.polysub(t1, t2)
            size = max(np.max(np.abs(t1)), np.max(np.abs(t2)))
            entry = _exact_div(num, div)
            if j == 0 and size > 0 and np.max(np.abs(num)) <= NOISE * size:
                entry = np.zeros(1)
            new.append(_trim(entry))
        rows.append(new)
        if k < n and not np.any(new[0]):
            return rows, f"D{k}"
    if not np.any(rows[1][0]):
        return rows, "D1"
    return rows, None


def _eval(c: np.ndarray, u: float) -> float:
    return float(npoly.polyval(u, c))


def _real_roots_ascending(c: np.ndarray) -> np.ndarray:
    c = _trim(c)
    if c.size < 2:
        return np.empty(0)
    if c.size == 2:  # a linear condition: its root exactly rounded (a0 and a_n)
        return np.array([-c[0] / c[1] + 0.0])
    desc = c[::-1].copy()  # a few polynomials per analysis: interpreted, nothing to compile
    bound = interpreted(root_bound)(desc) * 1.0000001 + 1e-300
    roots, _ = interpreted(real_roots)(desc, -bound, bound)
    return np.asarray(roots)


def routh_analysis(model: Model, p: np.ndarray) -> RouthResult:
    """The Routh array of the model's ``P + g Q`` with ``g`` symbolic, and the exact intervals of stable ``g``."""
    try:
        return routh_from_coefficients(*model.kernels.char_coeffs(p))
    except RouthOverflow as exc:

        def fails(q: np.ndarray) -> bool:
            try:
                routh_from_coefficients(*model.kernels.char_coeffs(q))
            except RouthOverflow:
                return True
            return False

        raise range_error(model.param_names, p, model.defaults, str(exc), fails) from None


def routh_from_coefficients(P: np.ndarray, Q: np.ndarray) -> RouthResult:
    """Routh analysis of ``P(s) + g Q(s)`` (coefficients highest degree first, ``P[0] != 0``).

    ``RouthOverflow`` if the array's products overflow float64.
    """
    P = np.asarray(P, dtype=float)
    Q = np.asarray(Q, dtype=float)
    if Q.size > P.size:
        raise ModelError("deg Q > deg P: not a retarded system")
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(Q))):
        raise RouthOverflow("the characteristic coefficients are not finite")
    for c, t in ((0, 0), balance_exponents(P)):  # as given; balanced if that overflows
        try:
            with np.errstate(over="raise", invalid="raise", divide="raise", under="ignore"):
                return _routh(P, Q, c, t)
        except FloatingPointError:
            continue
    raise RouthOverflow("the Routh array's entries leave the float64 range (overflow or underflow)")


def _routh(P: np.ndarray, Q: np.ndarray, c: int, t: int) -> RouthResult:
    """The analysis on coefficients scaled by ``2^(c + t (n - i))`` (exact), reported in the original scale."""
    n = P.size - 1
    m = gain_exponent(P, Q)
    g_scale = float(np.ldexp(1.0, m))
    qa = np.zeros(n + 1)
    qa[n + 1 - Q.size :] = Q
    shift = c + t * (n - np.arange(n + 1))
    Pb, qb = _ldexp(P, shift), _ldexp(qa, shift)
    rows, degenerate = routh_rows(Pb, qb[n + 1 - Q.size :], g_scale)
    exps = entry_exponents(n, len(rows))

    def to_g(poly: np.ndarray, exponent: tuple[int, int]) -> np.ndarray:
        """A balanced polynomial in ``u`` as the original one in ``g``."""
        return _ldexp(poly, -m * np.arange(poly.size) - (exponent[0] * c + exponent[1] * t))

    numerators = [[to_g(poly, exps[k][j]) for j, poly in enumerate(row)] for k, row in enumerate(rows)]
    denominators = [np.ones(1), np.ones(1)] + [to_g(rows[k - 1][0], exps[k - 1][0]) for k in range(2, len(rows))]
    # conditions in u (balanced): a0 > 0, D_1..D_{n-1} > 0, a_n > 0
    conds_u = [("a0", "leading coefficient P_0 + g Q_0", _trim(np.array([Pb[0], g_scale * qb[0]])), exps[0][0])]
    for k in range(1, min(n, len(rows))):
        meaning = "Hurwitz determinant: zero when a root pair is at s = +-i w" if k == n - 1 else "Hurwitz determinant"
        conds_u.append((f"D{k}", meaning, rows[k][0], exps[k][0]))
    constant = _trim(np.array([Pb[-1], g_scale * qb[-1]]))
    conds_u.append((f"a{n}", "constant term P(0) + g Q(0): zero when s = 0 is a root", constant, (1, 0)))
    conditions = [RouthCondition(name, meaning, to_g(poly, e)) for name, meaning, poly, e in conds_u]
    conds_u = [(name, meaning, poly) for name, meaning, poly, _ in conds_u]
    if degenerate is not None:
        return RouthResult(n, numerators, denominators, conditions, [], [], degenerate)
    breaks = np.unique(np.concatenate([_real_roots_ascending(c) for _, _, c in conds_u] + [np.empty(0)]))
    edges = [-math.inf, *breaks.tolist(), math.inf]
    pieces = []
    for a, b in zip(edges[:-1], edges[1:]):
        if math.isinf(a) and math.isinf(b):
            u = 0.0
        elif math.isinf(a):
            u = b - max(1.0, abs(b))
        elif math.isinf(b):
            u = a + max(1.0, abs(a))
        else:
            u = 0.5 * (a + b)
        pieces.append((a, b, all(_eval(c, u) > 0 for _, _, c in conds_u)))
    intervals: list[tuple[float | None, float | None]] = []
    ends: list[tuple[IntervalEnd | None, IntervalEnd | None]] = []
    i = 0
    while i < len(pieces):
        if not pieces[i][2]:
            i += 1
            continue
        lo = pieces[i][0]
        while i + 1 < len(pieces) and pieces[i + 1][2]:
            i += 1
        hi = pieces[i][1]
        intervals.append(tuple(None if math.isinf(x) else float(x * g_scale) for x in (lo, hi)))
        ends.append((_end(lo, conds_u, P, Q, g_scale), _end(hi, conds_u, P, Q, g_scale)))
        i += 1
    return RouthResult(n, numerators, denominators, conditions, intervals, ends, None)


def _end(u: float, conds_u, P: np.ndarray, Q: np.ndarray, g_scale: float) -> IntervalEnd | None:
    if math.isinf(u):
        return None
    scale_u = max(1.0, abs(u))
    names = []
    for name, _, c in conds_u:
        size = float(np.sum(np.abs(c) * scale_u ** np.arange(c.size)))
        if abs(_eval(c, u)) <= 1e-9 * size:
            names.append(name)
    g = float(u * g_scale)
    roots = np.roots(np.polyadd(P, g * Q))
    nearest = roots[np.argmin(np.abs(roots.real))]
    n = P.size - 1
    if f"a{n}" in names:
        return IntervalEnd(g, tuple(names), "s = 0 is a root (P(0) + g Q(0) = 0)", None)
    return IntervalEnd(g, tuple(names), "a root pair on the imaginary axis", float(abs(nearest.imag)))


def format_polynomial(c: np.ndarray, var: str = "g") -> str:
    """``c`` (ascending coefficients) as text, e.g. ``1.2e+05 + 3.4 g + 5.6e-02 g^2``."""
    terms = []
    for k, v in enumerate(c):
        if v == 0:
            continue
        power = "" if k == 0 else (f" {var}" if k == 1 else f" {var}^{k}")
        terms.append(f"{v:.6g}{power}")
    return " + ".join(terms).replace("+ -", "- ") if terms else "0"
