"""Engine orders: the integrator's sum of cosines, the objective at the orders' lines, and the commands' options.

Sources independent of the code under test: the closed-form solution of a
linear ODE under cosines (matrix exponential plus the particular solution),
SciPy's DOP853 by the method of steps, linearity (a sum of inputs gives the sum
of responses), a linear solve of ``Delta(i w) X = b`` from the generated
matrices, and the firing-frequency formula ``f = (2 N / strokes) rpm / 60``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import expm

from halfcar_sym import ParameterError, load_model
from halfcar_sym.response.engine_orders import EngineExcitation, EngineOrder, SpeedRange
from halfcar_sym.response.excitation import Excitation
from halfcar_sym.response.objective import LINES, Objective, ObjectiveSpec
from halfcar_sym.timedomain.integrate import integrate
from halfcar_sym.timedomain.simulate import output_weights, simulate
from tests.cli_helpers import run_inline
from tests.dde_reference import method_of_steps
from tests.test_frf import solve_from_matrices

EQ7 = {"outputs": ("body_displacement", "pitch_angle"), "weights": (0.3, 0.7)}
#: A stable point of the half-car (spectral abscissa -2.47 1/s) and two engine orders at 750 rpm.
POINT = (-140000.0, 0.03)
ORDERS = (EngineOrder(2.0, 150.0), EngineOrder(4.0, 30.0))


def _lines(rpm: float) -> tuple[np.ndarray, np.ndarray]:
    """Forces (N) and angular frequencies (rad/s) of ORDERS at ``rpm``: ``w = 2 pi K rpm / 60``."""
    return np.array([o.amplitude for o in ORDERS]), np.array([2 * math.pi * o.order * rpm / 60 for o in ORDERS])


def _oscillator_2dof() -> tuple[np.ndarray, np.ndarray]:
    A = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [-5.0, 2.0, -0.4, 0.1], [1.0, -3.0, 0.1, -0.3]])
    return A, np.array([0.0, 0.0, 1.0, 0.0])


def test_sum_of_cosines_matches_the_closed_form_without_delay():
    """y' = A y + B sum_j F_j cos(w_j t), y(0) = 0: y = yp(t) - e^{At} yp(0).

    yp = Re sum_j (i w_j - A)^-1 B F_j e^{i w_j t}, the particular solution.
    """
    A, B = _oscillator_2dof()
    F, W = np.array([2.0, 0.7, 1.3]), np.array([1.1, 3.7, 9.0])
    Cy, Cd = np.eye(4)[:2], np.zeros((2, 4))
    P = [np.linalg.solve(1j * w * np.eye(4) - A, B * f) for f, w in zip(F, W)]

    def exact(t: float) -> np.ndarray:
        yp = sum((p * np.exp(1j * w * t)).real for p, w in zip(P, W))
        return yp - expm(A * t) @ sum(p.real for p in P)

    t_end = 6.0
    out_t = np.linspace(0.0, t_end, 61)
    sol = integrate(A, np.zeros((4, 4)), B, 0.0, t_end, F, W, Cy, Cd, out_t)
    ref = np.array([exact(t) for t in out_t])
    assert np.max(np.abs(sol.y - ref)) < 1e-8 * np.max(np.abs(ref))
    for k in range(2):
        ms = quad(lambda t, k=k: exact(t)[k] ** 2, 0.0, t_end, limit=400, epsabs=0, epsrel=1e-12)[0] / t_end
        assert sol.rms[k] == pytest.approx(math.sqrt(ms), rel=1e-8)


def test_sum_of_cosines_with_the_delay_matches_the_method_of_steps(halfcar):
    """The half-car at a delayed point under two engine orders: RMS and samples against DOP853, 1e-8."""
    p = halfcar.parameters()
    g, tau = POINT
    A0, A1, B = halfcar.kernels.first_order(g, p)
    Cy, Cd = output_weights(halfcar, p)
    F, W = _lines(750.0)
    t_end = 1.0
    ref = method_of_steps(A0, A1, B, tau, t_end, F, W, Cy, Cd)
    out_t = np.linspace(0.0, t_end, 101)
    sol = integrate(A0, A1, B, tau, t_end, F, W, Cy, Cd, out_t)
    np.testing.assert_allclose(sol.rms, np.sqrt(ref.mean_square), rtol=1e-8, atol=0)
    ref_y = np.array([ref.state(t) for t in out_t])
    assert np.max(np.abs(sol.y - ref_y) / np.abs(ref_y).max(axis=0)) < 2e-8


def test_sum_of_cosines_is_the_sum_of_single_line_runs(halfcar):
    """Linearity: the several-line run's outputs are the sum of one run per line (to rounding)."""
    p = halfcar.parameters()
    F, W = _lines(800.0)
    both = simulate(halfcar, p, *POINT, 1.0, F, W)
    parts = [simulate(halfcar, p, *POINT, 1.0, f, w, max_step=both.step) for f, w in zip(F, W)]  # the same steps
    total = parts[0].outputs + parts[1].outputs
    assert np.max(np.abs(both.outputs - total)) < 1e-12 * np.max(np.abs(total))
    assert both.force == (150.0, 30.0) and both.excitation_text() == "150 cos(167.552 t) + 30 cos(335.103 t)"


