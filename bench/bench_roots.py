"""Rightmost characteristic roots: ``rightmost_roots`` side by side with tdcpy (TDS-CONTROL's Python port) and qpmr.

The same (g, tau) points for all three: 40 random points of the chart's range
(delay > 0) and the paper's optimum.  Each baseline is asked in its own terms
for a region holding our 8 rightmost roots (taken from our answer, which
spares it the search for the region; its own default is timed separately):

- tdcpy: ``roots(RDDE([A0, A1], [0, tau]), r)`` with ``r`` 1/s left of our 8th root;
- qpmr: ``qpmr(coefs, delays, region)`` on ``P(s) + g Q(s) e^{-s tau}``, the rectangle
  1/s beyond our roots in real part, 0 to 10/s above the highest in imaginary part.

Accuracy: each of our roots is matched to the nearest baseline root (relative
to ``max(1, |s|)``); a root with no baseline root within ``MISSING`` counts as
missed.  Our own roots are checked by the residual of one Newton step on the
generated determinant.  A baseline that raises is counted, with its message.
"""

from __future__ import annotations

import logging
import statistics
import time
import warnings

import numpy as np

from halfcar_sym import load_model
from halfcar_sym.stability.roots import newton, rightmost_roots, spectral_abscissa

MODEL = load_model("halfcar")
P = MODEL.parameters()
COUNT = 8
MISSING = 1e-6
PAPER = (-155000.0, 0.02)


def _points(n: int = 40) -> list[tuple[float, float]]:
    rng = np.random.default_rng(3)
    pts = list(zip(rng.uniform(-2.5e5, 2.5e5, n), rng.uniform(0.005, 0.12, n)))
    return [(float(g), float(t)) for g, t in pts] + [PAPER]


def _median_time(fn, repeat: int = 3) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _tdcpy_roots(g: float, tau: float, r: float) -> np.ndarray:
    import tdcpy

    a0, a1, _ = MODEL.kernels.first_order(g, P)
    tds = tdcpy.RDDE(A=np.stack([a0, a1], axis=2), hA=np.array([0.0, tau]))
    return np.asarray(tdcpy.roots(tds, r=r)[0])


def _tdcpy_abscissa(g: float, tau: float) -> float:
    import tdcpy

    a0, a1, _ = MODEL.kernels.first_order(g, P)
    return float(tdcpy.spectral_abscissa(tdcpy.RDDE(A=np.stack([a0, a1], axis=2), hA=np.array([0.0, tau]))))


def _quasi_polynomial(g: float) -> np.ndarray:
    """qpmr's coefficient matrix (rows: delay 0, delay tau; lowest power first) of det A(s)."""
    p_c, q_c = MODEL.kernels.char_coeffs(P)
    coefs = np.zeros((2, p_c.size))
    coefs[0] = p_c[::-1]
    coefs[1, : q_c.size] = g * q_c[::-1]
    return coefs


def _qpmr_roots(g: float, tau: float, region: tuple[float, float, float, float] | None) -> np.ndarray:
    import qpmr

    kwargs = {} if region is None else {"region": region}
    return np.asarray(qpmr.qpmr(_quasi_polynomial(g), np.array([0.0, tau]), **kwargs)[0])


def _match(ours: np.ndarray, theirs: np.ndarray) -> tuple[float, list[complex]]:
    """Largest relative distance of a matched root, and our roots with no baseline root within MISSING."""
    if theirs.size == 0:
        return float("nan"), list(ours)
    worst, missed = 0.0, []
    for z in ours:
        d = float(np.min(np.abs(theirs - z))) / max(1.0, abs(z))
        if d > MISSING:
            missed.append(complex(z))
        else:
            worst = max(worst, d)
    return worst, missed


class Tally:
    """Times, accuracy and failures of one method over the points."""

    def __init__(self, name: str) -> None:
        self.name, self.times, self.worst, self.failures = name, [], 0.0, {}
        self.missed: list[str] = []

    def run(self, fn, ours: np.ndarray | None, where: str = "") -> None:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                t, got = _median_time(fn)
        except Exception as exc:  # a baseline's failure is a result to report
            key = f"{type(exc).__name__}: {str(exc).splitlines()[0][:90]}"
            self.failures[key] = self.failures.get(key, 0) + 1
            return
        self.times.append(t)
        if ours is not None:
            worst, missed = _match(ours, got)
            self.missed += [f"{z:.6g} at {where}" for z in missed]
            self.worst = max(self.worst, worst) if np.isfinite(worst) else self.worst

    def line(self, n_points: int, ours_median: float | None) -> str:
        failed = sum(self.failures.values())
        if not self.times:
            return f"  {self.name}: failed at all {n_points} points"
        med = statistics.median(self.times)
        ratio = f", {med / ours_median:.0f}x our time" if ours_median else ""
        return (f"  {self.name}: median {med * 1e3:.2f} ms{ratio}; roots missed {len(self.missed)}, "
                f"matched roots within {self.worst:.1e}; failed at {failed} of {n_points} points")

    def failure_lines(self) -> list[str]:
        lines = [f"    {self.name} failure x{k}: {msg}" for msg, k in self.failures.items()]
        return lines + [f"    {self.name} missed root {m}" for m in self.missed]


