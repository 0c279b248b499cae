"""Frequency response and objective against independent linear solves, quadrature and the printed matrix."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import minimize_scalar

from halfcar_sym import ModelError, ParameterError, load_model
from halfcar_sym.response.frf import amplitude_db, frequency_grid, frequency_response, transfer_on_axis
from halfcar_sym.response.objective import Objective, ObjectiveSpec
from tests.cli_helpers import run_inline

OMEGAS = np.array([0.0, 0.3, 4.0, 7.7, 17.0, 50.0, 120.0])  # rad/s
#: The paper's eq. (7) objective terms.
EQ7 = {"outputs": ("body_displacement", "pitch_angle"), "weights": (0.3, 0.7)}
POINTS = [(0.0, 0.0), (-100000.0, 0.03), (80000.0, 0.011), (-155000.0, 0.02), (2.5e5, 0.3)]


def solve_from_matrices(model, p, g: float, tau: float, w: float) -> np.ndarray:
    """Every output at s = i w from M, C, K, Kd, b: solve A(i w) X = b, then s^order O X."""
    k = model.kernels
    M, C, K, Kd, b = k.matrices(p)
    s = 1j * w
    A = M * s**2 + C * s + K + g * np.exp(-s * tau) * Kd
    X = np.linalg.solve(A, b.astype(complex))
    out_map = k.output_matrix(p)
    return np.array([(out_map[i] @ X) * s ** k.OUTPUT_ORDERS[i] for i in range(out_map.shape[0])])


def printed_matrix(pars: dict, g: float, tau: float, w: float) -> np.ndarray:
    """The paper's eq. (2), entry by entry as printed (signs as read in the paper notes), at s = i w."""
    Lf, Lr, Le = pars["Lf"], pars["Lr"], pars["Le"]
    mc, Ic, me = pars["mc"], pars["Ic"], pars["me"]
    ke, ksf, ksr, ce, csf, csr = (pars[n] for n in ("ke", "ksf", "ksr", "ce", "csf", "csr"))
    s = 1j * w
    E = g * np.exp(-s * tau)
    a11 = me * s**2 + ce * s + ke + E
    a12 = -(ke + ce * s)
    a13 = Lf * ke + Lf * ce * s
    a21 = -(ce * s + ke + E)
    a22 = mc * s**2 + (ksf + ksr + ke) + s * (csf + csr + ce)
    a23 = (Lr * ksr - Lf * ksf - Lf * ke) + s * (Lr * csr - Lf * csf - Lf * ce)
    a31 = Le * (ce * s + ke + E)
    a32 = (Lr * ksr - Lf * ksf - Le * ke) + s * (Lr * csr - Lf * csf - Le * ce)
    a33 = Ic * s**2 + Lf * (Lf * ksf + Le * ke) + Lr**2 * ksr + s * (Lf * (Lf * csf + Le * ce) + Lr**2 * csr)
    return np.array([[a11, a12, a13], [a21, a22, a23], [a31, a32, a33]])


def assert_rel(got, ref, rtol: float) -> None:
    got, ref = np.asarray(got), np.asarray(ref)
    err = np.abs(got - ref) / np.abs(ref)
    assert np.all(err <= rtol), f"max relative error {err.max():.3e} > {rtol:g}"


@pytest.mark.parametrize("g, tau", POINTS)
def test_transfer_equals_linear_solve_of_the_matrices(any_model, g, tau):
    p = any_model.parameters()
    H = transfer_on_axis(any_model, p, g, tau, OMEGAS[1:])
    for j, w in enumerate(OMEGAS[1:]):
        assert_rel(H[:, j], solve_from_matrices(any_model, p, g, tau, w), 1e-10)


def test_static_response_equals_linear_solve(halfcar):
    p = halfcar.parameters()
    H = transfer_on_axis(halfcar, p, -50000.0, 0.04, np.array([0.0]))
    ref = solve_from_matrices(halfcar, p, -50000.0, 0.04, 0.0)
    disp = [i for i, o in enumerate(halfcar.kernels.OUTPUT_ORDERS) if o == 0]
    assert_rel(H[disp, 0], ref[disp], 1e-10)
    assert np.all(H[[i for i in range(H.shape[0]) if i not in disp], 0] == 0)


