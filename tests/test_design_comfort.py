"""``--weighting iso2631`` in frf, simulate and optimise, against ISO 2631-1's tabulated factors and linear solves.

ISO 2631-1:1997 Table 3 prints Wk = 0.513 at 25 Hz and 0.246 at 50 Hz; Table 4
prints We = 0.0399 at 25 Hz and 0.0194 at 50 Hz (factors x 1000: 513, 246, 39.9,
19.4).  A 4-cylinder 4-stroke engine at 750 rpm has its 2nd order at 25 Hz and
its 4th at 50 Hz, so a weighted RMS there can be had from the table alone, to
its three digits.  The combined value uses clause 8.2's factors (1 for z, 0.40
m/rad for pitch).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from halfcar_sym import ParameterError, load_model
from halfcar_sym.response import comfort
from tests.cli_helpers import run_inline
from tests.test_frf import solve_from_matrices

POINT = (-140000.0, 0.03)
#: (frequency Hz, force N, Wk, We) of the orders 2=150,4=30 at 750 rpm; factors as printed in the standard.
TABLE_LINES = ((25.0, 150.0, 0.513, 0.0399), (50.0, 30.0, 0.246, 0.0194))
#: Three printed digits: half a unit of the last one, relative (0.0194: 2.6e-3).
TABLE_REL = 3e-3


def _table_comfort(model, g: float, tau: float) -> tuple[float, float, float]:
    """(a_w body, a_w pitch, a_v) of the steady state at the table's lines, H by linear solves."""
    p = model.parameters()
    kz, kr = model.output_index("body_acceleration"), model.output_index("pitch_acceleration")
    z2 = r2 = 0.0
    for f, a, wk, we in TABLE_LINES:
        X = solve_from_matrices(model, p, g, tau, 2 * math.pi * f)
        z2 += (a * abs(X[kz]) * wk) ** 2 / 2
        r2 += (a * abs(X[kr]) * we) ** 2 / 2
    return math.sqrt(z2), math.sqrt(r2), math.hypot(math.sqrt(z2), 0.40 * math.sqrt(r2))


def test_axes_of_the_shipped_models(halfcar, oscillator):
    axes = comfort.comfort_axes(halfcar)
    assert [(a.output, a.weighting, a.axis, a.factor) for a in axes] == [
        ("body_acceleration", "Wk", "z", 1.0), ("pitch_acceleration", "We", "ry", 0.40)]
    assert [(a.output, a.weighting, a.axis) for a in comfort.comfort_axes(oscillator)] == [("acceleration", "Wk", "z")]
    with pytest.raises(ParameterError, match="is not one"):
        comfort.comfort_axes(halfcar, ["body_displacement"])
    z = comfort.ComfortAxis("a", "Wk", "z", 1.0)
    with pytest.raises(ParameterError, match="both on axis z"):
        comfort.check_combined([z, comfort.ComfortAxis("b", "Wk", "z", 1.0)])


