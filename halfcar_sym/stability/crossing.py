"""Crossing curves of ``P(s) + g e^{-s tau} Q(s)`` on the imaginary axis (the paper's frequency scanning).

A root ``s = i w`` (``w > 0``) needs ``e^{-i w tau} = -P(i w) / (g Q(i w))``, so

* modulus: ``|P(i w)| = |g| |Q(i w)|``, i.e. ``g = +-G(w) = +-|P(i w) / Q(i w)|``, or, for a
  given ``g``, ``z = w^2`` a positive root of the crossing polynomial ``c(z) = |P|^2 - g^2 |Q|^2``;
* phase: ``tau = T_k(w) = (theta + 2 pi k) / w``, ``theta = arg(-g Q(i w) / P(i w))`` taken in ``[0, 2 pi)``.

A pair of roots crosses at every ``T_k`` in the direction ``sign Re(ds/dtau) = sign c'(z)``
(Cooke and van den Driessche), the same for every ``k``; a double root of ``c`` is a
tangency (no net change).  ``s = 0`` is a root, for every ``tau``, exactly when
``g = -P(0)/Q(0)``.  Below the smallest ``G(w)`` on ``w > 0`` (the delay-independent
gain) no root crosses at any delay.  Frequencies in rad/s, delays in s, gains in the
model's gain unit.
"""

from __future__ import annotations

import cmath
import functools
import math
from dataclasses import dataclass

import numpy as np

from halfcar_sym.core import jit, limits
from halfcar_sym.core.errors import InputError, ModelError
from halfcar_sym.core.interpret import interpreted
from halfcar_sym.core.loader import Model
from halfcar_sym.stability.polynomials import (
    derivative,
    horner,
    horner_abs,
    horner_complex,
    linear_combination,
    real_roots,
    root_bound,
    routh_count,
    square_magnitude,
)
from halfcar_sym.stability.sorting import stable_order

TWO_PI = 2.0 * math.pi
#: |Q(i w)| and |P(i w)| both below this (relative to their term sizes) means a common root on the axis.
COMMON_ROOT = 1e-10


@jit.kernel
def crossing_polynomials(P, Q):
    """``|P(i w)|^2`` and ``|Q(i w)|^2`` as polynomials in ``z = w^2``, the second padded to the first's length."""
    pp = square_magnitude(P)
    qq0 = square_magnitude(Q)
    qq = np.zeros(pp.shape[0])
    off = pp.shape[0] - qq0.shape[0]
    for k in range(qq0.shape[0]):
        qq[off + k] = qq0[k]
    return pp, qq


@jit.inlined
def column_crossings(P, Q, pp, qq, g, omega, theta, change):
    """Crossing frequencies of gain ``g``: fills ``omega``, ``theta`` (in ``(0, 2 pi]``) and ``change`` (+-2 or 0).

    Returns how many.  Crossing delays are ``(theta + 2 pi k) / omega``, ``k = 0, 1, ...``;
    ``change`` is the change of the unstable-root count as ``tau`` passes each of them.
    ``theta`` is ``2 pi`` rather than 0 for a destabilising root that sits on the
    axis already at ``tau = 0`` (it is counted in the ``tau = 0`` count).
    """
    if g == 0.0:
        return 0
    c = linear_combination(pp, qq, -g * g)
    bound = root_bound(c)
    zs, mult = real_roots(c, 0.0, bound * 1.0000001 + 1e-300)
    dc = derivative(c)
    count = 0
    for i in range(zs.shape[0]):
        z = zs[i]
        w = math.sqrt(z)
        pv, _ = horner_complex(P, 1j * w)
        qv, _ = horner_complex(Q, 1j * w)
        if abs(qv) <= COMMON_ROOT * horner_abs(Q, w) and abs(pv) <= COMMON_ROOT * horner_abs(P, w):
            continue  # i w is a root for every g and tau: not a crossing
        r = -pv / (g * qv)
        th = -cmath.phase(r)
        if th < 0.0:
            th += TWO_PI
        if mult[i] == 2:
            ch = 0
        else:
            ch = 2 if horner(dc, z) > 0.0 else -2
        if th == 0.0 and ch > 0:
            th = TWO_PI
        omega[count] = w
        theta[count] = th
        change[count] = ch
        count += 1
    return count


