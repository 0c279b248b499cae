"""Kernels run interpreted (``core.interpret``): the same numbers as compiled, and nothing compiled.

A command that counts once runs the count in the interpreter (issue 15, cold
start).  The compiled kernel is the reference here: the interpreted run is the
same source, so the counts must be equal and the roots equal to rounding.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from halfcar_sym import load_model
from halfcar_sym.core.interpret import InterpretedKernels, compile_for, interpreted, is_kernel
from halfcar_sym.stability import chart
from halfcar_sym.stability.crossing import characteristic_polynomials, count_at
from halfcar_sym.stability.feasibility import feasibility
from halfcar_sym.stability.roots import modulus_bound, rightmost_roots
from tests.compile_probe import compiled_by

HALFCAR = load_model("halfcar")
P_HALFCAR = HALFCAR.parameters()


@njit(cache=False)
def _divide(a, b):
    return a[0] / b[0]


def test_an_interpreted_kernel_is_plain_python_and_leaves_the_kernel_compiled() -> None:
    run = interpreted(count_at)
    assert is_kernel(count_at) and not is_kernel(run)
    assert interpreted(len) is len  # a plain function passes through
    P, Q = characteristic_polynomials(HALFCAR, P_HALFCAR)
    run(P, Q, -155000.0, 0.02)
    assert is_kernel(count_at.py_func.__globals__["crossing_table"])  # the module's own callees untouched


def test_division_by_zero_raises_interpreted_as_compiled() -> None:
    with pytest.raises(ZeroDivisionError):
        _divide(np.array([1.0]), np.array([0.0]))
    with pytest.raises(FloatingPointError):
        interpreted(_divide)(np.array([1.0]), np.array([0.0]))


@settings(max_examples=60, deadline=None)
@given(g=st.floats(-4e5, 4e5, allow_nan=False), tau=st.floats(0.0, 0.3, allow_nan=False))
def test_interpreted_count_equals_the_compiled_count(g: float, tau: float) -> None:
    P, Q = characteristic_polynomials(HALFCAR, P_HALFCAR)
    assert interpreted(count_at)(P, Q, g, tau) == count_at(P, Q, g, tau)


@pytest.mark.parametrize("G", [0.0, 1.0, 155000.0, 1e9])
def test_interpreted_modulus_bound_equals_the_compiled_one(G: float) -> None:
    P, Q = characteristic_polynomials(HALFCAR, P_HALFCAR)
    assert interpreted(modulus_bound)(P, Q, G) == modulus_bound(P, Q, G)


@pytest.mark.parametrize("name, g, tau", [("halfcar", -155000.0, 0.02), ("halfcar", -60000.0, 0.08),
                                          ("halfcar-paper", -155000.0, 0.02), ("delayed-resonator", 5102.18, 0.0125)])
def test_interpreted_roots_and_verdict_equal_the_compiled_ones(name: str, g: float, tau: float) -> None:
    model = load_model(name)
    p = model.parameters()
    a = rightmost_roots(model, p, g, tau, count=4)
    b = rightmost_roots(model, p, g, tau, count=4, compiled=False)
    assert b.counted == a.counted and b.discretisation == a.discretisation and b.stable == a.stable
    np.testing.assert_allclose(b.roots, a.roots, rtol=1e-12, atol=1e-12)
    assert feasibility(model, p, g, tau, compiled=False) == feasibility(model, p, g, tau)


@pytest.mark.parametrize("margin", [0.0, 0.5])
def test_interpreted_unstable_count_with_a_margin_equals_the_compiled_one(margin: float) -> None:
    for g, tau in [(-155000.0, 0.02), (-120000.0, 0.03), (50000.0, 0.1)]:
        assert (chart.unstable_count(HALFCAR, P_HALFCAR, g, tau, margin, compiled=False)
                == chart.unstable_count(HALFCAR, P_HALFCAR, g, tau, margin))
        a = chart.stable_delay_intervals(HALFCAR, P_HALFCAR, g, 0.15, margin)
        b = chart.stable_delay_intervals(HALFCAR, P_HALFCAR, g, 0.15, margin, compiled=False)
        assert len(a) == len(b)
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-15)


def test_interpreted_kernels_of_a_model_run_its_kernels_interpreted() -> None:
    k = InterpretedKernels(HALFCAR.kernels)
    assert not is_kernel(k.char_det_ds) and k.GAIN_UNIT == HALFCAR.kernels.GAIN_UNIT
    s = complex(-1.0, 30.0)
    assert k.char_det_ds(s, -1e5, 0.02, P_HALFCAR) == HALFCAR.kernels.char_det_ds(s, -1e5, 0.02, P_HALFCAR)


PROBE = r"""
from halfcar_sym import load_model
from halfcar_sym.stability.feasibility import feasibility

