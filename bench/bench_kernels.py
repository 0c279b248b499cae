"""Characteristic-determinant speed against SymPy ``lambdify`` (cold and warm start: ``bench_startup``)."""

from __future__ import annotations

import numpy as np
import sympy as sp
from numba import njit

from bench.timing import best
from halfcar_sym import load_model
from halfcar_sym.definitions import definitions
from halfcar_sym.symbolic.characteristic import E, s
from halfcar_sym.symbolic.matrices import linear_system

MODEL = load_model("halfcar")
char_det = MODEL.kernels.char_det


@njit(cache=True)
def _det_loop(svals, g, tau, p):
    acc = 0.0j
    for k in range(svals.shape[0]):
        acc += char_det(svals[k], g, tau, p)
    return acc


def _lambdified():
    model = [m for m in definitions() if m.name == "halfcar"][0]
    system = linear_system(model)
    g, tau = sp.symbols("g tau", real=True)
    det = (system.M * s**2 + system.C * s + system.K + E * system.Kd).det(method="berkowitz")
    det = sp.expand(det).subs(E, g * sp.exp(-s * tau))
    args = [s, g, tau, *(par.symbol for par in model.parameters)]
    return sp.lambdify(args, det, modules="numpy")


def main() -> None:
    """Print throughput and ratios, measured side by side."""
    p = MODEL.defaults
    g, tau = -1.55e5, 0.02
    rng = np.random.default_rng(0)
    n = 2_000_000
    svals = rng.normal(size=n) + 1j * rng.uniform(0, 100, size=n)
    _det_loop(svals[:10], g, tau, p)
    t_loop = best(lambda: _det_loop(svals, g, tau, p))
    rate = n / t_loop
    print(f"char_det in a numba loop (one core): {rate:.3g} evaluations/s ({1e9 / rate:.1f} ns each)")

    lam = _lambdified()
    m = 2000
    pts = svals[:m]
    pars = list(p)
    t_kernel = best(lambda: [char_det(complex(x), g, tau, p) for x in pts]) / m
    t_lam = best(lambda: [lam(complex(x), g, tau, *pars) for x in pts], repeat=3) / m
    print(f"per point from Python: kernel {t_kernel * 1e6:.2f} us, lambdify(numpy) on scalars {t_lam * 1e6:.1f} us")
    print(f"  per-point speed-up over scalar lambdify: {t_lam / t_kernel:.0f}x (target >= 50x)")
    big = svals[:200_000]
    t_lam_vec = best(lambda: lam(big, g, tau, *pars), repeat=3) / big.size
    t_loop_each = t_loop / n
    print(f"vectorised lambdify(numpy) {t_lam_vec * 1e9:.0f} ns/point vs numba loop {t_loop_each * 1e9:.1f} ns/point")
    print(f"  numba-loop speed-up over vectorised lambdify: {t_lam_vec / t_loop_each:.1f}x")
    # Agreement of the two on the points timed (so the ratio compares like with like).
    ref = lam(pts, g, tau, *pars)
    got = np.array([char_det(complex(x), g, tau, p) for x in pts])
    print(f"  max relative difference kernel vs lambdify: {np.max(np.abs(got - ref) / np.abs(ref)):.1e}")
