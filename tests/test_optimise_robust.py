"""``optimise --robust``: stable with the margin at every enforced car (by the roots), and for the sampled set.

Second methods: the rightmost roots (Chebyshev collocation + Newton, not the
chart the search uses) at every vertex and enforced sample; an independent set
of cars drawn with NumPy's generator, checked by the roots; and the objective
over the set recomputed car by car.
"""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from halfcar_sym import load_model
from halfcar_sym.response.objective import Objective, ObjectiveSpec
from halfcar_sym.response.optimise import SearchSettings
from halfcar_sym.response.robust import optimise_robust, robust_set
from halfcar_sym.stability.roots import rightmost_roots
from halfcar_sym.sweep.sampling import parse_vary
from tests.cli_helpers import run_inline

EQ7 = {"outputs": ("body_displacement", "pitch_angle"), "weights": (0.3, 0.7)}
MARGIN = 0.5
#: The issue's set: ke, me, mc within 10 %, ce within 20 %.
VARY = ["ke=+-10%", "me=+-10%", "mc=+-10%", "ce=+-20%"]


@pytest.fixture(scope="module")
def robust():
    model = load_model("halfcar")
    p = model.parameters()
    specs = parse_vary(VARY, model, p)
    settings = SearchSettings(gain_bounds=(-200000.0, 100000.0), delay_bounds=(0.0, 0.08), margin=MARGIN, seed=4)
    spec = ObjectiveSpec(norm="peak", points=201, **EQ7)
    result = optimise_robust(model, p, "halfcar", specs, spec, settings, verify_samples=2000, samples=32)
    return model, p, specs, result


def test_robust_set_vertices_and_samples(halfcar):
    p = halfcar.parameters()
    specs = parse_vary(["ke=+-10%", "me=50:70", "ce=normal:1100:50"], halfcar, p)
    s = robust_set(p, specs, samples=8, seed=2)
    ke, me, ce = (halfcar.param_names.index(n) for n in ("ke", "me", "ce"))
    assert s.vertices.shape == (4, p.size)  # the two uniform specs; the normal one at its mean
    assert sorted(map(tuple, s.vertices[:, [ke, me]].tolist())) == sorted(itertools.product((135000.0, 165000.0),
                                                                                             (50.0, 70.0)))
    assert np.all(s.vertices[:, ce] == 1100.0)
    assert s.samples.shape == (8, p.size) and np.array_equal(s.samples, robust_set(p, specs, 8, 2).samples)
    others = [i for i in range(p.size) if i not in (ke, me, ce)]
    assert np.array_equal(s.samples[:, others], np.repeat(p[None, others], 8, axis=0))


def test_robust_optimum_stable_at_every_enforced_car_by_the_roots(robust):
    model, p, _, r = robust
    cars = r.cars.cars
    assert cars.shape[0] == 16 + 32 + r.cars.added.shape[0]
    for car in [p, *cars]:
        roots = rightmost_roots(model, np.ascontiguousarray(car), r.robust.gain, r.robust.delay, count=4)
        assert roots.spectral_abscissa <= -MARGIN


def test_robust_optimum_stable_on_an_independent_sample(robust):
    """600 cars uniform in the box from NumPy's generator: every one stable with the margin by the roots."""
    model, p, specs, r = robust
    rng = np.random.default_rng(12345)
    for _ in range(600):
        car = p.copy()
        for s in specs:
            car[s.index] = rng.uniform(s.a, s.b)
        assert rightmost_roots(model, car, r.robust.gain, r.robust.delay, count=2).spectral_abscissa <= -MARGIN


def test_robust_sweep_meets_the_request_and_the_nominal_does_not(robust):
    _, _, _, r = robust
    assert r.meets_request and r.robust_check.ci95[0] >= 0.99 and r.robust_check.samples == 2000
    assert r.nominal_check.probability < 0.9  # the nominal optimum sits on the margin boundary at g ~ -ke
    assert r.robust.objective >= r.nominal.objective * (1 - 1e-9)  # a smaller feasible set
    data = r.as_json(load_model("halfcar"))
    assert data["price_of_robustness"]["percent"] == pytest.approx(
        100 * (r.robust.objective / r.nominal.objective - 1), rel=1e-12)
    assert set(data["robust"]) >= {"gain", "delay", "controls", "objective", "spectral_abscissa",
                                   "stable_probability", "ci95"}