@pytest.mark.parametrize("g, tau", POINTS)
def test_paper_model_equals_printed_matrix_and_eq6(halfcar_paper, g, tau):
    p = halfcar_paper.parameters()
    pars = halfcar_paper.as_dict(p)
    resp = frequency_response(halfcar_paper, p, g, tau, OMEGAS[1:] / (2 * math.pi))
    for j, w in enumerate(OMEGAS[1:]):
        A = printed_matrix(pars, g, tau, w)
        X = np.linalg.solve(A, np.array([1.0, 0.0, 0.0], dtype=complex))
        assert_rel(resp.of("engine_displacement")[j], X[0], 1e-10)
        assert_rel(resp.of("body_displacement")[j], X[1], 1e-10)
        assert_rel(resp.of("pitch_angle")[j], X[2], 1e-10)
        # The paper's eq. (6): H_Xc = (a23 a31 - a33 a21) / det A, H_theta = (a32 a21 - a22 a31) / det A
        a = A
        det = np.linalg.det(A)
        assert_rel(resp.of("body_displacement")[j], (a[1, 2] * a[2, 0] - a[2, 2] * a[1, 0]) / det, 1e-9)
        assert_rel(resp.of("pitch_angle")[j], (a[2, 1] * a[1, 0] - a[1, 1] * a[2, 0]) / det, 1e-9)


def test_lagrangian_model_equals_printed_matrix_when_le_equals_lf(halfcar):
    p = halfcar.parameters({"Le": 1.3})
    pars = halfcar.as_dict(p)
    for g, tau in POINTS:
        H = transfer_on_axis(halfcar, p, g, tau, OMEGAS[1:])
        for j, w in enumerate(OMEGAS[1:]):
            X = np.linalg.solve(printed_matrix(pars, g, tau, w), np.array([1.0, 0.0, 0.0], dtype=complex))
            assert_rel(H[halfcar.output_index("body_displacement"), j], X[1], 1e-10)
            assert_rel(H[halfcar.output_index("pitch_angle"), j], X[2], 1e-10)
            assert_rel(H[halfcar.output_index("engine_displacement"), j], X[0], 1e-10)


def test_lagrangian_model_differs_from_printed_matrix_when_le_differs(halfcar):
    p = halfcar.parameters()
    H = transfer_on_axis(halfcar, p, 0.0, 0.0, np.array([7.7]))
    X = np.linalg.solve(printed_matrix(halfcar.as_dict(p), 0.0, 0.0, 7.7), np.array([1.0, 0.0, 0.0], dtype=complex))
    assert abs(H[halfcar.output_index("pitch_angle"), 0] / X[2] - 1) > 1e-3


def test_passive_response_does_not_depend_on_delay(any_model):
    p = any_model.parameters()
    w = 2 * math.pi * frequency_grid((0.0, 10.0), 201)
    H0 = transfer_on_axis(any_model, p, 0.0, 0.0, w)
    for tau in (0.02, 0.137, 3.0):
        np.testing.assert_array_equal(transfer_on_axis(any_model, p, 0.0, tau, w), H0)
    assert_rel(H0[:, 57], solve_from_matrices(any_model, p, 0.0, 0.0, w[57]), 1e-10)


def test_feedback_changes_the_response(halfcar):
    p = halfcar.parameters()
    w = np.array([6.0, 9.0])
    a, b = transfer_on_axis(halfcar, p, -1e5, 0.02, w), transfer_on_axis(halfcar, p, -1e5, 0.05, w)
    assert np.all(np.abs(a - b) > 1e-3 * np.abs(a))


def test_pole_on_the_axis_gives_non_finite_value_not_an_error(halfcar):
    p = halfcar.parameters()
    P, Q = halfcar.kernels.char_coeffs(p)
    g0 = -P[-1] / Q[-1]  # det A(0) = 0
    H = transfer_on_axis(halfcar, p, g0, 0.01, np.array([0.0, 3.0]))
    assert not np.all(np.isfinite(H[:, 0]))
    assert_rel(H[:, 1], solve_from_matrices(halfcar, p, g0, 0.01, 3.0), 1e-10)


def _J_solve(model, p, g, tau, w, weights=(0.3, 0.7)) -> float:
    X = solve_from_matrices(model, p, g, tau, w)
    return weights[0] * abs(X[model.output_index("body_displacement")]) + weights[1] * abs(
        X[model.output_index("pitch_angle")]
    )


