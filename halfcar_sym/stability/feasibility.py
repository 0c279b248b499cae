"""Is ``(g, tau)`` stable with a margin?  Two independent verdicts, reconciled.

Feasible means every characteristic root has ``Re s <= -margin`` (1/s).  The
verdict needs both: no root counted in ``Re s >= -margin`` by the crossing
analysis (``chart.unstable_count``), and a spectral abscissa ``<= -margin``
from the rightmost roots (``roots.rightmost_roots``, which checks the number
of roots it finds right of ``-margin`` against that count and raises the
collocation size until they agree).  If they cannot be reconciled the
roots raise a ``ComputationError``: with ``strict`` it propagates (a command
refuses, exit 3); otherwise the abscissa is ``nan`` and the point is not
feasible (an optimiser moves on).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from halfcar_sym.core.errors import ComputationError
from halfcar_sym.core.loader import Model
from halfcar_sym.stability import chart, roots


@dataclass(frozen=True)
class Feasibility:
    """The two verdicts on one ``(g, tau)`` and whether they agree."""

    gain: float  # N/m
    delay: float  # s
    margin: float  # 1/s
    unstable_count: int  # roots with Re s >= -margin, by the crossing analysis (a root on the line counts)
    spectral_abscissa: float  # 1/s, max Re s of the rightmost roots (nan: not reconciled with the count)
    feasible: bool  # both verdicts say Re s <= -margin for every root
    agree: bool  # the roots found right of -margin are as many as the count says


def feasibility(
    model: Model, p: np.ndarray, g: float, tau: float, margin: float = 0.0, *, strict: bool = False,
    compiled: bool = True,
) -> Feasibility:
    """Both verdicts on ``(g, tau)`` with stability margin ``margin`` (1/s); ``strict``: raise if irreconcilable.

    ``compiled=False``: the kernels run interpreted (one verdict, nothing to compile; ``core.interpret``).
    """
    try:
        res = roots.rightmost_roots(model, p, g, tau, count=2, margin=margin, compiled=compiled)
    except ComputationError:
        if strict:
            raise
        count = int(chart.unstable_count(model, p, g, tau, margin=margin, compiled=compiled))
        abscissa, agree = math.nan, False
    else:
        count, abscissa, agree = res.counted, res.spectral_abscissa, True
    return Feasibility(
        gain=float(g),
        delay=float(tau),
        margin=float(margin),
        unstable_count=count,
        spectral_abscissa=abscissa,
        feasible=agree and count == 0 and abscissa <= -margin,
        agree=agree,
    )
