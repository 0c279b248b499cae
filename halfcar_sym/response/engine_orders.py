"""Idle excitation by engine orders: frequencies, amplitudes over a speed range, force histories.

An engine order ``K`` is a force at ``K`` times the crankshaft rotation
frequency: ``f = K rpm / 60`` Hz.  An ``N``-cylinder ``k``-stroke engine fires
``N`` times per cycle of ``k / 2`` revolutions, so its firing order is
``2 N / k`` (a 4-cylinder 4-stroke engine: the 2nd order, 25 Hz at 750 rpm).

Amplitudes (N) are given per order at a reference speed ``rpm_ref``.  Over a
speed range they are either held (``scale_with_rpm=False``) or scaled as
``(rpm / rpm_ref)^2``, the growth of a rotating or reciprocating inertia force
with speed (``scale_with_rpm=True``).  An objective over a speed range is
taken at its worst speed on a grid (``speed_grid``, ``worst_case``).

The excitation's time history is ``F(t) = sum_k a_k cos(2 pi f_k t + phi_k)``
(phases ``phi_k`` in rad, default 0).  Pure numpy; errors name the arguments.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from halfcar_sym.core.errors import ComputationError, InputError, SizeLimitError

#: Strokes per cycle an engine may have.
STROKES = (2, 4)
#: Most speeds one grid may hold.
MAX_SPEEDS = 100_000
#: Default number of speeds in a grid over a range.
DEFAULT_SPEEDS = 101


def firing_order(cylinders: int, strokes: int = 4) -> float:
    """Firing order ``2 N / k`` of an ``N``-cylinder ``k``-stroke engine (firings per revolution)."""
    if isinstance(cylinders, bool) or not isinstance(cylinders, (int, np.integer)) or cylinders < 1:
        raise InputError(f"cylinders {cylinders!r}: need a whole number >= 1")
    if isinstance(strokes, bool) or strokes not in STROKES:
        raise InputError(f"strokes {strokes!r}: need 2 or 4")
    return 2.0 * int(cylinders) / int(strokes)


def _check_rpm(rpm: float, what: str = "rpm") -> float:
    """``rpm`` as a float if finite and > 0; else ``InputError`` naming ``what``."""
    try:
        v = float(rpm)
    except (TypeError, ValueError):
        raise InputError(f"{what} {rpm!r}: not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{what} {rpm!r}: need a finite speed > 0 rpm")
    return v


def order_frequency(order: float, rpm: float) -> float:
    """Frequency (Hz) of engine order ``order`` at ``rpm`` rev/min: ``order * rpm / 60``."""
    try:
        k = float(order)
    except (TypeError, ValueError):
        raise InputError(f"order {order!r}: not a number") from None
    if not (math.isfinite(k) and k > 0):
        raise InputError(f"order {order!r}: need a finite order > 0")
    return k * _check_rpm(rpm) / 60.0


def firing_frequency(rpm: float, cylinders: int, strokes: int = 4) -> float:
    """Firing frequency (Hz) of an ``N``-cylinder ``k``-stroke engine at ``rpm``: ``(2 N / k) rpm / 60``."""
    return order_frequency(firing_order(cylinders, strokes), rpm)


@dataclass(frozen=True)
class EngineOrder:
    """One order: ``order`` (multiple of the rotation frequency), force amplitude (N) at the reference speed."""

    order: float
    amplitude: float  # N


def parse_orders(text: str) -> tuple[EngineOrder, ...]:
    """``"K=AMPLITUDE,..."`` (e.g. ``"2=150,4=30"``) as orders in the given sequence; else ``InputError``.

    Each order must be finite and > 0 and appear once; each amplitude finite and >= 0 (N).
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError("orders: empty; need K=AMPLITUDE[,K=AMPLITUDE...]")
    out: list[EngineOrder] = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            raise InputError(f"orders {text!r}: an empty entry; need K=AMPLITUDE[,K=AMPLITUDE...]")
        key, sep, value = item.partition("=")
        if not sep:
            raise InputError(f"orders {text!r}: entry {item!r} is not K=AMPLITUDE")
        order = _number(key, f"orders {text!r}: order {key.strip()!r}")
        amplitude = _number(value, f"orders {text!r}: amplitude {value.strip()!r} of order {key.strip()}")
        out.append(EngineOrder(order, amplitude))
    return check_orders(out)


def _number(text: str, what: str) -> float:
    try:
        return float(text.strip())
    except ValueError:
        raise InputError(f"{what} is not a number") from None


def check_orders(orders: Sequence[EngineOrder]) -> tuple[EngineOrder, ...]:
    """``orders`` as a tuple if non-empty, each order finite > 0 and distinct, each amplitude finite >= 0."""
    if len(orders) == 0:
        raise InputError("orders: none given")
    seen: set[float] = set()
    for o in orders:
        if not (math.isfinite(o.order) and o.order > 0):
            raise InputError(f"orders: order {o.order!r} must be finite and > 0")
        if not math.isfinite(o.amplitude):
            raise InputError(f"orders: amplitude {o.amplitude!r} of order {o.order:g} must be finite")
        if o.amplitude < 0:
            raise InputError(f"orders: amplitude {o.amplitude:g} N of order {o.order:g} must be >= 0 "
                             "(a phase gives the sign)")
        if o.order in seen:
            raise InputError(f"orders: order {o.order:g} given twice")
        seen.add(o.order)
    return tuple(orders)