def test_objective_over_the_worst_car_is_the_largest_j():
    """Two uncertain parameters (4 vertices, 8 samples), J at 50 rad/s: the worst case recomputed car by car."""
    model = load_model("halfcar")
    p = model.parameters()
    specs = parse_vary(["ke=+-10%", "me=+-10%"], model, p)
    settings = SearchSettings(gain_bounds=(-200000.0, 100000.0), delay_bounds=(0.0, 0.08), margin=MARGIN, seed=1,
                              maxiter=20)
    spec = ObjectiveSpec(norm="at", omega0=50.0, **EQ7)
    r = optimise_robust(model, p, "halfcar", specs, spec, settings, "worst", samples=8, verify_samples=1000)
    g, tau = r.robust.gain, r.robust.delay
    worst = max(Objective(model, np.ascontiguousarray(c), spec)(g, tau) for c in [p, *r.cars.cars])
    assert r.robust.objective == pytest.approx(worst, rel=1e-12)
    for car in [p, *r.cars.cars]:
        assert rightmost_roots(model, np.ascontiguousarray(car), g, tau).spectral_abscissa <= -MARGIN


def test_cli_robust_json_and_refusals():
    res = run_inline("optimise", "--norm", "at", "--gain-bounds", "-200000", "100000", "--delay-bounds", "0", "0.08",
                  "--robust", "ke=+-10%", "--robust", "me=+-10%", "--robust-samples", "8", "--verify-samples",
                  "1000", "--workers", "1", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["robust_set"]["vertices"] == 4 and data["samples"] == 1000 and data["meets_request"] is True
    model = load_model("halfcar")
    roots = rightmost_roots(model, model.parameters(), data["robust"]["gain"], data["robust"]["delay"])
    assert roots.spectral_abscissa == pytest.approx(data["robust"]["spectral_abscissa"], abs=1e-9)
    high = run_inline("optimise", "--norm", "at", "--gain-bounds", "-200000", "100000", "--delay-bounds", "0", "0.08",
                   "--robust", "ke=+-10%", "--robust-samples", "8", "--verify-samples", "1000",
                   "--stable-probability", "0.9999", "--workers", "1", "--json")
    assert high.returncode == 3 and "below the requested 0.9999" in high.stderr  # 1000 cars cannot show 0.9999
    assert json.loads(high.stdout)["meets_request"] is False
    for argv, message in ((("--robust", "zz=+-1%"), "unknown parameter"),
                          (("--robust", "ke=+-10%", "--verify-samples", "10"), "at least 1000")):
        bad = run_inline("optimise", *argv)
        assert bad.returncode == 2 and message in bad.stderr, bad.stderr


@pytest.mark.slow
def test_cli_robust_with_the_issues_set_and_10000_cars():
    """The issue's set (ke, me, mc 10 %, ce 20 %), the paper's objective, a sweep of 10 000 cars on dask."""
    res = run_inline("optimise", "--robust", "ke=+-10%", "--robust", "me=+-10%", "--robust", "mc=+-10%", "--robust",
                  "ce=+-20%", "--workers", "2", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["samples"] == 10000 and data["ci95"][0] >= 0.99
    assert data["nominal"]["stable_probability"] < 0.6


def test_a_nominal_optimum_found_before_is_the_one_optimise_robust_finds(robust):
    """``nominal_optimum`` (what a caller with several sets passes back as ``nominal``) equals the nominal row
    that ``optimise_robust`` searched itself, to the last bit."""
    from halfcar_sym.response.robust import nominal_optimum

    model, p, _, r = robust
    settings = SearchSettings(gain_bounds=(-200000.0, 100000.0), delay_bounds=(0.0, 0.08), margin=MARGIN, seed=4)
    n = nominal_optimum(model, p, ObjectiveSpec(norm="peak", points=201, **EQ7), settings)
    assert (n.gain, n.delay, n.objective, n.spectral_abscissa) == \
        (r.nominal.gain, r.nominal.delay, r.nominal.objective, r.nominal.spectral_abscissa)
