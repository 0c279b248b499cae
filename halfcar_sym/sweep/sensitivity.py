"""Which uncertain parameter matters most: Spearman rank correlations.

The sensitivity of an output ``y`` (e.g. the spectral abscissa, 1/s) to an
input ``x_k`` is Spearman's rank correlation ``rho_k``: the Pearson correlation
of their ranks (ties get their average rank).  It lies in ``[-1, 1]``, measures
any monotone dependence whatever its shape and units, and needs no special
sampling design, so it works on the Sobol or Latin hypercube samples of a
sweep as they are.  A positive ``rho`` means a larger parameter value goes
with a larger output (for the spectral abscissa: less stable).  The ranking
orders parameters by ``|rho|``.  A parameter that does not vary (zero-width
range) or a constant output has no correlation: ``nan``.  Rows where ``y`` is
not finite are left out.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.stats import rankdata

METHOD = "spearman rank correlation"


def spearman(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Spearman's rho of each column of ``x`` (n x d) with ``y`` (n); ``nan`` where undefined."""
    x = np.atleast_2d(np.asarray(x, dtype=np.float64).T).T
    y = np.asarray(y, dtype=np.float64)
    if x.shape[0] != y.shape[0]:
        raise ValueError(f"x has {x.shape[0]} rows but y has {y.shape[0]}")
    keep = np.isfinite(y) & np.all(np.isfinite(x), axis=1)
    x, y = x[keep], y[keep]
    out = np.full(x.shape[1], np.nan)
    if y.size < 3:
        return out
    ry = rankdata(y)
    ry -= ry.mean()
    sy = np.sqrt(ry @ ry)
    for k in range(x.shape[1]):
        rx = rankdata(x[:, k])
        rx -= rx.mean()
        sx = np.sqrt(rx @ rx)
        if sx > 0 and sy > 0:
            out[k] = float(np.clip((rx @ ry) / (sx * sy), -1.0, 1.0))
    return out


def ranking(names: Sequence[str], values: np.ndarray) -> list[tuple[str, float]]:
    """``(name, rho)`` ordered by ``|rho|``, largest first (``nan`` last; ties keep the given order)."""
    pairs = list(zip(names, (float(v) for v in values)))
    return sorted(pairs, key=lambda nv: -abs(nv[1]) if np.isfinite(nv[1]) else np.inf)


__all__ = ["METHOD", "ranking", "spearman"]