def test_one_line_given_as_arrays_is_the_scalar_run_bit_for_bit(halfcar):
    p = halfcar.parameters()
    a = simulate(halfcar, p, *POINT, 0.5, 300.0, 50.0)
    b = simulate(halfcar, p, *POINT, 0.5, np.array([300.0]), np.array([50.0]))
    assert np.array_equal(a.outputs, b.outputs) and np.array_equal(a.rms, b.rms)
    assert (b.force, b.omega) == (300.0, 50.0)


def test_the_simulated_steady_state_is_the_response_at_the_lines(halfcar):
    """After the transient (abscissa -2.47 1/s) the history is Re sum_j F_j H(i w_j) e^{i w_j t}, H by linear solve."""
    p = halfcar.parameters()
    F, W = _lines(750.0)
    run = simulate(halfcar, p, *POINT, 8.0, F, W, rate=2000.0)
    H = [solve_from_matrices(halfcar, p, *POINT, w) for w in W]
    tail = run.t >= 7.5
    t = run.t[tail]
    for name in ("body_acceleration", "engine_displacement", "pitch_angle"):
        k = halfcar.output_index(name)
        steady = sum((f * h[k] * np.exp(1j * w * t)).real for f, h, w in zip(F, H, W))
        assert np.max(np.abs(run.of(name)[tail] - steady)) < 1e-5 * np.max(np.abs(steady))


def _lines_J(model, p, g, tau, rpm, weights=(0.3, 0.7), scale=1.0) -> float:
    """sum_k c_k sqrt(sum_j |a_j H_k(i w_j)|^2 / 2) by linear solves."""
    F, W = _lines(rpm)
    X = [solve_from_matrices(model, p, g, tau, w) for w in W]
    total = 0.0
    for c, name in zip(weights, EQ7["outputs"]):
        k = model.output_index(name)
        total += c * math.sqrt(sum((scale * f * abs(x[k])) ** 2 / 2 for f, x in zip(F, X)))
    return total


def test_the_lines_objective_at_one_speed_is_the_steady_rms(halfcar):
    p = halfcar.parameters()
    ex = Excitation.engine_orders(EngineExcitation(ORDERS, 750.0), SpeedRange(750.0, 750.0))
    J = Objective(halfcar, p, ObjectiveSpec(norm=LINES, excitation=ex, **EQ7))
    for point in (POINT, (0.0, 0.0), (50000.0, 0.012)):
        assert J(*point) == pytest.approx(_lines_J(halfcar, p, *point, 750.0), rel=1e-10)
    # amplitudes given at 600 rpm and scaled with rpm^2: J at 750 rpm is (750/600)^2 times the held one
    scaled = Excitation.engine_orders(EngineExcitation(ORDERS, 600.0, scale_with_rpm=True), SpeedRange(750.0, 750.0))
    Js = Objective(halfcar, p, ObjectiveSpec(norm=LINES, excitation=scaled, **EQ7))
    assert Js(*POINT) == pytest.approx((750.0 / 600.0) ** 2 * J(*POINT), rel=1e-12)


