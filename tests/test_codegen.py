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


def _same_as_committed(out: Path) -> None:
    files = sorted(p.name for p in (ROOT / "generated").glob("*.py"))
    assert files == sorted(p.name for p in out.glob("*.py"))
    match, mismatch, errors = filecmp.cmpfiles(out, ROOT / "generated", files, shallow=False)
    assert mismatch == [] and errors == [], f"generated/ is out of sync ({mismatch}): run `make generate`"


@pytest.mark.slow
def test_generation_is_in_sync(tmp_path):
    """A generation with hash seed 1 gives the committed generated/ byte for byte (``make generate`` ran with a
    random seed, so this is already a second seed).  Under ``-m slow``: CI's ``.ci/run`` runs ``make generate``
    and ``git diff --exit-code -- generated/`` after the default tests, the same check with a third seed."""
    _generate(tmp_path / "a", "1")
    _same_as_committed(tmp_path / "a")


@pytest.mark.slow
def test_generation_is_deterministic_across_hash_seeds(tmp_path):
    """Two more hash seeds, both equal to the committed files."""
    for seed in ("2", "12345"):
        _generate(tmp_path / seed, seed)
        _same_as_committed(tmp_path / seed)


def test_generated_modules_import_only_numpy_numba_and_the_runtime():
    for path in (ROOT / "generated").glob("*.py"):
        imports = {line.split()[1] for line in path.read_text().splitlines() if line.startswith(("import ", "from "))}
        assert imports <= {"cmath", "numpy", "numba", "halfcar_sym.runtime"}, (path.name, imports)
        text = path.read_text()
        assert "Do not edit by hand" in text and "make generate" in text
        assert "/work" not in text
        if path.name != "__init__.py":
            assert "@njit(cache=True)" in text


def _contract_names_in_docstring() -> list[str]:
    """Names the numbered items of the contract in ``halfcar_sym.codegen``'s docstring start with, in order."""
    import re

    import halfcar_sym.codegen as codegen

    return re.findall(r"(?m)^\d+\. ``([A-Za-z_]+)", codegen.__doc__)


def test_contract_docstring_lists_exactly_the_checked_names():
    """The numbered list in the generator's docstring and the tuples the loader checks name the same items, in order."""
    from halfcar_sym.codegen import KERNELS, METADATA, ORACLES, SINGLE_LOOP_KERNELS, SINGLE_LOOP_METADATA

    listed = _contract_names_in_docstring()
    items = METADATA + KERNELS + SINGLE_LOOP_METADATA + SINGLE_LOOP_KERNELS + ORACLES
    assert listed == [n for n, _ in items]
    assert len(listed) == len(set(listed))


def test_shipped_modules_keep_the_contract():
    """Every generated module passes the loader's check; its kernels return the shapes the contract states."""
    from halfcar_sym.core.loader import check_module, model_names

    for name in model_names():
        model = load_model(name)
        k, p, n, m = model.kernels, model.defaults, model.kernels.N_DOF, len(model.output_names)
        check_module(k)
        P, Q = k.char_coeffs(p)
        assert (P.shape, Q.shape) == ((k.DEGREE_P + 1,), (k.DEGREE_Q + 1,))
        assert [a.shape for a in k.matrices(p)] == [(n, n)] * 4 + [(n,)]
        assert [a.shape for a in k.first_order(-1.0, p)] == [(2 * n, 2 * n)] * 2 + [(2 * n,)]
        assert k.output_matrix(p).shape == (m, n)
        H = k.frf(np.array([1.0, 2.0, 3.0]), -1.0, 0.01, p)
        assert H.shape == (m, 3) and H.dtype == np.complex128
        assert k.crossing_coeffs(-1.0, p).shape == (k.DEGREE_P + 1,)


def _broken_module(drop: str = "", **change):
    import types

    base = load_model("oscillator").kernels
    module = types.ModuleType("halfcar_sym.generated.broken")
    module.__dict__.update({k: v for k, v in vars(base).items() if k != drop and not k.startswith("__")})
    module.__dict__.update(change)
    return module


