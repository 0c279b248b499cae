"""The delay integrator against independent references: SciPy method of steps, closed forms, SymPy."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad
from scipy.linalg import expm

from halfcar_sym.timedomain.integrate import ORDER, default_step, integrate, step_grid
from halfcar_sym.timedomain.simulate import output_weights
from tests.dde_reference import method_of_steps

F, W = 300.0, 50.0


def system(model, g):
    p = model.parameters()
    A0, A1, B = model.kernels.first_order(g, p)
    Cy, Cd = output_weights(model, p)
    return A0, A1, B, Cy, Cd


def test_first_order_matrices_equal_rhs_kernel(any_model):
    """A0 y + A1 yd + B u equals the generated rhs kernel at random states, gains and inputs."""
    k = any_model.kernels
    p = any_model.parameters()
    rng = np.random.default_rng(5)
    n = 2 * k.N_DOF
    for g in (0.0, -1.55e5, 3.1e4, 0.7):
        A0, A1, B = k.first_order(g, p)
        for _ in range(5):
            y, yd, u = rng.normal(size=n), rng.normal(size=n), rng.normal()
            out = np.zeros(n)
            k.rhs(y, yd, u, g, p, out)
            np.testing.assert_allclose(A0 @ y + A1 @ yd + B * u, out, rtol=1e-12, atol=1e-12 * np.abs(out).max())


@pytest.mark.parametrize(
    ("name", "g", "tau", "t_end"),
    [
        ("halfcar", -155000.0, 0.02, 5.0),  # the paper's optimum and scenario
        ("halfcar", -100000.0, 0.0237, 3.0),  # t_end not a multiple of the step: a short last step
        ("halfcar-paper", 60000.0, 0.05, 3.0),
    ],
)
def test_rms_matches_method_of_steps(request, name, g, tau, t_end):
    """Continuous RMS at the default step agrees with DOP853 method of steps to 1e-8 relative."""
    from halfcar_sym import load_model

    model = load_model(name)
    A0, A1, B, Cy, Cd = system(model, g)
    ref = method_of_steps(A0, A1, B, tau, t_end, F, W, Cy, Cd)
    out_t = np.linspace(0.0, t_end, 301)
    sol = integrate(A0, A1, B, tau, t_end, F, W, Cy, Cd, out_t)
    assert not sol.stopped and sol.t_reached == pytest.approx(t_end, rel=1e-14)
    np.testing.assert_allclose(sol.rms, np.sqrt(ref.mean_square), rtol=1e-8, atol=0)
    # Samples (cubic Hermite dense output) agree with the reference's dense solution too.
    ref_y = np.array([ref.state(t) for t in out_t])
    scale = np.abs(ref_y).max(axis=0)
    assert np.max(np.abs(sol.y - ref_y) / scale) < 2e-8


def test_observed_order_is_four(halfcar):
    """Halving h = tau/m divides the error by 2^4, for the RMS and for the final state."""
    A0, A1, B, Cy, Cd = system(halfcar, -100000.0)
    tau, t_end = 0.02, 1.0
    ref = method_of_steps(A0, A1, B, tau, t_end, F, W, Cy, Cd)
    rms_err, y_err = [], []
    for m in (8, 16, 32):
        sol = integrate(A0, A1, B, tau, t_end, F, W, Cy, Cd, np.array([t_end]), max_step=tau / m)
        assert sol.steps_per_delay == m
        rms_err.append(np.max(np.abs(sol.rms / np.sqrt(ref.mean_square) - 1)))
        y_ref = ref.state(t_end)
        y_err.append(np.max(np.abs(sol.y[-1] - y_ref)) / np.max(np.abs(y_ref)))
    for errors in (rms_err, y_err):
        orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
        np.testing.assert_allclose(orders, ORDER, atol=0.15)


def _forced_linear_ode(A, B, t):
    """Closed form of y' = A y + B F cos(W t), y(0) = 0: steady state plus exp(A t) transient."""
    Y = np.linalg.solve(1j * W * np.eye(A.shape[0]) - A, B * F)
    steady = np.real(np.outer(np.exp(1j * W * t), Y))
    return steady - np.array([expm(A * ti) @ steady[0] for ti in t])


