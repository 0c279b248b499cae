"""The compiled, count-verified spectral abscissa and the sweep's one-pass ``stability`` and ``abscissa`` analyses.

References: the collocation path (``roots.rightmost_roots``, itself checked
by the crossing count), the 1-D margin search of ``chart.unstable_count``,
NumPy's polynomial roots, and the per-sample ``sweep.stability_row``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from halfcar_sym.stability import abscissa
from halfcar_sym.stability.chart import unstable_count
from halfcar_sym.stability.crossing import count_at
from halfcar_sym.stability.polynomials import linear_combination
from halfcar_sym.stability.roots import rightmost_roots
from halfcar_sym.sweep import run as sweep
from halfcar_sym.sweep import stability as sweep_stability
from halfcar_sym.sweep.chunk import abscissa_row
from halfcar_sym.sweep.sampling import draw_samples, parameter_rows, parse_vary


def test_aberth_roots_equal_numpy_roots(any_model):
    p = any_model.parameters()
    P, Q = any_model.kernels.char_coeffs(p)
    for g in (0.0, 0.37 * P[-1] / Q[-1], -1.2 * P[-1] / Q[-1]):
        c = linear_combination(P, Q, g)
        z, done = abscissa.polynomial_roots(c)
        assert done
        expected = np.roots(c)
        for root in expected:  # Aberth's values are starts for Newton: 1e-7 is ample
            assert np.min(np.abs(z - root)) < 1e-7 * max(1.0, abs(root))


@pytest.mark.parametrize("name", ["halfcar", "oscillator"])
def test_count_right_of_a_line_equals_the_margin_search(name, request):
    """The shifted-gain count against the 1-D search in w of ``unstable_count(..., margin)`` and the roots."""
    model = request.getfixturevalue(name)
    p = model.parameters()
    P, Q = model.kernels.char_coeffs(p)
    scale = abs(P[-1] / Q[-1])
    rng = np.random.default_rng(5)
    top = 0.12 if name == "halfcar" else 6.0
    for _ in range(40):
        g, tau, margin = rng.uniform(-1.6, 1.6) * scale, rng.uniform(0.0, top), rng.uniform(0.05, 3.0)
        r = rightmost_roots(model, p, g, tau, count=30)
        if np.min(np.abs(r.roots.real + margin)) < 1e-6 or r.roots[-1].real >= -margin:
            continue
        expected = unstable_count(model, p, g, tau, margin)
        assert abscissa.count_right_of(P, Q, g, tau, -margin) == expected == int(np.sum(r.roots.real >= -margin))


def _window(rng, model, n):
    P, Q = model.kernels.char_coeffs(model.parameters())
    scale = abs(P[-1] / Q[-1])
    top = 10.0 if model.name == "oscillator" else 0.15
    for i in range(n):
        g = 0.0 if i % 17 == 0 else rng.uniform(-1.8, 1.8) * scale
        tau = 0.0 if i % 11 == 0 else rng.uniform(0.0, top)
        yield g, tau


def test_verified_abscissa_is_the_collocation_root(any_model):
    """Wherever the counts accept it, the same rightmost root as the collocation path, to 1e-9 (40 points)."""
    _compare_with_collocation(any_model, 40)


@pytest.mark.slow
def test_verified_abscissa_is_the_collocation_root_on_many_points(any_model):
    """The same comparison on 600 points."""
    _compare_with_collocation(any_model, 600)


def _compare_with_collocation(any_model, n_points):
    p = any_model.parameters()
    P, Q = any_model.kernels.char_coeffs(p)
    rng = np.random.default_rng(8)
    accepted = 0
    points = list(_window(rng, any_model, n_points))
    for g, tau in points:
        ok, a, w = abscissa.verified_abscissa(P, Q, g, tau, count_at(P, Q, g, tau))
        if not ok:
            continue
        accepted += 1
        r = rightmost_roots(any_model, p, g, tau, count=2)
        assert a == pytest.approx(r.spectral_abscissa, rel=1e-9, abs=1e-9), (g, tau)
        assert w == pytest.approx(abs(r.rightmost.imag), rel=1e-9, abs=1e-9), (g, tau)
    assert accepted >= 0.9 * len(points)


def test_verified_abscissa_refuses_a_wrong_count(halfcar):
    """Told there are 3 unstable roots where the crossing count says 1: no set of roots passes."""
    P, Q = halfcar.kernels.char_coeffs(halfcar.parameters())
    g, tau = -1.55e5, 0.02
    assert count_at(P, Q, g, tau) == 1
    assert abscissa.verified_abscissa(P, Q, g, tau, 1)[0]
    assert not abscissa.verified_abscissa(P, Q, g, tau, 3)[0]


def _rows(model, n, seed=2):
    specs = parse_vary(["ke=+-20%", "me=+-20%", "mc=+-10%", "ce=+-20%", "csf=+-20%", "csr=+-20%"], model,
                       model.defaults)
    return parameter_rows(model.defaults, [s.index for s in specs], draw_samples(specs, n, seed=seed))


def _assert_rows_equal(table, reference):
    for i, ref in enumerate(reference):
        for name, value in ref.items():
            got = table[name][i]
            if name == "stable_delay_intervals":
                np.testing.assert_array_equal(got, np.asarray(value, dtype=float).reshape(-1, 2))
            elif isinstance(value, float) and math.isnan(value):
                assert math.isnan(got), (i, name)
            elif isinstance(value, float):
                assert got == pytest.approx(value, rel=1e-9, abs=1e-12), (i, name)
            else:
                assert got == value, (i, name)


@pytest.mark.parametrize(("g", "tau"), [(-1.4e5, 0.01), (-1.55e5, 0.02), (1.2e5, 0.05), (-2.4e5, 0.1), (3e4, 3.5)])
def test_sweep_chunk_equals_the_per_sample_rows(halfcar, g, tau):
    """The one-pass chunk against ``stability_row`` (collocation, interval and count calls per sample)."""
    rows = _rows(halfcar, 40 if tau < 1 else 4)
    delay_max = max(sweep.DEFAULT_DELAY_MAX, 2 * tau)
    table = sweep.run_chunk("halfcar", rows, g, tau, "stability", delay_max)
    reference = [sweep.stability_row(halfcar, np.ascontiguousarray(r), g, tau, delay_max) for r in rows]
    _assert_rows_equal(table, reference)


def test_sweep_chunk_goes_sample_by_sample_if_the_compiled_pass_fails(halfcar, monkeypatch):
    rows = _rows(halfcar, 6)

    def broken(*args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(sweep_stability, "_chunk", broken)
    table = sweep.run_chunk("halfcar", rows, -1.4e5, 0.01)
    reference = [sweep.stability_row(halfcar, np.ascontiguousarray(r), -1.4e5, 0.01, 0.2) for r in rows]
    _assert_rows_equal(table, reference)


@pytest.mark.parametrize(("g", "tau"), [(-1.4e5, 0.01), (1.2e5, 0.05), (-2.4e5, 0.1), (3e4, 3.5)])
def test_abscissa_chunk_is_the_stability_chunk_and_the_per_sample_rows(halfcar, g, tau):
    """The ``abscissa`` pass: the ``stability`` pass's columns bit for bit (interpreted: to rounding), and
    ``abscissa_row`` (collocation) per sample."""
    rows = _rows(halfcar, 30 if tau < 1 else 4)
    full = sweep.run_chunk("halfcar", rows, g, tau, "stability", max(sweep.DEFAULT_DELAY_MAX, 2 * tau))
    table = sweep.run_chunk("halfcar", rows, g, tau, "abscissa")
    assert set(table) == set(sweep_stability.ABSCISSA_DTYPES)
    for name in table:
        np.testing.assert_array_equal(table[name], full[name], err_msg=name)
    interpreted = sweep.run_chunk("halfcar", rows, g, tau, "abscissa", compiled=False)
    for name in ("stable", "unstable_roots"):
        np.testing.assert_array_equal(interpreted[name], table[name], err_msg=name)
    for name in ("spectral_abscissa", "rightmost_frequency"):
        np.testing.assert_allclose(interpreted[name], table[name], rtol=1e-12, atol=1e-12, err_msg=name)
    reference = [abscissa_row(halfcar, np.ascontiguousarray(r), g, tau, 0.0) for r in rows]
    _assert_rows_equal(table, reference)


def test_abscissa_chunk_goes_sample_by_sample_if_the_compiled_pass_fails(halfcar, monkeypatch):
    rows = _rows(halfcar, 5)

    def broken(*args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(sweep_stability, "_abscissa_chunk", broken)
    table = sweep.run_chunk("halfcar", rows, -1.4e5, 0.01, "abscissa")
    _assert_rows_equal(table, [abscissa_row(halfcar, np.ascontiguousarray(r), -1.4e5, 0.01, 0.0) for r in rows])
    assert sweep.run_chunk("halfcar", rows[:0], -1.4e5, 0.01, "abscissa")["stable"].shape == (0,)
