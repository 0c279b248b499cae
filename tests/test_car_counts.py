"""``CarCounts`` (a robust search's constraint over many cars) against ``unstable_count`` car by car.

The reference is ``chart.unstable_count`` called per car in order, as the
search did before: the same first unstable car, the same errors; and the
vectorised range check never clears a pair that ``check_gain_range`` refuses.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from halfcar_sym.core.errors import HalfcarError, InputError
from halfcar_sym.stability.car_counts import CarCounts, clear_range
from halfcar_sym.stability.chart import unstable_count
from halfcar_sym.stability.crossing import characteristic_polynomials, check_gain_range, crossing_terms


def _cars(model, n: int, width: float, seed: int) -> np.ndarray:
    """``n`` cars with every parameter within ``width`` (relative) of the model's defaults."""
    rng = np.random.default_rng(seed)
    return model.defaults[None, :] * rng.uniform(1.0 - width, 1.0 + width, (n, model.defaults.size))


def _first_unstable_by_hand(model, cars, g, tau, margin, compiled=True):
    for i, car in enumerate(cars):
        if unstable_count(model, car, g, tau, margin, compiled=compiled) > 0:
            return i
    return -1


def _outcome(f, *args):
    """``f(*args)``, or the type and message of the error it raises."""
    try:
        return f(*args)
    except HalfcarError as exc:
        return type(exc), str(exc)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), g=st.floats(-3e5, 3e5), tau=st.floats(0.0, 0.3),
       margin=st.sampled_from([0.0, 0.5, 2.0]), width=st.sampled_from([0.05, 0.2]))
def test_first_unstable_is_the_car_by_car_count(halfcar, seed, g, tau, margin, width):
    cars = _cars(halfcar, 12, width, seed)
    counts = CarCounts(halfcar, cars, margin)
    assert _outcome(counts.first_unstable, g, tau) == _outcome(_first_unstable_by_hand, halfcar, cars, g, tau,
                                                               margin)


@pytest.mark.parametrize("name", ["halfcar-paper", "oscillator", "delayed-resonator"])
def test_first_unstable_of_other_models_and_interpreted(name):
    from halfcar_sym.core.loader import load_model

    model = load_model(name)
    cars = _cars(model, 8, 0.1, 3)
    P, Q = characteristic_polynomials(model, model.defaults)
    g0 = P[-1] / Q[-1]  # the static boundary's scale
    found = set()
    for margin in (0.0, 0.5):
        counts = {c: CarCounts(model, cars, margin, compiled=c) for c in (True, False)}
        for g in (-2.0 * g0, -0.9 * g0, 0.5 * g0, 3.0 * g0):
            for tau in (0.0, 0.01, 0.1):
                want = _first_unstable_by_hand(model, cars, g, tau, margin)
                assert [counts[c].first_unstable(g, tau) for c in (True, False)] == [want, want], (margin, g, tau)
                found.add(want)
    assert -1 in found and len(found) > 1  # both verdicts occur


def test_errors_and_unclear_cars_are_those_of_unstable_count(halfcar):
    cars = _cars(halfcar, 6, 0.1, 7)
    counts = CarCounts(halfcar, cars, 0.5)
    for g, tau in ((1e200, 0.01), (-1e160, 0.0), (float("nan"), 0.01), (-1.4e5, -1.0), (-1.4e5, 1e4)):
        got = _outcome(counts.first_unstable, g, tau)
        assert got == _outcome(_first_unstable_by_hand, halfcar, cars, g, tau, 0.5), (g, tau)
        assert isinstance(got, tuple) and issubclass(got[0], HalfcarError)
    assert CarCounts(halfcar, cars[:0], 0.5).first_unstable(-1.4e5, 0.01) == -1
    with pytest.raises(InputError):
        CarCounts(halfcar, cars, -1.0).first_unstable(-1.4e5, 0.01)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), log_gain=st.floats(-2.0, 200.0), tau=st.floats(0.0, 1e6))
def test_a_clear_range_is_one_check_gain_range_passes(halfcar, seed, log_gain, tau):
    cars = _cars(halfcar, 4, 0.3, seed)
    pairs = [characteristic_polynomials(halfcar, car) for car in cars]
    terms = [crossing_terms(P, Q) for P, Q in pairs]
    pp, qq = np.array([t[0] for t in terms]), np.array([t[1] for t in terms])
    g = -(10.0 ** log_gain)
    clear = clear_range(pp, qq, pairs[0][0].size - 1, g, tau)
    for (P, Q), ok in zip(pairs, clear):
        if ok:
            check_gain_range(P, Q, g, tau)  # must not raise


def test_clear_range_clears_the_ordinary_gains(halfcar):
    cars = _cars(halfcar, 16, 0.1, 1)
    pairs = [characteristic_polynomials(halfcar, car) for car in cars]
    terms = [crossing_terms(P, Q) for P, Q in pairs]
    pp, qq = np.array([t[0] for t in terms]), np.array([t[1] for t in terms])
    assert clear_range(pp, qq, pairs[0][0].size - 1, -1.4e5, 0.05).all()
    assert not clear_range(pp, qq, pairs[0][0].size - 1, 1e200, 0.05).any()  # |P|^2 - g^2 |Q|^2 overflows
