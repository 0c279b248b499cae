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

Limits (``halfcar_sym.response.constraints``: output amplitudes, the
actuator's force, the static stiffness ratio, at the excitation's lines) are
constraints of the same kind: the differential evolution takes their
violations as a second constraint, the scan samples only where they are met,
the polish searches only the delays where they are met (the parts of each
stable interval found by sampling and ``brentq``), and the verification checks
them again.  If no stable point meets them, ``LimitsNotMet`` names the closest
stable point found and its values.  ``cars`` (parameter arrays of a robust set,
``response.robust``) must be stable with the margin too: the count then stops
at the first car that is not, the stable delay intervals are intersected over
the cars, and the verification runs at every car.

Beside the optimum the result holds ``J`` of the passive system ``g = 0``
and, if the caller gives a ``reference`` point (a published design, say),
``J`` and both feasibility verdicts there.  Gains are in the model's gain
unit (``GAIN_UNIT``); the default gain bounds are plain numbers in that unit.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from halfcar_sym.core import limits
from halfcar_sym.core.errors import InfeasibleError
from halfcar_sym.core.interpret import compile_for
from halfcar_sym.core.loader import Model
from halfcar_sym.core.params import ParameterError
from halfcar_sym.response.constraints import Constraints, Limit, limit_pieces, single_loop_limits
from halfcar_sym.response.excitation import Excitation
from halfcar_sym.response.objective import Objective, ObjectiveSpec
from halfcar_sym.stability import chart
from halfcar_sym.stability.car_counts import CarCounts
from halfcar_sym.stability.feasibility import Feasibility, feasibility

DEFAULT_GAIN_BOUNDS = (-300000.0, 300000.0)  # the model's gain unit
DEFAULT_DELAY_BOUNDS = (0.0, 0.2)  # s
DEFAULT_MARGIN = 0.5  # 1/s
DEFAULT_SEED = 0
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
#: Objective evaluations of the polish, about (golden-section steps times a bounded minimisation each).
POLISH_EVALUATIONS = 1000


class NoFeasiblePoint(InfeasibleError):
    """No point in the bounds was found (and verified) stable with the margin."""


class LimitsNotMet(NoFeasiblePoint):
    """Stable points were found, none meeting every limit; ``closest`` is the one nearest to meeting them."""

    def __init__(self, message: str, closest: dict) -> None:
        super().__init__(message)
        self.closest = closest


@dataclass(frozen=True)
class SearchSettings:
    """Bounds, margin and the knobs of the search."""

    gain_bounds: tuple[float, float] = DEFAULT_GAIN_BOUNDS  # the model's gain unit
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
        glo, ghi = _bounds(self.gain_bounds, "gain_bounds", "")
        tlo, thi = _bounds(self.delay_bounds, "delay_bounds", " s")
        if tlo < 0:
            raise ParameterError(f"delay_bounds {tlo:g} {thi:g} s: the delay must be >= 0")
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
        raise ParameterError(f"{what} {lo:g} {hi:g}{unit}: need finite LO < HI")
    return lo, hi


def _point(point: tuple[float, float], what: str) -> tuple[float, float]:
    g, tau = (float(v) for v in point)
    if not (math.isfinite(g) and math.isfinite(tau)) or tau < 0:
        raise ParameterError(f"{what} ({g:g}, {tau:g}): need a finite gain and a finite delay >= 0 s")
    return g, tau


@dataclass(frozen=True)
class PointReport:
    """``J`` at one ``(g, tau)`` and its feasibility with the margin."""

    gain: float  # the model's gain unit
    delay: float  # s
    objective: float
    spectral_abscissa: float  # 1/s
    unstable_count: int  # roots with Re s >= -margin (crossing analysis)
    feasible: bool

    def as_json(self) -> dict:
        """``{"gain", "delay", "objective", "spectral_abscissa", "feasible"}``."""
        return {
            "gain": self.gain,
            "delay": self.delay,
            "objective": self.objective,
            "spectral_abscissa": self.spectral_abscissa,
            "feasible": self.feasible,
        }


class Candidate(NamedTuple):
    """A point the search may return; ``J`` comes first, so candidates sort by it."""

    objective: float
    gain: float
    delay: float
    stage: str  # "global", "polish" or "passive"


