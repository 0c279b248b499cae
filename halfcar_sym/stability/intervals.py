"""Interval bookkeeping shared by the chart kernels and the margin kernels (numba, arrays only).

In a module of its own so that a chart at margin 0 compiles nothing of ``margin``.
"""

from __future__ import annotations

from halfcar_sym.core import jit


@jit.kernel
def keep_interval(out, n_out, start, end, lo, hi):
    """Write ``[start, end]`` clipped to the window ``[lo, hi]`` as row ``n_out`` of ``out`` if anything of it is
    left (a point only for a one-point window); returns the rows used."""
    a, b = max(start, lo), min(end, hi)
    if a < b or (a == b and lo == hi):
        out[n_out, 0] = a
        out[n_out, 1] = b
        n_out += 1
    return n_out
