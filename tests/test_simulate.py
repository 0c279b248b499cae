"""The simulation driver and ``halfcar simulate``: outputs, steady state against the transfer kernel, RMS table, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from halfcar_sym.core.errors import SizeLimitError
from halfcar_sym.report import paper
from halfcar_sym.timedomain.simulate import (
    compare,
    output_weights,
    sample_times,
    simulate,
    table_rows,
)
from tests.cli_helpers import run_inline

JSON_KEYS = {"rms", "passive_rms", "reduction_percent", "stable", "spectral_abscissa", "stopped_at"}
#: The paper's Table 2 row order, which ``halfcar simulate`` prints its table in.
TABLE_ORDER = tuple(paper.TABLE_2)
#: The paper's scenario: 300 cos(50 t) N on the engine.
FORCE, OMEGA = 300.0, 50.0


def test_accelerations_come_from_the_equations_of_motion(any_model):
    """Cd y' equals O q'' with q'' solved from M q'' + C q' + K q + g Kd q(t - tau) = b u (matrices kernel)."""
    k = any_model.kernels
    p = any_model.parameters()
    n = k.N_DOF
    rng = np.random.default_rng(11)
    g = -1.2e5 if any_model.name != "oscillator" else 0.4
    A0, A1, B = k.first_order(g, p)
    M, C, K, Kd, b = k.matrices(p)
    Cy, Cd = output_weights(any_model, p)
    rows = k.output_matrix(p)
    for _ in range(4):
        y, yd, u = rng.normal(size=2 * n), rng.normal(size=2 * n), rng.normal()
        q, v, qd = y[:n], y[n:], yd[:n]
        acc = np.linalg.solve(M, b * u - C @ v - K @ q - g * Kd @ qd)
        z = Cy @ y + Cd @ (A0 @ y + A1 @ yd + B * u)
        for j, order in enumerate(k.OUTPUT_ORDERS):
            expected = rows[j] @ (q if order == 0 else acc)
            assert z[j] == pytest.approx(expected, rel=1e-10, abs=1e-12 * np.abs(acc).max())


@pytest.mark.parametrize(("name", "g", "tau"), [("halfcar", -100000.0, 0.02), ("halfcar-paper", 0.0, 0.0)])
def test_steady_state_equals_the_transfer_function(name, g, tau):
    """After the transients (slowest decay ~1.6/s) the samples are Re(H(i w) F e^{i w t}) from the transfer kernel."""
    from halfcar_sym import load_model

    model = load_model(name)
    p = model.parameters()
    run = simulate(model, p, g, tau, t_end=20.0, force=FORCE, omega=OMEGA, rate=200.0)
    late = run.t >= 19.0
    H = np.zeros(len(model.output_names), dtype=complex)
    model.kernels.transfer(1j * 50.0, g, tau, p, H)
    steady = np.real(np.outer(np.exp(1j * 50.0 * run.t[late]), H * 300.0))
    scale = np.abs(H) * 300.0
    assert np.max(np.abs(run.outputs[late] - steady) / scale) < 1e-7


def test_compare_json_and_reduction(halfcar):
    """JSON has exactly the issue's keys; reduction = 100 (1 - feedback / passive); passive is the g = 0 run."""
    p = halfcar.parameters()
    result = compare(halfcar, p, -100000.0, 0.02, t_end=2.0, force=FORCE, omega=OMEGA, rate=100.0)
    data = result.as_json()
    assert set(data) == JSON_KEYS
    for key in ("rms", "passive_rms", "reduction_percent"):
        assert set(data[key]) == set(TABLE_ORDER)
    assert data["stable"] is True and data["stopped_at"] is None and data["spectral_abscissa"] < 0
    alone = simulate(halfcar, p, 0.0, 0.0, t_end=2.0, force=FORCE, omega=OMEGA, rate=100.0)
    for name in TABLE_ORDER:
        assert data["passive_rms"][name] == alone.rms_dict()[name]
        expected = 100.0 * (1.0 - data["rms"][name] / data["passive_rms"][name])
        assert data["reduction_percent"][name] == pytest.approx(expected, rel=1e-14)
    assert [r[0] for r in table_rows(result)] == list(halfcar.output_names)
    assert [r[0] for r in table_rows(result, TABLE_ORDER)] == list(TABLE_ORDER)


def test_table_rows_put_the_named_outputs_first_then_the_models_others(halfcar, oscillator):
    """The order is the caller's: named outputs first (unknown names skipped), the rest in the model's order."""
    result = compare(halfcar, halfcar.parameters(), 0.0, 0.0, t_end=0.5, force=1.0, omega=5.0, rate=20.0)
    rows = table_rows(result, ("pitch_angle", "no_such_output", "body_acceleration"))
    assert [r[0] for r in rows] == ["pitch_angle", "body_acceleration", "body_displacement", "engine_displacement",
                                    "pitch_acceleration"]
    assert [r[1] for r in rows] == ["rad", "m/s^2", "m", "m", "rad/s^2"]
    run = compare(oscillator, oscillator.parameters(), 0.0, 0.0, t_end=0.5, force=1.0, omega=5.0, rate=20.0)
    assert [r[0] for r in table_rows(run, TABLE_ORDER)] == ["displacement", "acceleration"]


def test_rms_is_continuous_not_the_sample_mean(halfcar):
    """Close to (but not) the mean of 10 kHz samples squared; the trapezoid of those samples agrees to ~h^2."""
    run = simulate(halfcar, halfcar.parameters(), -100000.0, 0.02, t_end=1.0, force=FORCE, omega=OMEGA, rate=10000.0)
    trap = np.sqrt(np.trapezoid(run.outputs ** 2, run.t, axis=0) / run.t[-1])
    np.testing.assert_allclose(trap, run.rms, rtol=2e-5)


