"""Minimise the objective ``J(g, tau)`` subject to stability with a margin, exactly.

Feasible: every characteristic root has ``Re s <= -margin`` (1/s).  The
constraint is never a penalty:

1. Global search: ``scipy.optimize.differential_evolution`` (seeded) with the
   constraint ``unstable_count(g, tau, margin) <= 0`` from the crossing
   analysis.  SciPy's rule for constraints is feasibility first: a feasible
   point always beats an infeasible one, and the objective of an infeasible
   point is never evaluated, so no value of ``J`` can buy back instability.
   The first population: the passive point ``(0, delay_lo)`` when ``0`` lies
   in the gain bounds (so the answer is never worse than passive), the best
   points of an exact-interval scan (``scan_delays`` delays inside each stable
   delay interval of ``scan_gains`` gains, so every basin the scan sees is
   represented), and scrambled Sobol points for the rest.
2. Local polish on the exact feasible set: around the global answer's gain,
   a golden-section search over ``g`` of the profile
   ``min over tau in the stable delay intervals of J(g, tau)``; the intervals
   come from ``stable_delay_intervals(g, delay_hi, margin)``, whose ends are
   the exact delays where a root crosses ``Re s = -margin``.  Ends inside the
   delay bounds are moved inward by ``inward`` seconds, so an optimum on the
   stability boundary is returned just inside it.
3. Verification: the returned point must pass both verdicts of
   ``halfcar_sym.stability.feasibility`` (crossing count zero, and spectral
   abscissa ``<= -margin`` from ``rightmost_roots``).  The best verified
   candidate is returned; if none passes, ``NoFeasiblePoint``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from halfcar_sym import paper
from halfcar_sym.core import limits
from halfcar_sym.core.errors import InfeasibleError
from halfcar_sym.core.loader import Model
from halfcar_sym.core.params import ParameterError
from halfcar_sym.response.objective import Objective, ObjectiveSpec
from halfcar_sym.stability import chart
from halfcar_sym.stability.feasibility import Feasibility, feasibility

DEFAULT_GAIN_BOUNDS = (-300000.0, 300000.0)  # N/m
DEFAULT_DELAY_BOUNDS = (0.0, 0.2)  # s
DEFAULT_MARGIN = 0.5  # 1/s
DEFAULT_SEED = 0
PAPER_POINT = (paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY)
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
#: Objective evaluations of the polish, about (golden-section steps times a bounded minimisation each).
POLISH_EVALUATIONS = 1000


class NoFeasiblePoint(InfeasibleError):
    """No point in the bounds was found (and verified) stable with the margin."""


@dataclass(frozen=True)
class SearchSettings:
    """Bounds, margin and the knobs of the search."""

    gain_bounds: tuple[float, float] = DEFAULT_GAIN_BOUNDS  # N/m
    delay_bounds: tuple[float, float] = DEFAULT_DELAY_BOUNDS  # s
    margin: float = DEFAULT_MARGIN  # 1/s
    seed: int = DEFAULT_SEED
    population: int = 32  # members of the differential evolution
    scan_gains: int = 48  # gains of the exact-interval scan that seeds the population
    scan_delays: int = 5  # delays sampled in each stable interval of a scanned gain
    seeds_from_scan: int = 8  # best scan points put in the first population
    maxiter: int = 40  # generations
    tol: float = 1e-3  # DE's relative spread of the population's objective values
    polish: bool = True
    polish_window: float = 0.02  # half-width of the polish's gain window, fraction of the gain range
    polish_xtol: float = 1e-9  # golden-section tolerance, fraction of the gain range
    inward: float = 1e-9  # s, stable-interval ends moved inward by this

    def __post_init__(self) -> None:
        glo, ghi = _bounds(self.gain_bounds, "gain bounds", "N/m")
        tlo, thi = _bounds(self.delay_bounds, "delay bounds", "s")
        if tlo < 0:
            raise ParameterError(f"delay bounds {tlo:g} {thi:g} s: the delay must be >= 0")
        if not math.isfinite(self.margin) or self.margin < 0:
            raise ParameterError(f"margin {self.margin:g} 1/s: need a finite value >= 0")
        if int(self.seed) < 0:
            raise ParameterError(f"seed {self.seed}: need an integer >= 0")
        if self.population < 5 or self.seeds_from_scan + 1 > self.population:
            raise ParameterError(f"population {self.population}: need >= 5 and more than the scan's seeds")
        object.__setattr__(self, "gain_bounds", (glo, ghi))
        object.__setattr__(self, "delay_bounds", (tlo, thi))

    @property
    def evaluations(self) -> int:
        """Objective evaluations a search takes at most, about (population, interval scan, polish)."""
        return self.population * (self.maxiter + 1) + 2 * self.scan_gains * self.scan_delays + POLISH_EVALUATIONS


def _bounds(pair: tuple[float, float], what: str, unit: str) -> tuple[float, float]:
    lo, hi = (float(v) for v in pair)
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        raise ParameterError(f"{what} {lo:g} {hi:g} {unit}: need finite LO < HI")
    return lo, hi


@dataclass(frozen=True)
class PointReport:
    """``J`` at one ``(g, tau)`` and its feasibility with the margin."""

    gain: float  # N/m
    delay: float  # s
    objective: float
    spectral_abscissa: float  # 1/s
    unstable_count: int  # roots with Re s >= -margin (crossing analysis)
    feasible: bool


@dataclass(frozen=True)
class OptimumResult:
    """The optimum, the passive reference and the paper's published point under the same norm."""

    gain: float  # N/m
    delay: float  # s
    objective: float
    passive_objective: float
    improvement_percent: float  # 100 (J_passive - J) / J_passive
    spectral_abscissa: float  # 1/s at the optimum (rightmost_roots)
    norm: str
    margin: float  # 1/s
    paper_point: PointReport
    spec: ObjectiveSpec
    settings: SearchSettings
    search: dict = field(default_factory=dict)  # evaluations, stability checks, stage results

    def as_json(self) -> dict:
        """The JSON object of ``halfcar optimise --json``."""
        pp = self.paper_point
        return {
            "gain": self.gain,
            "delay": self.delay,
            "objective": self.objective,
            "passive_objective": self.passive_objective,
            "improvement_percent": self.improvement_percent,
            "spectral_abscissa": self.spectral_abscissa,
            "norm": self.norm,
            "paper_point": {
                "gain": pp.gain,
                "delay": pp.delay,
                "objective": pp.objective,
                "spectral_abscissa": pp.spectral_abscissa,
                "feasible": pp.feasible,
            },
            "margin": self.margin,
            "band_hz": list(self.spec.band_hz),
            "omega0": self.spec.omega0,
            "weights": list(self.spec.weights),
            "gain_bounds": list(self.settings.gain_bounds),
            "delay_bounds": list(self.settings.delay_bounds),
            "seed": self.settings.seed,
            "search": self.search,
        }


