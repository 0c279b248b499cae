"""Objective evaluations per second (kernels against a SymPy-lambdify baseline) and full ``optimise`` times."""

from __future__ import annotations

import math
import subprocess
import sys
import time

import numpy as np
import sympy as sp

from bench.timing import best
from halfcar_sym import load_model
from halfcar_sym.definitions import definitions
from halfcar_sym.report import paper
from halfcar_sym.response.objective import PEAK_REFINE_POINTS, Objective, ObjectiveSpec, rms_over_band
from halfcar_sym.response.optimise import SearchSettings, optimise
from halfcar_sym.symbolic.characteristic import E, s
from halfcar_sym.symbolic.matrices import linear_system

MODEL_NAME = "halfcar"
POINT = (-120000.0, 0.035)


def paper_spec(norm: str) -> ObjectiveSpec:
    """The paper's eq. (7) under ``norm``, as ``halfcar optimise`` uses it for the half-car models."""
    return ObjectiveSpec(norm=norm, omega0=paper.OMEGA, outputs=paper.OBJECTIVE_OUTPUTS, weights=paper.WEIGHTS)


def _lambdified_transfers(name: str):
    """``(H_Xc, H_theta)(s, g, tau, *p)`` solved symbolically from A(s) by SymPy (Cramer), lambdified on numpy."""
    model = [m for m in definitions() if m.name == name][0]
    system = linear_system(model)
    g, tau = sp.symbols("g tau", real=True)
    A = system.M * s**2 + system.C * s + system.K + E * system.Kd
    det = sp.expand(A.det(method="berkowitz"))
    adj_b = A.adjugate(method="berkowitz") * system.b
    names = [o.name for o in model.outputs]
    rows = [system.outputs[names.index(n), :] for n in paper.OBJECTIVE_OUTPUTS]
    exprs = [sp.expand((row * adj_b)[0]) / det for row in rows]
    exprs = [e.subs(E, g * sp.exp(-s * tau)) for e in exprs]
    args = [s, g, tau, *(par.symbol for par in model.parameters)]
    return sp.lambdify(args, exprs, modules="numpy", cse=True)


class LambdifyObjective:
    """The same objective and norms as ``Objective``, evaluated with the lambdified SymPy transfers."""

    def __init__(self, name: str, p: np.ndarray, spec: ObjectiveSpec) -> None:
        self.fn = _lambdified_transfers(name)
        self.pars = [float(v) for v in p]
        self.spec = spec
        self.f = np.linspace(*spec.band_hz, spec.points)
        self.omega = 2 * math.pi * self.f

    def curve_at(self, g: float, tau: float, omega: np.ndarray) -> np.ndarray:
        hx, ht = self.fn(1j * omega, g, tau, *self.pars)
        c1, c2 = self.spec.weights
        return c1 * np.abs(hx) + c2 * np.abs(ht)

    def __call__(self, g: float, tau: float) -> float:
        values = self.curve_at(g, tau, self.omega)
        if self.spec.norm == "rms":
            return rms_over_band(values, self.f)
        k = int(np.argmax(values))
        lo, hi = self.omega[max(k - 1, 0)], self.omega[min(k + 1, values.size - 1)]
        return float(max(values[k], self.curve_at(g, tau, np.linspace(lo, hi, PEAK_REFINE_POINTS)).max()))


def _rates(fns, rounds: int = 5, seconds: float = 0.3) -> list[float]:
    """Best evaluations/s of each function over ``rounds`` alternating bursts (robust to a busy machine)."""
    best = [0.0] * len(fns)
    for _ in range(rounds):
        for i, fn in enumerate(fns):
            n, t0 = 0, time.perf_counter()
            while time.perf_counter() - t0 < seconds:
                fn(*POINT)
                n += 1
            best[i] = max(best[i], n / (time.perf_counter() - t0))
    return best


def main() -> None:
    """Print evaluation rates, the ratio to lambdify, and optimise times (target < 2 s each)."""
    model = load_model(MODEL_NAME)
    p = model.parameters()
    for norm in ("peak", "rms"):
        spec = paper_spec(norm)
        ours, base = Objective(model, p, spec), LambdifyObjective(MODEL_NAME, p, spec)
        ours(*POINT)
        rel = abs(ours(*POINT) - base(*POINT)) / abs(base(*POINT))
        r_ours, r_base = _rates([ours, base])
        print(f"objective ({norm}, {spec.points} frequencies): kernel {r_ours:,.0f} evaluations/s, "
              f"SymPy lambdify(numpy, cse) {r_base:,.0f}/s: {r_ours / r_base:.1f}x (values agree to {rel:.1e})")
    for name in ("halfcar", "halfcar-paper"):
        m = load_model(name)
        pm = m.parameters()
        for norm in ("peak", "rms", "at"):
            spec = paper_spec(norm)
            result = optimise(m, pm, spec, SearchSettings())  # compiles and warms every kernel
            t = best(lambda m=m, pm=pm, spec=spec: optimise(m, pm, spec, SearchSettings()))
            sr = result.search
            print(f"optimise {name} --norm {norm}: {t:.2f} s (target < 2 s); "
                  f"{sr.objective_evaluations} objective evaluations, {sr.unstable_count_calls} margin checks, "
                  f"{sr.interval_calls} interval scans; g = {result.gain:.6g} N/m, tau = {result.delay:.6g} s, "
                  f"J = {result.objective:.5g}")
    cmd = [sys.executable, "-m", "halfcar_sym.cli", "optimise", "--json"]
    subprocess.run(cmd, capture_output=True, check=True)
    t0 = time.perf_counter()
    subprocess.run(cmd, capture_output=True, check=True)
    wall = time.perf_counter() - t0
    print(f"`halfcar optimise --json` wall time, warm numba cache (includes start-up): {wall:.2f} s")
