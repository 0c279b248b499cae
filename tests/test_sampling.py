"""Sweep sampling: SPEC parsing, constraint checks, seeded Sobol / Latin hypercube samples."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import ndtri
from scipy.stats import kstest

from halfcar_sym.core.params import ParameterError
from halfcar_sym.sweep.sampling import (
    TRUNCATE_SD,
    draw_range,
    draw_samples,
    parameter_rows,
    parse_spec,
    parse_vary,
    unit_samples,
)


@pytest.mark.parametrize(
    ("text", "nominal", "expected"),
    [
        ("+-10%", 150000.0, ("uniform", 135000.0, 165000.0)),
        ("+-2.5%", 60.0, ("uniform", 58.5, 61.5)),
        ("+-5", 60.0, ("uniform", 55.0, 65.0)),
        ("1.2e5:1.8e5", 0.0, ("uniform", 120000.0, 180000.0)),
        ("-3:3", 0.0, ("uniform", -3.0, 3.0)),
        ("normal:60:2", 0.0, ("normal", 60.0, 2.0)),
        ("+-0%", 7.0, ("uniform", 7.0, 7.0)),
    ],
)
def test_parse_spec(text, nominal, expected):
    kind, a, b = parse_spec("x", text, nominal)
    assert kind == expected[0]
    assert (a, b) == pytest.approx(expected[1:], rel=1e-15)


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("mass=+-10%", "unknown parameter 'mass'"),
        ("me", "expected NAME=SPEC"),
        ("me=", "expected NAME=SPEC"),
        ("me=10%", "expected +-P%"),
        ("me=1:2:3", "expected +-P%"),
        ("me=70:50", "LO 70 is above HI 50"),
        ("me=normal:60", "expected normal:MEAN:SD"),
        ("me=normal:60:-1", "standard deviation must be >= 0"),
        ("me=+-x%", "is not a number"),
        ("me=+-110%", "breaks the constraint me > 0"),  # engine mass could go negative
        ("me=0:60", "breaks the constraint me > 0"),  # zero mass is not allowed
        ("ke=-1:2", "breaks the constraint ke >= 0"),
        ("me=normal:60:12.5", "checked at MEAN +- 5 SD"),  # 60 - 5 * 12.5 < 0
    ],
)
def test_bad_vary_is_one_line_parameter_error(halfcar, item, message):
    with pytest.raises(ParameterError, match=message.replace("+", r"\+").replace("(", r"\(")) as info:
        parse_vary([item], halfcar, halfcar.defaults)
    assert "\n" not in str(info.value)


def test_constraint_ends_that_are_allowed(halfcar):
    # ke >= 0 allows 0; a normal with MEAN - 5 SD = 10 kg > 0 is accepted.
    specs = parse_vary(["ke=0:1e5", "me=normal:60:10"], halfcar, halfcar.defaults)
    assert [s.bounds for s in specs] == [(10.0, 110.0), (0.0, 1e5)]


def test_duplicate_and_order(halfcar):
    with pytest.raises(ParameterError, match="given twice"):
        parse_vary(["ke=+-1%", "ke=+-2%"], halfcar, halfcar.defaults)
    a = parse_vary(["ke=+-10%", "me=50:70"], halfcar, halfcar.defaults)
    b = parse_vary(["me=50:70", "ke=+-10%"], halfcar, halfcar.defaults)
    assert a == b and [s.name for s in a] == ["me", "ke"]  # model order: me before ke
    np.testing.assert_array_equal(draw_samples(a, 64, 3), draw_samples(b, 64, 3))


def test_relative_spec_uses_overridden_nominal(halfcar):
    (spec,) = parse_vary(["ke=+-10%"], halfcar, halfcar.parameters(ke=200000.0))
    assert spec.bounds == pytest.approx((180000.0, 220000.0), rel=1e-15)


@pytest.mark.parametrize("design", ["sobol", "lhs"])
def test_seeded_and_stratified(design):
    n, d = 256, 3
    u = unit_samples(n, d, seed=11, design=design)
    np.testing.assert_array_equal(u, unit_samples(n, d, seed=11, design=design))
    assert not np.array_equal(u, unit_samples(n, d, seed=12, design=design))
    assert u.shape == (n, d) and np.all((u >= 0) & (u < 1))
    # Both designs put exactly one point in each of the n equal strata of every coordinate
    # (scrambled Sobol with n = 2^8 points; Latin hypercube by construction).
    for k in range(d):
        np.testing.assert_array_equal(np.sort(np.floor(u[:, k] * n)), np.arange(n))


def test_uniform_and_normal_distributions(halfcar):
    specs = parse_vary(["ke=+-10%", "me=normal:60:2"], halfcar, halfcar.defaults)
    values = draw_samples(specs, 4096, seed=0)
    me, ke = values[:, 0], values[:, 1]
    assert ke.min() >= 135000.0 and ke.max() < 165000.0
    # Quasi-random means converge much faster than 1/sqrt(n): compare with the closed forms tightly.
    assert abs(ke.mean() - 150000.0) < 1e-3 * 30000.0
    assert abs(np.var(ke) - 30000.0**2 / 12) < 1e-3 * 30000.0**2 / 12
    assert abs(me.mean() - 60.0) < 1e-3 * 2.0
    assert abs(me.std() - 2.0) < 5e-3 * 2.0
    assert kstest((me - 60.0) / 2.0, "norm").pvalue > 0.5
    assert np.all(np.abs(me - 60.0) <= TRUNCATE_SD * 2.0)


def test_normal_truncation_at_five_sd(halfcar):
    (spec,) = parse_vary(["me=normal:60:10"], halfcar, halfcar.defaults)
    u = np.array([0.0, 1e-12, 0.5, 1 - 1e-12])
    v = spec.transform(u)
    assert v[0] == v[1] == pytest.approx(60.0 - 50.0, rel=1e-12)
    assert v[2] == 60.0 and v[3] == pytest.approx(110.0, rel=1e-12)
    assert spec.transform(np.array([0.3]))[0] == pytest.approx(60.0 + 10.0 * ndtri(0.3), rel=1e-14)


def test_zero_width_gives_the_nominal_exactly(halfcar):
    p = halfcar.defaults
    specs = parse_vary(["ke=+-0%", "mc=690:690", "me=normal:60:0"], halfcar, p)
    values = draw_samples(specs, 32, seed=5, design="lhs")
    rows = parameter_rows(p, [s.index for s in specs], values)
    assert rows.shape == (32, p.size)
    np.testing.assert_array_equal(rows, np.repeat(p[None, :], 32, axis=0))


def test_parameter_rows_places_columns(halfcar):
    p = halfcar.defaults
    rows = parameter_rows(p, [6, 3], np.array([[1.0, 2.0], [3.0, 4.0]]))
    expected = np.repeat(p[None, :], 2, axis=0)
    expected[:, 6] = [1.0, 3.0]
    expected[:, 3] = [2.0, 4.0]
    np.testing.assert_array_equal(rows, expected)


def test_unknown_design():
    with pytest.raises(ParameterError, match="unknown design"):
        unit_samples(4, 1, design="halton")


@pytest.mark.parametrize(("n", "start", "stop"), [(1000, 0, 1000), (1000, 0, 1), (3000, 1000, 2000),
                                                  (4097, 4000, 4097), (1_000_000, 999_000, 1_000_000)])
def test_draw_range_is_the_slice_of_the_whole_draw(halfcar, n, start, stop):
    """A worker draws its own chunk by index: bit for bit the rows of the whole Sobol draw (scipy's random(n))."""
    specs = parse_vary(["ke=+-10%", "me=normal:60:2", "mc=600:700", "ce=+-20%"], halfcar, halfcar.defaults)
    whole = draw_samples(specs, n, seed=3)[start:stop]
    part = draw_range(specs, n, start, stop, seed=3)
    assert part.shape == (stop - start, 4) and part.tobytes() == whole.tobytes()
    with pytest.raises(ParameterError, match="start < stop"):
        draw_range(specs, n, stop, stop, seed=3)
