"""Generated kernels against SymPy's own evaluation; determinism and sync of generated/."""

from __future__ import annotations

import filecmp
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from halfcar_sym import load_model
from tests.cli_helpers import ROOT
from tests.reference import characteristic_of, first_order_of, random_params, reference

RTOL = 1e-12
POINTS = [0.37 + 1.9j, -0.8 + 12.5j, 2.1 - 0.4j, 0.0 + 47.0j]


def _close(got, want, rtol=RTOL):
    got, want = np.asarray(got, dtype=complex), np.asarray(want, dtype=complex)
    scale = np.max(np.abs(want)) if want.size else 1.0
    np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol * scale)


@pytest.fixture(scope="module", params=["halfcar", "halfcar-paper", "oscillator"])
def case(request):
    model = load_model(request.param)
    p = random_params(model, np.random.default_rng(11))
    return model, p, reference(request.param)


def test_char_det_and_derivative(case):
    model, p, ref = case
    k = model.kernels
    gval, tval = -1.3e5 if model.name != "oscillator" else 0.7, 0.031
    det_expr = ref.matrix.subs(ref.subs(p)).det(method="berkowitz")
    from halfcar_sym.symbolic.characteristic import E, s

    full = det_expr.subs(E, sp.Float(gval, 30) * sp.exp(-s * sp.Float(tval, 30)))
    ddet = sp.diff(full, s)
    for sv in POINTS:
        want = ref.det(sv, gval, tval, p)
        _close(k.char_det(sv, gval, tval, p), want)
        D, dD = k.char_det_ds(sv, gval, tval, p)
        _close(D, want)
        _close(dD, complex(sp.N(ddet.subs(s, sp.sympify(sv)), 30)))


def test_re_im_and_cos_sin(case):
    model, p, ref = case
    k = model.kernels
    ch = characteristic_of(model.name)
    from halfcar_sym.symbolic.characteristic import s

    sub = ref.subs(p)
    P = sum(c.subs(sub) * s**i for i, c in enumerate(reversed(ch.P)))
    Q = sum(c.subs(sub) * s**i for i, c in enumerate(reversed(ch.Q)))
    gval = -0.9e5 if model.name != "oscillator" else 1.4
    for wv in (0.7, 5.3, 31.0):
        pv = complex(sp.N(P.subs(s, sp.I * wv), 30))
        qv = complex(sp.N(Q.subs(s, sp.I * wv), 30))
        _close(k.re_im(wv, p), [pv.real, pv.imag, qv.real, qv.imag])
        ratio = -pv / (gval * qv)  # = e^{-i w tau} on a crossing
        _close(k.cos_sin(gval, wv, p), [ratio.real, -ratio.imag])


