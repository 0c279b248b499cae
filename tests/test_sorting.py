"""The insertion sorts of the chart kernels give numpy's results (stable order, equal keys included)."""

from __future__ import annotations

import numpy as np
import pytest

from halfcar_sym.stability.sorting import sort_in_place, stable_order


@pytest.mark.parametrize("n", [0, 1, 2, 7, 40, 300])
def test_stable_order_is_numpy_mergesort(n: int) -> None:
    rng = np.random.default_rng(n)
    keys = rng.integers(0, max(n // 3, 1), size=n).astype(np.float64)  # many ties
    keys[: n // 4] = np.sort(rng.uniform(0, 10, n // 4))  # a sorted run as the event lists have
    np.testing.assert_array_equal(stable_order(keys), np.argsort(keys, kind="mergesort"))


@pytest.mark.parametrize("n", [0, 1, 5, 64])
def test_sort_in_place_is_numpy_sort(n: int) -> None:
    x = np.random.default_rng(10 + n).normal(size=n)
    x[::3] = 0.0
    expected = np.sort(x)
    got = sort_in_place(x)
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(x, expected)