m = load_model("halfcar")
result = feasibility(m, m.parameters(), -155000.0, 0.02, compiled=False).unstable_count
"""


def test_a_verdict_run_interpreted_compiles_nothing(tmp_path) -> None:
    """From an empty numba cache: both verdicts on one point, nothing compiled (the paper's optimum: one real root
    at Re s = 1.048 1/s)."""
    compiled, count = compiled_by(PROBE, tmp_path)
    assert count == chart.unstable_count(HALFCAR, P_HALFCAR, -155000.0, 0.02) == 1
    assert compiled == []


def _same_chart(a: chart.ChartResult, b: chart.ChartResult) -> None:
    """Counts, row structure and merges equal; crossing delays and frequencies equal to rounding."""
    for name in ("counts", "count_at_zero", "event_start", "event_change", "event_count", "events_total",
                 "interval_start"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    for name in ("event_delay", "event_frequency", "interval_lo", "interval_hi"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-12, atol=1e-14, err_msg=name)
    assert (b.delay_independent_gain, b.delay_independent_frequency) == (a.delay_independent_gain,
                                                                         a.delay_independent_frequency)


@pytest.mark.parametrize("name, gains, delays", [("halfcar", (-2.5e5, 2.5e5), (0.0, 0.12)),
                                                 ("oscillator", (-3.0, 3.0), (0.0, 5.0))])
@pytest.mark.parametrize("margin", [0.0, 0.5])
def test_interpreted_chart_equals_the_compiled_chart(name: str, gains: tuple, delays: tuple, margin: float) -> None:
    model = load_model(name)
    p = model.parameters()
    g, d = np.linspace(*gains, 60), np.linspace(*delays, 90)[::-1]  # descending delays: the reordering too
    _same_chart(chart.chart(model, p, g, d, margin, compiled=True), chart.chart(model, p, g, d, margin, compiled=False))


def test_a_chart_runs_interpreted_up_to_its_estimate_and_compiled_beyond() -> None:
    """The choice is by the sizes alone: the scan's default 400 x 400 and the report's 501 x 241 charts interpret,
    a 1000 x 1000 chart (the benchmark's) compiles."""
    from halfcar_sym.core.interpret import INTERPRET_SECONDS

    assert not compile_for(chart.interpreted_seconds(400, 400)) and not compile_for(chart.interpreted_seconds(501, 241))
    assert compile_for(chart.interpreted_seconds(1000, 1000))
    assert compile_for(INTERPRET_SECONDS * 1.01) and not compile_for(INTERPRET_SECONDS)
    assert compile_for(0.0, True) and not compile_for(1e9, False) and compile_for(float("nan"))
    # a margin trace of many steps compiles, whatever the grid
    assert compile_for(chart.interpreted_seconds(10, 10, 0.5, steps=1e6))
    # a model of degree 20 isolates the roots of a degree-20 polynomial per column: its 400 x 400 chart compiles
    assert compile_for(chart.interpreted_seconds(400, 400, degree=20))
    assert chart.plan_seconds(12) == 4 * chart.plan_seconds(6)


@pytest.mark.parametrize("name, gains, delays", [("oscillator", (-3.0, 3.0), (0.0, 5.0)),
                                                 ("halfcar", (-2.5e5, 2.5e5), (0.0, 0.12)),
                                                 ("delayed-resonator", (-2e4, 2e4), (0.0, 0.05))])
def test_the_interpreted_estimate_is_not_below_half_the_time_taken(name: str, gains: tuple, delays: tuple) -> None:
    """The estimate that picks interpreted columns, against the clock (degrees 2, 6 and 8; a loaded machine
    only makes the estimate look smaller, so the bound is generous the other way)."""
    import time

    model = load_model(name)
    p = model.parameters()
    g, d = np.linspace(*gains, 120), np.linspace(*delays, 120)
    chart.chart(model, p, g[:2], d, compiled=False)
    t0 = time.perf_counter()
    chart.chart(model, p, g, d, compiled=False)
    taken = time.perf_counter() - t0
    degree = chart.characteristic_polynomials(model, p)[0].shape[0] - 1
    assert chart.interpreted_seconds(120, 120, degree=degree) >= 0.5 * taken / 3.0  # within a 3x slower machine


CHART_PROBE = r"""
import numpy as np
from halfcar_sym import load_model
from halfcar_sym.stability.chart import chart

m = load_model("halfcar")
p = m.parameters()
a = chart(m, p, np.linspace(-2.5e5, 2.5e5, 400), np.linspace(0.0, 0.12, 400))
b = chart(m, p, np.linspace(-2.5e5, 2.5e5, 50), np.linspace(0.0, 0.12, 50), 0.5)
result = [int(a.counts.sum()), int(b.counts.sum())]
"""


def test_a_chart_of_the_scans_default_size_compiles_nothing(tmp_path) -> None:
    """From an empty numba cache: ``scan``'s default 400 x 400 chart, and a small one with a margin, run
    interpreted, with the compiled charts' counts."""
    compiled, sums = compiled_by(CHART_PROBE, tmp_path)
    assert compiled == []
    g = np.linspace(-2.5e5, 2.5e5, 400), np.linspace(-2.5e5, 2.5e5, 50)
    d = np.linspace(0.0, 0.12, 400), np.linspace(0.0, 0.12, 50)
    assert sums == [int(chart.chart(HALFCAR, P_HALFCAR, g[0], d[0], compiled=True).counts.sum()),
                    int(chart.chart(HALFCAR, P_HALFCAR, g[1], d[1], 0.5, compiled=True).counts.sum())]


def test_a_gain_delay_maps_columns_interpreted_equal_the_compiled_ones() -> None:
    """A model of the user's kind (the PD quarter car of ``tests.maps_reference``, kv held): the same counts,
    intervals and crossings either way; the map at ``scan --axis``'s default 200 x 200 runs interpreted."""
    from halfcar_sym.stability.maps.gain_delay import delay_columns
    from halfcar_sym.stability.maps.structure import gain_delay_form
    from tests.maps_reference import pd_quarter_car

    family = pd_quarter_car()
    form = gain_delay_form(family, "kp", "tau", (-3e4, 3e4), (0.0, 0.1), {"kv": 1000.0})
    gains, delays = np.linspace(-3e4, 3e4, 70), np.linspace(0.0, 0.1, 80)
    a, b = delay_columns(form, gains, delays, compiled=True), delay_columns(form, gains, delays, compiled=False)
    np.testing.assert_array_equal(b[0], a[0])
    for x, y in zip(a[1] + a[2], b[1] + b[2]):
        np.testing.assert_allclose(y, x, rtol=1e-12, atol=1e-14)
    assert 0 < int(np.sum(a[0] == 0)) < a[0].size
    assert not compile_for(chart.interpreted_seconds(200, 200, degree=4))


SEARCH_PROBE = r"""
from halfcar_sym import load_model
from halfcar_sym.response.optimise import optimise

m = load_model("halfcar")
r = optimise(m, m.parameters())
result = [r.gain, r.delay, r.objective]
"""


def test_a_search_of_the_default_size_compiles_only_its_objective(tmp_path) -> None:
    """From an empty numba cache: ``optimise`` at its defaults runs its counts and stable intervals interpreted
    (about 1.5 s estimated), so it compiles the objective's response kernels alone, and finds the optimum the
    compiled search finds, to the last digit."""
    from halfcar_sym.response.optimise import SearchSettings, optimise, search_compiled, search_seconds

    compiled, found = compiled_by(SEARCH_PROBE, tmp_path)
    ours = {name for name in compiled if name.startswith("halfcar_sym")}
    assert ours == {"halfcar_sym.runtime.frf_from_coeffs", "halfcar_sym.runtime.horner", "halfcar_sym.runtime.ratio"}
    reference = optimise(HALFCAR, P_HALFCAR, compiled=True)
    assert found == [reference.gain, reference.delay, reference.objective]
    settings = SearchSettings()
    once = search_seconds(HALFCAR, P_HALFCAR, settings)
    assert 0.5 < once < 2.0 and not search_compiled(HALFCAR, P_HALFCAR, settings)
    assert search_compiled(HALFCAR, P_HALFCAR, settings, cars=1)
    assert search_compiled(HALFCAR, P_HALFCAR, settings, spent=once)


def test_a_process_that_searches_again_compiles(monkeypatch) -> None:
    """The first search of the default size runs interpreted and is booked; the second, whose estimate would take
    the process past the budget, compiles, and finds the same optimum."""
    from halfcar_sym.response import optimise as module

    monkeypatch.setattr(module._Interpreted, "seconds", 0.0)
    first = module.optimise(HALFCAR, P_HALFCAR)
    booked = module._Interpreted.seconds
    assert booked == module.search_seconds(HALFCAR, P_HALFCAR, module.SearchSettings())
    second = module.optimise(HALFCAR, P_HALFCAR)
    assert module._Interpreted.seconds == booked  # compiled: nothing more booked
    assert (second.gain, second.delay, second.objective) == (first.gain, first.delay, first.objective)


def test_a_sweeps_pass_interpreted_equals_the_compiled_pass() -> None:
    """64 cars of the half-car's +-10 % ``ke`` and ``me``: the same counts, bounds and intervals, the abscissa to
    rounding; a sweep of a few hundred samples runs so, a larger one and the ``optimise`` analysis compile."""
    from halfcar_sym.sweep.config import sweep_compiled
    from halfcar_sym.sweep.stability import stability_rows

    rng = np.random.default_rng(3)
    rows = np.tile(P_HALFCAR, (64, 1))
    for name in ("ke", "me"):
        rows[:, HALFCAR.param_names.index(name)] *= rng.uniform(0.9, 1.1, 64)

    def no_fallback(p):
        raise AssertionError("every sample of this set goes through the pass")

    a = stability_rows(HALFCAR, rows, -147817.0, 0.0241, 0.2, no_fallback, compiled=True)
    b = stability_rows(HALFCAR, rows, -147817.0, 0.0241, 0.2, no_fallback, compiled=False)
    for name in ("stable", "unstable_roots", "gain_bound"):
        np.testing.assert_array_equal(b[name], a[name], err_msg=name)
    for name in ("spectral_abscissa", "rightmost_frequency", "delay_interval_lo", "delay_interval_hi"):
        np.testing.assert_allclose(b[name], a[name], rtol=1e-12, atol=1e-12, equal_nan=True, err_msg=name)
    assert 0 < int(np.sum(a["stable"])) < 64
    assert not sweep_compiled("stability", 64) and not sweep_compiled("stability", 400)
    assert sweep_compiled("stability", 1000) and sweep_compiled("optimise", 1)


def test_halfcar_kernels_overrides_every_choice_by_size(monkeypatch) -> None:
    """``HALFCAR_KERNELS=compiled|interpreted`` decides where the sizes would; a caller's own choice still wins; a
    bad value is one line and exit 2 from any command that would choose."""
    from halfcar_sym.core.interpret import compile_for
    from tests.cli_helpers import run_main

    monkeypatch.setenv("HALFCAR_KERNELS", "compiled")
    assert compile_for(0.0) and not compile_for(0.0, False)
    monkeypatch.setenv("HALFCAR_KERNELS", "interpreted")
    assert not compile_for(1e9) and compile_for(1e9, True)
    monkeypatch.setenv("HALFCAR_KERNELS", " Auto ")
    assert not compile_for(1.0) and compile_for(3.0)
    monkeypatch.setenv("HALFCAR_KERNELS", "fast")
    code, out, err = run_main(["scan", "--gain", "-1e5", "1e5", "--delay", "0", "0.1", "--grid", "4", "4",
                               "--out", "never-written"])
    assert code == 2 and out == "" and err.count("\n") == 1 and "HALFCAR_KERNELS='fast'" in err