@pytest.mark.parametrize(("g", "tau"), [(-100000.0, 0.0), (0.0, 0.03)])
def test_no_delay_or_no_gain_equals_the_ode(halfcar, g, tau):
    """tau = 0 (delayed term = current state) and g = 0 both reduce to a linear ODE with a closed form."""
    A0, A1, B, Cy, Cd = system(halfcar, g)
    t = np.linspace(0.0, 2.0, 81)
    sol = integrate(A0, A1, B, tau, 2.0, F, W, Cy, Cd, t)
    exact = _forced_linear_ode(A0 + A1, B, t)
    scale = np.abs(exact).max(axis=0)
    assert np.max(np.abs(sol.y - exact) / scale) < 2e-8
    # Outputs: accelerations from the right-hand side at the closed-form state.
    z = exact @ Cy.T + (exact @ (A0 + A1).T + np.outer(F * np.cos(W * t), B)) @ Cd.T
    assert np.max(np.abs(sol.z - z) / np.abs(z).max(axis=0)) < 2e-8


def _oscillator_method_of_steps(g, tau, force, omega, intervals):
    """x'' + x + g x(t - tau) = force cos(omega t), zero history, solved by SymPy interval by interval.

    Variation of parameters on [k tau, (k + 1) tau]:
    x(t) = x(t0) cos(t - t0) + x'(t0) sin(t - t0) + int_t0^t sin(t - s) r(s) ds.
    """
    t, s = sp.symbols("t s", real=True)
    pieces = []
    prev = sp.Integer(0)
    x0, v0 = sp.Integer(0), sp.Integer(0)
    for k in range(intervals):
        t0 = k * tau
        r = force * sp.cos(omega * s) - g * prev.subs(t, s - tau)
        x = x0 * sp.cos(t - t0) + v0 * sp.sin(t - t0) + sp.integrate(sp.expand(sp.sin(t - s) * r), (s, t0, t))
        x = sp.simplify(x)
        pieces.append(x)
        x0, v0 = x.subs(t, t0 + tau), sp.diff(x, t).subs(t, t0 + tau)
        prev = x
    return t, pieces


def test_oscillator_matches_symbolic_method_of_steps(oscillator):
    """Undamped delayed oscillator: three delay intervals solved exactly by SymPy."""
    g, tau, force, omega = sp.Rational(1, 2), sp.Integer(1), sp.Integer(1), sp.Integer(2)
    t, pieces = _oscillator_method_of_steps(g, tau, force, omega, 3)
    p = oscillator.parameters(zeta=0.0, wn=1.0)
    A0, A1, B = oscillator.kernels.first_order(float(g), p)
    Cy, Cd = output_weights(oscillator, p)
    sample = np.linspace(0.0, 3.0, 61)
    sol = integrate(A0, A1, B, 1.0, 3.0, 1.0, 2.0, Cy, Cd, sample, max_step=1.0 / 200)
    x_f = [sp.lambdify(t, x, "math") for x in pieces]
    a_f = [sp.lambdify(t, sp.diff(x, t, 2), "math") for x in pieces]
    k = np.minimum(sample.astype(int), 2)
    exact_x = np.array([x_f[i](ti) for i, ti in zip(k, sample)])
    exact_a = np.array([a_f[i](ti) for i, ti in zip(k, sample)])
    i_x, i_a = oscillator.output_index("displacement"), oscillator.output_index("acceleration")
    np.testing.assert_allclose(sol.z[:, i_x], exact_x, rtol=0, atol=1e-9 * np.abs(exact_x).max())
    np.testing.assert_allclose(sol.z[:, i_a], exact_a, rtol=0, atol=1e-9 * np.abs(exact_a).max())
    ms = sum(quad(lambda u, f=x_f[i]: f(u) ** 2, i, i + 1, epsabs=0, epsrel=1e-13)[0] for i in range(3)) / 3.0
    assert sol.rms[i_x] == pytest.approx(math.sqrt(ms), rel=1e-9)