@pytest.mark.parametrize(
    ("drop", "change", "needle"),
    [
        ("char_det_ds", {}, "has no kernel char_det_ds; regenerate it"),
        ("crossing_coeffs", {}, "has no kernel crossing_coeffs"),
        ("GAIN_UNIT", {}, "has no GAIN_UNIT"),
        ("", {"frf": 3.0}, "has no kernel frf"),
        ("", {"first_order": lambda p: p}, "kernel first_order takes ('p',), not ('g', 'p')"),
        ("", {"PARAM_DEFAULTS": (0.05,)}, "PARAM_DEFAULTS has 1 entries for 2 parameters"),
        ("", {"OUTPUT_ORDERS": (0, 2, 1)}, "OUTPUT_ORDERS has 3 entries for 2 outputs"),
        ("", {"P_LATEX": ("1",)}, "P_LATEX has 1 entries for 3 P coefficients"),
        ("", {"N_DOF": "1"}, "N_DOF is a str, not a int"),
        ("char_terms", {}, "has no kernel char_terms"),
        ("", {"delta_matrices": lambda p: p}, "kernel delta_matrices takes ('p',), not ('p', 'c')"),
        ("", {"CONTROL_DEFAULTS": (0.0,)}, "CONTROL_DEFAULTS has 1 entries for 2 controls"),
        ("", {"TERM_POWERS": ((0,), (1, 0))}, "a row of TERM_POWERS does not have 1 entries"),
        ("", {"DELAY_CONTROLS": (0,)}, "DELAY_CONTROLS (0,) must index delay controls"),
        ("", {"SINGLE_LOOP": 1}, "SINGLE_LOOP is a int, not a bool"),
    ],
)
def test_module_breaking_the_contract_is_refused(drop, change, needle):
    from halfcar_sym.core.errors import ModelError
    from halfcar_sym.core.loader import check_module

    with pytest.raises(ModelError) as err:
        check_module(_broken_module(drop, **change))
    message = str(err.value)
    assert needle in message and "\n" not in message and "halfcar_sym.generated.broken" in message


def test_load_model_checks_the_module(monkeypatch):
    """``load_model`` refuses a module without a kernel (as a stale generated/ would be)."""
    import halfcar_sym.core.loader as loader
    from halfcar_sym.core.errors import ModelError

    broken = _broken_module("frf_from_coeffs")
    monkeypatch.setattr(loader.importlib, "import_module", lambda name: broken)
    with pytest.raises(ModelError, match="has no kernel frf_from_coeffs"):
        loader.load_model("oscillator")


def test_generated_bodies_are_sectioned_and_wrapped():
    """No generated line is longer than 130 characters; compiled bodies read inputs, intermediate terms, outputs."""
    for path in (ROOT / "generated").glob("*.py"):
        text = path.read_text()
        longest = max(len(line) for line in text.splitlines())
        assert longest <= 130, (path.name, longest)
    body = (ROOT / "generated" / "halfcar.py").read_text().split("def char_det_ds(")[1].split("\ndef ")[0]
    heads = [line.strip() for line in body.splitlines() if line.strip().startswith("# ")]
    assert heads[0] == "# inputs" and heads[-1] == "# outputs"
    assert any(h.startswith("# intermediate terms (") for h in heads)
    assert "    Lf = p[" in body


def test_wrapping_changes_only_whitespace():
    """A wrapped expression evaluates to the same float, bit for bit, as the one-line text."""
    from halfcar_sym.codegen.kernel import wrap

    text = " + ".join(f"{k}.25*x**{k % 5} - {k}.5/x" for k in range(60))
    lines = wrap("    y = ", text, width=60)
    assert len(lines) > 3 and max(len(line) for line in lines) <= 60
    x = 1.37
    scope: dict = {"x": x}
    exec("\n".join(line[4:] for line in lines), scope)
    assert scope["y"] == eval(text, {"x": x})


