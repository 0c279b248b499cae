"""Is ``(g, tau)`` stable with a margin?  Two independent verdicts, both required.

Feasible means every characteristic root has ``Re s <= -margin`` (1/s).  The
verdict needs both: no root counted in ``Re s >= -margin`` by the crossing
analysis (``chart.unstable_count``), and a spectral abscissa
``<= -margin`` from the rightmost roots (``roots.rightmost_roots``).  If the
roots do not converge the abscissa is ``nan`` and the point is not feasible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from halfcar_sym.analysis import chart, roots
from halfcar_sym.kernels import Model


@dataclass(frozen=True)
class Feasibility:
    """The two verdicts on one ``(g, tau)`` and whether they agree."""

    gain: float  # N/m
    delay: float  # s
    margin: float  # 1/s
    unstable_count: int  # roots with Re s >= -margin, by the crossing analysis (a root on the line counts)
    spectral_abscissa: float  # 1/s, max Re s of the rightmost roots
    feasible: bool  # both verdicts say Re s <= -margin for every root
    agree: bool  # the two verdicts agree


def feasibility(model: Model, p: np.ndarray, g: float, tau: float, margin: float = 0.0) -> Feasibility:
    """Both verdicts on ``(g, tau)`` with stability margin ``margin`` (1/s)."""
    count = int(chart.unstable_count(model, p, g, tau, margin=margin))
    try:
        abscissa = float(roots.rightmost_roots(model, p, g, tau).spectral_abscissa)
    except RuntimeError:  # the collocation did not converge: no verdict, so not verified
        abscissa = math.nan
    by_roots = abscissa <= -margin
    return Feasibility(
        gain=float(g),
        delay=float(tau),
        margin=float(margin),
        unstable_count=count,
        spectral_abscissa=abscissa,
        feasible=count == 0 and by_roots,
        agree=(count == 0) == by_roots,
    )