@jit.inlined
def crossing_table(P, Q, pp, qq, g):
    """``(omega, theta, change, m)``: ``column_crossings`` of gain ``g`` into fresh arrays, ``m`` rows used."""
    n = pp.shape[0]
    omega = np.empty(n)
    theta = np.empty(n)
    change = np.empty(n, dtype=np.int64)
    m = column_crossings(P, Q, pp, qq, g, omega, theta, change)
    return omega, theta, change, m


@jit.inner
def _passed(omega, theta, change, m, tau):
    """The count's change from ``tau = 0`` to ``tau`` over ``m`` crossing frequencies (``crossings_before``)."""
    total = 0
    for j in range(m):
        if change[j] != 0:
            total += change[j] * crossings_before(omega[j], theta[j], change[j], tau)
    return total


@jit.kernel
def crossings_before(w, th, ch, tau):
    """How many crossing delays ``(th + 2 pi k) / w`` the count has passed at ``tau``.

    A destabilising crossing (``ch > 0``) counts from its delay on (the root on the
    axis is unstable), a stabilising one only after it.
    """
    x = (w * tau - th) / TWO_PI
    if ch > 0:
        return int(math.floor(x)) + 1 if x >= 0.0 else 0
    return int(math.ceil(x)) if x > 0.0 else 0


@jit.kernel
def crossings_up_to(w, th, tau):
    """How many crossing delays ``(th + 2 pi k) / w``, ``k >= 0``, are ``<= tau`` (a float)."""
    x = w * tau - th
    return math.floor(x / TWO_PI) + 1.0 if x >= 0.0 else 0.0


@jit.kernel
def interval_horizon(n0, omega, theta, change, m):
    """A delay (s) from which on the count is at least 1 for good (``inf`` if no such bound is known).

    With ``x_j = (w_j tau - theta_j) / 2 pi``, a destabilising frequency has passed at least
    ``x_j`` crossings and a stabilising one at most ``x_j + 1`` once ``x_j >= 0``, so
    ``count >= n0 + (S tau - sum_+ theta + sum_- theta) / pi - 2 m_-`` with
    ``S = sum_+ w - sum_- w``.  ``S > 0`` whenever a pair crosses: the simple roots of the
    crossing polynomial alternate in slope and the largest one destabilises.
    """
    s = 0.0
    th = 0.0
    t_theta = 0.0
    n_minus = 0
    any_crossing = False
    for j in range(m):
        if change[j] > 0:
            s += omega[j]
            th += theta[j]
            any_crossing = True
        elif change[j] < 0:
            s -= omega[j]
            th -= theta[j]
            n_minus += 1
            t_theta = max(t_theta, theta[j] / omega[j])
            any_crossing = True
    if not any_crossing:
        return 0.0 if n0 >= 1 else math.inf
    if s <= 0.0:
        return math.inf
    return max(t_theta, (math.pi * (1 + 2 * n_minus - n0) + th) / s, 0.0)


@jit.kernel
def decisive_events(P, Q, pp, qq, g, tau_max):
    """``column_events_pq`` up to ``min(tau_max, interval_horizon)``: every crossing the stable intervals need."""
    omega, theta, change, m = crossing_table(P, Q, pp, qq, g)
    n0 = routh_count(linear_combination(P, Q, g))
    top = min(tau_max, interval_horizon(n0, omega, theta, change, m))
    taus, ws, chs = branch_events(omega, theta, change, m, top)
    return n0, taus, ws, chs


@jit.kernel
def count_at(P, Q, g, tau):
    """Unstable roots (``Re s >= 0``) of ``P + g e^{-s tau} Q`` at one point, by D-subdivision."""
    n0 = routh_count(linear_combination(P, Q, g))
    if tau == 0.0 or g == 0.0:
        return n0
    pp, qq = crossing_polynomials(P, Q)
    omega, theta, change, m = crossing_table(P, Q, pp, qq, g)
    return n0 + _passed(omega, theta, change, m, tau)