@pytest.mark.parametrize("name", ["halfcar", "halfcar-paper"])
@pytest.mark.parametrize("g, tau", [(0.0, 0.0), (-120000.0, 0.035)])
def test_objective_norms_against_quadrature_and_solve(name, g, tau):
    model = load_model(name)
    p = model.parameters()
    # at: the value at omega0 = 50 rad/s
    at = Objective(model, p, ObjectiveSpec(norm="at", omega0=50.0, outputs=EQ7["outputs"], weights=(0.4, 0.9)))(g, tau)
    assert_rel(at, _J_solve(model, p, g, tau, 50.0, (0.4, 0.9)), 1e-10)
    # rms: sqrt(mean of J^2 over the band in Hz), against adaptive quadrature of the solved response;
    # the trapezoid rule on 1001 points is O(h^2): a few 1e-6 relative on this band
    spec = ObjectiveSpec(norm="rms", band_hz=(0.5, 8.0), **EQ7)
    rms = Objective(model, p, spec)(g, tau)
    integral = quad(lambda f: _J_solve(model, p, g, tau, 2 * math.pi * f) ** 2, 0.5, 8.0,
                    points=[1.0, 1.3, 1.6, 2.0], limit=400, epsrel=1e-11)[0]
    assert_rel(rms, math.sqrt(integral / 7.5), 1e-5)
    # peak: against a bounded maximisation of the solved response around a dense scan's maximum
    peak = Objective(model, p, ObjectiveSpec(norm="peak", **EQ7))(g, tau)
    f = np.linspace(0.0, 10.0, 20001)
    k = int(np.argmax(Objective(model, p, ObjectiveSpec(**EQ7)).curve_at(g, tau, 2 * math.pi * f)))
    res = minimize_scalar(lambda x: -_J_solve(model, p, g, tau, 2 * math.pi * x),
                          bounds=(f[max(k - 1, 0)], f[k + 1]), method="bounded", options={"xatol": 1e-10})
    assert_rel(peak, -res.fun, 2e-6)
    assert peak <= -res.fun * (1 + 1e-12)


def test_objective_rejects_bad_specs():
    for kwargs in ({"norm": "max"}, {"band_hz": (3.0, 1.0)}, {"band_hz": (-1.0, 2.0)}, {"weights": (-0.1, 1.0)},
                   {"weights": (0.0, 0.0)}, {"weights": ()}, {"omega0": math.nan}, {"points": 1},
                   {"norm": "at"}, {"outputs": ()}, {"outputs": ("pitch_angle", "pitch_angle")},
                   {"outputs": ("pitch_angle",), "weights": (0.3, 0.7)}):
        with pytest.raises(ParameterError):
            ObjectiveSpec(**kwargs)


def test_objective_weights_must_match_the_default_outputs(oscillator):
    with pytest.raises(ParameterError, match="2 value"):
        Objective(oscillator, oscillator.parameters(), ObjectiveSpec(weights=(0.3, 0.7)))


def test_objective_of_an_output_the_model_lacks_is_a_model_error(oscillator):
    with pytest.raises(ModelError, match="no output 'body_displacement'"):
        Objective(oscillator, oscillator.parameters(), ObjectiveSpec(**EQ7))


@pytest.mark.parametrize("g, tau", [(0.0, 0.0), (0.4, 0.3), (-0.6, 1.1)])
def test_objective_of_the_oscillator_is_its_displacement_response(oscillator, g, tau):
    """Default J of a model with one displacement output: weight 1, |1 / (wn^2 - w^2 + 2 zeta wn i w + g e^(-i w tau))|.

    (The objective used to name the half-car's outputs and refuse every other model.)
    """
    p = oscillator.parameters(zeta=0.2, wn=1.5)
    J = Objective(oscillator, p, ObjectiveSpec(norm="at", omega0=1.3))
    assert J.spec.outputs == ("displacement",) and J.spec.weights == (1.0,)
    w = np.linspace(0.1, 4.0, 40)
    closed = np.abs(1.0 / (1.5**2 - w**2 + 2j * 0.2 * 1.5 * w + g * np.exp(-1j * w * tau)))
    assert_rel(J.curve_at(g, tau, w), closed, 1e-12)
    at = abs(1.0 / (1.5**2 - 1.3**2 + 2j * 0.2 * 1.5 * 1.3 + g * np.exp(-1.3j * tau)))
    assert_rel(J(g, tau), at, 1e-12)


def test_objective_default_on_the_half_car_is_the_mean_of_its_displacements(halfcar):
    """Every displacement output (body, pitch, engine) with weights 1/3, against solved matrices."""
    p = halfcar.parameters()
    J = Objective(halfcar, p, ObjectiveSpec(norm="at", omega0=7.7))
    assert J.spec.outputs == ("body_displacement", "pitch_angle", "engine_displacement")
    X = solve_from_matrices(halfcar, p, -1.0e5, 0.03, 7.7)
    expected = sum(abs(X[halfcar.output_index(n)]) / 3.0 for n in J.spec.outputs)
    assert_rel(J(-1.0e5, 0.03), expected, 1e-10)


def test_amplitude_db_reference_is_one_si_unit_per_newton():
    np.testing.assert_allclose(amplitude_db(np.array([1.0, 1e-5, 10.0])), [0.0, -100.0, 20.0], rtol=0, atol=1e-12)


