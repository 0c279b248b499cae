"""Delay integrator: accuracy and speed on the paper's 5 s scenario, side by side with jitcdde and SciPy.

The reference is the method of steps with SciPy's DOP853 (rtol 1e-13), the
same construction the tests use.  jitcdde integrates the same system, with
``int z^2 dt`` as extra states, at the loosest tolerance of a scan that gives
1e-8 relative accuracy on every RMS; its C compilation is not timed.
"""

from __future__ import annotations

import contextlib
import tempfile
import time

import numpy as np

from bench.timing import best_and_median
from halfcar_sym import load_model
from halfcar_sym.timedomain.integrate import integrate
from halfcar_sym.timedomain.simulate import output_weights, sample_times, simulate
from tests.dde_reference import method_of_steps

T_END, FORCE, OMEGA, RATE = 5.0, 300.0, 50.0, 1000.0
POINTS = (("passive", 0.0, 0.0), ("stable feedback", -100000.0, 0.02), ("paper optimum", -155000.0, 0.02))
TARGET = 1e-8


def _rel(rms: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(rms / ref - 1.0)))


def _jitcdde_setup(A0, A1, B, Cy, Cd, tau):
    """A compiled jitcdde for y' = A0 y + A1 y(t - tau) + B F cos(w t) plus z_k^2 quadratures; or a reason."""
    try:
        import symengine as se
        from jitcdde import jitcdde, t, y
    except ImportError as exc:
        return None, f"jitcdde not importable ({exc})"
    n, nz = A0.shape[0], Cy.shape[0]
    cur = [y(i) for i in range(n)]
    past = [y(i, t - tau) for i in range(n)] if tau > 0 else cur
    A = A0 if tau > 0 else A0 + A1
    f = [sum(A[r, c] * cur[c] for c in range(n) if A[r, c] != 0)
         + (sum(A1[r, c] * past[c] for c in range(n) if A1[r, c] != 0) if tau > 0 else 0)
         + B[r] * FORCE * se.cos(OMEGA * t) for r in range(n)]
    z = [sum(Cy[k, c] * cur[c] for c in range(n) if Cy[k, c] != 0)
         + sum(Cd[k, c] * f[c] for c in range(n) if Cd[k, c] != 0) for k in range(nz)]
    dde = jitcdde(f + [zk**2 for zk in z], max_delay=max(tau, 1e-3), verbose=False)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="jitcdde-") as build, contextlib.chdir(build):
        # jitcdde calls setuptools' setup(), which reads the working directory's pyproject.toml/setup.cfg.
        dde.compile_C(simplify=False, verbose=False)
    return (dde, time.perf_counter() - t0), ""


def _jitcdde_run(dde, n: int, nz: int, rtol: float, atol: float, out_t: np.ndarray) -> np.ndarray:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "spline already contains points", "target time smaller": both expected
        dde.constant_past(np.zeros(n + nz), time=0.0)
        dde.set_integration_parameters(rtol=rtol, atol=atol, first_step=1e-6, min_step=1e-13, max_step=0.01)
        dde.step_on_discontinuities()
        for tt in out_t[1:]:
            state = dde.integrate(tt)
    return np.sqrt(state[n:] / T_END)