@jit.kernel
def column_events(P, Q, g, tau_max):
    """Count at ``tau = 0`` and the crossing events ``(tau, w, change)`` of one gain up to ``tau_max``, by delay."""
    pp, qq = crossing_polynomials(P, Q)
    return column_events_pq(P, Q, pp, qq, g, tau_max)


@jit.kernel
def column_events_pq(P, Q, pp, qq, g, tau_max):
    """``column_events`` with the crossing polynomials ``pp``, ``qq`` given."""
    n0 = routh_count(linear_combination(P, Q, g))
    omega, theta, change, m = crossing_table(P, Q, pp, qq, g)
    taus, ws, chs = branch_events(omega, theta, change, m, tau_max)
    return n0, taus, ws, chs


@jit.kernel
def count_and_events(P, Q, g, tau, tau_max):
    """``count_at(P, Q, g, tau)`` and ``column_events(P, Q, g, tau_max)`` from one crossing computation.

    Returns ``(count at tau, n0, taus, ws, changes)``.
    """
    n0 = routh_count(linear_combination(P, Q, g))
    pp, qq = crossing_polynomials(P, Q)
    omega, theta, change, m = crossing_table(P, Q, pp, qq, g)
    total = n0 + _passed(omega, theta, change, m, tau) if tau != 0.0 and g != 0.0 else n0
    taus, ws, chs = branch_events(omega, theta, change, m, tau_max)
    return total, n0, taus, ws, chs


@jit.kernel
def branch_events(omega, theta, change, m, tau_max):
    """The crossing events ``(tau, w, change)`` up to ``tau_max`` of ``m`` crossing frequencies, by delay."""
    total = 0
    for j in range(m):
        if change[j] != 0 and theta[j] <= omega[j] * tau_max:
            total += int(math.floor((omega[j] * tau_max - theta[j]) / TWO_PI)) + 1
    taus = np.empty(total)
    ws = np.empty(total)
    chs = np.empty(total, dtype=np.int64)
    e = 0
    for j in range(m):
        if change[j] == 0:
            continue
        k = 0
        while True:
            t = (theta[j] + TWO_PI * k) / omega[j]
            if t > tau_max or e >= total:
                break
            taus[e] = t
            ws[e] = omega[j]
            chs[e] = change[j]
            e += 1
            k += 1
    taus, ws, chs = sorted_events(taus[:e], ws[:e], chs[:e])
    return taus, ws, chs


@jit.kernel
def sorted_events(taus, ws, chs):
    """The events ``(taus, ws, chs)`` sorted by delay, ties in their given order (new arrays)."""
    order = stable_order(taus)
    n = order.shape[0]
    t_out, w_out, c_out = np.empty(n), np.empty(n), np.empty(n, dtype=np.int64)
    for i in range(n):
        t_out[i] = taus[order[i]]
        w_out[i] = ws[order[i]]
        c_out[i] = chs[order[i]]
    return t_out, w_out, c_out


@jit.kernel
def delay_independent_bound(P, Q):
    """Infimum of ``G(w) = |P(i w) / Q(i w)|`` over ``w > 0`` and a frequency where it is reached (0: as ``w -> 0``)."""
    pp, qq = crossing_polynomials(P, Q)
    # d/dz (pp / qq) = 0  <=>  pp' qq - pp qq' = 0
    dpp = derivative(pp)
    dqq = derivative(qq)
    num = np.zeros(2 * pp.shape[0] - 2)
    for i in range(pp.shape[0]):
        for j in range(dqq.shape[0]):
            num[i + j] -= pp[i] * dqq[j]
    for i in range(dpp.shape[0]):
        for j in range(qq.shape[0]):
            num[i + j] += dpp[i] * qq[j]
    best_w = 0.0
    q0 = horner(qq, 0.0)
    best = math.sqrt(horner(pp, 0.0) / q0) if q0 > 0.0 else math.inf
    k = 0
    while k < num.shape[0] - 1 and num[k] == 0.0:
        k += 1
    num = num[k:]
    if num.shape[0] > 1:
        zs, _ = real_roots(num, 0.0, root_bound(num) * 1.0000001 + 1e-300)
        for z in zs:
            q = horner(qq, z)
            if q > 0.0:
                value = math.sqrt(max(horner(pp, z), 0.0) / q)
                if value < best:
                    best = value
                    best_w = math.sqrt(z)
    return best, best_w