@dataclass
class SearchLog:
    """What one search did: the calls it made and where each stage ended."""

    stage: str = ""  # the stage whose candidate was returned
    global_best: Candidate | None = None  # the differential evolution's feasible answer
    polish_objective: float = math.nan  # the last profile minimum of the polish
    generations: int = 0
    scan_points: int = 0
    scan_best: tuple[float, float, float] | None = None  # (J, g, tau) of the interval scan
    objective_evaluations: int = 0
    global_objective_evaluations: int = 0  # of those, before the polish
    unstable_count_calls: int = 0
    interval_calls: int = 0
    verifications: int = 0
    fewest_unstable: tuple[float, float, float] = (math.inf, math.nan, math.nan)  # (count, g, tau) seen
    closest: tuple[float, float, float] = (math.inf, math.nan, math.nan)  # (largest violation, g, tau), stable
    limit_calls: int = 0

    def as_json(self) -> dict:
        """The ``search`` object of the optimum's JSON."""
        best, scan = self.global_best, self.scan_best
        return {
            "stage": self.stage,
            "global_objective": best.objective if best is not None else None,
            "global_point": [best.gain, best.delay] if best is not None else None,
            "polish_objective": self.polish_objective,
            "generations": self.generations,
            "scan_points": self.scan_points,
            "scan_best": [scan[1], scan[2], scan[0]] if scan is not None else None,
            "objective_evaluations": self.objective_evaluations,
            "global_objective_evaluations": self.global_objective_evaluations,
            "unstable_count_calls": self.unstable_count_calls,
            "interval_calls": self.interval_calls,
            "verifications": self.verifications,
            **({"limit_calls": self.limit_calls} if self.limit_calls else {}),
        }


@dataclass(frozen=True)
class OptimumResult:
    """The optimum, the passive reference and (if asked for) a reference point under the same norm."""

    gain: float  # the model's gain unit
    delay: float  # s
    objective: float
    passive_objective: float
    improvement_percent: float  # 100 (J_passive - J) / J_passive
    spectral_abscissa: float  # 1/s at the optimum (rightmost_roots)
    norm: str
    margin: float  # 1/s
    reference_point: PointReport | None
    spec: ObjectiveSpec  # with the model's outputs and weights filled in
    settings: SearchSettings
    search: SearchLog = field(default_factory=SearchLog)
    worst_rpm: float | None = None  # the optimum's worst speed over an rpm range (norm lines), else None
    limits: dict | None = None  # each limit at the optimum and at the passive point (None: no limits)

    def as_json(self) -> dict:
        """The JSON object of the optimum (the command line prints it after the model's name).

        ``excitation``, ``weighting`` and ``worst_rpm`` are added when the objective has them.
        """
        ref = self.reference_point
        extra = {k: v for k, v in self.spec.as_json().items() if k in ("excitation", "weighting")}
        if self.worst_rpm is not None:
            extra["worst_rpm"] = self.worst_rpm
        if self.limits is not None:
            extra["limits"] = self.limits
        return {
            "gain": self.gain,
            "delay": self.delay,
            "objective": self.objective,
            "passive_objective": self.passive_objective,
            "improvement_percent": self.improvement_percent,
            "spectral_abscissa": self.spectral_abscissa,
            "norm": self.norm,
            "reference_point": ref.as_json() if ref is not None else None,
            "margin": self.margin,
            "band_hz": list(self.spec.band_hz),
            "omega0": self.spec.omega0,
            "outputs": list(self.spec.outputs or ()),
            "weights": list(self.spec.weights or ()),
            "gain_bounds": list(self.settings.gain_bounds),
            "delay_bounds": list(self.settings.delay_bounds),
            "seed": self.settings.seed,
            "search": self.search.as_json(),
            **extra,
        }


def stable_pieces(
    model: Model, p: np.ndarray, g: float, delay_bounds: tuple[float, float], margin: float, inward: float,
    compiled: bool = True,
) -> list[tuple[float, float]]:
    """Delay intervals within ``delay_bounds`` where ``g`` is stable with ``margin``, ends moved inward."""
    tlo, thi = delay_bounds
    pieces = []
    for a, b in chart.stable_delay_intervals(model, p, g, thi, margin=margin, compiled=compiled):
        a, b = max(float(a), tlo), min(float(b), thi)
        if a > tlo:
            a += inward
        if b < thi:
            b -= inward
        if b >= a:
            pieces.append((a, b))
    return pieces