def test_sample_times():
    np.testing.assert_array_equal(sample_times(1.0, 4.0), [0.0, 0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(sample_times(0.3, 10.0), np.arange(4) / 10.0)
    with pytest.raises(SizeLimitError, match="samples"):
        sample_times(5.0, 1e9)


def test_tiny_delay_is_refused_unless_nothing_is_delayed(halfcar):
    p = halfcar.parameters()
    with pytest.raises(SizeLimitError, match="steps"):
        simulate(halfcar, p, -1e5, 1e-9, 5.0, FORCE, OMEGA)
    run = simulate(halfcar, p, 0.0, 1e-9, 1.0, FORCE, OMEGA, rate=10.0)  # g = 0: the delay plays no part
    assert run.steps_per_delay == 0
    np.testing.assert_array_equal(run.rms, simulate(halfcar, p, 0.0, 0.0, 1.0, FORCE, OMEGA, rate=10.0).rms)


def test_cli_writes_table_csv_and_figures(tmp_path):
    out = tmp_path / "sim"
    res = run_inline("simulate", "--gain", "-100000", "--delay", "0.02", "--t-end", "1", "--rate", "200",
                  "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""
    for name in TABLE_ORDER:
        assert name in res.stdout
    pngs = sorted(f.name for f in out.glob("*.png"))
    assert pngs == [f"fig{i}_{n}.png" for i, n in enumerate(TABLE_ORDER, start=4)]
    data = np.loadtxt(out / "simulation.csv", delimiter=",", skiprows=1)
    assert data.shape == (201, 11)
    header = (out / "simulation.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time_s" and header[6].startswith("passive_")


def test_cli_names_the_models_own_excitation_and_gain_unit(tmp_path):
    """The oscillator is driven by f in m/s^2 with g in 1/s^2: the text says so (it said "N on the engine")."""
    out = tmp_path / "osc"
    res = run_inline("simulate", "--model", "oscillator", "--gain", "0.2", "--delay", "0.5", "--t-end", "2",
                  "--rate", "20", "--out", str(out))
    assert res.returncode == 0, res.stderr
    first = res.stdout.splitlines()[0]
    assert "g = 0.2 1/s^2" in first and "f = 300 cos(50 t) m/s^2" in first
    assert "engine" not in res.stdout and "N/m" not in res.stdout
    assert sorted(f.name for f in out.glob("*.png")) == ["acceleration.png", "displacement.png"]


def test_cli_json_no_passive(tmp_path):
    res = run_inline("simulate", "--gain", "-100000", "--delay", "0.02", "--t-end", "1", "--rate", "50", "--no-passive",
                  "--model", "halfcar-paper", "--json", "--out", str(tmp_path / "s"))
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert set(data) == JSON_KEYS | {"controls"}  # the command adds the point's controls by name
    assert data["controls"] == {"g": -100000.0, "tau": 0.02}
    assert all(v is None for v in data["passive_rms"].values())
    assert all(v is None for v in data["reduction_percent"].values())
    assert all(isinstance(v, float) and v > 0 for v in data["rms"].values())


def test_cli_unstable_point_stops_with_exit_3(tmp_path):
    """g = -3e5 < -ke at tau = 0 diverges: warning with the abscissa first, clean stop, exit 3, no inf/nan."""
    res = run_inline("simulate", "--gain", "-300000", "--delay", "0", "--rate", "100", "--json", "--out",
                  str(tmp_path / "u"))
    assert res.returncode == 3
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 2
    assert "unstable" in lines[0] and "spectral abscissa 36.45" in lines[0]
    assert "stopped at t = " in lines[1] and "Traceback" not in res.stderr
    assert "nan" not in res.stdout.lower() and "inf" not in res.stdout.lower()
    data = json.loads(res.stdout)
    assert data["stable"] is False and 0 < data["stopped_at"] < 5
    assert all(v is None for v in data["rms"].values())
    assert all(v > 0 for v in data["passive_rms"].values())


def test_cli_unstable_but_bounded_run_warns_and_finishes(tmp_path):
    """The paper's optimum is unstable here (g < -ke: a positive real root for every tau) but stays in the bound."""
    res = run_inline("simulate", "--gain", "-155000", "--delay", "0.02", "--rate", "10", "--no-passive", "--json",
                  "--out", str(tmp_path / "w"))
    assert res.returncode == 0, res.stderr
    assert "unstable" in res.stderr and "spectral abscissa 1.048" in res.stderr
    data = json.loads(res.stdout)
    assert data["stable"] is False and data["stopped_at"] is None
    assert data["spectral_abscissa"] == pytest.approx(1.0484, abs=1e-4)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--delay", "-0.1"], "delay must be >= 0"),
        (["--delay", "0.02", "--rate", "0"], "--rate"),
        (["--delay", "0.02", "--t-end", "-1"], "--t-end"),
        (["--delay", "0.02", "--param", "me=-1"], "me"),
        (["--delay", "nan"], "not finite"),
    ],
)
def test_cli_bad_input_exits_2_without_files(tmp_path, capsys, args, message):
    """In-process (fast); the subprocess path of the same handling is covered by the exit-3 test."""
    from halfcar_sym.cli import main

    out = tmp_path / "bad"
    try:
        code = main(["simulate", "--gain", "1000", *args, "--out", str(out)])
    except SystemExit as exc:  # argparse rejects the value itself
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
