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

METHOD = "spearman rank correlation"


def ranks(v: np.ndarray) -> np.ndarray:
    """Ranks ``1 .. n`` of ``v``, ties getting their average rank (``scipy.stats.rankdata``'s default, exactly).

    One unstable ``argsort`` (ties share a rank, so their order does not matter):
    about half the time of ``rankdata``'s stable sort on a million values.
    """
    v = np.asarray(v, dtype=np.float64)
    order = np.argsort(v)
    sorted_v = v[order]
    first = np.ones(v.size, dtype=bool)
    np.not_equal(sorted_v[1:], sorted_v[:-1], out=first[1:])
    starts = np.flatnonzero(first)
    counts = np.diff(np.append(starts, v.size))
    out = np.empty(v.size)
    out[order] = np.repeat(starts + (counts + 1) / 2.0, counts)
    return out


def spearman(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Spearman's rho of each column of ``x`` (n x d) with ``y`` (n); ``nan`` where undefined."""
    x = np.atleast_2d(np.asarray(x, dtype=np.float64).T).T
    y = np.asarray(y, dtype=np.float64)
    if x.shape[0] != y.shape[0]:
        raise ValueError(f"x has {x.shape[0]} rows but y has {y.shape[0]}")
    keep = np.isfinite(y) & np.all(np.isfinite(x), axis=1)
    if not keep.all():  # (no copy of a million rows when every value is finite)
        x, y = x[keep], y[keep]
    out = np.full(x.shape[1], np.nan)
    if y.size < 3:
        return out
    ry = ranks(y)
    ry -= ry.mean()
    sy = np.sqrt(_dot(ry, ry))
    for k in range(x.shape[1]):
        rx = ranks(x[:, k])
        rx -= rx.mean()
        sx = np.sqrt(_dot(rx, rx))
        if sx > 0 and sy > 0:
            out[k] = float(np.clip(_dot(rx, ry) / (sx * sy), -1.0, 1.0))
    return out


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    # numpy's pairwise sum, not BLAS: OpenBLAS threads spin after each call, tripling the CPU time here.
    return float(np.sum(a * b))


def ranking(names: Sequence[str], values: np.ndarray) -> list[tuple[str, float]]:
    """``(name, rho)`` ordered by ``|rho|``, largest first (``nan`` last; ties keep the given order)."""
    pairs = list(zip(names, (float(v) for v in values)))
    return sorted(pairs, key=lambda nv: -abs(nv[1]) if np.isfinite(nv[1]) else np.inf)


__all__ = ["METHOD", "ranking", "ranks", "spearman"]