def test_the_lines_objective_over_a_range_is_the_worst_speed(halfcar):
    """Worst case over 600-900 rpm against a dense scan of 3001 speeds by linear solves."""
    p = halfcar.parameters()
    ex = Excitation.engine_orders(EngineExcitation(ORDERS, 600.0), SpeedRange(600.0, 900.0), points=31)
    J = Objective(halfcar, p, ObjectiveSpec(norm=LINES, excitation=ex, **EQ7))
    speeds = np.linspace(600.0, 900.0, 3001)
    dense = [_lines_J(halfcar, p, *POINT, r) for r in speeds]
    rpm, value = J.worst(POINT)
    assert value == pytest.approx(max(dense), rel=1e-4) and value <= max(dense) * (1 + 1e-4)
    assert value == pytest.approx(_lines_J(halfcar, p, *POINT, rpm), rel=1e-10)
    assert J(*POINT) == value


def test_engine_orders_widen_the_band_and_refuse_the_norm_at():
    ex = Excitation.engine_orders(EngineExcitation(ORDERS, 750.0), SpeedRange(650.0, 850.0))
    spec = ObjectiveSpec(norm="peak", excitation=ex, **EQ7)
    assert spec.band_hz == (0.0, 4 * 850.0 / 60)
    with pytest.raises(ParameterError, match="norm at"):
        ObjectiveSpec(norm="at", omega0=50.0, excitation=ex)
    with pytest.raises(ParameterError, match="lines"):
        ObjectiveSpec(norm=LINES)


def test_frf_cli_with_the_firing_order(tmp_path):
    """A 4-cylinder 4-stroke engine at 750 rpm fires at 25 Hz (2nd order); 300 N there by a linear solve."""
    res = run_inline("frf", "--gain", "-140000", "--delay", "0.03", "--rpm", "750", "--cylinders", "4",
                  "--out", str(tmp_path / "frf"), "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["excitation"]["orders"] == [{"order": 2.0, "amplitude": 300.0}]
    assert data["lines"]["frequency_hz"] == [[25.0]]
    assert max(data["frequency_hz"]) == 25.0  # the band 0-10 Hz widened to hold the line
    model = load_model("halfcar")
    p = model.parameters()
    X = solve_from_matrices(model, p, *POINT, 2 * math.pi * 25.0)
    for name, info in data["lines"]["outputs"].items():
        k = model.output_index(name)
        assert info["amplitude"][0][0] == pytest.approx(300.0 * abs(X[k]), rel=1e-10)
        assert info["worst_rms"] == pytest.approx(300.0 * abs(X[k]) / math.sqrt(2), rel=1e-10)
    J = _lines_J(model, p, *POINT, 750.0, scale=1.0)
    assert J > 0 and data["lines_objective"]["value"] == pytest.approx(
        0.3 * 300 * abs(X[0]) / math.sqrt(2) + 0.7 * 300 * abs(X[1]) / math.sqrt(2), rel=1e-10)


@pytest.mark.parametrize("argv, message", [
    (("simulate", "--rpm", "650:850", "--cylinders", "4"), "one speed"),
    (("simulate", "--orders", "2=100"), "--orders needs the engine speed --rpm"),
    (("frf", "--rpm", "750", "--cylinders", "4", "--orders", "2=100"), "give one of them"),
    (("frf", "--rpm", "750"), "--cylinders N or --orders"),
    (("optimise", "--rpm", "750", "--orders", "2=1,2=3"), "--orders"),
    (("optimise", "--rpm", "750", "--cylinders", "4", "--norm", "at"), "norm at"),
    (("frf", "--rpm", "900:700", "--cylinders", "4"), "--rpm"),
])
def test_engine_options_refuse_bad_combinations(argv, message, tmp_path):
    res = run_inline(*argv, "--out", str(tmp_path / "x")) if argv[0] != "optimise" else run_inline(*argv)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_simulate_cli_with_orders_reports_the_sum(tmp_path):
    res = run_inline("simulate", "--gain", "-140000", "--delay", "0.03", "--rpm", "750", "--orders", "2=150,4=30",
                  "--t-end", "1", "--no-passive", "--out", str(tmp_path / "sim"), "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    model = load_model("halfcar")
    run = simulate(model, model.parameters(), *POINT, 1.0, *_lines(750.0))
    for name, value in data["rms"].items():
        assert value == pytest.approx(run.rms_dict()[name], rel=1e-12)
    assert data["excitation"]["rpm"] == [750.0, 750.0]
