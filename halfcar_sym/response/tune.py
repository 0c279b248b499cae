"""Notch tuning: every ``(g, tau)`` that puts a zero of one output's transfer at a frequency.

For a single-loop model the transfer of output ``k`` is
``H_k(s) = (NP_k(s) + E NQ_k(s)) / (P(s) + E Q(s))`` with ``E = g e^{-s tau}``.
It vanishes at ``s = i w`` exactly when ``E = E* = -NP_k(i w) / NQ_k(i w)``.
A real gain and a delay ``tau >= 0`` reach ``E*`` on two families of branches:
``g = +|E*|`` with ``w tau = -arg(E*) (mod 2 pi)`` and ``g = -|E*|`` with
``w tau = -arg(-E*) (mod 2 pi)``; each family repeats every ``2 pi / w`` in
``tau``.  Every branch up to the delay bound is listed with its stability (the
exact D-subdivision count, and the rightmost roots by collocation checked
against it), its spectral abscissa and its notch depth; the answer is the
stable branch with the shortest delay.

The numerator ``NP_k + E NQ_k`` is itself a quasi-polynomial whose root at
``i w`` is the notch: the "zero dynamics" (for a delayed resonator, the
absorber on a fixed base), marginal by construction.  Its number of roots with
``Re s > 0`` besides the notch pair is reported too.

Units: ``F`` in Hz, ``w`` in rad/s, delays in s, gains in the model's gain unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from halfcar_sym.core import limits
from halfcar_sym.core.errors import InputError, ModelError
from halfcar_sym.core.interpret import interpreted
from halfcar_sym.core.loader import Model
from halfcar_sym.response.frf import transfer_on_axis
from halfcar_sym.stability.crossing import count_at
from halfcar_sym.stability.polynomials import trim
from halfcar_sym.stability.roots import rightmost_roots

#: Default upper bound of the delays searched (s).
DEFAULT_DELAY_BOUND = 0.2
#: Most branches one request may list (two families, ``tau_max F`` branches each).
MAX_BRANCHES = 2000
#: Coefficients of ``NQ_k`` below this fraction of ``NP_k``'s largest: the feedback does not reach the output.
NEGLIGIBLE = 1e-14
#: Relative size of a rounding-level residual: the numerical zero of a notch (``notch_depth_db``'s floor).
ROUNDING = 8 * np.finfo(np.float64).eps
#: Relative delay step either side of a branch at which the zero dynamics are counted.
NEARBY = 1e-9


@dataclass(frozen=True)
class Branch:
    """One ``(g, tau)`` with a zero of the output at the frequency, and what it does."""

    gain: float
    delay: float
    stable: bool
    spectral_abscissa: float
    unstable_count: int
    notch_depth_db: float
    zero_dynamics_unstable: int

    def as_json(self) -> dict:
        return {
            "gain": self.gain, "delay": self.delay, "stable": self.stable,
            "spectral_abscissa": self.spectral_abscissa, "unstable_count": self.unstable_count,
            "notch_depth_db": self.notch_depth_db, "zero_dynamics_unstable": self.zero_dynamics_unstable,
        }


@dataclass(frozen=True)
class TuneResult:
    """Every branch up to the delay bound, shortest delay first, and the chosen one (``None``: none stable)."""

    output: str
    frequency_hz: float
    delay_bound: float
    target: complex  # E* = g e^{-i w tau} at the notch
    branches: tuple[Branch, ...]
    chosen: Branch | None


def _numerator(model: Model, p: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    NP, NQ = model.kernels.transfer_coeffs(p)
    a, b = np.asarray(NP[k], dtype=np.float64), np.asarray(NQ[k], dtype=np.float64)
    if not np.any(np.abs(b) > NEGLIGIBLE * np.max(np.abs(a))):
        raise InputError(
            f"output {model.output_names[k]!r}: the feedback does not enter its transfer's numerator "
            "(it is the signal the loop feeds back, or beyond its reach), so no gain and delay can zero it"
        )
    return a, b


def notch_target(model: Model, p: np.ndarray, output: str, frequency_hz: float) -> complex:
    """``E* = g e^{-i w tau}`` that zeroes ``output`` at ``frequency_hz``."""
    if not (math.isfinite(frequency_hz) and frequency_hz > 0.0):
        raise InputError(f"frequency must be finite and > 0 Hz, got {frequency_hz!r}")
    a, b = _numerator(model, p, model.output_index(output))
    s = 2j * math.pi * frequency_hz
    nq = np.polyval(b, s)
    if nq == 0:
        raise InputError(f"output {output!r}: the feedback's part of the numerator vanishes at {frequency_hz:g} Hz")
    return complex(-np.polyval(a, s) / nq)


def branch_points(target: complex, w: float, delay_bound: float) -> list[tuple[float, float]]:
    """Every ``(g, tau)``, ``0 <= tau <= delay_bound``, with ``g e^{-i w tau} = target``, shortest delay first."""
    period = 2.0 * math.pi / w
    count = 2 * (math.floor(delay_bound / period) + 1)
    if count > MAX_BRANCHES:
        raise limits.SizeLimitError(
            f"delay bound {delay_bound:g} s at {w / (2 * math.pi):g} Hz gives {count} branches, more than "
            f"{MAX_BRANCHES}; lower the delay bound"
        )
    points = []
    for g in (abs(target), -abs(target)):
        first = (-np.angle(target / g)) % (2.0 * math.pi) / w
        points += [(g, first + j * period) for j in range(count) if first + j * period <= delay_bound]
    return sorted(points, key=lambda gt: (gt[1], gt[0]))


def _depth_db(model: Model, p: np.ndarray, k: int, g: float, tau: float, w: float) -> float:
    """``20 log10 |H_k(i w)| / |H_k passive(i w)|``, the controlled amplitude floored at its rounding level."""
    omega = np.array([w])
    controlled = abs(transfer_on_axis(model, p, g, tau, omega)[k, 0])
    passive = abs(transfer_on_axis(model, p, 0.0, 0.0, omega)[k, 0])
    a, b = _numerator(model, p, k)
    P, Q = model.kernels.char_coeffs(p)
    s = 1j * w
    scale = (abs(np.polyval(a, s)) + abs(g) * abs(np.polyval(b, s))) / abs(
        np.polyval(P, s) + g * np.exp(-s * tau) * np.polyval(Q, s))
    return 20.0 * math.log10(max(controlled, ROUNDING * scale) / passive)


def tune(model: Model, p: np.ndarray, output: str, frequency_hz: float,
         delay_bound: float = DEFAULT_DELAY_BOUND) -> TuneResult:
    """Every notch branch of ``output`` at ``frequency_hz`` up to ``delay_bound`` (s), and the best stable one."""
    if not hasattr(model.kernels, "transfer_coeffs"):
        raise ModelError(f"model {model.name}: tune needs a single-loop model (one gain, one delayed displacement)")
    if not (math.isfinite(delay_bound) and delay_bound > 0.0):
        raise InputError(f"delay_bound must be finite and > 0 s, got {delay_bound!r}")
    target = notch_target(model, p, output, frequency_hz)
    k = model.output_index(output)
    w = 2.0 * math.pi * frequency_hz
    a, b = _numerator(model, p, k)
    scale = np.max(np.abs(a))
    NPk, NQk = trim(a / scale), trim(b / scale)
    branches = []
    for g, tau in branch_points(target, w, delay_bound):
        roots = rightmost_roots(model, p, g, tau, count=2, compiled=False)
        branches.append(Branch(
            gain=float(g), delay=float(tau), stable=roots.stable, spectral_abscissa=roots.spectral_abscissa,
            unstable_count=roots.counted, notch_depth_db=_depth_db(model, p, k, g, tau, w),
            zero_dynamics_unstable=_zero_dynamics_unstable(NPk, NQk, g, tau),
        ))
    chosen = next((br for br in branches if br.stable), None)
    return TuneResult(output, float(frequency_hz), float(delay_bound), target, tuple(branches), chosen)


def _zero_dynamics_unstable(NP: np.ndarray, NQ: np.ndarray, g: float, tau: float) -> int:
    """Roots of ``NP + g e^{-s tau} NQ`` with ``Re s > 0`` besides the notch pair on the axis (-1: no exact count).

    The pair crosses the axis at ``tau`` itself, so the exact count is taken just before and
    just after it; the smaller leaves the pair out.
    """
    if NP.shape[0] <= NQ.shape[0] or NP.shape[0] < 2:
        return -1  # not a retarded quasi-polynomial: no exact count
    step = NEARBY * max(tau, 1e-300)
    count = interpreted(count_at)  # a few counts per branch: nothing to compile
    counts = [int(count(NP, NQ, float(g), float(t))) for t in (max(tau - step, 0.0), tau + step)]
    return min(counts)