#: Stable-interval calls of one polish, about (golden-section steps; 42 measured at the defaults).
POLISH_INTERVALS = 60


def search_seconds(model: Model, p: np.ndarray, settings: SearchSettings, cars: int = 0) -> float:
    """Estimated time (s) of a search's counts and stable intervals run interpreted (``chart.count_seconds``,
    ``chart.intervals_seconds``; ``cars``: the cars of a robust set).  At the defaults, one car: about 1.5 s."""
    degree = chart.characteristic_polynomials(model, p)[0].shape[0] - 1
    each = 1 + cars
    counts = settings.population * (settings.maxiter + 1) * each * chart.count_seconds(degree)
    intervals = (settings.scan_gains + POLISH_INTERVALS) * each * chart.intervals_seconds(degree, settings.margin)
    return counts + intervals


def search_compiled(model: Model, p: np.ndarray, settings: SearchSettings, cars: int = 0, spent: float = 0.0
                    ) -> bool:
    """Whether a search runs its counts and stable intervals compiled: when ``spent`` (s, what this process has
    run interpreted already) and the search's ``search_seconds`` come to more than
    ``core.interpret.INTERPRET_SECONDS``, less than compiling them takes (10-13 s from an empty cache)."""
    return compile_for(spent + search_seconds(model, p, settings, cars))


class _Interpreted:
    """What this process's searches have run interpreted (s): a process that searches again will search many
    times (a notebook, a script, a test run), so once that reaches the budget its later searches compile."""

    seconds = 0.0