def test_frf_cli_json_csv_png(tmp_path):
    out = tmp_path / "resp"
    res = run_inline("frf", "--gain", "-100000", "--delay", "0.03", "--points", "41", "--band", "0", "5",
                  "--out", str(out), "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    model = load_model("halfcar")
    p = model.parameters()
    f = np.linspace(0.0, 5.0, 41)
    np.testing.assert_allclose(data["frequency_hz"], f, rtol=0, atol=1e-15)
    assert set(data["outputs"]) == {"body_displacement", "pitch_angle", "engine_displacement"}
    for j in (3, 20, 40):
        X = solve_from_matrices(model, p, -100000.0, 0.03, 2 * math.pi * f[j])
        Xp = solve_from_matrices(model, p, 0.0, 0.0, 2 * math.pi * f[j])
        for name in data["outputs"]:
            i = model.output_index(name)
            assert_rel(data["outputs"][name]["amplitude"][j], abs(X[i]), 1e-10)
            assert abs(data["outputs"][name]["phase_deg"][j] - math.degrees(np.angle(X[i]))) < 1e-8
            assert_rel(data["passive"]["outputs"][name]["amplitude"][j], abs(Xp[i]), 1e-10)
        assert_rel(data["objective"][j], _J_solve(model, p, -100000.0, 0.03, 2 * math.pi * f[j]), 1e-10)
        assert_rel(data["passive"]["objective"][j], _J_solve(model, p, 0.0, 0.0, 2 * math.pi * f[j]), 1e-10)
    assert data["stable"] is True
    with open(out / "frf.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 41
    r = rows[20]
    assert abs(float(r["objective_db"]) - 20 * math.log10(float(r["objective"]))) < 1e-6
    assert_rel(float(r["passive_pitch_angle_amplitude"]), data["passive"]["outputs"]["pitch_angle"]["amplitude"][20],
               1e-9)
    assert (out / "frf.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_frf_cli_on_the_oscillator(tmp_path):
    """Any model: J defaults to its displacement output (weight 1); ``--outputs``/``--weights`` choose others."""
    res = run_inline("frf", "--model", "oscillator", "--gain", "0.3", "--delay", "0.4", "--points", "21",
                  "--out", str(tmp_path / "a"), "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["objective_outputs"] == ["displacement"] and data["weights"] == [1.0]
    w = 2 * math.pi * np.asarray(data["frequency_hz"])
    closed = np.abs(1.0 / (1.0 - w**2 + 2j * 0.05 * w + 0.3 * np.exp(-0.4j * w)))
    assert_rel(data["objective"], closed, 1e-10)
    res = run_inline("frf", "--model", "oscillator", "--gain", "0.3", "--delay", "0.4", "--points", "21",
                  "--outputs", "displacement", "acceleration", "--weights", "2", "0.5", "--out", str(tmp_path / "b"),
                  "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert_rel(data["objective"], 2 * closed + 0.5 * w**2 * closed, 1e-10)


def test_frf_cli_says_when_unstable(tmp_path):
    res = run_inline("frf", "--gain", "-155000", "--delay", "0.02", "--points", "11", "--out", str(tmp_path), "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["stable"] is False
    assert data["spectral_abscissa"] > 0
    assert "unstable" in res.stderr and "only formal" in res.stderr


@pytest.mark.parametrize(
    "args",
    [
        ("--band", "5", "1"),
        ("--points", "1"),
        ("--weights", "-1", "1"),
        ("--weights", "1"),
        ("--outputs", "pitch_angle", "nope"),
        ("--delay", "-0.1"),
        ("--band", "0", "nan"),
        ("--param", "mc=-3"),
    ],
)
def test_frf_cli_bad_input_one_line_exit_2_nothing_written(tmp_path, args):
    base = {"--gain": "-1e5", "--delay": "0.02", "--out": str(tmp_path / "x")}
    argv = ["frf"]
    for key, value in base.items():
        if key not in args:
            argv += [key, value]
    res = run_inline(*argv, *args)
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
    assert not (tmp_path / "x").exists()


def test_transfer_keeps_coefficients_per_car_not_per_array(halfcar):
    """``transfer_on_axis`` keeps each car's coefficients: a car changed in place, or another model's car,
    gets its own; every value is the generated ``frf``'s to the last bit."""
    p = halfcar.defaults.copy()
    w = np.ascontiguousarray(OMEGAS)
    for ke in (p[halfcar.param_names.index("ke")], 1.3e5, 2.4e5):
        p[halfcar.param_names.index("ke")] = ke  # the same array, another car
        np.testing.assert_array_equal(transfer_on_axis(halfcar, p, -1.2e5, 0.03, w),
                                      halfcar.kernels.frf(w, -1.2e5, 0.03, p))
    other = load_model("halfcar-paper")
    np.testing.assert_array_equal(transfer_on_axis(other, other.defaults, -1.2e5, 0.03, w),
                                  other.kernels.frf(w, -1.2e5, 0.03, other.defaults))
    assert not np.array_equal(transfer_on_axis(halfcar, halfcar.defaults, -1.2e5, 0.03, w),
                              transfer_on_axis(halfcar, p, -1.2e5, 0.03, w))
