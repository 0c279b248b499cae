"""How the hand-written kernels are compiled: ``@jit.kernel``, ``@jit.inner`` and ``@jit.inlined``.

numba builds two wrappers around each function it compiles, beside the function itself:
one that Python calls (it unboxes the arguments and boxes the result) and one with a C
signature (for ``cfunc`` and first-class function values).  No kernel here is used as
a C callback, so none is given the second.  A function that only other kernels call
needs neither.  For a small kernel the two make about half of what numba generates,
and a cold start compiles some ninety kernels (``docs/performance.md``).

- ``kernel``: called from Python (a driver, a test, ``core.interpret.runner``) and from kernels.
- ``inner``: a private kernel (``_name``) that only other kernels call.  It has no Python
  wrapper.  numba would call the missing wrapper and crash the interpreter, so no Python
  code may call one.  ``tests/test_jit.py`` checks that no Python code outside a kernel
  refers to one.  Interpreted runs (``core.interpret``) call its Python source instead.
- ``inlined``: numba copies it into each kernel that calls it (``inline="always"``).  Used for
  a few lines on a hot path with one caller, and for the middle of a deep kernel tree: numba
  links every callee into its caller and optimises and emits the callee's whole subtree again
  in each library up the tree, so a middle kernel inlined into its one or two callers removes
  a level (the verified abscissa's and the margin's trees, ``docs/performance.md``).  Not for
  leaves with many callers: each call site types the copy again.

All are cached on disk (``cache=True``).  Generated model modules keep plain
``@njit(cache=True)`` (``halfcar_sym.codegen``).
"""

from __future__ import annotations

from numba import njit

kernel = njit(cache=True, no_cfunc_wrapper=True)
inner = njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True)
inlined = njit(cache=True, no_cfunc_wrapper=True, inline="always")