def _jitcdde_matched(A0, A1, B, Cy, Cd, tau, ref, out_t):
    """Fastest (rtol, atol) of a scan reaching TARGET on every RMS: (time 1 kHz, time end only, error, rtol, atol,
    compile time); or a reason it could not."""
    setup, why = _jitcdde_setup(A0, A1, B, Cy, Cd, tau)
    if setup is None:
        return why
    dde, compile_time = setup
    n, nz = A0.shape[0], Cy.shape[0]
    from jitcdde import UnsuccessfulIntegration

    found = []
    for rtol in (1e-8, 5e-9, 2e-9, 1e-9, 5e-10, 2e-10, 1e-10):
        for ratio in (1e-3, 1e-4, 1e-5):
            atol = rtol * ratio
            try:
                rms = _jitcdde_run(dde, n, nz, rtol, atol, out_t)
            except UnsuccessfulIntegration:
                continue
            err = _rel(rms, ref)
            if err <= TARGET:
                t_run, _ = best_and_median(lambda rtol=rtol, atol=atol: _jitcdde_run(dde, n, nz, rtol, atol, out_t), 3)
                found.append((t_run, err, rtol, atol))
    if not found:
        return "no tolerance of the scan reached 1e-8 on every RMS"
    t_run, err, rtol, atol = min(found)
    t_end_only, _ = best_and_median(lambda: _jitcdde_run(dde, n, nz, rtol, atol, out_t[[0, -1]]), 3)
    return t_run, t_end_only, err, rtol, atol, compile_time


def main() -> None:
    """Print accuracy, times and ratios, measured side by side in this run."""
    model = load_model("halfcar")
    p = model.parameters()
    Cy, Cd = output_weights(model, p)
    out_t = sample_times(T_END, RATE)
    print(f"halfcar, {FORCE:g} cos({OMEGA:g} t) N on the engine, 0-{T_END:g} s, {RATE:g} Hz samples "
          f"({out_t.size} samples), zero history; target: RMS within {TARGET:g} relative, < 5 ms")
    ours_paper = None
    for label, g, tau in POINTS:
        A0, A1, B = model.kernels.first_order(g, p)
        t0 = time.perf_counter()
        ref = np.sqrt(method_of_steps(A0, A1, B, tau, T_END, FORCE, OMEGA, Cy, Cd).mean_square)
        t_scipy = time.perf_counter() - t0
        simulate(model, p, g, tau, T_END, FORCE, OMEGA)  # compiled / loaded from the cache
        run = simulate(model, p, g, tau, T_END, FORCE, OMEGA)
        err = _rel(run.rms, ref)
        best, median = best_and_median(lambda g=g, tau=tau: simulate(model, p, g, tau, T_END, FORCE, OMEGA), 30)
        raw, _ = best_and_median(
            lambda A0=A0, A1=A1, B=B, tau=tau: integrate(A0, A1, B, tau, T_END, FORCE, OMEGA, Cy, Cd, out_t), 30
        )
        ok = "OK" if err <= TARGET and best < 5e-3 else "MISSED"
        print(f"  {label} (g = {g:g} N/m, tau = {tau:g} s): step {run.step:.3g} s; max RMS rel. error {err:.1e}; "
              f"simulate() best {best * 1e3:.2f} ms (median {median * 1e3:.2f}), integrate() {raw * 1e3:.2f} ms "
              f"[{ok}]; scipy DOP853 method of steps (rtol 1e-13) {t_scipy:.2f} s")
        if label == "paper optimum":
            ours_paper = (best, A0, A1, B, tau, ref)
    best, A0, A1, B, tau, ref = ours_paper
    matched = _jitcdde_matched(A0, A1, B, Cy, Cd, tau, ref, out_t)
    if isinstance(matched, str):
        print(f"  jitcdde: not compared: {matched}")
    else:
        t_jit, t_jit_end, err_jit, rtol, atol, compile_time = matched
        verdict = "OK" if t_jit / best >= 10 else "MISSED"
        print(f"  jitcdde at the paper optimum, fastest of a tolerance scan with every RMS within {TARGET:g} "
              f"(rtol {rtol:g}, atol {atol:g}): {t_jit * 1e3:.1f} ms with 1 kHz samples, {t_jit_end * 1e3:.1f} ms "
              f"with the end state only (C compile {compile_time:.1f} s, not timed); RMS error {err_jit:.1e}")
        print(f"  ours {best * 1e3:.2f} ms: {t_jit / best:.0f}x faster than jitcdde at 1 kHz (target >= 10x) "
              f"[{verdict}], {t_jit_end / best:.0f}x faster than its end-state-only run")


if __name__ == "__main__":
    main()