def test_runtime_and_contract_import_no_sympy():
    """``halfcar_sym.runtime`` imports cmath, numpy and numba only; loading a model pulls in no SymPy."""
    import ast

    tree = ast.parse((ROOT / "halfcar_sym" / "runtime.py").read_text())
    imports = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imports |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert imports <= {"__future__", "cmath", "numpy", "numba"}, imports
    code = (
        "import sys; from halfcar_sym import load_model\n"
        "for name in ('halfcar', 'halfcar-paper', 'oscillator'): load_model(name)\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'sympy'))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "[]"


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


# ----------------------------------------------------------------------------------------------
# Validation of definitions: one line naming the model, the item and the problem


def _quarter_car(**change):
    """A 2-DOF quarter car (sprung x_s, unsprung x_u), with fields of the definition replaced by ``change``."""
    import dataclasses

    from halfcar_sym.definitions.base import Excitation, Feedback, LagrangianModel, Output, coordinate, parameter

    xs, xu = coordinate("x_s", "m", "sprung mass"), coordinate("x_u", "m", "unsprung mass")
    ms, mu = parameter("ms", "kg", 300.0, "> 0", "sprung"), parameter("mu", "kg", 40.0, "> 0", "unsprung")
    ks, kt = parameter("ks", "N/m", 2e4, ">= 0", "spring"), parameter("kt", "N/m", 2e5, ">= 0", "tyre")
    cs = parameter("cs", "N s/m", 1500.0, ">= 0", "damper")
    s_, u_, sd, ud = xs.symbol, xu.symbol, xs.velocity, xu.velocity
    half = sp.Rational(1, 2)
    model = LagrangianModel(
        name="quarter-car",
        description="2-DOF quarter car",
        coordinates=(xs, xu),
        kinetic=half * (ms.symbol * sd**2 + mu.symbol * ud**2),
        potential=half * (ks.symbol * (s_ - u_) ** 2 + kt.symbol * u_**2),
        dissipation=half * cs.symbol * (sd - ud) ** 2,
        excitation=Excitation("f", "N", u_, "force on the wheel"),
        feedback=Feedback(s_, s_ - u_, "N/m", "f = g x_s(t - tau)"),
        outputs=(Output("body", "m", s_, 0, "body"), Output("body_acc", "m/s^2", s_, 2, "body acceleration")),
        parameters=(ms, mu, ks, kt, cs),
    )
    symbols = {str(x): x for x in (s_, u_, sd, ud, ms.symbol, mu.symbol, ks.symbol, kt.symbol, cs.symbol)}
    fields = {k: (v(symbols, model) if callable(v) else v) for k, v in change.items()}
    return dataclasses.replace(model, **fields)


def _validation_error(model) -> str:
    from halfcar_sym.core.errors import ModelError
    from halfcar_sym.symbolic.validate import validate

    with pytest.raises(ModelError) as info:
        validate(model)
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message
    return message


def test_valid_quarter_car_passes():
    from halfcar_sym.symbolic.validate import validate

    validate(_quarter_car())


@pytest.mark.parametrize(
    ("change", "needles"),
    [
        (  # the case: feedback on a velocity once gave Q = 0 and "|g| < inf"
            {"feedback": lambda s, m: m.feedback.__class__(s["x_s_dot"], s["x_s"], "N s/m", "velocity")},
            ["feedback signal", "x_s_dot", "velocity feedback is not supported"],
        ),
        (
            {"feedback": lambda s, m: m.feedback.__class__(s["ks"], s["x_s"], "N/m", "a parameter")},
            ["feedback signal", "does not involve any coordinate"],
        ),
        (
            {"feedback": lambda s, m: m.feedback.__class__(s["x_s"] ** 2, s["x_s"], "N/m", "square")},
            ["feedback signal", "not a linear expression"],
        ),
        (
            {"outputs": lambda s, m: (m.outputs[0], m.outputs[0])},
            ["output body", "already used"],
        ),
        (
            {"outputs": lambda s, m: (m.outputs[0].__class__("body travel", "m", s["x_s"], 0, "d"),)},
            ["output 'body travel'", "identifier"],
        ),
        (
            {"outputs": lambda s, m: (m.outputs[0].__class__("v", "m/s", s["x_s_dot"], 0, "d"),)},
            ["output v", "velocity x_s_dot", "order 1"],
        ),
        ({"outputs": ()}, ["outputs", "at least one"]),
        (
            {"parameters": lambda s, m: m.parameters + (m.parameters[0],)},
            ["parameter ms", "already used"],
        ),
        (
            {"coordinates": lambda s, m: (m.coordinates[0], m.coordinates[0])},
            ["coordinate x_s", "already used"],
        ),
        (  # the case: a coordinate with no mass once ended in SymPy's "Matrix det == 0"
            {"kinetic": lambda s, m: sp.Rational(1, 2) * s["ms"] * s["x_s_dot"] ** 2},
            ["coordinate x_u", "has no mass", "x_u_dot"],
        ),
        (
            {"kinetic": lambda s, m: sp.Rational(1, 2) * s["ms"] * (s["x_s_dot"] + s["x_u_dot"]) ** 2},
            ["mass matrix", "singular", "x_s, x_u"],
        ),
        (
            {"potential": lambda s, m: m.potential + s["ms"] * 9.81 * s["x_s"]},
            ["potential energy", "not a quadratic form"],
        ),
        (
            {"kinetic": lambda s, m: m.kinetic + s["x_s"] * s["x_s_dot"] ** 2},
            ["kinetic energy", "depends on x_s"],
        ),
        (
            {"dissipation": lambda s, m: m.dissipation + sp.Symbol("c_extra", real=True) * s["x_s_dot"] ** 2},
            ["dissipation", "c_extra", "neither a parameter nor a coordinate"],
        ),
        ({"name": "quarter car"}, ["model name 'quarter car'", "no spaces"]),
        ({"name": "class"}, ["model name 'class'", "keyword"]),
        (
            {"excitation": lambda s, m: m.excitation.__class__("f", "N", s["ks"], "nowhere")},
            ["excitation acts_along", "does not involve any coordinate"],
        ),
    ],
)
def test_definition_mistakes_are_one_line(change, needles):
    message = _validation_error(_quarter_car(**change))
    for needle in needles:
        assert needle in message, message
    assert message.startswith("model name") or "model 'quarter-car'" in message or "model 'class'" in message


def test_reserved_parameter_name():
    from halfcar_sym.definitions.base import parameter

    g = parameter("g", "m/s^2", 9.81, "> 0", "gravity")  # the gain's own symbol: would mix with the gain
    message = _validation_error(_quarter_car(parameters=lambda s, m: m.parameters + (g,)))
    assert "parameter g" in message and "reserved" in message


def test_default_breaking_its_constraint_is_caught_at_definition():
    from halfcar_sym.core.errors import ModelError
    from halfcar_sym.definitions.base import parameter

    with pytest.raises(ModelError, match=r"parameter k: the default -1 breaks its constraint k >= 0"):
        parameter("k", "N/m", -1.0, ">= 0", "stiffness")
    with pytest.raises(ModelError, match="not a finite number"):
        parameter("k", "N/m", float("nan"), ">= 0", "stiffness")


def test_feedback_that_does_not_enter_det_is_refused():
    """Sensing and acting on a mode the equations decouple from: Q = 0 at the defaults."""
    from halfcar_sym.definitions.base import Feedback

    def decoupled(s, m):
        return sp.Rational(1, 2) * (s["ms"] * s["x_s_dot"] ** 2 + s["mu"] * s["x_u_dot"] ** 2)

    model = _quarter_car(
        kinetic=decoupled,
        potential=lambda s, m: sp.Rational(1, 2) * (s["ks"] * s["x_s"] ** 2 + s["kt"] * s["x_u"] ** 2),
        dissipation=lambda s, m: sp.Rational(1, 2) * s["cs"] * s["x_s_dot"] ** 2,
        feedback=lambda s, m: Feedback(s["x_u"], s["x_s"], "N/m", "x_u sensed, force on x_s"),
    )
    # A = diag(ms s^2 + cs s + ks, mu s^2 + kt) + E Kd with Kd's only entry at (x_s, x_u):
    # det A = (ms s^2 + cs s + ks)(mu s^2 + kt), no E term.
    message = _validation_error(model)
    assert "feedback" in message and "Q = 0" in message


def _definitions(*models):
    from halfcar_sym.definitions import Definition

    return [Definition(f"defs/{m.name.replace('-', '_')}.py", m) for m in models]


def test_clash_with_shipped_model_writes_nothing(tmp_path):
    """A definition named like a shipped model once overwrote its kernels."""
    from halfcar_sym.codegen.writer import write_all
    from halfcar_sym.core.errors import ModelError
    from halfcar_sym.definitions import find_definitions

    shipped = find_definitions()
    impostor = _definitions(_quarter_car(name="halfcar"))
    with pytest.raises(ModelError, match=r"model .halfcar. is defined twice: in halfcar_sym/definitions/halfcar.py"):
        write_all(tmp_path / "out", shipped + impostor)
    assert not (tmp_path / "out").exists()


def test_module_file_collision(tmp_path):
    from halfcar_sym.codegen.writer import write_all
    from halfcar_sym.core.errors import ModelError

    pair = _definitions(_quarter_car(name="quarter-car"), _quarter_car(name="quarter_car"))
    with pytest.raises(ModelError, match=r"would both be written to quarter_car.py"):
        write_all(tmp_path / "out", pair)


def test_removed_model_loses_its_generated_file(tmp_path):
    """Generation removes the modules it wrote for models no longer defined; other files stay."""
    from halfcar_sym.codegen.writer import is_generated_module, write_all

    out = tmp_path / "out"
    first = write_all(out, _definitions(_quarter_car()))
    module = out / "quarter_car.py"
    assert module in first.written and is_generated_module(module)
    (out / "notes.py").write_text('"""Hand-written notes."""\n')
    again = write_all(out, _definitions(_quarter_car()))
    assert again.written == [] and module in again.unchanged  # unchanged text: not rewritten
    renamed = write_all(out, _definitions(_quarter_car(name="quarter-car2")))
    assert renamed.removed == [module] and not module.exists()
    assert (out / "quarter_car2.py").is_file() and (out / "notes.py").is_file()
    index = (out / "__init__.py").read_text()
    assert "'quarter-car2': 'quarter_car2'" in index and "'quarter-car':" not in index


def test_sympy_failure_is_one_line(monkeypatch):
    from halfcar_sym.codegen import writer
    from halfcar_sym.core.errors import ModelError

    def broken(model, source):
        raise sp.PolynomialError("cannot split this")

    monkeypatch.setattr(writer, "render", broken)
    (definition,) = _definitions(_quarter_car())
    with pytest.raises(ModelError) as info:
        writer.derive(definition)
    assert str(info.value) == (
        "defs/quarter_car.py: model 'quarter-car': the derivation failed (PolynomialError: cannot split this)"
    )


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("def build(:\n", "cannot import the definition (SyntaxError"),
        ("def build():\n    return undefined_name\n", "build() failed (NameError"),
        (
            "from halfcar_sym.definitions.base import parameter\n\ndef build():\n"
            "    parameter('k', 'N/m', -5, '>= 0', 'spring')\n",
            "parameter k: the default -5 breaks its constraint k >= 0",
        ),
        ("X = 1\n", "defines no build() function"),
    ],
)
def test_broken_definition_file_is_one_line(tmp_path, text, needle):
    from halfcar_sym.core.errors import ModelError
    from halfcar_sym.definitions import definition_from_file

    path = tmp_path / "truck.py"
    path.write_text(text)
    with pytest.raises(ModelError) as info:
        definition_from_file(path)
    message = str(info.value)
    assert message.startswith(str(path)) and needle in message and "\n" not in message


def test_generate_command_one_line_exit_2(tmp_path, monkeypatch, capsys):
    from halfcar_sym.codegen import __main__ as generate
    from halfcar_sym.codegen import writer

    bad = _definitions(_quarter_car(outputs=()))
    monkeypatch.setattr(writer, "find_definitions", lambda: bad)
    assert generate.main([str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["python -m halfcar_sym.codegen: error: defs/quarter_car.py: model 'quarter-car': outputs: "
                   "there must be at least one"]
    assert not (tmp_path / "out").exists()
    assert generate.main(["a", "b"]) == 2


def test_malformed_field_is_one_line():
    from halfcar_sym.core.errors import ModelError
    from halfcar_sym.symbolic.validate import validate_all

    with pytest.raises(ModelError, match=r"defs/q.py: model 'quarter-car': malformed definition \(AttributeError"):
        validate_all([("defs/q.py", _quarter_car(excitation=None))])