def stable_pieces(
    model: Model, p: np.ndarray, g: float, delay_bounds: tuple[float, float], margin: float, inward: float
) -> list[tuple[float, float]]:
    """Delay intervals within ``delay_bounds`` where ``g`` is stable with ``margin``, ends moved inward."""
    tlo, thi = delay_bounds
    pieces = []
    for a, b in chart.stable_delay_intervals(model, p, g, thi, margin=margin):
        a, b = max(float(a), tlo), min(float(b), thi)
        if a > tlo:
            a += inward
        if b < thi:
            b -= inward
        if b >= a:
            pieces.append((a, b))
    return pieces


def interval_scan(
    model: Model, p: np.ndarray, J: Objective, settings: SearchSettings
) -> list[tuple[float, float, float]]:
    """``(J, g, tau)`` at ``scan_delays`` delays inside each exact stable interval of ``scan_gains`` gains, best first.

    Every point is feasible by the crossing analysis (interval ends moved inward).
    """
    out = []
    for g in np.linspace(*settings.gain_bounds, settings.scan_gains):
        for a, b in stable_pieces(model, p, float(g), settings.delay_bounds, settings.margin, settings.inward):
            for tau in np.linspace(a, b, settings.scan_delays if b > a else 1):
                out.append((J(float(g), float(tau)), float(g), float(tau)))
    out.sort()
    return out


