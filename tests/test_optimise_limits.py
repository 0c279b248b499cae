"""``optimise --limit``: every constrained optimum meets its limits by an independent evaluation and beats a grid.

Independent of the code under test: output amplitudes by linear solves of the
generated matrices (``M s^2 + C s + K + g e^{-s tau} Kd``), the actuator force
as the half-car declares it (``f = g x_e(t - tau)``, so ``|f| = |g| |X_e|``), the
static stiffness ``1 / (b^T (K + g Kd)^{-1} b)`` by a linear solve, stability by
the roots and the crossing count, and a brute-force grid over the same bounds
under the same limits.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from halfcar_sym import load_model
from halfcar_sym.core.errors import InputError
from halfcar_sym.response.constraints import Limit, parse_limits
from halfcar_sym.response.engine_orders import EngineExcitation, EngineOrder, SpeedRange
from halfcar_sym.response.excitation import Excitation
from halfcar_sym.response.objective import LINES, Objective, ObjectiveSpec
from halfcar_sym.response.optimise import LimitsNotMet, SearchSettings, optimise
from halfcar_sym.stability import chart
from halfcar_sym.stability.roots import rightmost_roots
from tests.cli_helpers import run_inline

EQ7 = {"outputs": ("body_displacement", "pitch_angle"), "weights": (0.3, 0.7)}
ORDERS = (EngineOrder(2.0, 150.0), EngineOrder(4.0, 30.0))
COSINE = Excitation.single(300.0, 50.0)
MARGIN = 0.5
GAINS, DELAYS = (-200000.0, 100000.0), (0.0, 0.08)
GRID = 21


def _orders(lo: float, hi: float) -> Excitation:
    return Excitation.engine_orders(EngineExcitation(ORDERS, lo), SpeedRange(lo, hi), points=21)


#: name: (objective, excitation of the limits, limits); each case has at least one limit active at its optimum.
CASES = {
    "at-stiffness-force": (ObjectiveSpec(norm="at", omega0=50.0, **EQ7), COSINE,
                           (Limit("static_stiffness_ratio", 0.5, upper=False), Limit("actuator_force", 150.0))),
    "peak-stiffness": (ObjectiveSpec(norm="peak", points=201, **EQ7), COSINE,
                       (Limit("static_stiffness_ratio", 0.3, upper=False),)),
    "orders-force": (ObjectiveSpec(norm=LINES, excitation=_orders(750.0, 750.0), **EQ7), _orders(750.0, 750.0),
                     (Limit("actuator_force", 8.0), Limit("static_stiffness_ratio", 0.1, upper=False))),
    "range-acceleration": (ObjectiveSpec(norm=LINES, excitation=_orders(650.0, 850.0), **EQ7), _orders(650.0, 850.0),
                           (Limit("body_acceleration", 0.04), Limit("static_stiffness_ratio", 0.25, upper=False))),
}


def _solve(model, p, g: float, tau: float, w: float) -> np.ndarray:
    """Coordinates X at s = i w per unit force: (M s^2 + C s + K + g e^{-s tau} Kd) X = b."""
    M, C, K, Kd, b = model.kernels.matrices(p)
    s = 1j * w
    return np.linalg.solve(M * s**2 + C * s + K + g * np.exp(-s * tau) * Kd, b.astype(complex))


def _quantity(model, p, g: float, tau: float, limit: Limit, ex: Excitation, speeds: np.ndarray) -> float:
    """The limited quantity, worst over ``speeds`` and the lines, by linear solves."""
    M, C, K, Kd, b = model.kernels.matrices(p)
    if limit.name == "static_stiffness_ratio":
        return float(b @ np.linalg.solve(K, b)) / float(b @ np.linalg.solve(K + g * Kd, b))
    f, a = ex.table(speeds)
    worst = 0.0
    for fj, aj in zip(f.ravel(), a.ravel()):
        w = 2 * math.pi * fj
        X = _solve(model, p, g, tau, w)
        if limit.name == "actuator_force":
            value = abs(g) * abs(X[model.kernels.COORDINATES.index("x_e")])
        else:
            row = model.kernels.output_matrix(p)[model.output_index(limit.name)]
            value = abs(row @ X) * w ** model.kernels.OUTPUT_ORDERS[model.output_index(limit.name)]
        worst = max(worst, aj * value)
    return worst


def _meets(model, p, g, tau, limits, ex, speeds, rel=1e-9) -> bool:
    for lim in limits:
        q = _quantity(model, p, g, tau, lim, ex, speeds)
        if (q > lim.value * (1 + rel)) if lim.upper else (q < lim.value * (1 - rel)):
            return False
    return True


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    model = load_model("halfcar")
    p = model.parameters()
    spec, ex, limits = CASES[request.param]
    settings = SearchSettings(gain_bounds=GAINS, delay_bounds=DELAYS, margin=MARGIN, seed=5, maxiter=25)
    return model, p, spec, ex, limits, optimise(model, p, spec, settings, design_limits=limits, excitation=ex)


def test_constrained_optimum_is_stable_by_the_roots(case):
    model, p, *_, res = case
    roots = rightmost_roots(model, p, res.gain, res.delay, count=8)
    assert roots.spectral_abscissa <= -MARGIN and np.all(roots.roots.real <= -MARGIN)
    assert chart.unstable_count(model, p, res.gain, res.delay, margin=MARGIN) == 0


def test_constrained_optimum_meets_its_limits_by_linear_solves(case):
    """At the optimiser's speeds to 1e-9; over a range also at 201 speeds, to 1e-3 (the grid's reach)."""
    model, p, _, ex, limits, res = case
    assert _meets(model, p, res.gain, res.delay, limits, ex, ex.speed_grid())
    if ex.is_range:
        assert _meets(model, p, res.gain, res.delay, limits, ex, np.linspace(ex.speeds.lo, ex.speeds.hi, 201), 1e-3)
    active = [lim for lim in limits if math.isclose(_quantity(model, p, res.gain, res.delay, lim, ex,
                                                              ex.speed_grid()), lim.value, rel_tol=1e-4)]
    assert active, "the case should have a limit on its boundary"
    for lim in limits:
        want = _quantity(model, p, res.gain, res.delay, lim, ex, ex.speed_grid())
        assert res.limits["optimum"][lim.name]["value"] == pytest.approx(want, rel=1e-6)


def test_constrained_optimum_no_worse_than_a_grid_under_the_same_limits(case):
    model, p, spec, ex, limits, res = case
    J = Objective(model, p, spec)
    assert res.objective == pytest.approx(J(res.gain, res.delay), rel=1e-12)
    best = math.inf
    for g in np.linspace(*GAINS, GRID):
        for t in np.linspace(*DELAYS, GRID):
            if chart.is_stable(model, p, g, t, margin=MARGIN) and _meets(model, p, g, t, limits, ex, ex.speed_grid()):
                best = min(best, J(g, t))
    assert math.isfinite(best)
    assert res.objective <= best * (1 + 1e-6)


def test_a_limit_no_stable_point_meets_gives_the_closest():
    """At 50 rad/s the engine's amplitude cannot go below 1.136e-3 m on a 121 x 81 grid of stable points."""
    model = load_model("halfcar")
    p = model.parameters()
    settings = SearchSettings(gain_bounds=GAINS, delay_bounds=DELAYS, margin=MARGIN, seed=1)
    with pytest.raises(LimitsNotMet) as err:
        optimise(model, p, ObjectiveSpec(norm="at", omega0=50.0, **EQ7), settings,
                 design_limits=(Limit("engine_displacement", 1e-3),), excitation=COSINE)
    closest = err.value.closest
    q = _quantity(model, p, closest["gain"], closest["delay"], Limit("engine_displacement", 1e-3), COSINE,
                  COSINE.speed_grid())
    assert 1e-3 < q <= 1.137e-3 and closest["limits"]["engine_displacement"]["value"] == pytest.approx(q, rel=1e-9)
    assert chart.unstable_count(model, p, closest["gain"], closest["delay"], margin=MARGIN) == 0