def _newton_residual(roots: np.ndarray, g: float, tau: float) -> float:
    """Largest relative change of one more Newton step from our roots (0 if they are roots to rounding)."""
    worst = 0.0
    for z in roots:
        z1, _ = newton(MODEL.kernels, complex(z), g, tau, P)
        worst = max(worst, abs(z1 - z) / max(1.0, abs(z)))
    return worst


def main() -> None:
    """Print times, ratios, accuracy and failures of the three methods on the same points."""
    logging.getLogger("qpmr").setLevel(logging.ERROR)
    pts = _points()
    rightmost_roots(MODEL, P, *PAPER, count=COUNT)  # compile / load the caches
    ours, td, qp = Tally("ours"), Tally("tdcpy roots"), Tally("qpmr")
    residual = 0.0
    for g, tau in pts:
        t, res = _median_time(lambda g=g, tau=tau: rightmost_roots(MODEL, P, g, tau, count=COUNT))
        ours.times.append(t)
        roots = res.roots
        residual = max(residual, _newton_residual(roots, g, tau))
        r = float(roots[-1].real) - 1.0
        upper = roots[roots.imag >= 0]
        region = (r, float(roots[0].real) + 1.0, 0.0, float(upper.imag.max()) + 10.0)
        where = f"g = {g:.6g}, tau = {tau:.4g}"
        td.run(lambda g=g, tau=tau, r=r: _tdcpy_roots(g, tau, r), roots, where)
        qp.run(lambda g=g, tau=tau, region=region: _qpmr_roots(g, tau, region), upper, where)
    med = statistics.median(ours.times)
    print(f"halfcar, {COUNT} rightmost roots at {len(pts)} points (random g in +-2.5e5 N/m, tau in 0.005-0.12 s, "
          f"and the paper optimum); baselines get a region holding our roots")
    print(f"  ours rightmost_roots(count={COUNT}): median {med * 1e3:.2f} ms, max {max(ours.times) * 1e3:.2f} ms; "
          f"largest Newton correction of our roots {residual:.1e}")
    for tally in (td, qp):
        print(tally.line(len(pts), med))
        for line in tally.failure_lines():
            print(line)
    # The spectral abscissa (the stability verdict), each with its own defaults: no region given.
    ours_sa, td_sa, qp_sa = Tally("ours spectral_abscissa"), Tally("tdcpy spectral_abscissa"), Tally("qpmr default")
    diffs, verdicts = [], 0
    for g, tau in pts:
        t, a = _median_time(lambda g=g, tau=tau: spectral_abscissa(MODEL, P, g, tau))
        ours_sa.times.append(t)
        before = len(td_sa.times)
        td_sa.run(lambda g=g, tau=tau: _tdcpy_abscissa(g, tau), None)
        if len(td_sa.times) > before:
            b = _tdcpy_abscissa(g, tau)
            diffs.append(abs(b - a) / max(1.0, abs(a)))
            verdicts += (b < 0) != (a < 0)
        qp_sa.run(lambda g=g, tau=tau: _qpmr_roots(g, tau, None), None)
    med_sa = statistics.median(ours_sa.times)
    print(f"spectral abscissa, each method's defaults, same {len(pts)} points:")
    print(f"  ours spectral_abscissa: median {med_sa * 1e3:.2f} ms")
    if td_sa.times:
        print(f"  tdcpy spectral_abscissa: median {statistics.median(td_sa.times) * 1e3:.2f} ms, "
              f"{statistics.median(td_sa.times) / med_sa:.0f}x our time; differs from ours by at most "
              f"{max(diffs):.1e} (relative); stability verdicts that differ: {verdicts}; "
              f"failed at {sum(td_sa.failures.values())} points")
    for line in td_sa.failure_lines():
        print(line)
    if qp_sa.times:
        print(f"  qpmr with its region heuristic: median {statistics.median(qp_sa.times) * 1e3:.2f} ms, "
              f"failed at {sum(qp_sa.failures.values())} points")
    else:
        print(f"  qpmr with its region heuristic: failed at all {len(pts)} points")
    for line in qp_sa.failure_lines():
        print(line)


if __name__ == "__main__":
    main()
