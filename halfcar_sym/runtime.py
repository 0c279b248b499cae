"""Helpers every generated kernel module imports: Horner evaluation and the transfer functions.

Model-independent, so they are written (and linted) once here instead of
being pasted into each ``generated/<model>.py``, and numba caches one
compilation for all models.  Imports numpy and numba only: the numeric
commands load it without SymPy.  ``VERSION`` goes into each generated
module's header (``RUNTIME_VERSION``); raise it when a change here must
regenerate the modules.
"""

from __future__ import annotations

import cmath

import numpy as np
from numba import njit

#: Version of these helpers; a generated module records the one it was generated against.
VERSION = 1


@njit(cache=True)
def horner(c, x):
    """``c(x) = sum c[k] x^(n-1-k)`` (coefficients highest first) at real or complex ``x``."""
    acc = 0.0 * x
    for k in range(c.shape[0]):
        acc = acc * x + c[k]
    return acc


@njit(cache=True)
def ratio(n, d):
    """``n / d`` for complex values; nan + nan i where ``d`` is exactly 0 (a pole), never an error."""
    if d == 0:
        return complex(np.nan, np.nan)
    return n / d


@njit(cache=True)
def transfer_from_coeffs(s, g, tau, P, Q, NP, NQ, out):
    """Write (NP[k](s) + E NQ[k](s)) / (P(s) + E Q(s)), E = g e^{-s tau}, into ``out[k]`` (complex s in 1/s)."""
    E = g * cmath.exp(-s * tau)
    D = horner(P, s) + E * horner(Q, s)
    for k in range(NP.shape[0]):
        out[k] = ratio(horner(NP[k], s) + E * horner(NQ[k], s), D)
    return out


@njit(cache=True)
def frf_from_coeffs(w, g, tau, P, Q, NP, NQ):
    """H[k, j] = transfer of output k at s = i w[j] (w in rad/s), complex128 (outputs, len(w)); nan at a pole."""
    H = np.empty((NP.shape[0], w.shape[0]), dtype=np.complex128)
    for j in range(w.shape[0]):
        s = 1j * w[j]
        E = g * cmath.exp(-s * tau)
        D = horner(P, s) + E * horner(Q, s)
        for k in range(NP.shape[0]):
            H[k, j] = ratio(horner(NP[k], s) + E * horner(NQ[k], s), D)
    return H
