"""Engine orders: firing frequencies from first principles, parsing, speed ranges, force histories."""

from __future__ import annotations

import math

import numpy as np
import pytest

from halfcar_sym.core.errors import ComputationError, InputError, SizeLimitError
from halfcar_sym.response import engine_orders as eo


@pytest.mark.parametrize(
    ("cylinders", "strokes", "rpm", "hz"),
    [
        # 4-stroke: a cycle is 2 revolutions, every cylinder fires once per cycle.
        (4, 4, 750.0, 25.0),  # 4 firings / 2 rev = 2nd order; 750/60 = 12.5 rev/s -> 25 Hz
        (6, 4, 800.0, 40.0),  # 3rd order; 13.33 rev/s -> 40 Hz
        (1, 4, 600.0, 5.0),  # 0.5th order: one firing every other revolution
        (3, 4, 900.0, 22.5),  # 1.5th order
        # 2-stroke: a cycle is 1 revolution.
        (3, 2, 600.0, 30.0),  # 3rd order; 10 rev/s -> 30 Hz
        (2, 2, 1200.0, 40.0),
    ],
)
def test_firing_frequency(cylinders, strokes, rpm, hz):
    """Firing frequency = firings per revolution x revolutions per second, worked out by hand."""
    assert eo.firing_frequency(rpm, cylinders, strokes) == pytest.approx(hz, rel=1e-15)
    assert eo.firing_order(cylinders, strokes) == pytest.approx(hz / (rpm / 60.0), rel=1e-15)


def test_order_frequency():
    """Order K at R rpm is K R / 60 Hz: the 1st order at 750 rpm is 12.5 Hz."""
    assert eo.order_frequency(1, 750.0) == 12.5
    assert eo.order_frequency(4, 750.0) == 50.0


@pytest.mark.parametrize(
    ("cylinders", "strokes", "needle"),
    [(0, 4, "cylinders"), (2.5, 4, "cylinders"), (True, 4, "cylinders"), (4, 3, "strokes"), (4, 0, "strokes")],
)
def test_firing_order_bad_input(cylinders, strokes, needle):
    """A cylinder count that is not a whole number >= 1, or strokes other than 2 or 4, are InputErrors."""
    with pytest.raises(InputError, match=needle):
        eo.firing_order(cylinders, strokes)


def test_parse_orders():
    """``K=AMPLITUDE`` entries, spaces allowed, in the order given."""
    got = eo.parse_orders(" 2=150, 4 = 30.5,1.5=0 ")
    assert got == (eo.EngineOrder(2.0, 150.0), eo.EngineOrder(4.0, 30.5), eo.EngineOrder(1.5, 0.0))


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("", "empty"),
        ("   ", "empty"),
        ("2", "not K=AMPLITUDE"),
        ("2=150,,4=3", "empty entry"),
        ("2=150,", "empty entry"),
        ("x=1", "order 'x' is not a number"),
        ("2=abc", "amplitude 'abc' of order 2 is not a number"),
        ("0=1", "must be finite and > 0"),
        ("-2=1", "must be finite and > 0"),
        ("nan=1", "must be finite and > 0"),
        ("inf=1", "must be finite and > 0"),
        ("2=nan", "must be finite"),
        ("2=inf", "must be finite"),
        ("2=-5", ">= 0"),
        ("2=1,2.0=3", "order 2 given twice"),
    ],
)
def test_parse_orders_errors(text, needle):
    """Every malformed orders string is one InputError naming the argument ``orders``."""
    with pytest.raises(InputError, match="orders") as err:
        eo.parse_orders(text)
    assert needle in str(err.value)


def test_parse_rpm():
    """``R`` is one speed, ``LO:HI`` a range."""
    assert eo.parse_rpm("750") == eo.SpeedRange(750.0, 750.0)
    assert eo.parse_rpm("750").single
    assert eo.parse_rpm(" 650 : 850 ") == eo.SpeedRange(650.0, 850.0)


@pytest.mark.parametrize("text", ["", "0", "-750", "nan", "inf", "abc", "850:650", "650:650", "650:", ":850", "1:2:3"])
def test_parse_rpm_errors(text):
    """Non-positive, non-finite, non-numeric speeds and empty or reversed ranges are InputErrors."""
    with pytest.raises(InputError, match="rpm"):
        eo.parse_rpm(text)


def test_speed_grid():
    """Both ends included, equally spaced; a single speed is itself; sizes are checked."""
    np.testing.assert_allclose(eo.speed_grid(eo.SpeedRange(650.0, 850.0), 5), [650, 700, 750, 800, 850])
    np.testing.assert_array_equal(eo.speed_grid(eo.SpeedRange(750.0, 750.0)), [750.0])
    with pytest.raises(InputError, match="points"):
        eo.speed_grid(eo.SpeedRange(650.0, 850.0), 1)
    with pytest.raises(SizeLimitError, match="points"):
        eo.speed_grid(eo.SpeedRange(650.0, 850.0), eo.MAX_SPEEDS + 1)