def test_frf_weighting_against_the_standards_table(tmp_path):
    res = run_inline("frf", "--gain", str(POINT[0]), "--delay", str(POINT[1]), "--rpm", "750", "--orders",
                  "2=150,4=30", "--weighting", "iso2631", "--out", str(tmp_path / "f"), "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)["comfort"]
    z, r, av = _table_comfort(load_model("halfcar"), *POINT)
    fb = data["feedback"]
    assert fb["outputs"]["body_acceleration"]["rms"][0] == pytest.approx(z, rel=TABLE_REL)
    assert fb["outputs"]["pitch_acceleration"]["rms"][0] == pytest.approx(r, rel=TABLE_REL)
    assert fb["combined"][0] == pytest.approx(av, rel=TABLE_REL) and fb["worst"] == fb["combined"][0]
    assert "0.4 a_w pitch_acceleration" in fb["formula"] and "ISO 2631-1" in fb["formula"]
    assert data["passive"]["combined"][0] == pytest.approx(_table_comfort(load_model("halfcar"), 0, 0)[2],
                                                           rel=TABLE_REL)


def test_frf_weighting_text_states_the_factors(tmp_path):
    res = run_inline("frf", "--weighting", "iso2631", "--out", str(tmp_path / "f"))
    assert res.returncode == 0, res.stderr
    assert "a_v = sqrt((a_w body_acceleration)^2 + (0.4 a_w pitch_acceleration)^2)" in res.stdout
    assert "Wk" in res.stdout and "We" in res.stdout and "under 300 cos(50 t) N" in res.stdout


@pytest.mark.slow
def test_simulate_weighting_tends_to_the_steady_state(tmp_path):
    """The record's weighted RMS differs from the steady state's by the start-up, a share falling as 1/T."""
    _, _, av = _table_comfort(load_model("halfcar"), *POINT)
    errors = []
    for t_end in ("20", "40"):
        res = run_inline("simulate", "--gain", str(POINT[0]), "--delay", str(POINT[1]), "--rpm", "750", "--orders",
                      "2=150,4=30", "--weighting", "iso2631", "--t-end", t_end, "--no-passive",
                      "--out", str(tmp_path / t_end), "--json")
        assert res.returncode == 0, res.stderr
        errors.append(json.loads(res.stdout)["comfort"]["feedback_combined"] / av - 1)
    assert abs(errors[0]) < 0.015 and abs(errors[1]) < 0.6 * abs(errors[0]) + TABLE_REL


def test_simulate_weighting_is_the_weighted_record(tmp_path):
    """simulate's value is the record's frequency-domain weighting (the steady state's lines weighted by the table)."""
    res = run_inline("simulate", "--gain", str(POINT[0]), "--delay", str(POINT[1]), "--rpm", "750", "--orders",
                  "2=150,4=30", "--weighting", "iso2631", "--t-end", "8", "--out", str(tmp_path / "s"), "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)["comfort"]
    _, _, av = _table_comfort(load_model("halfcar"), *POINT)
    assert data["feedback_combined"] == pytest.approx(av, rel=0.05)
    z = data["outputs"]["body_acceleration"]
    assert data["feedback_combined"] == pytest.approx(math.hypot(z["feedback_rms"], 0.4 * data["outputs"][
        "pitch_acceleration"]["feedback_rms"]), rel=1e-12)
    assert data["passive_combined"] > 0


def test_optimise_weighting_json_is_the_tables_value():
    res = run_inline("optimise", "--rpm", "750", "--orders", "2=150,4=30", "--weighting", "iso2631", "--gain-bounds",
                  "-200000", "100000", "--delay-bounds", "0", "0.08", "--seed", "1", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["norm"] == "lines" and data["weighting"] == "iso2631"
    assert data["outputs"] == ["body_acceleration", "pitch_acceleration"] and data["weights"] == [1.0, 0.4]
    model = load_model("halfcar")
    assert data["objective"] == pytest.approx(_table_comfort(model, data["gain"], data["delay"])[2], rel=TABLE_REL)
    assert data["passive_objective"] == pytest.approx(_table_comfort(model, 0.0, 0.0)[2], rel=TABLE_REL)
    assert data["objective"] < data["passive_objective"]


@pytest.mark.parametrize("argv, message", [
    (("optimise", "--weighting", "iso2631", "--weights", "1", "2"), "multiplying factors"),
    (("optimise", "--weighting", "iso2631", "--norm", "peak"), "use the norm lines"),
    (("optimise", "--weighting", "iso2631", "--outputs", "body_displacement"), "is not one"),
    (("optimise", "--weighting", "iso"), "invalid choice"),
])
def test_weighting_refusals(argv, message):
    res = run_inline(*argv)
    assert res.returncode == 2 and message in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_weighting_of_an_axis_pair_is_the_vibration_total_value():
    """a_v = sqrt(a_z^2 + (0.4 a_ry)^2): clause 6.5's formula with clause 8.2's factors."""
    axes = comfort.comfort_axes(load_model("halfcar"))
    assert comfort.combined_value(axes, [0.3, 0.5]) == pytest.approx(math.sqrt(0.09 + 0.04), rel=1e-15)
    assert np.allclose(comfort.combined_array(axes, np.array([[0.3, 0.6], [0.5, 0.0]])), [math.sqrt(0.13), 0.6])
