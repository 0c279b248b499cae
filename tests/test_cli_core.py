"""``halfcar models`` and ``halfcar coefficients``: JSON, errors, parameter input, no SymPy at run time."""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from halfcar_sym import load_model
from halfcar_sym.cli.common import in_option_terms
from halfcar_sym.core.errors import InfeasibleError, ModelError, ParameterError
from tests.cli_helpers import ROOT, run_cli, run_inline


def test_coefficients_json_matches_kernel():
    res = run_inline("coefficients", "--json", "--param", "ke=160000", "--param", "me=55")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    model = load_model("halfcar")
    P, Q = model.kernels.char_coeffs(model.parameters(ke=160000.0, me=55.0))
    assert data["model"] == "halfcar" and data["degree"] == {"P": 6, "Q": 4}
    assert data["params"]["ke"] == 160000.0 and data["params"]["me"] == 55.0
    np.testing.assert_array_equal(data["P"], P)
    np.testing.assert_array_equal(data["Q"], Q)
    # Independent check of two coefficients: leading Ic mc me and constant ke ksf ksr (Lf + Lr)^2.
    assert data["P"][0] == pytest.approx(1222 * 690 * 55, rel=1e-15)
    assert data["P"][-1] == pytest.approx(160000 * 17000 * 22000 * (1.3 + 1.5) ** 2, rel=1e-14)


def test_coefficients_symbolic_json_and_text():
    res = run_inline("coefficients", "--model", "oscillator", "--symbolic", "--json")
    data = json.loads(res.stdout)
    assert data["symbolic"]["P"] == ["1", "2*wn*zeta", "wn**2"]
    assert data["P"] == [1.0, 0.1, 1.0]
    text = run_inline("coefficients", "--symbolic").stdout
    assert "Ic*mc*me" in text and "LaTeX" in text


def test_params_toml(tmp_path):
    path = tmp_path / "car.toml"
    path.write_text("[params]\nke = 120000\nmc = 700.5\n")
    data = json.loads(run_inline("coefficients", "--json", "--params", str(path), "--param", "mc=710").stdout)
    assert data["params"]["ke"] == 120000.0 and data["params"]["mc"] == 710.0


def test_models_json():
    data = json.loads(run_inline("models", "--json").stdout)
    names = [m["name"] for m in data["models"]]
    assert names == ["delayed-resonator", "halfcar", "halfcar-paper", "oscillator"]
    halfcar = data["models"][1]
    assert [p["name"] for p in halfcar["parameters"]][:3] == ["Lf", "Lr", "Le"]
    assert {p["name"]: p["constraint"] for p in halfcar["parameters"]}["mc"] == "> 0"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--param", "bogus=1"], "unknown parameter"),
        (["--param", "ke=abc"], "not a number"),
        (["--param", "ke=nan"], "not finite"),
        (["--param", "ke=inf"], "not finite"),
        (["--param", "mc=0"], "mc > 0"),
        (["--param", "me=-5"], "me > 0"),
        (["--param", "ksf=-1"], "ksf >= 0"),
        (["--param", "ce=-0.1"], "ce >= 0"),
        (["--param", "Lr=-1.5"], "Lr >= 0"),
        (["--param", "ke"], "NAME=VALUE"),
        (["--model", "truck"], "unknown model"),
        (["--params", "missing.toml"], "missing.toml"),
        (["--params", ""], "no file name given"),
        (["--param", "ke=1", "--param", "ke=2"], "ke given twice"),
        (["--param", "ke=1e300"], "parameter ke = 1e+300 out of range"),
        (["--param", "me=1e-300"], "parameter me = 1e-300 out of range"),
        (["--bogus-option"], "unrecognized arguments"),
    ],
)
def test_bad_input_one_line_exit_2(args, needle):
    res = run_inline("coefficients", *args)
    assert res.returncode == 2
    assert res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert "Traceback" not in res.stderr


def test_bad_toml_one_line(tmp_path):
    for text, needle in (("ke = [1, 2]", "not a number"), ("ke = = 3", "not valid TOML")):
        path = tmp_path / "bad.toml"
        path.write_text(text)
        res = run_inline("coefficients", "--params", str(path))
        assert res.returncode == 2 and needle in res.stderr and len(res.stderr.strip().splitlines()) == 1