def test_cli_limits_json_and_exit_3():
    res = run_inline("optimise", "--norm", "at", "--gain-bounds", "-200000", "100000", "--delay-bounds", "0", "0.08",
                  "--limit", "static_stiffness_ratio=0.3", "--limit", "engine_displacement=2e-3", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    model = load_model("halfcar")
    p = model.parameters()
    for name, info in data["limits"]["optimum"].items():
        lim = Limit(name, info["limit"], upper=info["bound"] == "upper")
        assert info["value"] == pytest.approx(_quantity(model, p, data["gain"], data["delay"], lim, COSINE,
                                                        COSINE.speed_grid()), rel=1e-9)
        assert info["met"]
    assert data["limits"]["passive"]["engine_displacement"]["met"] is False
    bad = run_inline("optimise", "--norm", "at", "--gain-bounds", "-200000", "100000", "--delay-bounds", "0", "0.08",
                  "--limit", "engine_displacement=1e-3", "--json")
    assert bad.returncode == 3 and "closest found" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    closest = json.loads(bad.stdout)
    assert closest["feasible"] is False and closest["closest"]["limits"]["engine_displacement"]["met"] is False


@pytest.mark.parametrize("items, message", [
    (["x"], "NAME=VALUE"), (["engine_displacement=-1"], "> 0"), (["a=1", "a=2"], "twice"),
    (["engine_displacement=abc"], "not a number"),
])
def test_parse_limits_refuses(items, message):
    with pytest.raises(InputError, match=message):
        parse_limits(items)


def test_cli_limit_of_an_unknown_output():
    res = run_inline("optimise", "--limit", "wheel_travel=0.01")
    assert res.returncode == 2 and "no output 'wheel_travel'" in res.stderr


def test_single_loop_actuator_force_from_kd_is_the_declared_feedback_term():
    """The Kd rule (signal row scaled to largest entry 1) and the generated feedback_terms give one force."""
    from halfcar_sym.response.constraints import feedback_force, single_loop_limits

    model = load_model("halfcar")
    p = model.parameters()
    lm = single_loop_limits(model, p)
    general = feedback_force(model, p)
    w = np.array([3.0, 50.0, 157.0])
    point = (-120000.0, 0.03)
    X = lm.coordinates(point, w)
    np.testing.assert_allclose(lm.force(point, w, X), general(model.controls({"g": point[0], "tau": point[1]}), w, X),
                               rtol=1e-14)
    np.testing.assert_allclose(np.abs(lm.force(point, w, X)), 120000.0 * np.abs(X[0]), rtol=1e-14)  # f = g x_e