def initial_population(
    settings: SearchSettings, first: list[tuple[float, float]], rng: np.random.Generator
) -> np.ndarray:
    """Scrambled Sobol points over the bounds, the first rows replaced by ``first`` (``(g, tau)`` pairs)."""
    from scipy.stats import qmc

    lo = np.array([settings.gain_bounds[0], settings.delay_bounds[0]])
    hi = np.array([settings.gain_bounds[1], settings.delay_bounds[1]])
    n = settings.population
    pts = qmc.Sobol(d=2, scramble=True, seed=rng).random_base2(max(1, math.ceil(math.log2(n))))[:n]
    pop = lo + pts * (hi - lo)
    for i, x in enumerate(first[: settings.population]):
        pop[i] = np.clip(x, lo, hi)
    return pop


def _golden_min(
    f: Callable[[float], float], lo: float, hi: float, xtol: float, start: float
) -> tuple[float, float]:
    """Golden-section minimum of ``f`` on ``[lo, hi]`` (``inf`` allowed); (x, f(x)), best of all points seen.

    ``start`` and both ends are evaluated too, so the answer is never worse than ``f(start)``.
    """
    best = (math.inf, lo)
    a, b = lo, hi
    c, d = b - GOLDEN * (b - a), a + GOLDEN * (b - a)
    fc, fd = f(c), f(d)
    for x, fx in ((c, fc), (d, fd), (lo, f(lo)), (hi, f(hi)), (start, f(start))):
        best = min(best, (fx, x))
    while b - a > xtol:
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - GOLDEN * (b - a)
            fc = f(c)
            best = min(best, (fc, c))
        else:
            a, c, fc = c, d, fd
            d = a + GOLDEN * (b - a)
            fd = f(d)
            best = min(best, (fd, d))
    return best[1], best[0]


class _Profile:
    """``h(g) = min over stable tau of J(g, tau)``, remembering the best ``tau`` for each ``g``."""

    def __init__(self, model: Model, p: np.ndarray, J: Objective, settings: SearchSettings, inward: float) -> None:
        self.model, self.p, self.J, self.settings, self.inward = model, p, J, settings, inward
        self.best_tau: dict[float, float] = {}
        self.interval_calls = 0

    def __call__(self, g: float) -> float:
        from scipy.optimize import minimize_scalar  # scipy.optimize is slow to import: only when searching

        self.interval_calls += 1
        s = self.settings
        pieces = stable_pieces(self.model, self.p, g, s.delay_bounds, s.margin, self.inward)
        best = (math.inf, math.nan)
        for a, b in pieces:
            best = min(best, (self.J(g, a), a), (self.J(g, b), b))
            if b - a > 1e-12:
                res = minimize_scalar(
                    lambda t, g=g: self.J(g, t), bounds=(a, b), method="bounded",
                    options={"xatol": 1e-9 * max(1.0, b - a)},
                )
                best = min(best, (float(res.fun), float(res.x)))
        self.best_tau[g] = best[1]
        return best[0]