@dataclass(frozen=True)
class SpeedRange:
    """Engine speeds ``lo``..``hi`` in rpm (``lo == hi`` for one speed)."""

    lo: float
    hi: float

    @property
    def single(self) -> bool:
        """Whether the range is a single speed."""
        return self.lo == self.hi


def parse_rpm(text: str) -> SpeedRange:
    """``"R"`` (one speed) or ``"LO:HI"`` with ``0 < LO < HI`` (rpm); else ``InputError``."""
    if not isinstance(text, str) or not text.strip():
        raise InputError("rpm: empty; need R or LO:HI")
    lo_text, sep, hi_text = text.partition(":")
    lo = _check_rpm(_number(lo_text, f"rpm {text!r}: {lo_text.strip()!r}"), "rpm")
    if not sep:
        return SpeedRange(lo, lo)
    hi = _check_rpm(_number(hi_text, f"rpm {text!r}: {hi_text.strip()!r}"), "rpm")
    if hi <= lo:
        raise InputError(f"rpm {text!r}: need LO < HI")
    return SpeedRange(lo, hi)


def speed_grid(speeds: SpeedRange, points: int = DEFAULT_SPEEDS) -> np.ndarray:
    """Equally spaced speeds (rpm) over ``speeds``, both ends included; one speed for a single speed."""
    if speeds.single:
        return np.array([speeds.lo])
    n = int(points)
    if n < 2:
        raise InputError(f"points {points!r}: need at least 2 speeds over a range")
    if n > MAX_SPEEDS:
        raise SizeLimitError(f"points {n}: at most {MAX_SPEEDS} speeds")
    return np.linspace(speeds.lo, speeds.hi, n)


@dataclass(frozen=True)
class EngineExcitation:
    """Engine orders with amplitudes (N) at ``rpm_ref``, optionally scaled as ``(rpm/rpm_ref)^2``."""

    orders: tuple[EngineOrder, ...]
    rpm_ref: float
    scale_with_rpm: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "orders", check_orders(tuple(self.orders)))
        object.__setattr__(self, "rpm_ref", _check_rpm(self.rpm_ref, "rpm_ref"))

    def frequencies(self, rpm: float) -> np.ndarray:
        """Each order's frequency (Hz) at ``rpm``."""
        v = _check_rpm(rpm)
        return np.array([o.order * v / 60.0 for o in self.orders])

    def amplitudes(self, rpm: float) -> np.ndarray:
        """Each order's force amplitude (N) at ``rpm``."""
        scale = (_check_rpm(rpm) / self.rpm_ref) ** 2 if self.scale_with_rpm else 1.0
        return np.array([o.amplitude * scale for o in self.orders])

    def frequency_span(self, speeds: SpeedRange) -> tuple[float, float]:
        """Lowest and highest order frequency (Hz) over ``speeds``."""
        k = [o.order for o in self.orders]
        return min(k) * speeds.lo / 60.0, max(k) * speeds.hi / 60.0

    def force(self, rpm: float, t: np.ndarray, phases: Sequence[float] | None = None) -> np.ndarray:
        """``F(t) = sum_k a_k cos(2 pi f_k t + phi_k)`` (N) at ``rpm``, times ``t`` in s, phases in rad (default 0)."""
        tt = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(tt)):
            raise InputError("t: every time must be finite")
        phi = np.zeros(len(self.orders)) if phases is None else np.asarray(phases, dtype=float)
        if phi.shape != (len(self.orders),):
            raise InputError(f"phases: need one phase per order ({len(self.orders)}), got shape {phi.shape}")
        if not np.all(np.isfinite(phi)):
            raise InputError("phases: every phase must be finite")
        out = np.zeros_like(tt)
        for f, a, p in zip(self.frequencies(rpm), self.amplitudes(rpm), phi):
            out += a * np.cos(2.0 * np.pi * f * tt + p)
        return out


def firing_excitation(cylinders: int, rpm_ref: float, amplitude: float = 1.0, strokes: int = 4,
                      scale_with_rpm: bool = False) -> EngineExcitation:
    """The firing order alone, ``amplitude`` N at ``rpm_ref`` (1 N: responses per unit force)."""
    return EngineExcitation((EngineOrder(firing_order(cylinders, strokes), float(amplitude)),), rpm_ref, scale_with_rpm)


def band_including(band_hz: tuple[float, float], span_hz: tuple[float, float]) -> tuple[float, float]:
    """The band ``(lo, hi)`` (Hz) widened just enough to hold ``span_hz`` (the orders' frequencies)."""
    return min(float(band_hz[0]), float(span_hz[0])), max(float(band_hz[1]), float(span_hz[1]))


def worst_case(objective: Callable[[float], float], speeds: np.ndarray) -> tuple[float, float]:
    """``(rpm, value)`` where ``objective(rpm)`` is largest over ``speeds`` (rpm).

    A non-finite value at any speed is a ``ComputationError``: no worst case can be had.
    """
    grid = np.asarray(speeds, dtype=float)
    if grid.ndim != 1 or grid.size == 0:
        raise InputError("speeds: need a non-empty 1-D grid of speeds")
    best_rpm, best = math.nan, -math.inf
    for rpm in grid:
        value = float(objective(float(rpm)))
        if not math.isfinite(value):
            raise ComputationError(f"objective at {rpm:g} rpm is {value}: no worst case over the speeds")
        if value > best:
            best_rpm, best = float(rpm), value
    return best_rpm, best
