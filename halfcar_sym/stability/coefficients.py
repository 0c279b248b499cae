"""The characteristic polynomial's coefficients: ``det A(s) = P(s) + g e^{-s tau} Q(s)``, highest degree first.

Numeric values come from the generated kernel ``char_coeffs``; the symbolic
forms stored by the generator stay in the model's module (``P_SYMBOLIC``...).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from halfcar_sym.core.loader import Model


@dataclass(frozen=True)
class Coefficients:
    """``P`` and ``Q`` of one model at one parameter array, and their degrees."""

    model: str
    params: dict[str, float]
    P: np.ndarray  # highest degree first
    Q: np.ndarray  # highest degree first
    degree_p: int
    degree_q: int

    def as_json(self) -> dict:
        """``{"model", "params", "P", "Q", "degree": {"P", "Q"}}``."""
        return {
            "model": self.model,
            "params": dict(self.params),
            "P": self.P.tolist(),
            "Q": self.Q.tolist(),
            "degree": {"P": self.degree_p, "Q": self.degree_q},
        }


def coefficients(model: Model, p: np.ndarray) -> Coefficients:
    """The coefficients of ``P`` and ``Q`` at the parameters ``p``."""
    k = model.kernels
    P, Q = k.char_coeffs(p)
    return Coefficients(model.name, model.as_dict(p), np.asarray(P), np.asarray(Q), k.DEGREE_P, k.DEGREE_Q)
