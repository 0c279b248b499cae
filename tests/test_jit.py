"""``core.jit``: no Python code calls an ``inner`` kernel, and each kernel kind has the options it says.

An ``inner`` kernel has no Python wrapper: called from Python it would crash the interpreter. So
the scan below reads every Python file of the project. It fails on any reference to an ``inner``
kernel's name outside a kernel's body, whether a call, an alias, or a kernel handed to
``core.interpret.runner``.
"""

from __future__ import annotations

import ast
import functools
import importlib
import pkgutil
from pathlib import Path

import numpy as np
import pytest
from numba.core.caching import NullCache
from numba.core.registry import CPUDispatcher

import halfcar_sym
from halfcar_sym.core import interpret

PROJECT = Path(halfcar_sym.__file__).parent.parent
SCANNED = ("halfcar_sym", "tests", "bench", "examples", "docs")
KINDS = ("kernel", "inner", "inlined")


def _kind(node: ast.AST) -> str | None:
    """``kernel``, ``inner`` or ``inlined`` for a function decorated ``@jit.<kind>``, else None."""
    for d in getattr(node, "decorator_list", ()):
        if isinstance(d, ast.Attribute) and isinstance(d.value, ast.Name) and d.value.id == "jit" and d.attr in KINDS:
            return d.attr
    return None


def kind_names(trees: dict[str, ast.Module], kind: str) -> set[str]:
    """Names of the functions decorated ``@jit.<kind>`` in ``trees``."""
    return {n.name for t in trees.values() for n in ast.walk(t) if isinstance(n, ast.FunctionDef) and _kind(n) == kind}


def inner_names(trees: dict[str, ast.Module]) -> set[str]:
    return kind_names(trees, "inner")


def qualified_kind_names(trees: dict[str, ast.Module], kind: str) -> set[str]:
    """``module.function`` of each ``@jit.<kind>`` function (two modules may each have a ``column_crossings``)."""
    return {f"{path[:-3].replace('/', '.')}.{name}" for path, tree in trees.items()
            for name in kind_names({path: tree}, kind)}


def python_references(tree: ast.Module, names: set[str]) -> list[tuple[int, str]]:
    """``(line, name)`` of each use of one of ``names`` outside the body of a ``@jit`` kernel."""
    found = []
    todo: list[ast.AST] = [tree]
    while todo:
        node = todo.pop()
        if isinstance(node, ast.Name) and node.id in names and isinstance(node.ctx, ast.Load):
            found.append((node.lineno, node.id))
        elif isinstance(node, ast.Attribute) and node.attr in names:
            found.append((node.lineno, node.attr))
        elif isinstance(node, ast.alias) and node.name in names:
            found.append((node.lineno, node.name))
        if not (isinstance(node, ast.FunctionDef) and _kind(node) is not None):  # a kernel's body may call them
            todo.extend(ast.iter_child_nodes(node))
    return sorted(found)


@functools.cache
def _project_trees() -> dict[str, ast.Module]:
    """Every Python file of ``SCANNED``, parsed once for the tests of this file (they do not change them)."""
    trees = {}
    for folder in SCANNED:
        for path in sorted((PROJECT / folder).rglob("*.py")):
            trees[str(path.relative_to(PROJECT))] = ast.parse(path.read_text(encoding="utf-8"))
    return trees


def test_no_python_code_refers_to_an_inner_kernel() -> None:
    trees = _project_trees()
    names = inner_names(trees)
    assert len(names) > 20  # the scan found the inner kernels it guards
    bad = [f"{path}:{line} {name}" for path, tree in trees.items() for line, name in python_references(tree, names)]
    assert bad == []


def test_inner_kernels_are_private() -> None:
    assert sorted(n for n in inner_names(_project_trees()) if not n.startswith("_")) == []


def test_the_scan_finds_a_call_an_alias_and_a_runner_argument() -> None:
    source = '''
from halfcar_sym.stability.margin import _ratio

@jit.inner
def _helper(x):
    return x + 1.0

@jit.kernel
def public(x):
    return _helper(x)

def driver(x):
    f = _helper
    return runner(True)(_helper)(x) + public(x) + f(x)
'''
    found = python_references(ast.parse(source), {"_helper", "_ratio"})
    assert [name for _, name in found] == ["_ratio", "_helper", "_helper"]


def _dispatchers() -> dict[str, CPUDispatcher]:
    out = {}
    for info in pkgutil.walk_packages(halfcar_sym.__path__, "halfcar_sym."):
        if ".cli" in info.name or info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for name, value in vars(module).items():
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ == info.name:
                out[f"{info.name}.{name}"] = value
    return out


def test_each_kind_has_its_options() -> None:
    """Every hand-written kernel has no C wrapper; exactly the ``inner`` ones have no Python wrapper either, and
    exactly the ``inlined`` ones are inlined."""
    trees = _project_trees()
    names, inlined = qualified_kind_names(trees, "inner"), qualified_kind_names(trees, "inlined")
    found = _dispatchers()
    hand_written = {k: d for k, d in found.items() if not k.startswith("halfcar_sym.runtime.")}
    assert len(hand_written) > 100
    for key, d in hand_written.items():
        assert d.targetoptions.get("no_cfunc_wrapper") is True, key
        assert not isinstance(d._cache, NullCache), key  # cache=True
        assert bool(d.targetoptions.get("no_cpython_wrapper")) == (key in names), key
        assert (d.targetoptions.get("inline") == "always") == (key in inlined), key
    assert len(inlined) >= 5 and not names & inlined and inlined <= set(found)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_tree_with_inner_kernels_runs_compiled_and_interpreted(compiled: bool) -> None:
    """``real_roots`` calls the inner ``_roots_between`` and ``_bracketed_root``: roots of (z-1)(z-2)(z-3)."""
    from halfcar_sym.stability.polynomials import real_roots

    run = interpret.runner(compiled)(real_roots)
    roots, multiplicity = run(np.array([1.0, -6.0, 11.0, -6.0]), 0.0, 10.0)
    np.testing.assert_allclose(roots, [1.0, 2.0, 3.0], rtol=1e-12)
    assert list(multiplicity) == [1, 1, 1]