#: Every numeric command with arguments that make it run; none may import SymPy.
NUMERIC_COMMANDS = [
    ["models", "--json"],
    ["coefficients", "--json"],
    ["coefficients", "--symbolic", "--json"],
    ["routh", "--json"],
    ["roots", "--gain", "-1.2e5", "--delay", "0.03", "--json"],
    ["scan", "--gain", "-2e5", "2e5", "--delay", "0", "0.1", "--grid", "21", "11", "--json"],
    ["frf", "--gain", "-1.2e5", "--delay", "0.03", "--json"],
    ["optimise", "--model", "halfcar-paper", "--norm", "at", "--json"],
    ["simulate", "--gain", "-1.2e5", "--delay", "0.03", "--t-end", "0.5", "--json"],
    ["reproduce", "--model", "halfcar-paper", "--json"],
]


def test_numeric_commands_do_not_import_sympy(tmp_path):
    """Every command of ``NUMERIC_COMMANDS`` in turn, in one process (they share its compilations)."""
    code = (
        "import sys, contextlib, io\n"
        "from halfcar_sym.cli import main\n"
        f"for argv in {NUMERIC_COMMANDS!r}:\n"
        "    with contextlib.redirect_stdout(io.StringIO()): rc = main(argv)\n"
        "    assert rc == 0, (argv, rc)\n"
        "    bad = sorted(m for m in sys.modules if m == 'sympy' or m.startswith('sympy.'))\n"
        "    print(' '.join(argv), 'SYMPY' if bad else 'CLEAN')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    lines = res.stdout.strip().splitlines()
    assert lines == [" ".join(argv) + " CLEAN" for argv in NUMERIC_COMMANDS], res.stderr


def test_a_command_imports_only_its_own_module():
    """``halfcar models`` registers only ``models``: matplotlib, SciPy's optimisers and statistics, dask and SymPy
    (what other commands use) stay unimported.  The top-level help still lists every command, also before a
    command's name, and a misspelt command is refused with the list."""
    code = (
        "import sys, contextlib, io\n"
        "from halfcar_sym.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()): rc = main(['models', '--json'])\n"
        "heavy = sorted(set(sys.modules) & {'matplotlib', 'scipy.optimize', 'scipy.stats', 'dask', 'sympy'})\n"
        "print(rc, heavy)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.stdout.split() == ["0", "[]"], res.stderr
    from halfcar_sym.cli import COMMANDS

    for argv in (["--help"], ["-h", "models"]):
        helped = run_inline(*argv)
        assert helped.returncode == 0 and all(name in helped.stdout for name in COMMANDS), argv
    typo = run_inline("modles")
    assert typo.returncode == 2 and "invalid choice: 'modles'" in typo.stderr and "reproduce" in typo.stderr


def test_pip_install_non_editable_gives_working_command(tmp_path):
    """``pip install .`` (not editable) ships the generated kernels and a working entry point."""
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target), str(ROOT)],
        check=True,
        capture_output=True,
    )
    assert (target / "halfcar_sym" / "generated" / "halfcar.py").is_file()
    script = (target / "bin" / "halfcar").read_text()
    assert "halfcar_sym.cli" in script
    env = dict(os.environ, PYTHONPATH=str(target))
    res = subprocess.run(
        [sys.executable, "-c", "from halfcar_sym.cli import main; raise SystemExit(main(['coefficients', '--json']))"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
    )
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["degree"] == {"P": 6, "Q": 4}
    where = subprocess.run(
        [sys.executable, "-c", "import halfcar_sym.generated.halfcar as h; print(h.__file__)"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        check=True,
    )
    assert where.stdout.strip().startswith(str(target)), "the installed copy, not the source tree, must be used"


@pytest.mark.parametrize(
    "argv",
    [["frf", "--gain", "-1e5", "--delay", "0.02"], ["reproduce", "--model", "halfcar"]],
    ids=["frf", "reproduce"],
)
def test_unwritable_output_one_line_exit_2(argv, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n")
    res = run_inline(*argv, "--out", str(blocker / "out"))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert "Traceback" not in res.stderr and "error" in lines[-1] and "a-file" in lines[-1]
    assert [p.name for p in tmp_path.iterdir()] == ["a-file"]


# --- the layers: the library names its arguments, the command line its options ------------------------------

#: Packages below the command line (the report builds command lines on purpose; the generator has its own).
LIBRARY = ("core", "definitions", "plotting", "response", "stability", "sweep", "symbolic", "timedomain")


def _strings_outside_docstrings(tree) -> list:
    docstrings = {
        id(node.body[0].value) for node in ast.walk(tree)
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef) and node.body
        and isinstance(node.body[0], ast.Expr) and isinstance(node.body[0].value, ast.Constant)
    }
    return [node for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings]


def test_no_library_string_names_a_command_line_option():
    """Messages used to say ``--vary``, ``--out``, ``--param``, ``--delay-max``; the library names its arguments."""
    found = []
    for package in LIBRARY:
        for path in sorted((ROOT / "halfcar_sym" / package).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for node in _strings_outside_docstrings(tree):
                if re.search(r"(^|[\s(])--[a-z]", node.value):
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value!r}")
    assert found == []


def test_nothing_below_the_command_line_imports_it():
    """The report used to import ``coefficients`` and ``routh_json`` from the commands."""
    found = []
    for path in sorted((ROOT / "halfcar_sym").rglob("*.py")):
        if path.parent.name == "cli":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            found += [f"{path.relative_to(ROOT)}: {n}" for n in names if n.startswith("halfcar_sym.cli")]
    assert found == []


def test_no_analysis_imports_the_paper():
    """The objective, the optimiser and the simulation used to import the paper's numbers as their defaults."""
    found = []
    for package in LIBRARY:
        for path in sorted((ROOT / "halfcar_sym" / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.ImportFrom):
                    names = [f"{node.module}.{a.name}" for a in node.names]
                elif isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                else:
                    continue
                found += [f"{path.relative_to(ROOT)}: {n}" for n in names
                          if n.startswith("halfcar_sym.report") or n.endswith(".paper")]
    assert found == []


@pytest.mark.parametrize(
    ("error", "options", "shown"),
    [
        (ParameterError("delay_max 0.1 s is below the delay 0.2 s"), {"--delay-max"}, "--delay-max 0.1 s is below"),
        (ParameterError("omega0 -1 rad/s: need a finite value >= 0"), {"--omega"}, "--omega -1 rad/s: need"),
        (ParameterError("points 1: need at least 2 frequencies"), {"--gain"}, "points 1: need"),  # no such option
        (ParameterError("parameter ke = -1 N/m breaks its constraint"), {"--param"}, "parameter ke = -1"),
        (ModelError("model oscillator has no output 'x'"), {"--model"}, "model oscillator has no output"),
        (InfeasibleError("margin 9 cannot be had"), {"--margin"}, "margin 9 cannot be had"),  # not an input error
    ],
)
def test_library_messages_are_shown_with_the_option(error, options, shown):
    assert in_option_terms(error, frozenset(options)).startswith(shown)


def test_a_library_message_reaches_the_user_with_the_option():
    res = run_cli("coefficients", "--param", "ke")
    assert res.returncode == 2
    assert res.stderr.strip() == "halfcar coefficients: error: --param 'ke': expected NAME=VALUE"


@pytest.mark.parametrize("name", ["halfcar", "oscillator"])
def test_results_serialise_themselves_as_the_commands_print_them(name):
    """``routh --json`` and ``coefficients --json`` print the results' own ``as_json`` (the report calls the same)."""
    from halfcar_sym.stability.coefficients import coefficients
    from halfcar_sym.stability.routh import routh_analysis

    model = load_model(name)
    p = model.parameters()
    routh = json.loads(run_inline("routh", "--model", name, "--json").stdout)
    assert routh == {"model": name, "gain_unit": model.kernels.GAIN_UNIT,
                     **json.loads(json.dumps(routh_analysis(model, p).as_json()))}
    coeffs = json.loads(run_inline("coefficients", "--model", name, "--json").stdout)
    expected = json.loads(json.dumps(coefficients(model, p).as_json()))
    assert {k: v for k, v in coeffs.items() if k in expected} == expected
    P, Q = model.kernels.char_coeffs(p)
    assert coeffs["P"] == P.tolist() and coeffs["Q"] == Q.tolist()
