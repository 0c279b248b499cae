"""Cold-start compile cost (issue 15): what a command compiles, checked on an empty numba cache.

The slow test runs the analyses behind ``scan``, ``routh``, ``roots``, ``frf``
and ``simulate`` in a fresh interpreter with an empty ``NUMBA_CACHE_DIR`` and
records every function numba compiles (numba's ``numba:compile`` event).
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest
import sympy as sp
from numba.core.registry import CPUDispatcher

from halfcar_sym import load_model, model_names
from halfcar_sym.codegen.module import _parameter_names
from tests.compile_probe import compiled_by

PROBE = r"""
import numpy as np
from halfcar_sym import load_model
from halfcar_sym.stability.chart import chart
from halfcar_sym.stability.feasibility import feasibility
from halfcar_sym.response.frf import transfer_on_axis
from halfcar_sym.stability.routh import routh_analysis
from halfcar_sym.timedomain.simulate import simulate

m = load_model("halfcar")
p = m.parameters()
chart(m, p, np.linspace(-2e5, 2e5, 5), np.linspace(0.0, 0.1, 5), compiled=True)
routh_analysis(m, p)
feasibility(m, p, -1e5, 0.02)
transfer_on_axis(m, p, -1e5, 0.02, np.linspace(1.0, 100.0, 5))
simulate(m, p, -1e5, 0.02, t_end=0.1, force=300.0, omega=50.0)
result = None
"""


@pytest.mark.slow
def test_cold_commands_compile_no_string_formatting_sorting_or_margin_kernels(tmp_path) -> None:
    """Slice assignment (numba's shape-error message), np.sort/np.argsort, LAPACK's eigenvalues (``routh_count``
    needs none) and an unused margin branch each cost seconds on a cold cache; none of them is compiled by the
    margin-0 analyses."""
    compiled, _ = compiled_by(PROBE, tmp_path)
    assert "halfcar_sym.stability.chart._axis_block" in compiled  # the probe did compile, from empty
    unwanted = [name for name in compiled if name.startswith(("numba.cpython.unicode", "numba.misc.quicksort",
                                                              "numba.misc.mergesort", "numba.np.linalg",
                                                              "halfcar_sym.stability.margin"))]
    assert unwanted == []


@pytest.mark.parametrize("name", model_names())
def test_run_once_kernels_are_plain_python(name: str) -> None:
    """Coefficients and matrices, computed once per analysis from Python, are not numba dispatchers."""
    k = load_model(name).kernels
    for fn in (k.char_coeffs, k.transfer_coeffs, k.first_order, k.output_matrix, k.matrices, k.frf, k.transfer):
        assert not isinstance(fn, CPUDispatcher), fn.__name__
    for fn in (k.char_det, k.char_det_ds, k.frf_from_coeffs, k.transfer_from_coeffs):
        assert isinstance(fn, CPUDispatcher), fn.__name__


def test_parameter_names_fall_back_to_array_reads_on_a_clash() -> None:
    """A parameter named like a kernel's own local (``s``, ``x3``, ``P0``) or a name it calls stays ``p[i]``."""
    names = ["Lf", "s", "x3", "P0", "lambda_", "Kd", "float"]
    model = SimpleNamespace(parameters=[SimpleNamespace(symbol=sp.Symbol(n)) for n in names])
    got = list(_parameter_names(model).values())
    assert got == ["Lf", "p[1]", "p[2]", "p[3]", "lambda_", "p[5]", "p[6]"]
