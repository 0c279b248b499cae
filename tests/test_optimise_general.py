"""``optimise`` over any named controls: model files with several gains and delays, limits, the options.

Independent of the search: stability by a winding number of ``det Delta(s)``
(the matrix route, LU of ``Delta`` assembled here from ``delta_matrices``) around
the rectangle ``[-A, R] x [-iY, iY]``, which holds every root with
``Re s >= -A`` of these retarded models; the objective and the limits by linear
solves of ``Delta(i w) X = b``; and a brute-force grid over the same bounds.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from halfcar_sym import load_model
from halfcar_sym.response.constraints import Limit
from halfcar_sym.response.engine_orders import EngineExcitation, EngineOrder, SpeedRange
from halfcar_sym.response.excitation import Excitation
from halfcar_sym.response.objective import LINES, Objective, ObjectiveSpec
from halfcar_sym.response.search import (
    GeneralSettings,
    control_bounds,
    general_transfer,
    optimise_controls,
    rule_gain_bound,
)
from halfcar_sym.stability.spectrum import stability_verdict
from tests.cli_helpers import run_inline

ROOT = Path(__file__).resolve().parents[1]
PD = str(ROOT / "examples" / "quarter_car_pd.toml")
TWO = str(ROOT / "examples" / "two_delay_quarter_car.toml")
VELOCITY = str(ROOT / "tests" / "models" / "halfcar_velocity.py")
MARGIN = 0.5
ORDERS = Excitation.engine_orders(EngineExcitation((EngineOrder(2.0, 150.0), EngineOrder(4.0, 30.0)), 750.0),
                                  SpeedRange(750.0, 750.0))
PD_BOUNDS = {"kp": (-20000.0, 20000.0), "kv": (0.0, 3000.0), "tau": (0.0, 0.05)}
FAST = GeneralSettings(margin=MARGIN, seed=3, population=12, maxiter=25)


def _delta(model, p, c, s: np.ndarray) -> np.ndarray:
    """Delta(s) = sum_j s^j (X[j,0] + sum_k X[j,k] e^{-s tau_k}) from the generated matrices, at every s."""
    X = model.kernels.delta_matrices(p, c)
    tau = np.asarray(c)[list(model.kernels.DELAY_CONTROLS)]
    E = np.concatenate([np.ones((s.size, 1)), np.exp(-np.outer(s, tau))], axis=1)
    return sum(s[:, None, None] ** j * np.einsum("wk,kab->wab", E, X[j]) for j in range(3))


def winding_count(model, p, c, A: float, R: float = 400.0, Y: float = 400.0, n: int = 4000) -> int:
    """Zeros of det Delta in [-A, R] x [-iY, iY], by the change of its argument around the rectangle.

    The contour is refined where the argument turns by more than 0.2 rad between two points (near a root
    close to it), so every step of the sum is small.
    """
    corners = [-A - 1j * Y, R - 1j * Y, R + 1j * Y, -A + 1j * Y, -A - 1j * Y]
    z = np.concatenate([np.linspace(a, b, n, endpoint=False) for a, b in zip(corners, corners[1:])] + [[corners[0]]])
    d = np.linalg.det(_delta(model, p, c, z))
    for _ in range(60):
        step = np.angle(d[1:] / d[:-1])
        big = np.flatnonzero(np.abs(step) > 0.2)
        if big.size == 0:
            return round(float(np.sum(step)) / (2 * math.pi))
        mid = 0.5 * (z[big] + z[big + 1])
        z, d = np.insert(z, big + 1, mid), np.insert(d, big + 1, np.linalg.det(_delta(model, p, c, mid)))
    raise AssertionError("the contour passes through a root")


def _steady_rms(model, p, c, name: str, ex: Excitation) -> float:
    """An output's steady-state RMS under the lines, by linear solves."""
    f, a = ex.table(ex.speed_grid())
    k = model.output_index(name)
    row, order = model.kernels.output_matrix(p)[k], model.kernels.OUTPUT_ORDERS[k]
    total = 0.0
    for fj, aj in zip(f[0], a[0]):
        s = 2j * math.pi * fj
        X = np.linalg.solve(_delta(model, p, c, np.array([s]))[0], model.kernels.input_vector(p).astype(complex))
        total += (aj * abs(s**order * (row @ X))) ** 2 / 2
    return math.sqrt(total)