def test_history_function_matches_reference(oscillator):
    """A non-constant initial history phi(t) (with its derivative) against the method of steps."""
    p = oscillator.parameters(zeta=0.1, wn=2.0)
    A0, A1, B = oscillator.kernels.first_order(1.5, p)
    Cy, Cd = output_weights(oscillator, p)

    def phi(t):
        return np.array([np.cos(3 * t), -3 * np.sin(3 * t)])

    def dphi(t):
        return np.array([-3 * np.sin(3 * t), -9 * np.cos(3 * t)])

    tau, t_end = 0.7, 4.1  # t_end not a multiple of the step
    ref = method_of_steps(A0, A1, B, tau, t_end, 2.0, 1.3, Cy, Cd, history=phi)
    out_t = np.linspace(0, t_end, 83)
    sol = integrate(A0, A1, B, tau, t_end, 2.0, 1.3, Cy, Cd, out_t, history=phi, history_derivative=dphi,
                    max_step=0.7 / 100)
    np.testing.assert_allclose(sol.rms, np.sqrt(ref.mean_square), rtol=1e-8)
    ref_y = np.array([ref.state(t) for t in out_t])
    assert np.max(np.abs(sol.y - ref_y)) < 1e-8 * np.abs(ref_y).max()


def test_delay_of_one_step(oscillator):
    """tau below the step: h = tau, each stage's delayed value is the previous step's; samples off the grid."""
    p = oscillator.parameters(zeta=0.1, wn=2.0)
    A0, A1, B = oscillator.kernels.first_order(1.5, p)
    Cy, Cd = output_weights(oscillator, p)
    tau, t_end = 0.0043, 3.0
    ref = method_of_steps(A0, A1, B, tau, t_end, 2.0, 1.3, Cy, Cd)
    out_t = np.linspace(0, t_end, 31)
    sol = integrate(A0, A1, B, tau, t_end, 2.0, 1.3, Cy, Cd, out_t, max_step=0.01)
    assert sol.steps_per_delay == 1 and sol.step == tau
    np.testing.assert_allclose(sol.rms, np.sqrt(ref.mean_square), rtol=1e-9)
    ref_y = np.array([ref.state(t) for t in out_t])
    assert np.max(np.abs(sol.y - ref_y)) < 1e-9 * np.abs(ref_y).max()


def test_rms_does_not_depend_on_sampling(halfcar):
    """The RMS is the integrator's own quadrature: identical with 1 kHz, 37 Hz or no samples."""
    A0, A1, B, Cy, Cd = system(halfcar, -100000.0)
    grids = (np.arange(2001) / 1000, np.arange(75) / 37, None)
    runs = [integrate(A0, A1, B, 0.02, 2.0, F, W, Cy, Cd, t) for t in grids]
    for other in runs[1:]:
        np.testing.assert_array_equal(other.rms, runs[0].rms)
    # ... while the RMS of the 37 Hz samples is a different number.
    coarse = np.sqrt(np.mean(runs[1].z ** 2, axis=0))
    assert np.max(np.abs(coarse / runs[0].rms - 1)) > 1e-3


def test_growth_rate_equals_spectral_abscissa(halfcar):
    """Unforced, from a constant history, the solution grows like exp(a t), a = the rightmost root."""
    from halfcar_sym.stability.roots import spectral_abscissa

    g, tau = -155000.0, 0.02
    A0, A1, B, Cy, Cd = system(halfcar, g)
    y_hist = np.zeros(6)
    y_hist[0] = 1e-3
    t = np.array([4.0, 5.0])
    sol = integrate(A0, A1, B, tau, 5.0, 0.0, W, Cy, Cd, t, history=y_hist)
    rate = math.log(np.linalg.norm(sol.y[1]) / np.linalg.norm(sol.y[0]))
    assert rate == pytest.approx(spectral_abscissa(halfcar, halfcar.parameters(), g, tau), rel=1e-4)


def test_stops_cleanly_at_the_bound(halfcar):
    """g < -ke at tau = 0: exponential divergence; the run stops where |y| first passes the bound."""
    A0, A1, B, Cy, Cd = system(halfcar, -300000.0)
    out_t = np.arange(5001) / 1000
    sol = integrate(A0, A1, B, 0.0, 5.0, F, W, Cy, Cd, out_t, bound=1.0)
    assert sol.stopped and 0.0 < sol.t_reached < 5.0
    assert np.all(np.isfinite(sol.y)) and np.all(np.isfinite(sol.z))
    assert np.abs(sol.y).max() <= 1.0 and sol.t[-1] <= sol.t_reached
    free = integrate(A0, A1, B, 0.0, sol.t_reached, F, W, Cy, Cd, np.array([sol.t_reached]))
    assert np.abs(free.y[-1]).max() > 1.0


