"""The constrained optimum: stable with the margin (by the roots), no worse than passive or a brute-force grid."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from halfcar_sym import ParameterError, load_model
from halfcar_sym.response.objective import Objective, ObjectiveSpec
from halfcar_sym.response.optimise import NoFeasiblePoint, SearchSettings, optimise
from halfcar_sym.stability import chart
from halfcar_sym.stability.roots import rightmost_roots
from tests.cli_helpers import run_inline

#: The paper's eq. (7) objective terms, and its published point.
EQ7 = {"outputs": ("body_displacement", "pitch_angle"), "weights": (0.3, 0.7)}
PAPER_POINT = (-155000.0, 0.02)
#: Small bounds and a coarse frequency grid keep the tests fast; the full search is timed in bench/.
#: The oscillator's objective is the library's default (its displacement, weight 1).
CASES = {
    "halfcar-peak": ("halfcar", ObjectiveSpec(norm="peak", points=201, **EQ7), (-200000.0, 100000.0), (0.0, 0.08)),
    "paper-rms": ("halfcar-paper", ObjectiveSpec(norm="rms", points=201, **EQ7), (-200000.0, 100000.0), (0.0, 0.08)),
    "halfcar-at": ("halfcar", ObjectiveSpec(norm="at", omega0=50.0, **EQ7), (-200000.0, 100000.0), (0.0, 0.08)),
    "oscillator-peak": ("oscillator", ObjectiveSpec(norm="peak", band_hz=(0.0, 1.0), points=201), (-2.0, 2.0),
                        (0.0, 3.0)),
}
MARGIN = 0.5
GRID = 31  # brute-force grid: GRID x GRID points over the same bounds
#: The optimum may exceed the grid's best feasible value by at most this (relative): the search is continuous,
#: so it should be at or below every grid point; the slack covers only the polish's stopping tolerances.
GRID_TOLERANCE = 1e-6


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    name, spec, gain_bounds, delay_bounds = CASES[request.param]
    model = load_model(name)
    p = model.parameters()
    settings = SearchSettings(gain_bounds=gain_bounds, delay_bounds=delay_bounds, margin=MARGIN, seed=3)
    return model, p, spec, settings, optimise(model, p, spec, settings, reference=PAPER_POINT)


def test_optimum_is_stable_with_the_margin_by_the_roots(case):
    model, p, spec, settings, res = case
    roots = rightmost_roots(model, p, res.gain, res.delay, count=8)
    assert roots.spectral_abscissa <= -MARGIN
    assert np.all(roots.roots.real <= -MARGIN)
    assert res.spectral_abscissa == pytest.approx(roots.spectral_abscissa, abs=1e-9)
    assert chart.unstable_count(model, p, res.gain, res.delay, margin=MARGIN) == 0
    glo, ghi = settings.gain_bounds
    tlo, thi = settings.delay_bounds
    assert glo <= res.gain <= ghi and tlo <= res.delay <= thi


def test_optimum_objective_is_the_objective_there(case):
    model, p, spec, _, res = case
    assert res.objective == pytest.approx(Objective(model, p, spec)(res.gain, res.delay), rel=1e-12)


def test_optimum_no_worse_than_passive(case):
    model, p, spec, _, res = case
    passive = Objective(model, p, spec)(0.0, 0.0)
    assert res.passive_objective == pytest.approx(passive, rel=1e-12)
    assert res.objective <= passive
    assert res.improvement_percent == pytest.approx(100 * (passive - res.objective) / passive, rel=1e-9)


def test_optimum_no_worse_than_a_brute_force_grid(case):
    model, p, spec, settings, res = case
    J = Objective(model, p, spec)
    best = math.inf
    for g in np.linspace(*settings.gain_bounds, GRID):
        for tau in np.linspace(*settings.delay_bounds, GRID):
            if chart.is_stable(model, p, g, tau, margin=MARGIN):
                best = min(best, J(g, tau))
    assert math.isfinite(best)
    assert res.objective <= best * (1 + GRID_TOLERANCE)


def test_optimum_no_worse_than_a_fine_grid_around_it(case):
    model, p, spec, settings, res = case
    J = Objective(model, p, spec)
    (glo, ghi), (tlo, thi) = settings.gain_bounds, settings.delay_bounds
    dg, dt = 0.01 * (ghi - glo), 0.01 * (thi - tlo)
    best = math.inf
    for g in np.linspace(max(glo, res.gain - dg), min(ghi, res.gain + dg), 21):
        for tau in np.linspace(max(tlo, res.delay - dt), min(thi, res.delay + dt), 21):
            if chart.is_stable(model, p, g, tau, margin=MARGIN):
                best = min(best, J(g, tau))
    assert math.isfinite(best)
    assert res.objective <= best * (1 + GRID_TOLERANCE)


def test_reference_point_reported_with_its_feasibility(case):
    model, p, spec, _, res = case
    pp = res.reference_point
    assert (pp.gain, pp.delay) == PAPER_POINT
    roots = rightmost_roots(model, p, *PAPER_POINT)
    assert pp.spectral_abscissa == pytest.approx(roots.spectral_abscissa, abs=1e-9)
    assert pp.feasible == (roots.spectral_abscissa <= -MARGIN)
    assert pp.objective == pytest.approx(Objective(model, p, spec)(*PAPER_POINT), rel=1e-12)


def test_no_reference_point_unless_asked_for():
    """The optimiser used to evaluate the paper's point for every model; now only a caller's point."""
    model = load_model("oscillator")
    p = model.parameters()
    settings = SearchSettings(gain_bounds=(-2.0, 2.0), delay_bounds=(0.0, 3.0), margin=0.3, maxiter=10)
    res = optimise(model, p, ObjectiveSpec(points=101, band_hz=(0.0, 1.0)), settings)
    assert res.reference_point is None and res.as_json()["reference_point"] is None
    assert res.spec.outputs == ("displacement",) and res.as_json()["outputs"] == ["displacement"]
    assert rightmost_roots(model, p, res.gain, res.delay).spectral_abscissa <= -0.3
    with pytest.raises(ParameterError, match="reference"):
        optimise(model, p, settings=settings, reference=(0.0, -1.0))


def test_same_seed_same_answer():
    model = load_model("halfcar")
    p = model.parameters()
    spec = ObjectiveSpec(norm="rms", points=101, **EQ7)
    settings = SearchSettings(gain_bounds=(-160000.0, 50000.0), delay_bounds=(0.0, 0.05), seed=11, maxiter=15)
    a, b = optimise(model, p, spec, settings), optimise(model, p, spec, settings)
    assert (a.gain, a.delay, a.objective) == (b.gain, b.delay, b.objective)


def test_different_seeds_reach_the_same_optimum():
    # A case where a plain differential evolution (no scan in the first population) ended in the basin at
    # g = +99159 N/m, J = 3.9e-7 for 2 of 6 seeds, while the optimum near g = -ke has J = 1.97e-7.
    model = load_model("halfcar")
    p = model.parameters()
    spec = ObjectiveSpec(norm="at", omega0=50.0, **EQ7)
    values = []
    for seed in range(6):
        settings = SearchSettings(gain_bounds=(-290248.0, 299712.0), delay_bounds=(0.0, 0.264), margin=0.0, seed=seed)
        values.append(optimise(model, p, spec, settings).objective)
    assert max(values) <= min(values) * (1 + 1e-5)
    assert max(values) < 2.0e-7


def test_a_margin_nothing_meets_raises():
    model = load_model("halfcar")
    p = model.parameters()
    passive = rightmost_roots(model, p, 0.0, 0.0).spectral_abscissa
    settings = SearchSettings(gain_bounds=(-1000.0, 1000.0), delay_bounds=(0.0, 0.01), margin=-passive + 1.0,
                              maxiter=5, population=16, scan_gains=5)
    with pytest.raises(NoFeasiblePoint):
        optimise(model, p, ObjectiveSpec(norm="at", omega0=50.0), settings)


@pytest.mark.parametrize("kwargs", [{"gain_bounds": (1.0, -1.0)}, {"delay_bounds": (-0.1, 0.1)},
                                    {"margin": -0.5}, {"margin": math.inf}, {"seed": -1}])
def test_search_settings_reject_bad_input(kwargs):
    with pytest.raises(ParameterError):
        SearchSettings(**kwargs)


def test_optimise_cli_json():
    res = run_inline("optimise", "--norm", "at", "--gain-bounds", "-150000", "50000", "--delay-bounds", "0", "0.05",
                  "--seed", "2", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    for key in ("gain", "delay", "objective", "passive_objective", "improvement_percent", "spectral_abscissa"):
        assert isinstance(data[key], float)
    assert data["norm"] == "at"
    assert set(data["reference_point"]) == {"gain", "delay", "objective", "spectral_abscissa", "feasible"}
    assert (data["reference_point"]["gain"], data["reference_point"]["delay"]) == PAPER_POINT
    assert data["reference_point"]["feasible"] is False
    assert (data["outputs"], data["weights"]) == (list(EQ7["outputs"]), list(EQ7["weights"]))
    model = load_model("halfcar")
    p = model.parameters()
    assert rightmost_roots(model, p, data["gain"], data["delay"]).spectral_abscissa <= -0.5
    J = Objective(model, p, ObjectiveSpec(norm="at", omega0=50.0, **EQ7))
    assert data["objective"] == pytest.approx(J(data["gain"], data["delay"]), rel=1e-12)
    assert data["objective"] <= data["passive_objective"]


def test_optimise_cli_on_the_oscillator():
    """``optimise --model oscillator`` used to fail (the objective named the half-car's outputs)."""
    res = run_inline("optimise", "--model", "oscillator", "--gain-bounds", "-2", "2", "--delay-bounds", "0", "3",
                  "--band", "0", "1", "--points", "201", "--reference", "-0.7", "1", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["outputs"] == ["displacement"] and data["weights"] == [1.0]
    model = load_model("oscillator")
    p = model.parameters()
    roots = rightmost_roots(model, p, data["gain"], data["delay"], count=8)
    assert roots.spectral_abscissa <= -0.5 and np.all(roots.roots.real <= -0.5)
    J = Objective(model, p, ObjectiveSpec(band_hz=(0.0, 1.0), points=201))
    assert data["objective"] == pytest.approx(J(data["gain"], data["delay"]), rel=1e-12)
    assert data["objective"] <= data["passive_objective"]
    ref = data["reference_point"]
    assert ref["objective"] == pytest.approx(J(-0.7, 1.0), rel=1e-12)
    assert ref["feasible"] == (rightmost_roots(model, p, -0.7, 1.0).spectral_abscissa <= -0.5)
    text = run_inline("optimise", "--model", "oscillator", "--gain-bounds", "-2", "2", "--delay-bounds", "0", "3",
                   "--band", "0", "1", "--points", "201")
    assert text.returncode == 0, text.stderr
    assert "g (1/s^2)" in text.stdout and "paper" not in text.stdout and "N/m" not in text.stdout


def test_messages_name_the_argument_and_the_cli_the_option():
    with pytest.raises(ParameterError, match=r"^gain_bounds 5 1: need finite LO < HI$"):
        SearchSettings(gain_bounds=(5.0, 1.0))
    res = run_inline("optimise", "--gain-bounds", "5", "1")
    assert res.returncode == 2
    assert res.stderr.strip() == "halfcar optimise: error: --gain-bounds 5 1: need finite LO < HI"


@pytest.mark.parametrize(
    "args, code",
    [
        (("--gain-bounds", "5", "1"), 2),
        (("--delay-bounds", "-1", "1"), 2),
        (("--margin", "-1"), 2),
        (("--norm", "max"), 2),
        (("--band", "3", "1"), 2),
        (("--margin", "50", "--gain-bounds", "-10", "10", "--delay-bounds", "0", "0.001"), 3),
    ],
)
def test_optimise_cli_errors_are_one_line(args, code):
    res = run_inline("optimise", *args)
    assert res.returncode == code
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
