"""A non-editable install works: the wheel holds every subpackage, and a command runs from it.

The editable install the tests otherwise use finds any folder under
``halfcar_sym/``, so a subpackage missing from ``pyproject.toml``'s package
list would only show in a real install.  Here the wheel is built from a copy
of the source tree (so the build writes nothing into the checkout), installed
into a temporary folder, and run from a working folder outside the checkout
with only that install on the path for ``halfcar_sym``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# What the build does not need: version control, environments, caches, outputs, tests (top level) and caches.
TOP_SKIP = {".git", ".venv", "build", "dist", ".pytest_cache", ".ruff_cache", "report", "tests", "bench"}
ANY_SKIP = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.nbi", "*.nbc")


def _skip(folder: str, names: list[str]) -> set[str]:
    skipped = set(ANY_SKIP(folder, names))
    return skipped | (TOP_SKIP & set(names)) if Path(folder) == ROOT else skipped


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Build the wheel (offline, with the environment's setuptools) and install it into ``site/``."""
    base = tmp_path_factory.mktemp("wheel")
    source = base / "source"
    shutil.copytree(ROOT, source, ignore=_skip)
    dist = base / "dist"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index", "-q",
         "--disable-pip-version-check",
         "-w", str(dist), str(source)],
        capture_output=True, text=True,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    (wheel,) = dist.glob("halfcar_sym-*.whl")
    site = base / "site"
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q", "--disable-pip-version-check",
         "--target", str(site), str(wheel)],
        capture_output=True, text=True,
    )
    assert install.returncode == 0, install.stdout + install.stderr
    work = base / "work"
    work.mkdir()
    return {"wheel": wheel, "site": site, "work": work}


def _run(installed: dict, *args: str) -> subprocess.CompletedProcess:
    """``python ARGS`` from a folder outside the checkout, with the install first on the path."""
    env = dict(os.environ, PYTHONPATH=str(installed["site"]))
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=installed["work"], env=env)


def _source_modules() -> set[str]:
    """Every module file of the source tree as its path inside the installed package."""
    found = {str(p.relative_to(ROOT)) for p in (ROOT / "halfcar_sym").rglob("*.py") if "__pycache__" not in p.parts}
    found |= {f"halfcar_sym/generated/{p.name}" for p in (ROOT / "generated").glob("*.py")}
    return found


def test_wheel_holds_every_module_of_the_source_tree(installed: dict) -> None:
    with zipfile.ZipFile(installed["wheel"]) as wheel:
        names = set(wheel.namelist())
    packages = {str(p.parent.relative_to(ROOT)) for p in (ROOT / "halfcar_sym").rglob("__init__.py")}
    assert len(packages) >= 12  # the package and its subpackages (cli, core, stability, ...)
    missing = sorted(_source_modules() - names)
    assert not missing, f"not in the wheel (add the package to pyproject.toml): {missing}"
    assert "halfcar_sym/generated/halfcar.py" in names


def test_installed_package_imports_every_module_from_the_install(installed: dict) -> None:
    """Each module imports from the installed copy (not from the checkout), SymPy-free where it should be."""
    script = (
        "import importlib, json, pathlib, sys\n"
        "import halfcar_sym\n"
        "top = pathlib.Path(halfcar_sym.__file__).parent\n"
        "skip = ('halfcar_sym.symbolic', 'halfcar_sym.codegen', 'halfcar_sym.definitions')\n"
        "files = {}\n"
        "for path in sorted(top.rglob('*.py')):\n"
        "    name = '.'.join(('halfcar_sym',) + path.relative_to(top).with_suffix('').parts)\n"
        "    name = name.removesuffix('.__init__')\n"
        "    if not name.startswith(skip) and not name.endswith('.__main__'):\n"
        "        files[name] = importlib.import_module(name).__file__\n"
        "print(json.dumps({'files': files, 'sympy': 'sympy' in sys.modules}))\n"
    )
    run = _run(installed, "-c", script)
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    site = str(installed["site"])
    outside = {name: f for name, f in result["files"].items() if not f.startswith(site)}
    assert not outside, outside
    wanted = {m.replace("/", ".").removesuffix(".py").removesuffix(".__init__") for m in _source_modules()}
    wanted = {m for m in wanted if not m.startswith(("halfcar_sym.symbolic", "halfcar_sym.codegen",
                                                      "halfcar_sym.definitions")) and not m.endswith(".__main__")}
    assert wanted <= set(result["files"]), sorted(wanted - set(result["files"]))
    assert result["sympy"] is False  # the run-time modules never import SymPy


def test_installed_command_prints_the_closed_form_coefficients(installed: dict) -> None:
    """``python -m halfcar_sym.cli coefficients --json`` from the install: P(0), Q(0) and det M in closed form."""
    run = _run(installed, "-m", "halfcar_sym.cli", "coefficients", "--json", "--param", "ke=160000")
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    v = out["params"]
    assert v["ke"] == 160000.0
    assert out["P"][0] == pytest.approx(v["Ic"] * v["mc"] * v["me"], rel=1e-14)  # det M
    static = v["ksf"] * v["ksr"] * (v["Lf"] + v["Lr"]) ** 2
    assert out["P"][-1] == pytest.approx(v["ke"] * static, rel=1e-14)  # P(0) = ke ksf ksr (Lf + Lr)^2
    assert out["Q"][-1] == pytest.approx(static, rel=1e-14)  # so P(0)/Q(0) = ke: a root at s = 0 when g = -ke


def test_installed_console_script_runs(installed: dict) -> None:
    """The ``halfcar`` entry point the wheel installs: its version, its models, a one-line refusal."""
    script = str(installed["site"] / "bin" / "halfcar")
    with open(ROOT / "pyproject.toml", "rb") as f:
        version = tomllib.load(f)["project"]["version"]
    run = _run(installed, script, "--version")
    assert run.returncode == 0 and run.stdout.strip() == f"halfcar-sym {version}", run.stdout + run.stderr
    run = _run(installed, script, "models", "--json")
    assert run.returncode == 0, run.stderr
    shipped = {re.search(r"^MODEL_NAME = '(.+)'$", p.read_text(), re.M).group(1)
               for p in (ROOT / "generated").glob("*.py") if p.name != "__init__.py"}
    assert {m["name"] for m in json.loads(run.stdout)["models"]} == shipped
    bad = _run(installed, script, "coefficients", "--param", "ke=-1")
    assert bad.returncode == 2, bad.stderr
    assert bad.stderr.startswith("halfcar coefficients: error: parameter ke") and bad.stderr.count("\n") == 1