@pytest.fixture(scope="module")
def pd_case():
    model = load_model(PD)
    p = model.parameters()
    spec = ObjectiveSpec(norm=LINES, excitation=ORDERS, outputs=("body_displacement",), weights=(1.0,))
    return model, p, spec, optimise_controls(model, p, spec, PD_BOUNDS, FAST)


def test_general_optimum_is_stable_by_the_winding_number(pd_case):
    model, p, _, res = pd_case
    assert winding_count(model, p, res.controls, MARGIN - 1e-6) == 0  # the optimum may sit on Re s = -A
    assert winding_count(model, p, model.controls({"kp": -1.9e4, "tau": 0.05}), 0.0) > 0  # the count sees roots
    assert res.spectral_abscissa <= -MARGIN and "agree" in res.verdict


def test_general_objective_by_linear_solves(pd_case):
    model, p, spec, res = pd_case
    assert res.objective == pytest.approx(_steady_rms(model, p, res.controls, "body_displacement", ORDERS), rel=1e-9)
    passive = model.controls({})
    assert res.passive_objective == pytest.approx(_steady_rms(model, p, passive, "body_displacement", ORDERS),
                                                  rel=1e-9)
    assert res.objective < res.passive_objective


def test_general_optimum_no_worse_than_a_brute_force_grid(pd_case):
    model, p, spec, res = pd_case
    J = Objective(model, p, spec, transfer=general_transfer(model, p))
    best = math.inf
    for kp in np.linspace(*PD_BOUNDS["kp"], 9):
        for kv in np.linspace(*PD_BOUNDS["kv"], 9):
            for tau in np.linspace(*PD_BOUNDS["tau"], 9):
                c = model.controls({"kp": kp, "kv": kv, "tau": tau})
                if stability_verdict(model.system(p, c), MARGIN).stable:
                    best = min(best, J(*c))
    assert math.isfinite(best) and res.objective <= best * (1 + 1e-6)


def test_general_limits_met_by_linear_solves_and_no_worse_than_a_grid():
    """At 8 rad/s the unlimited optimum (kp = -16087 N/m) softens the car; a static stiffness ratio >= 0.8 moves it."""
    model = load_model(PD)
    p = model.parameters()
    w, force = 8.0, 300.0
    spec = ObjectiveSpec(norm="at", omega0=w, outputs=("body_displacement",), weights=(1.0,))
    limits = (Limit("body_acceleration", 0.65), Limit("static_stiffness_ratio", 0.8, upper=False))
    res = optimise_controls(model, p, spec, PD_BOUNDS, FAST, limits, Excitation.single(force, w))
    b = model.kernels.input_vector(p)
    k_passive = 1.0 / float(b @ np.linalg.solve(model.kernels.delta_matrices(p, model.controls({}))[0, 0], b))

    def meets(c) -> bool:
        ratio = 1.0 / float(b @ np.linalg.solve(model.kernels.delta_matrices(p, c)[0].sum(axis=0), b)) / k_passive
        X = np.linalg.solve(_delta(model, p, c, np.array([1j * w]))[0], b.astype(complex))
        return force * w**2 * abs(X[0]) <= 0.65 * (1 + 1e-9) and ratio >= 0.8 * (1 - 1e-9)

    assert meets(res.controls) and winding_count(model, p, res.controls, MARGIN - 1e-6) == 0
    assert not meets(model.controls({"kp": -16087.0, "kv": 3000.0, "tau": 0.0}))
    assert res.limits["optimum"]["static_stiffness_ratio"]["met"]
    J = Objective(model, p, spec, transfer=general_transfer(model, p))
    grid = (model.controls({"kp": kp, "kv": kv, "tau": t}) for kp in np.linspace(*PD_BOUNDS["kp"], 9)
            for kv in np.linspace(*PD_BOUNDS["kv"], 9) for t in np.linspace(*PD_BOUNDS["tau"], 9))
    best = min(J(*c) for c in grid if meets(c) and stability_verdict(model.system(p, c), MARGIN).stable)
    assert res.objective <= best * (1 + 1e-6)