@dataclass(frozen=True)
class Crossing:
    """One crossing frequency of a gain: delays ``(theta + 2 pi k) / omega``, count change ``change`` at each."""

    omega: float  # rad/s
    theta: float  # rad, in (0, 2 pi]
    change: int  # +2 destabilising, -2 stabilising, 0 tangency

    def delays(self, tau_max: float) -> np.ndarray:
        """The crossing delays up to ``tau_max`` (s)."""
        k_max = math.floor((self.omega * tau_max - self.theta) / TWO_PI)
        return (self.theta + TWO_PI * np.arange(k_max + 1)) / self.omega


@functools.lru_cache(maxsize=256)
def _crossing_terms(P: bytes, Q: bytes) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``crossing_polynomials`` of the float64 coefficient bytes ``P``, ``Q``, as tuples (memoised: a search asks
    for the same car thousands of times)."""
    pp, qq = interpreted(crossing_polynomials)(np.frombuffer(P), np.frombuffer(Q))
    return tuple(float(x) for x in pp), tuple(float(x) for x in qq)


def crossing_terms(P: np.ndarray, Q: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``crossing_polynomials(P, Q)`` as the tuples ``check_gain_range`` takes (memoised per pair)."""
    return _crossing_terms(np.ascontiguousarray(P, dtype=np.float64).tobytes(),
                           np.ascontiguousarray(Q, dtype=np.float64).tobytes())


def check_gain_range(P: np.ndarray, Q: np.ndarray, gain: float, tau: float = 0.0) -> None:
    """``InputError`` if the crossing polynomial ``|P|^2 - g^2 |Q|^2`` overflows float64 at ``|g| = |gain|``;
    ``SizeLimitError`` if a count at delay ``tau`` (s) may pass more crossings than a count holds exactly.

    ``car_counts.clear_range`` is the same arithmetic on many pairs at once: keep the two alike."""
    pp, qq = crossing_terms(P, Q)
    g2 = float(gain) * float(gain)
    c = [a - g2 * b for a, b in zip(pp, qq)]
    if not all(math.isfinite(x) for x in c):
        raise InputError(f"gain {gain:g}: the crossing polynomial |P|^2 - g^2 |Q|^2 overflows float64 at this gain")
    # Fujiwara's bound on its roots x = w^2: evaluating it up there must not overflow either
    nz = [i for i, x in enumerate(c) if x != 0.0]
    if len(nz) < 2:
        return
    lead, rest = c[nz[0]], c[nz[0] + 1:]
    ratios = [abs(x / lead) for x in rest]
    ratios[-1] /= 2.0
    logs = [math.log(r) / k for k, r in enumerate(ratios, start=1) if r > 0.0]
    if not logs:
        return
    log_bound = math.log(2.0) + max(logs)
    degree = len(rest)
    if degree * max(log_bound, 0.0) + math.log(abs(lead)) > 700.0:
        raise InputError(
            f"gain {gain:g}: the crossing frequencies (up to about {math.exp(log_bound / 2):.3g} rad/s) are "
            "beyond what float64 can evaluate the crossing polynomial at"
        )
    # each of the <= degree crossing frequencies w <= e^{log_bound / 2} passes w tau / (2 pi) + 1 times
    crossings = degree * (math.exp(log_bound / 2.0) * tau / TWO_PI + 1.0)
    limits.chart_count(len(P) - 1 + 2.0 * crossings, 0.0, tau)


