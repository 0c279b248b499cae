"""Kernels run by the Python interpreter, for work done once: nothing to compile.

A numba kernel costs 0.1-1 s to compile the first time (and on every machine
whose cache is empty), but a few microseconds to call.  Work a command does
once, such as one exact stability count, is cheaper interpreted: the
kernel's own source, run by CPython on the same numpy operations, with every
kernel it calls run the same way.  Nothing is compiled, and the numbers are
those of the one source the compiled kernel is built from (what numba's
``NUMBA_DISABLE_JIT`` does for the whole process, here for one call).

A kernel's callees are found among its module's globals (``from ... import``);
the clone's globals are a copy with every kernel replaced by its own clone, so
the compiled kernels are untouched.  Division by zero raises here too, as in
the compiled kernel.

Work of a size known beforehand, such as a chart, can be left to
``compile_for(seconds)``: interpreted when its estimated interpreted time is
at most ``INTERPRET_SECONDS`` (less than compiling its kernels would take from
an empty cache), compiled otherwise.  The choice depends on the sizes (and, for
a search, on what the process's earlier searches ran interpreted), never on
what a cache holds, so a command computes the same way on every machine;
interpreted and compiled results agree to rounding (counts exactly).
``HALFCAR_KERNELS=compiled`` (or ``interpreted``) in the environment makes
every such choice one way: for someone who runs the same search many times
on one machine, compiled once is cheaper.
"""

from __future__ import annotations

import functools
import os
import types
from collections.abc import Callable
from typing import Any

import numpy as np
from numba.core.registry import CPUDispatcher

from halfcar_sym.core.errors import InputError


def is_kernel(obj: Any) -> bool:
    """Whether ``obj`` is a numba-compiled function (``@njit``)."""
    return isinstance(obj, CPUDispatcher)


#: Estimated interpreted seconds up to which ``compile_for`` interprets: compiling the kernels of a
#: chart or a count takes 3-15 s on 2 cores from an empty cache.
INTERPRET_SECONDS = 2.0

#: The environment variable that overrides the choice by size, and its values.
KERNELS_VARIABLE = "HALFCAR_KERNELS"
KERNELS_SETTINGS = ("auto", "compiled", "interpreted")

_CLONES: dict[int, types.FunctionType] = {}


def _clone(kernel: CPUDispatcher) -> types.FunctionType:
    """The kernel's Python function with its own globals, every kernel among them cloned (once each)."""
    key = id(kernel.py_func)
    if key in _CLONES:
        return _CLONES[key]
    f = kernel.py_func
    names = dict(f.__globals__)
    clone = types.FunctionType(f.__code__, names, f.__name__, f.__defaults__, f.__closure__)
    clone.__doc__, clone.__qualname__, clone.__module__ = f.__doc__, f.__qualname__, f.__module__
    _CLONES[key] = clone  # before the callees, so a kernel reached twice is cloned once
    for name in f.__code__.co_names:
        value = names.get(name)
        if is_kernel(value):
            names[name] = _clone(value)
    return clone


def interpreted(fn: Callable) -> Callable:
    """``fn`` run by the interpreter on its own source (callees included); a plain function is returned as is."""
    if not is_kernel(fn):
        return fn
    body = _clone(fn)

    @functools.wraps(body)
    def run(*args: Any) -> Any:
        with np.errstate(divide="raise", over="ignore", invalid="ignore", under="ignore"):
            return body(*args)

    return run


class InterpretedKernels:
    """A generated model module seen through ``interpreted``: every kernel attribute runs interpreted."""

    def __init__(self, module: types.ModuleType) -> None:
        self._module = module

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._module, name)
        return interpreted(value) if is_kernel(value) else value


def _as_compiled(kernel: Callable) -> Callable:
    return kernel


def runner(compiled: bool) -> Callable[[Callable], Callable]:
    """How kernels run: as compiled, or ``interpreted`` (nothing to compile)."""
    return _as_compiled if compiled else interpreted


def kernels_setting() -> str:
    """``HALFCAR_KERNELS`` (``auto`` when unset): ``compiled`` or ``interpreted`` overrides every choice by size."""
    value = os.environ.get(KERNELS_VARIABLE, "auto").strip().lower() or "auto"
    if value not in KERNELS_SETTINGS:
        raise InputError(f"{KERNELS_VARIABLE}={value!r}: expected one of {', '.join(KERNELS_SETTINGS)}")
    return value


def compile_for(seconds: float, compiled: bool | None = None) -> bool:
    """Whether work estimated to take ``seconds`` (s) interpreted runs compiled: ``compiled`` if the caller chose,
    else as ``HALFCAR_KERNELS`` says, else (``auto``) when the estimate is above ``INTERPRET_SECONDS``."""
    if compiled is not None:
        return bool(compiled)
    setting = kernels_setting()
    if setting != "auto":
        return setting == "compiled"
    return not seconds <= INTERPRET_SECONDS