def test_step_grid():
    """h = tau / m <= max_step; full steps plus a remainder reach t_end; tau = 0 divides t_end."""
    h, m, n, last = step_grid(0.02, 5.0, 3e-4)
    assert (m, n, last) == (67, 16750, 0.0) and h == 0.02 / 67
    h, m, n, last = step_grid(0.0237, 1.0, 1e-3)
    assert m == 24 and n * h + last == pytest.approx(1.0, rel=1e-15) and 0 < last < h
    h, m, n, last = step_grid(0.0, 5.0, 3e-4)
    assert m == 0 and n == 16667 and h * n == pytest.approx(5.0, rel=1e-15)


def test_default_step_scales_with_the_fastest_rate(halfcar):
    """The default step is 0.02 / max(omega, spectral radii of A0, A0 + A1, A0 - A1)."""
    A0, A1, _, _, _ = system(halfcar, -100000.0)
    radius = max(np.abs(np.linalg.eigvals(M)).max() for M in (A0, A0 + A1, A0 - A1))
    assert default_step(A0, A1, 10.0) == pytest.approx(0.02 / radius)
    assert default_step(A0, A1, 1e4) == pytest.approx(0.02 / 1e4)


def test_bad_input_raises():
    A = -np.eye(2)
    C = np.zeros((1, 2))
    with pytest.raises(ValueError, match="delay"):
        integrate(A, A, np.ones(2), -1.0, 1.0, 1.0, 1.0, C, C)
    with pytest.raises(ValueError, match="t_end"):
        integrate(A, A, np.ones(2), 0.1, 0.0, 1.0, 1.0, C, C)
    with pytest.raises(ValueError, match="history_derivative"):
        integrate(A, A, np.ones(2), 0.1, 1.0, 1.0, 1.0, C, C, history=lambda t: np.zeros(2))
    with pytest.raises(ValueError, match="sorted"):
        integrate(A, A, np.ones(2), 0.1, 1.0, 1.0, 1.0, C, C, np.array([0.5, 0.2]))


@pytest.mark.slow
def test_jit_off_gives_the_same_numbers(oscillator):
    """The kernels run as plain Python (NUMBA_DISABLE_JIT=1) and agree with the compiled ones."""
    import json
    import os
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from halfcar_sym import load_model\n"
        "from halfcar_sym.timedomain.integrate import integrate\n"
        "from halfcar_sym.timedomain.simulate import output_weights\n"
        "m = load_model('oscillator'); p = m.parameters(zeta=0.1, wn=2.0)\n"
        "A0, A1, B = m.kernels.first_order(1.5, p); Cy, Cd = output_weights(m, p)\n"
        "s = integrate(A0, A1, B, 0.05, 0.73, 2.0, 1.3, Cy, Cd, np.linspace(0, 0.73, 7), max_step=0.01)\n"
        "import json; print(json.dumps(np.concatenate([s.rms, s.z.ravel()]).tolist()))\n"
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    python = np.array(json.loads(res.stdout))
    p = oscillator.parameters(zeta=0.1, wn=2.0)
    A0, A1, B = oscillator.kernels.first_order(1.5, p)
    Cy, Cd = output_weights(oscillator, p)
    s = integrate(A0, A1, B, 0.05, 0.73, 2.0, 1.3, Cy, Cd, np.linspace(0, 0.73, 7), max_step=0.01)
    np.testing.assert_allclose(python, np.concatenate([s.rms, s.z.ravel()]), rtol=1e-12, atol=1e-15)


@pytest.mark.slow
def test_kernel_cache_serves_a_second_process(tmp_path):
    """The kernels' records (named tuples) survive numba's on-disk cache: a second process compiles nothing."""
    import os
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from halfcar_sym import load_model\n"
        "from halfcar_sym.timedomain.simulate import simulate\n"
        "m = load_model('oscillator'); p = m.parameters()\n"
        "print(simulate(m, p, 0.5, 0.3, t_end=0.7, force=300.0, omega=50.0).rms[0])\n"
    )
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path), NUMBA_DEBUG_CACHE="1")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
            for _ in range(2)]
    assert "rk4_dde" in runs[0].stdout and "data saved" in runs[0].stdout  # the first one fills the cache
    assert "data saved" not in runs[1].stdout and "rk4_dde" in runs[1].stdout  # the second one only loads it
    assert runs[0].stdout.splitlines()[-1] == runs[1].stdout.splitlines()[-1]