def characteristic_polynomials(model: Model, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(P, Q)`` of ``P(s) + g e^{-s tau} Q(s)`` (highest degree first); ``ModelError`` unless ``deg Q < deg P``."""
    P, Q = model.kernels.char_coeffs(p)
    if Q.shape[0] >= P.shape[0]:
        raise ModelError(f"model {model.name}: deg Q >= deg P is a neutral delay equation, not handled here")
    return P, Q


def crossings(model: Model, p: np.ndarray, g: float) -> list[Crossing]:
    """The crossing frequencies of gain ``g`` with their phases and directions."""
    P, Q = characteristic_polynomials(model, p)
    check_gain_range(P, Q, g)
    pp, qq = crossing_polynomials(P, Q)
    omega, theta, change, m = crossing_table(P, Q, pp, qq, float(g))
    return [Crossing(float(omega[j]), float(theta[j]), int(change[j])) for j in range(m)]


def crossing_direction(model: Model, p: np.ndarray, g: float, omega: float, tau: float) -> float:
    """``Re(ds/dtau)`` at the root ``s = i omega`` for delay ``tau``, from the determinant kernel (1/s^2)."""
    s = 1j * omega
    d, dd = model.kernels.char_det_ds(s, g, tau, p)
    _, Q = characteristic_polynomials(model, p)
    qv = np.polyval(Q, s)
    return float((s * g * np.exp(-s * tau) * qv / dd).real)


def static_boundary(model: Model, p: np.ndarray) -> float:
    """The gain ``-P(0)/Q(0)`` at which ``s = 0`` is a root for every delay (``inf`` if ``Q(0) = 0``)."""
    P, Q = characteristic_polynomials(model, p)
    return -float(P[-1]) / float(Q[-1]) if Q[-1] != 0 else math.inf


def delay_independent_gain(model: Model, p: np.ndarray) -> tuple[float, float]:
    """``(min over w > 0 of |P(i w)/Q(i w)|, w at the minimum)``: no crossing for ``|g|`` below it.

    The frequency is 0 when the infimum is the limit ``w -> 0`` (``|P(0)/Q(0)|``).
    """
    P, Q = characteristic_polynomials(model, p)
    value, w = interpreted(delay_independent_bound)(P, Q)  # once per analysis: nothing to compile
    return float(value), float(w)


@dataclass(frozen=True)
class CrossingCurves:
    """Sampled crossing curves: for each ``w``, gains ``+-G(w)`` and delays ``T_k(w)`` for each sign."""

    omega: np.ndarray  # (n_w,) rad/s
    gain: np.ndarray  # (n_w,) G(w) = |P/Q| >= 0
    delay_positive: np.ndarray  # (n_k, n_w) T_k(w) on the branch g = +G(w), s
    delay_negative: np.ndarray  # (n_k, n_w) T_k(w) on the branch g = -G(w), s


def crossing_curves(model: Model, p: np.ndarray, omega: np.ndarray, n_k: int = 4) -> CrossingCurves:
    """``G(w)`` and ``T_k(w)``, ``k = 0..n_k-1``, on both gain branches, at frequencies ``omega`` (rad/s, > 0)."""
    P, Q = characteristic_polynomials(model, p)
    w = np.asarray(omega, dtype=float)
    pv = np.polyval(P, 1j * w)
    qv = np.polyval(Q, 1j * w)
    with np.errstate(divide="ignore", invalid="ignore"):
        gain = np.abs(pv / qv)
        out = []
        for sign in (1.0, -1.0):
            theta = np.mod(np.angle(-sign * qv / pv), TWO_PI)
            out.append(np.array([(theta + TWO_PI * k) / w for k in range(n_k)]))
    return CrossingCurves(w, gain, out[0], out[1])


def tau_zero_count(model: Model, p: np.ndarray, g: float) -> int:
    """Roots of ``P + g Q`` (``tau = 0``) with ``Re s >= 0``, by the Routh array."""
    P, Q = characteristic_polynomials(model, p)
    return int(routh_count(linear_combination(P, Q, float(g))))