def test_amplitudes_scale_with_rpm_squared():
    """With scaling, twice the speed gives twice the frequencies and four times the amplitudes."""
    orders = eo.parse_orders("2=100,4=20")
    held = eo.EngineExcitation(orders, rpm_ref=750.0)
    scaled = eo.EngineExcitation(orders, rpm_ref=750.0, scale_with_rpm=True)
    np.testing.assert_allclose(held.frequencies(750.0), [25.0, 50.0])
    np.testing.assert_allclose(scaled.frequencies(1500.0), [50.0, 100.0])
    np.testing.assert_allclose(held.amplitudes(1500.0), [100.0, 20.0])
    np.testing.assert_allclose(scaled.amplitudes(1500.0), [400.0, 80.0])
    np.testing.assert_allclose(scaled.amplitudes(600.0), [100.0 * 0.64, 20.0 * 0.64])


def test_frequency_span_and_band():
    """Orders 2 and 4 over 650-850 rpm span 2*650/60 to 4*850/60 Hz; the band widens to hold them."""
    exc = eo.EngineExcitation(eo.parse_orders("2=1,4=1"), rpm_ref=750.0)
    lo, hi = exc.frequency_span(eo.SpeedRange(650.0, 850.0))
    assert (lo, hi) == pytest.approx((1300.0 / 60.0, 3400.0 / 60.0))
    assert eo.band_including((0.0, 10.0), (lo, hi)) == pytest.approx((0.0, 3400.0 / 60.0))
    assert eo.band_including((0.0, 100.0), (lo, hi)) == (0.0, 100.0)


def test_force_history_has_the_orders_as_its_spectrum():
    """The DFT of F(t) over whole periods has a_k e^{i phi_k} at each order's bin and nothing elsewhere."""
    exc = eo.EngineExcitation(eo.parse_orders("2=150,4=30,6=7"), rpm_ref=750.0)
    phases = [0.0, 0.5, -1.2]
    dt, n = 1e-3, 2000  # 2 s: 25, 50, 75 Hz are bins 50, 100, 150
    force = exc.force(750.0, np.arange(n) * dt, phases)
    spectrum = 2.0 * np.fft.rfft(force) / n
    for k, a, p in ((50, 150.0, 0.0), (100, 30.0, 0.5), (150, 7.0, -1.2)):
        assert spectrum[k] == pytest.approx(a * np.exp(1j * p), abs=1e-9)
    spectrum[[50, 100, 150]] = 0.0
    assert np.max(np.abs(spectrum)) < 1e-9
    assert exc.force(750.0, np.array([0.0]))[0] == pytest.approx(187.0)


def test_force_history_bad_input():
    """Phases must match the orders and be finite; times finite."""
    exc = eo.EngineExcitation(eo.parse_orders("2=1,4=1"), rpm_ref=750.0)
    with pytest.raises(InputError, match="phases"):
        exc.force(750.0, np.zeros(3), [0.0])
    with pytest.raises(InputError, match="phases"):
        exc.force(750.0, np.zeros(3), [0.0, np.nan])
    with pytest.raises(InputError, match="t:"):
        exc.force(750.0, np.array([0.0, np.inf]))
    with pytest.raises(InputError, match="rpm"):
        exc.force(-1.0, np.zeros(3))
    with pytest.raises(InputError, match="rpm"):
        exc.force(None, np.zeros(3))
    with pytest.raises(InputError, match="order"):
        eo.order_frequency("two", 750.0)
    with pytest.raises(InputError, match="rpm_ref"):
        eo.EngineExcitation(eo.parse_orders("2=1"), rpm_ref=0.0)
    with pytest.raises(InputError, match="orders"):
        eo.EngineExcitation((), rpm_ref=750.0)


def test_firing_excitation():
    """The firing order alone: a 4-cylinder 4-stroke engine at 750 rpm excites 25 Hz with 1 N."""
    exc = eo.firing_excitation(4, rpm_ref=750.0)
    np.testing.assert_allclose(exc.frequencies(750.0), [25.0])
    np.testing.assert_allclose(exc.amplitudes(750.0), [1.0])


def test_worst_case_over_speeds():
    """The largest value on the grid, with its speed; a non-finite value is a ComputationError."""
    grid = eo.speed_grid(eo.SpeedRange(650.0, 850.0), 201)
    rpm, value = eo.worst_case(lambda r: -((r - 712.0) ** 2), grid)
    assert (rpm, value) == (712.0, 0.0)
    with pytest.raises(ComputationError, match="700 rpm"):
        eo.worst_case(lambda r: math.nan if r == 700.0 else 1.0, grid)
    with pytest.raises(InputError, match="speeds"):
        eo.worst_case(lambda r: 1.0, np.array([]))