def optimise(
    model: Model,
    p: np.ndarray,
    spec: ObjectiveSpec | None = None,
    settings: SearchSettings | None = None,
) -> OptimumResult:
    """The verified-feasible minimum of ``J`` over the bounds, with the passive and paper points beside it."""
    from scipy.optimize import NonlinearConstraint, differential_evolution  # slow to import: only when searching

    spec = spec or ObjectiveSpec()
    settings = settings or SearchSettings()
    limits.search_time(1 if spec.norm == "at" else spec.points, settings.evaluations)
    J = Objective(model, p, spec)
    A = settings.margin
    (glo, ghi), (tlo, thi) = settings.gain_bounds, settings.delay_bounds
    checks = {"unstable_count": 0, "verify": 0}
    fewest = [math.inf, math.nan, math.nan]  # the smallest count seen and where

    def count(x: np.ndarray) -> float:
        checks["unstable_count"] += 1
        n = float(chart.unstable_count(model, p, float(x[0]), float(x[1]), margin=A))
        if n < fewest[0]:
            fewest[:] = [n, float(x[0]), float(x[1])]
        return n

    x0 = (0.0, tlo) if glo <= 0.0 <= ghi else None
    scan = interval_scan(model, p, J, settings)
    first = ([x0] if x0 is not None else []) + [(g, t) for _, g, t in scan[: settings.seeds_from_scan]]
    rng = np.random.default_rng(int(settings.seed))
    de = differential_evolution(
        lambda x: J(float(x[0]), float(x[1])),
        bounds=[(glo, ghi), (tlo, thi)],
        constraints=NonlinearConstraint(count, -np.inf, 0.0),
        rng=rng,
        maxiter=settings.maxiter,
        tol=settings.tol,
        init=initial_population(settings, first, rng),
        polish=False,
    )
    de_evaluations = J.evaluations
    candidates: list[tuple[float, float, float, str]] = []  # (J, g, tau, stage)
    if math.isfinite(de.fun) and np.all(np.asarray(de.constr_violation) <= 0):
        candidates.append((float(de.fun), float(de.x[0]), float(de.x[1]), "global"))
    verified: Feasibility | None = None
    chosen: tuple[float, float, float, str] | None = None
    interval_calls = 0
    polish_objective = math.nan
    if settings.polish and candidates:
        g_de = candidates[0][1]
        half = settings.polish_window * (ghi - glo)
        for inward in (settings.inward, 100 * settings.inward, 1e4 * settings.inward):
            prof = _Profile(model, p, J, settings, inward)
            g_best, h_best = _golden_min(
                prof, max(glo, g_de - half), min(ghi, g_de + half), settings.polish_xtol * (ghi - glo), g_de
            )
            interval_calls += prof.interval_calls
            polish_objective = h_best
            if not math.isfinite(h_best):
                break
            checks["verify"] += 1
            v = feasibility(model, p, g_best, prof.best_tau[g_best], margin=A)
            if v.feasible:
                if h_best <= candidates[0][0]:
                    chosen, verified = (h_best, g_best, prof.best_tau[g_best], "polish"), v
                break
    if chosen is None:
        fallbacks = list(candidates)
        if x0 is not None:
            fallbacks.append((J(0.0, tlo), 0.0, tlo, "passive"))
        for cand in sorted(fallbacks):
            checks["verify"] += 1
            v = feasibility(model, p, cand[1], cand[2], margin=A)
            if v.feasible:
                chosen, verified = cand, v
                break
    if chosen is None or verified is None:
        seen = (
            f" (the fewest roots with Re s >= -{A:g} at a point tried: {fewest[0]:.0f}, "
            f"at g = {fewest[1]:.6g} N/m, tau = {fewest[2]:.6g} s)" if math.isfinite(fewest[0]) else ""
        )
        raise NoFeasiblePoint(
            f"no point with every root at Re s <= -{A:g} 1/s was found in g {glo:g}..{ghi:g} N/m, "
            f"tau {tlo:g}..{thi:g} s{seen}"
        )
    j_opt, g_opt, tau_opt, stage = chosen
    passive = J(0.0, 0.0)
    paper_pt = evaluate_point(model, p, J, *PAPER_POINT, margin=A)
    return OptimumResult(
        gain=g_opt,
        delay=tau_opt,
        objective=j_opt,
        passive_objective=passive,
        improvement_percent=100.0 * (passive - j_opt) / passive,
        spectral_abscissa=verified.spectral_abscissa,
        norm=spec.norm,
        margin=A,
        paper_point=paper_pt,
        spec=spec,
        settings=settings,
        search={
            "stage": stage,
            "global_objective": candidates[0][0] if candidates else None,
            "global_point": [candidates[0][1], candidates[0][2]] if candidates else None,
            "polish_objective": polish_objective,
            "generations": int(de.nit),
            "scan_points": len(scan),
            "scan_best": [scan[0][1], scan[0][2], scan[0][0]] if scan else None,
            "objective_evaluations": J.evaluations,
            "global_objective_evaluations": de_evaluations,
            "unstable_count_calls": checks["unstable_count"],
            "interval_calls": interval_calls,
            "verifications": checks["verify"],
        },
    )


def evaluate_point(model: Model, p: np.ndarray, J: Objective, g: float, tau: float, margin: float) -> PointReport:
    """``J`` and both feasibility verdicts at ``(g, tau)``."""
    v = feasibility(model, p, g, tau, margin=margin)
    return PointReport(
        gain=float(g),
        delay=float(tau),
        objective=J(g, tau),
        spectral_abscissa=v.spectral_abscissa,
        unstable_count=v.unstable_count,
        feasible=v.feasible,
    )