def test_crossing_coeffs(case):
    model, p, ref = case
    ch = characteristic_of(model.name)
    from halfcar_sym.symbolic.characteristic import s, w

    sub = ref.subs(p)
    gval = 1.1e5 if model.name != "oscillator" else 0.6
    P = sum(c.subs(sub) * s**i for i, c in enumerate(reversed(ch.P)))
    Q = sum(c.subs(sub) * s**i for i, c in enumerate(reversed(ch.Q)))
    Pw, Qw = P.subs(s, sp.I * w), Q.subs(s, sp.I * w)
    expr = sp.expand(Pw * sp.conjugate(Pw) - gval**2 * Qw * sp.conjugate(Qw))
    poly = sp.Poly(expr, w)
    want = [float(poly.coeff_monomial(w ** (2 * j))) for j in range(poly.degree() // 2, -1, -1)]
    _close(model.kernels.crossing_coeffs(gval, p), want)


def test_matrices_first_order_rhs_outputs(case):
    model, p, ref = case
    k = model.kernels
    sub = ref.subs(p)
    sysm = ref.system
    for got, want in zip(k.matrices(p), (sysm.M, sysm.C, sysm.K, sysm.Kd, sysm.b)):
        _close(got, np.array(want.subs(sub).evalf(), dtype=float).reshape(np.shape(got)))
    fo = first_order_of(model.name)
    from halfcar_sym.symbolic.characteristic import g

    gval = 2.3e4
    A0, A1, B = k.first_order(gval, p)
    _close(A0, np.array(fo.A0.subs(sub).evalf(), dtype=float))
    _close(A1, np.array(fo.A1.subs(sub).subs(g, gval).evalf(), dtype=float))
    _close(B, np.array(fo.B.subs(sub).evalf(), dtype=float).ravel())
    rng = np.random.default_rng(5)
    n2 = 2 * k.N_DOF
    y, yd, u = rng.normal(size=n2), rng.normal(size=n2), 0.8
    out = np.empty(n2)
    k.rhs(y, yd, u, gval, p, out)
    want = (fo.A0 * sp.Matrix(y) + fo.A1 * sp.Matrix(yd) + fo.B * u).subs(sub).subs(g, gval).evalf()
    _close(out, np.array(want, dtype=float).ravel())
    _close(k.output_matrix(p), np.array(sysm.outputs.subs(sub).evalf(), dtype=float))
    assert tuple(k.OUTPUT_ORDERS) == sysm.orders


def test_transfer_and_frf(case):
    model, p, ref = case
    k = model.kernels
    gval, tval = (-1.55e5, 0.02) if model.name != "oscillator" else (0.4, 0.9)
    out = np.empty(len(k.OUTPUT_NAMES), dtype=complex)
    for sv in POINTS:
        _close(k.transfer(sv, gval, tval, p, out), ref.transfer(sv, gval, tval, p))
    w = np.array([0.9, 7.7, 50.0])
    H = k.frf(w, gval, tval, p)
    for j, wv in enumerate(w):
        _close(H[:, j], ref.transfer(1j * wv, gval, tval, p))


def test_stored_symbolic_coefficients(case):
    model, p, ref = case
    ch = characteristic_of(model.name)
    k = model.kernels
    names = {str(sym): sym for sym in ref.params}
    for stored, expr in zip(k.P_SYMBOLIC + k.Q_SYMBOLIC, ch.P + ch.Q):
        assert sp.expand(sp.sympify(stored, locals=names) - expr) == 0


def _generate(out: Path, seed: str) -> None:
    env = dict(os.environ, PYTHONHASHSEED=seed)
    subprocess.run([sys.executable, "-m", "halfcar_sym.codegen", str(out)], check=True, env=env, capture_output=True)


def test_generation_is_deterministic_and_in_sync(tmp_path):
    """Two generations (different hash seeds) give identical bytes, equal to the committed generated/."""
    _generate(tmp_path / "a", "1")
    _generate(tmp_path / "b", "2")
    files = sorted(p.name for p in (ROOT / "generated").glob("*.py"))
    assert files == sorted(p.name for p in (tmp_path / "a").glob("*.py"))
    match, mismatch, errors = filecmp.cmpfiles(tmp_path / "a", tmp_path / "b", files, shallow=False)
    assert mismatch == [] and errors == []
    match, mismatch, errors = filecmp.cmpfiles(tmp_path / "a", ROOT / "generated", files, shallow=False)
    assert mismatch == [] and errors == [], f"generated/ is out of sync ({mismatch}): run `make generate`"


def test_generated_modules_import_only_numpy_and_numba():
    for path in (ROOT / "generated").glob("*.py"):
        imports = {
            line.split()[1].split(".")[0]
            for line in path.read_text().splitlines()
            if line.startswith(("import ", "from "))
        }
        assert imports <= {"cmath", "numpy", "numba"}, (path.name, imports)
        text = path.read_text()
        assert "Do not edit by hand" in text and "make generate" in text
        assert "/work" not in text
        if path.name != "__init__.py":
            assert "@njit(cache=True)" in text


def test_kernels_agree_with_jit_disabled():
    """The kernels run as plain Python (NUMBA_DISABLE_JIT=1) give the same numbers."""
    code = (
        "import numpy as np; from halfcar_sym import load_model\n"
        "m = load_model('halfcar'); p = m.defaults; k = m.kernels\n"
        "A0, A1, B = k.first_order(-1e5, p); out = np.empty(6); k.rhs(np.ones(6), np.ones(6), 1.0, -1e5, p, out)\n"
        "vals = [k.char_det(0.3+2j, -1e5, 0.02, p), *k.char_det_ds(0.3+2j, -1e5, 0.02, p), *k.re_im(3.0, p),\n"
        "        *k.cos_sin(-1e5, 3.0, p), *k.crossing_coeffs(-1e5, p), *k.frf(np.array([3.0]), -1e5, 0.02, p)[:, 0],\n"
        "        *out, *A0.ravel(), *A1.ravel(), *k.char_coeffs(p)[0], *k.transfer_coeffs(p)[0].ravel()]\n"
        "print(repr([complex(v) for v in vals]))\n"
    )
    runs = []
    for disable in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=disable)
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
        runs.append(np.array(eval(res.stdout)))
    np.testing.assert_allclose(runs[0], runs[1], rtol=1e-13, atol=0)