def test_default_bounds_rule_and_declared_bounds():
    """PD quarter car: K = [[ks, -ks], [-ks, ks + kt]], C = cs [[1, -1], [-1, 1]], kp and kv enter with |entry| 1."""
    model = load_model(PD)
    p = model.parameters()
    assert rule_gain_bound(model, p, 0) == pytest.approx(18000.0 + 200000.0, rel=1e-12)
    assert rule_gain_bound(model, p, 1) == pytest.approx(1000.0, rel=1e-12)
    b = control_bounds(model, p, {"kv": (0.0, 500.0)}).as_json()
    assert b["kp"] == {"lo": -218000.0, "hi": 218000.0, "from": "rule"}
    assert b["kv"] == {"lo": 0.0, "hi": 500.0, "from": "option"}
    assert b["tau"] == {"lo": 0.0, "hi": 0.2, "from": "rule"}
    two = load_model(TWO)
    assert control_bounds(two, two.parameters(), {}).as_json()["csky"] == {"lo": 0.0, "hi": 5000.0, "from": "model"}


def test_cli_general_json_and_weight():
    res = run_inline("optimise", "--model", PD, "--bound", "kp=-20000:20000", "--bound", "kv=0:3000", "--bound",
                  "tau=0:0.05", "--rpm", "750", "--orders", "2=150,4=30", "--weight", "body_displacement=1",
                  "--seed", "3", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert "gain" not in data and set(data["controls"]) == {"kp", "kv", "tau"}
    model = load_model(PD)
    p = model.parameters()
    c = model.controls(data["controls"])
    assert data["objective"] == pytest.approx(_steady_rms(model, p, c, "body_displacement", ORDERS), rel=1e-9)
    assert winding_count(model, p, c, MARGIN - 1e-6) == 0
    assert data["bounds"]["kv"] == {"lo": 0.0, "hi": 3000.0, "from": "option"}


def test_cli_one_gain_one_delay_model_keeps_gain_and_delay():
    """The half-car with a velocity loop (g, gv, tau), gv fixed at 0: JSON has controls, no gain/delay (two gains)."""
    res = run_inline("optimise", "--model", VELOCITY, "--norm", "at", "--bound", "g=-150000:50000", "--bound",
                  "gv=0:0", "--bound", "tau=0:0.05", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["controls"]["gv"] == 0.0 and "gain" not in data
    model = load_model(VELOCITY)
    assert winding_count(model, model.parameters(), model.controls(data["controls"]), MARGIN - 1e-6, R=600,
                         Y=600) == 0


def test_single_loop_bound_and_weight_are_the_shorthands():
    """--bound g=/tau= is --gain-bounds/--delay-bounds; --weight is --outputs with --weights; JSON adds controls."""
    common = ("optimise", "--norm", "at", "--seed", "2", "--json")
    a = run_inline(*common, "--gain-bounds", "-150000", "50000", "--delay-bounds", "0", "0.05", "--outputs",
                "body_displacement", "pitch_angle", "--weights", "0.3", "0.7")
    b = run_inline(*common, "--bound", "g=-150000:50000", "--bound", "tau=0:0.05", "--weight", "body_displacement=0.3",
                "--weight", "pitch_angle=0.7")
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    da, db = json.loads(a.stdout), json.loads(b.stdout)
    assert (da["gain"], da["delay"], da["objective"]) == (db["gain"], db["delay"], db["objective"])
    assert db["controls"] == {"g": db["gain"], "tau": db["delay"]}


@pytest.mark.parametrize("argv, message", [
    (("--weight", "body_displacement=1", "--outputs", "pitch_angle"), "not both"),
    (("--weight", "body_displacement"), "NAME=W"),
    (("--gain-bounds", "-1", "1", "--bound", "g=-2:2"), "give one of them"),
    (("--bound", "zz=0:1"), "no control 'zz'"),
    (("--bound", "g=1"), "NAME=LO:HI"),
    (("--model", PD, "--gain-bounds", "-1", "1"), "use --bound NAME=LO:HI"),
    (("--model", PD, "--reference", "0", "0"), "--reference"),
    (("--model", PD, "--bound", "tau=-1:0.1"), ">= 0"),
])
def test_optimise_option_refusals(argv, message):
    res = run_inline("optimise", *argv)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and len(res.stderr.strip().splitlines()) <= 2


def test_no_stable_point_is_exit_3():
    res = run_inline("optimise", "--model", PD, "--margin", "100", "--bound", "kp=-1000:1000", "--bound", "kv=0:10",
                  "--bound", "tau=0:0.01")
    assert res.returncode == 3 and "no point with every root at Re s <= -100" in res.stderr


def test_feedback_terms_of_the_model_files():
    """The PD car: f = kp x_s(t - tau) + kv x_s'(t - tau); the two-delay car: kd (x_s - x_u), csky x_s'."""
    pd = load_model(PD)
    gains, delays, orders, signals = pd.kernels.feedback_terms(pd.parameters(), pd.controls({"kp": 3.0, "kv": 5.0}))
    assert gains.tolist() == [3.0, 5.0] and delays.tolist() == [1, 1] and orders.tolist() == [0, 1]
    assert signals.tolist() == [[1.0, 0.0], [1.0, 0.0]]
    two = load_model(TWO)
    c = two.controls({"kd": 2.0, "csky": 7.0})
    gains, delays, orders, signals = two.kernels.feedback_terms(two.parameters(), c)
    assert gains.tolist() == [2.0, 7.0] and orders.tolist() == [0, 1] and signals.tolist() == [[1, -1], [1, 0]]
    assert [two.delay_names[k - 1] for k in delays] == ["tau_a", "tau_s"]


def test_general_actuator_force_limit_by_its_closed_form():
    """|f| = |kp + i w kv| |X_s| F at 8 rad/s; limited to 100 N the optimum moves off the unlimited one."""
    model = load_model(PD)
    p = model.parameters()
    w, force = 8.0, 300.0
    spec = ObjectiveSpec(norm="at", omega0=w, outputs=("body_displacement",), weights=(1.0,))
    res = optimise_controls(model, p, spec, PD_BOUNDS, FAST, (Limit("actuator_force", 100.0),),
                            Excitation.single(force, w))
    b = model.kernels.input_vector(p).astype(complex)

    def actuator(c) -> float:
        X = np.linalg.solve(_delta(model, p, c, np.array([1j * w]))[0], b)
        return force * abs(c[0] + 1j * w * c[1]) * abs(X[0])

    assert actuator(res.controls) <= 100.0 * (1 + 1e-9)
    assert res.limits["optimum"]["actuator_force"]["value"] == pytest.approx(actuator(res.controls), rel=1e-9)
    assert winding_count(model, p, res.controls, MARGIN - 1e-6) == 0
    J = Objective(model, p, spec, transfer=general_transfer(model, p))
    grid = (model.controls({"kp": kp, "kv": kv, "tau": t}) for kp in np.linspace(*PD_BOUNDS["kp"], 9)
            for kv in np.linspace(*PD_BOUNDS["kv"], 9) for t in np.linspace(*PD_BOUNDS["tau"], 9))
    best = min(J(*c) for c in grid if actuator(c) <= 100.0 and stability_verdict(model.system(p, c), MARGIN).stable)
    assert res.objective <= best * (1 + 1e-6)


def test_actuator_limit_at_resonance_meets_its_closed_form():
    """A mass on k, c at w = sqrt(k/m) (100 kg, 40000 N/m: 20 rad/s): m s^2 + c s + k = i c w, so with an actuator
    force f_a the amplitude is |F - f_a| / (c w) >= (|F| - |f_a|) / (c w).  With |f_a| <= 80 N of F = 100 N the best
    is (100 - 80) / (200 * 20) = 5e-3 m, J = 5e-5 m/N, reached with f_a in phase with F."""
    model = load_model(str(ROOT / "tests" / "models" / "pd_mass.toml"))
    p = model.parameters()
    spec = ObjectiveSpec(norm="at", omega0=20.0)
    res = optimise_controls(model, p, spec, None, FAST, (Limit("actuator_force", 80.0),),
                            Excitation.single(100.0, 20.0))
    assert res.objective == pytest.approx((100.0 - 80.0) / (200.0 * 20.0) / 100.0, rel=1e-9)
    assert res.limits["optimum"]["actuator_force"]["value"] == pytest.approx(80.0, rel=1e-9)
    assert winding_count(model, p, res.controls, MARGIN - 1e-6) == 0