def intersect(a: Sequence[tuple[float, float]], b: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """The intersection of two sorted lists of disjoint closed intervals."""
    out, i, j = [], 0, 0
    while i < len(a) and j < len(b):
        lo, hi = max(a[i][0], b[j][0]), min(a[i][1], b[j][1])
        if lo <= hi:
            out.append((lo, hi))
        if a[i][1] < b[j][1]:
            i += 1
        else:
            j += 1
    return out


@dataclass
class FeasibleSet:
    """Where a point is feasible: stable with the margin for the nominal car and every car of ``cars``, and the limits.

    ``cars``: extra parameter arrays (rows) that must be stable too (a robust set); ``None``: the nominal car only.
    ``compiled``: how the counts and intervals run (``search_compiled``).
    """

    model: Model
    p: np.ndarray
    settings: SearchSettings
    constraints: Constraints | None = None
    cars: np.ndarray | None = None
    compiled: bool = True

    def pieces(self, g: float, inward: float) -> list[tuple[float, float]]:
        """The delays of the bounds where ``g`` is feasible: exact stable intervals (intersected over the cars),
        ends moved inward, then the parts where the limits hold."""
        s = self.settings
        pieces = stable_pieces(self.model, self.p, g, s.delay_bounds, s.margin, inward, self.compiled)
        for car in () if self.cars is None else self.cars:
            if not pieces:
                break
            pieces = intersect(pieces, stable_pieces(self.model, car, g, s.delay_bounds, s.margin, inward,
                                                     self.compiled))
        if self.constraints is not None and pieces:
            pieces = limit_pieces(self.constraints, g, pieces, inward)
        return pieces

    @functools.cached_property
    def car_counts(self) -> CarCounts:
        """The counts of ``cars`` (prepared once for the search's many points)."""
        return CarCounts(self.model, self.cars, self.settings.margin, compiled=self.compiled)

    def unstable(self, g: float, tau: float) -> float:
        """Roots at ``Re s >= -margin`` of the nominal car; if none, the cars not (yet) found stable, in order."""
        margin = self.settings.margin
        n = float(chart.unstable_count(self.model, self.p, g, tau, margin=margin, compiled=self.compiled))
        if n > 0 or self.cars is None:
            return n
        i = self.car_counts.first_unstable(g, tau)
        return 0.0 if i < 0 else float(len(self.cars) - i)


def interval_scan(J: Objective, settings: SearchSettings, feasible: FeasibleSet) -> list[tuple[float, float, float]]:
    """``(J, g, tau)`` at ``scan_delays`` delays in each exact feasible interval of ``scan_gains`` gains, best first.

    Every point is feasible by the crossing analysis (interval ends moved inward), for every car
    of the set, and meets the limits.
    """
    out = []
    for g in np.linspace(*settings.gain_bounds, settings.scan_gains):
        for a, b in feasible.pieces(float(g), settings.inward):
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

    def __init__(self, J: Objective, feasible: FeasibleSet, inward: float) -> None:
        self.J, self.feasible, self.inward = J, feasible, inward
        self.best_tau: dict[float, float] = {}
        self.interval_calls = 0

    def __call__(self, g: float) -> float:
        from scipy.optimize import minimize_scalar  # scipy.optimize is slow to import: only when searching

        self.interval_calls += 1
        pieces = self.feasible.pieces(g, self.inward)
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


#: A candidate and its (feasible) verdicts.
Verified = tuple[Candidate, Feasibility]


@dataclass
class _Search:
    """One search: its fixed inputs, its log, and one method per stage."""

    model: Model
    p: np.ndarray
    J: Objective
    settings: SearchSettings
    log: SearchLog = field(default_factory=SearchLog)
    constraints: Constraints | None = None
    cars: np.ndarray | None = None
    compiled: bool = True

    @functools.cached_property
    def feasible(self) -> FeasibleSet:
        return FeasibleSet(self.model, self.p, self.settings, self.constraints, self.cars, self.compiled)

    @property
    def passive_start(self) -> tuple[float, float] | None:
        """``(0, delay_lo)`` if ``0`` lies in the gain bounds (so the answer is never worse than passive)."""
        (glo, ghi), (tlo, _) = self.settings.gain_bounds, self.settings.delay_bounds
        return (0.0, tlo) if glo <= 0.0 <= ghi else None

    def unstable_count(self, x: np.ndarray) -> float:
        """The global search's constraint at ``x = (g, tau)``: roots with ``Re s >= -margin``; the fewest logged."""
        self.log.unstable_count_calls += 1
        g, tau = float(x[0]), float(x[1])
        n = self.feasible.unstable(g, tau)
        if n < self.log.fewest_unstable[0]:
            self.log.fewest_unstable = (n, g, tau)
        return n

    def limit_violations(self, x: np.ndarray) -> np.ndarray:
        """The global search's second constraint: each limit's violation; the closest stable point logged."""
        self.log.limit_calls += 1
        g, tau = float(x[0]), float(x[1])
        v = self.constraints.violations((g, tau))
        worst = float(np.max(v))
        if worst < self.log.closest[0] and self.feasible.unstable(g, tau) == 0:
            self.log.closest = (worst, g, tau)
        return v

    def verify(self, candidate: Candidate) -> Feasibility:
        """Both feasibility verdicts at a candidate, and (with limits) every limit met there."""
        self.log.verifications += 1
        margin = self.settings.margin  # a few verifications a search: interpreted, nothing more to compile
        verdict = feasibility(self.model, self.p, candidate.gain, candidate.delay, margin=margin, compiled=False)
        if verdict.feasible and self.cars is not None and not all(
                feasibility(self.model, car, candidate.gain, candidate.delay, margin=margin, compiled=False).feasible
                for car in self.cars):
            return dataclasses.replace(verdict, feasible=False)
        if verdict.feasible and self.constraints is not None:
            v = self.constraints.violations((candidate.gain, candidate.delay))
            if float(np.max(v)) < self.log.closest[0]:
                self.log.closest = (float(np.max(v)), candidate.gain, candidate.delay)
            if not np.all(v <= 0.0):
                return dataclasses.replace(verdict, feasible=False)
        return verdict

    def global_stage(self) -> Candidate | None:
        """Differential evolution seeded by the interval scan; its answer if feasible."""
        from scipy.optimize import NonlinearConstraint, differential_evolution  # slow to import: only when searching

        s = self.settings
        scan = interval_scan(self.J, s, self.feasible)
        self.log.scan_points, self.log.scan_best = len(scan), (scan[0] if scan else None)
        x0 = self.passive_start
        first = ([x0] if x0 is not None else []) + [(g, t) for _, g, t in scan[: s.seeds_from_scan]]
        rng = np.random.default_rng(int(s.seed))
        de = differential_evolution(
            lambda x: self.J(float(x[0]), float(x[1])),
            bounds=[s.gain_bounds, s.delay_bounds],
            constraints=self._de_constraints(NonlinearConstraint),
            rng=rng,
            maxiter=s.maxiter,
            tol=s.tol,
            init=initial_population(s, first, rng),
            polish=False,
        )
        self.log.generations, self.log.global_objective_evaluations = int(de.nit), self.J.evaluations
        if math.isfinite(de.fun) and np.all(np.asarray(de.constr_violation) <= 0):
            self.log.global_best = Candidate(float(de.fun), float(de.x[0]), float(de.x[1]), "global")
        return self.log.global_best

    def _de_constraints(self, kind: type) -> list:
        """The stability count, and with limits their violations, as SciPy constraints (``<= 0``)."""
        out = [kind(self.unstable_count, -np.inf, 0.0)]
        if self.constraints is not None:
            out.append(kind(self.limit_violations, -np.inf, 0.0))
        return out

    def polish(self, start: Candidate) -> Verified | None:
        """The golden-section polish of the profile around ``start``'s gain, if verified and no worse than ``start``.

        An answer the verdicts reject is tried again with the interval ends moved further inward.
        """
        s = self.settings
        glo, ghi = s.gain_bounds
        half = s.polish_window * (ghi - glo)
        lo, hi = max(glo, start.gain - half), min(ghi, start.gain + half)
        for inward in (s.inward, 100 * s.inward, 1e4 * s.inward):
            profile = _Profile(self.J, self.feasible, inward)
            g_best, h_best = _golden_min(profile, lo, hi, s.polish_xtol * (ghi - glo), start.gain)
            self.log.interval_calls += profile.interval_calls
            self.log.polish_objective = h_best
            if not math.isfinite(h_best):
                return None
            polished = Candidate(h_best, g_best, profile.best_tau[g_best], "polish")
            verdict = self.verify(polished)
            if verdict.feasible:
                return (polished, verdict) if h_best <= start.objective else None
        return None

    def fallback(self, candidates: list[Candidate]) -> Verified | None:
        """The best of ``candidates`` and the passive start that both verdicts accept."""
        pool = list(candidates)
        x0 = self.passive_start
        if x0 is not None:
            pool.append(Candidate(self.J(*x0), *x0, "passive"))
        for candidate in sorted(pool):
            verdict = self.verify(candidate)
            if verdict.feasible:
                return candidate, verdict
        return None

    def no_feasible_point(self) -> NoFeasiblePoint:
        """The error when no candidate passed, with the fewest unstable roots seen."""
        unit = self.model.kernels.GAIN_UNIT
        (glo, ghi), (tlo, thi), a = self.settings.gain_bounds, self.settings.delay_bounds, self.settings.margin
        n, g, tau = self.log.fewest_unstable
        seen = (
            f" (the fewest roots with Re s >= -{a:g} at a point tried: {n:.0f}, "
            f"at g = {g:.6g} {unit}, tau = {tau:.6g} s)" if math.isfinite(n) else ""
        )
        where = f"g {glo:g}..{ghi:g} {unit}, tau {tlo:g}..{thi:g} s"
        worst, g, tau = self.log.closest
        if self.constraints is not None and math.isfinite(worst):
            values = self.constraints.quantities((g, tau))
            closest = {"gain": g, "delay": tau, "limits": self.constraints.as_json(values)}
            return LimitsNotMet(
                f"no point stable with margin {a:g} 1/s in {where} meets every limit; the closest found, "
                f"g = {g:.6g} {unit}, tau = {tau:.6g} s, has {self.constraints.report(values)}", closest)
        return NoFeasiblePoint(f"no point with every root at Re s <= -{a:g} 1/s was found in {where}{seen}")

    def result(self, found: Verified, reference: tuple[float, float] | None) -> OptimumResult:
        """The optimum beside the passive system and the reference point, under the same norm."""
        chosen, verdict = found
        passive = self.J(0.0, 0.0)
        margin = self.settings.margin
        ref = None if reference is None else evaluate_point(self.model, self.p, self.J, *reference, margin=margin)
        self.log.stage, self.log.objective_evaluations = chosen.stage, self.J.evaluations
        ex = self.J.spec.excitation
        worst = self.J.worst((chosen.gain, chosen.delay))[0] if ex is not None and ex.is_range else None
        return OptimumResult(
            gain=chosen.gain,
            delay=chosen.delay,
            objective=chosen.objective,
            passive_objective=passive,
            improvement_percent=100.0 * (passive - chosen.objective) / passive,
            spectral_abscissa=verdict.spectral_abscissa,
            norm=self.J.spec.norm,
            margin=margin,
            reference_point=ref,
            spec=self.J.spec,
            settings=self.settings,
            search=self.log,
            worst_rpm=worst,
            limits=self._limits_json(chosen),
        )

    def _limits_json(self, chosen: Candidate) -> dict | None:
        """Each limit at the optimum, and at the passive point beside it."""
        c = self.constraints
        if c is None:
            return None
        return {"optimum": c.as_json(c.quantities((chosen.gain, chosen.delay))),
                "passive": c.as_json(c.quantities((0.0, 0.0)))}


def optimise(
    model: Model,
    p: np.ndarray,
    spec: ObjectiveSpec | None = None,
    settings: SearchSettings | None = None,
    reference: tuple[float, float] | None = None,
    design_limits: Sequence[Limit] = (),
    excitation: Excitation | None = None,
    cars: np.ndarray | None = None,
    objective: Objective | None = None,
    compiled: bool | None = None,
) -> OptimumResult:
    """The verified-feasible minimum of ``J`` over the bounds, with the passive and ``reference`` points beside it.

    ``reference``: a ``(g, tau)`` to evaluate the same way (``None``: none).  ``design_limits``:
    limits to respect at the lines of ``excitation`` (default: the objective's excitation).
    ``cars``: parameter arrays (rows) that must be stable with the margin too (``response.robust``);
    ``objective``: the ``J`` to minimise if not the nominal car's (e.g. a worst case over cars).
    ``compiled``: the counts and stable intervals compiled (``True``), interpreted (``False``), or by the
    search's size and what this process has already run interpreted (``None``, ``search_compiled``: the
    first search of the default size interprets, the next compiles); a caller that knows it will run many
    searches passes ``True``.
    """
    spec = (spec or ObjectiveSpec()).for_model(model)
    settings = settings or SearchSettings()
    if reference is not None:
        reference = _point(reference, "reference")
    constraints = None
    if design_limits:
        excitation = excitation if excitation is not None else spec.excitation
        if excitation is None:
            raise ParameterError("limits: need the excitation's lines (a cosine or engine orders) to hold them at")
        constraints = Constraints(model, design_limits, excitation, single_loop_limits(model, p))
    per = spec.frequencies_per_evaluation * (1 + len(design_limits))
    limits.search_time(per, settings.evaluations)
    J = objective if objective is not None else Objective(model, p, spec)
    if compiled is None:
        cars_n = 0 if cars is None else len(cars)
        compiled = search_compiled(model, p, settings, cars_n, _Interpreted.seconds)
        if not compiled:
            _Interpreted.seconds += search_seconds(model, p, settings, cars_n)
    search = _Search(model, p, J, settings, constraints=constraints, cars=cars, compiled=compiled)
    best = search.global_stage()
    found = search.polish(best) if settings.polish and best is not None else None
    if found is None:
        found = search.fallback([best] if best is not None else [])
    if found is None:
        raise search.no_feasible_point()
    return search.result(found, reference)


def evaluate_point(model: Model, p: np.ndarray, J: Objective, g: float, tau: float, margin: float) -> PointReport:
    """``J`` and both feasibility verdicts at ``(g, tau)``."""
    v = feasibility(model, p, g, tau, margin=margin, compiled=False)
    return PointReport(
        gain=float(g),
        delay=float(tau),
        objective=J(g, tau),
        spectral_abscissa=v.spectral_abscissa,
        unstable_count=v.unstable_count,
        feasible=v.feasible,
    )
