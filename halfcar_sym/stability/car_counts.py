"""``chart.unstable_count`` over many cars at one point after another: a robust search's constraint.

A robust search asks, at each candidate ``(g, tau)``, whether any car of its
set (parameter arrays, rows) has a root with ``Re s >= -margin``; per car and
call, ``unstable_count`` spends most of its 60 us in Python: the car's
polynomials, the shifted pair, and two gain-range checks
(``crossing.check_gain_range``).  ``CarCounts`` prepares the polynomials,
the shifted pairs and their crossing terms once, runs the range checks on
every car at once (numpy), and calls the count kernel (``crossing.count_at``,
the one ``unstable_count`` calls, with the same arrays) per car.  A car whose
range check is not clear by a wide margin (near an overflow or the count
limit) takes ``unstable_count`` itself, so the verdicts, the numbers and the
errors are those of ``unstable_count`` car by car (``tests/test_car_counts.py``).
"""

from __future__ import annotations

import math

import numpy as np

from halfcar_sym.core.interpret import runner
from halfcar_sym.core.limits import MAX_COUNT
from halfcar_sym.core.loader import Model
from halfcar_sym.stability.chart import unstable_count
from halfcar_sym.stability.crossing import TWO_PI, characteristic_polynomials, count_at, crossing_terms
from halfcar_sym.stability.margin import EXP_TOP, shifted

#: A range check is clear when its exponent is this far below the overflow (``EXP_TOP``) and its crossing count
#: below this fraction of ``MAX_COUNT``; otherwise the car goes through ``unstable_count``.
CLEAR_EXPONENT = 1.0
CLEAR_COUNT = 0.5


def _terms(pairs: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """The crossing terms ``|P(i w)|^2``, ``|Q(i w)|^2`` (``crossing_terms``) of every pair, one row each."""
    rows = [crossing_terms(P, Q) for P, Q in pairs]
    return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])


def clear_range(pp: np.ndarray, qq: np.ndarray, degree_p: int, gain: float, tau: float) -> np.ndarray:
    """Per row of crossing terms: whether ``check_gain_range`` surely passes at ``gain`` and delay ``tau`` (s).

    The check's own arithmetic on every row at once, with the margins ``CLEAR_EXPONENT`` and ``CLEAR_COUNT``;
    a row with a vanishing leading term, or with no other term, is not clear (the check itself decides it).
    """
    n, m = pp.shape
    if m < 2:
        return np.zeros(n, dtype=bool)
    g2 = float(gain) * float(gain)
    with np.errstate(all="ignore"):
        c = pp - g2 * qq
        lead = c[:, 0]
        ratios = np.abs(c[:, 1:] / lead[:, None])
        ratios[:, -1] /= 2.0
        logs = np.where(ratios > 0.0, np.log(ratios) / np.arange(1, m), -np.inf)
        log_bound = math.log(2.0) + logs.max(axis=1)
        degree = m - 1
        exponent = degree * np.maximum(log_bound, 0.0) + np.log(np.abs(lead))
        crossings = degree * (np.exp(log_bound / 2.0) * tau / TWO_PI + 1.0)
        return (np.isfinite(c).all(axis=1) & (lead != 0.0) & np.isfinite(log_bound)
                & (exponent <= EXP_TOP - CLEAR_EXPONENT) & (degree_p + 2.0 * crossings < CLEAR_COUNT * MAX_COUNT))


class CarCounts:
    """``unstable_count(model, car, g, tau, margin)`` of every car (rows of ``cars``), asked one point at a time.

    ``compiled``: the counts run compiled or interpreted, as ``unstable_count``'s.
    """

    def __init__(self, model: Model, cars: np.ndarray, margin: float = 0.0, *, compiled: bool = True) -> None:
        self.model = model
        self.cars = np.asarray(cars, dtype=np.float64)
        self.margin = float(margin)
        self.compiled = compiled
        pairs = [characteristic_polynomials(model, np.ascontiguousarray(car)) for car in self.cars]
        self._batched = len({(P.shape, Q.shape) for P, Q in pairs}) == 1 and self.margin >= 0.0
        if not self._batched:  # cars of different degrees, or a margin unstable_count refuses: car by car
            return
        self._degree = pairs[0][0].shape[0] - 1
        self._terms = _terms(pairs)
        if self.margin > 0.0:
            run = runner(compiled)
            pairs = [run(shifted)(P, Q, self.margin) for P, Q in pairs]
            self._shifted_terms = _terms(pairs)
        self._pairs = pairs  # the pairs the counts take: shifted with a margin

    def _clear(self, g: float, tau: float) -> tuple[np.ndarray, float]:
        """Which cars' range checks surely pass at ``(g, tau)``, and the gain their counts take."""
        if self.margin == 0.0:
            return clear_range(*self._terms, self._degree, g, tau), g
        if 2.0 * self.margin * tau > EXP_TOP:  # unstable_count refuses this point: let it say so
            return np.zeros(len(self.cars), dtype=bool), g
        gs = g * math.exp(self.margin * tau)
        return clear_range(*self._terms, self._degree, g, 0.0) & clear_range(*self._shifted_terms, self._degree,
                                                                              gs, tau), gs

    def first_unstable(self, g: float, tau: float) -> int:
        """The index of the first car with a root at ``Re s >= -margin`` at gain ``g``, delay ``tau`` (s); -1 if
        none.  Errors are ``unstable_count``'s for the first car that raises one."""
        g, tau = float(g), float(tau)
        if not (self._batched and math.isfinite(g) and math.isfinite(tau) and tau >= 0.0):
            clear, gain = np.zeros(len(self.cars), dtype=bool), g  # unstable_count checks the input
        else:
            clear, gain = self._clear(g, tau)
        count = runner(self.compiled)(count_at)
        for i, car in enumerate(self.cars):
            if clear[i]:
                P, Q = self._pairs[i]
                n = int(count(P, Q, gain, tau))
            else:
                n = unstable_count(self.model, car, g, tau, self.margin, compiled=self.compiled)
            if n > 0:
                return i
        return -1
