"""Sorting of the short event lists inside the chart kernels (numba, arrays only).

numba's own ``np.sort``/``np.argsort`` bring a quicksort and a mergesort that
take seconds to compile on a cold cache; the lists sorted here hold a few
to a few hundred finite values, for which an insertion sort is as fast.
"""

from __future__ import annotations

import numpy as np

from halfcar_sym.core import jit


@jit.kernel
def stable_order(keys):
    """Indices that sort finite ``keys`` ascending, equal keys in their original order.

    The same permutation as ``np.argsort(keys, kind="mergesort")``.
    """
    n = keys.shape[0]
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        j = i
        while j > 0 and keys[order[j - 1]] > keys[i]:
            order[j] = order[j - 1]
            j -= 1
        order[j] = i
    return order


@jit.kernel
def sort_in_place(x):
    """Sort finite values ``x`` ascending, in place; returns ``x`` (the values of ``np.sort(x)``)."""
    for i in range(1, x.shape[0]):
        v = x[i]
        j = i
        while j > 0 and x[j - 1] > v:
            x[j] = x[j - 1]
            j -= 1
        x[j] = v
    return x
