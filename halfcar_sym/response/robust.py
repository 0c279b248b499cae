"""Robust stability: the optimum that keeps the margin for every car of an uncertain set, verified by a sweep.

The set is given as the sweep's specs (``halfcar_sym.sweep.sampling``:
``+-10%``, ``LO:HI``, ``normal:MEAN:SD``); only model parameters are
uncertain.  It is enforced, exactly, on

* the box's vertices: every combination of the uniform specs' ends (``+-P%``
  and ``LO:HI`` only; normal parameters at their mean), at most
  ``2^MAX_VERTEX_DIMENSIONS`` of them;
* a seeded sample of the whole set: ``samples`` scrambled Sobol points (seed
  ``seed``);

through the exact chart of a single-loop model: the search
(``response.optimise`` with ``cars``) counts the cars with a root at
``Re s >= -margin`` as its constraint, scans and polishes only on the
intersection of every car's stable delay intervals, and verifies the answer
with both verdicts at every car.  Then the answer is verified by a sweep of
``verify_samples`` (default 10 000) other cars of the set (seed ``seed + 1``,
on dask as ``halfcar sweep --analysis abscissa`` runs): the stable probability (spectral abscissa
``<= -margin``) with its Clopper-Pearson 95 % interval.  When the interval's
lower end is below the requested probability, the sweep's failing cars (the
``ADD_PER_ROUND`` with the largest abscissa) join the enforced set and the
search runs again, at most ``rounds`` times, each round judged by a fresh
sweep (seed ``seed + round``) so that no enforced car is among its judges.

What is minimised (``objective_over``): ``nominal`` (``J`` of the nominal car),
``worst`` (the largest ``J`` over the nominal car, the vertices and the
sample) or ``mean`` (the mean ``J`` over the sample).  The nominal optimum
(no robust set) is computed beside it and swept the same way, so the price of
robustness is the two objectives side by side.
"""

from __future__ import annotations

import itertools
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from halfcar_sym.core.errors import InputError, ModelError, ParameterError, SizeLimitError
from halfcar_sym.core.loader import Model
from halfcar_sym.response.objective import Objective, ObjectiveSpec
from halfcar_sym.response.optimise import OptimumResult, SearchSettings, optimise

OVER = ("nominal", "worst", "mean")
MAX_VERTEX_DIMENSIONS = 10
DEFAULT_SAMPLES = 64
DEFAULT_VERIFY_SAMPLES = 10_000
DEFAULT_PROBABILITY = 0.99
DEFAULT_ROUNDS = 3
ADD_PER_ROUND = 16
#: The sweep analysis that verifies a design: the count-verified spectral abscissa, nothing more.
VERIFY_ANALYSIS = "abscissa"


@dataclass(frozen=True)
class RobustSet:
    """The enforced cars: the box's vertices and a seeded sample, full parameter arrays (rows)."""

    specs: tuple
    vertices: np.ndarray  # (V, n_params)
    samples: np.ndarray  # (S, n_params)
    added: np.ndarray  # (A, n_params): failing cars of earlier verifying sweeps

    @property
    def cars(self) -> np.ndarray:
        return np.vstack([self.vertices, self.samples, self.added])

    def with_added(self, rows: np.ndarray) -> RobustSet:
        return RobustSet(self.specs, self.vertices, self.samples, np.vstack([self.added, rows]))

    def as_json(self) -> dict:
        return {"vary": [s.describe() for s in self.specs], "vertices": int(self.vertices.shape[0]),
                "samples": int(self.samples.shape[0]), "added": int(self.added.shape[0])}


def robust_set(p: np.ndarray, specs: Sequence, samples: int = DEFAULT_SAMPLES, seed: int = 0) -> RobustSet:
    """The vertices of the uniform specs and ``samples`` Sobol points of all specs, around the nominal ``p``."""
    from halfcar_sym.sweep.sampling import draw_samples, parameter_rows

    specs = tuple(specs)
    box = [s for s in specs if s.kind == "uniform" and s.a < s.b]
    if len(box) > MAX_VERTEX_DIMENSIONS:
        raise SizeLimitError(f"robust: {len(box)} uniform parameters give 2^{len(box)} vertices; at most "
                             f"{MAX_VERTEX_DIMENSIONS}")
    base = np.asarray(p, dtype=float).copy()
    for s in specs:
        if s.kind == "normal":
            base[s.index] = s.a
    corners = [parameter_rows(base, [s.index for s in box], np.array(v)) for v in
               itertools.product(*[(s.a, s.b) for s in box])] if box else []
    vertices = np.vstack(corners) if corners else np.zeros((0, base.size))
    rows = parameter_rows(p, [s.index for s in specs], draw_samples(specs, int(samples), int(seed)))
    return RobustSet(specs, vertices, rows, np.zeros((0, base.size)))


class SetObjective:
    """``J`` over a set of cars: the largest (``worst``) or the mean (``mean``) of each car's ``J``."""

    def __init__(self, model: Model, p: np.ndarray, spec: ObjectiveSpec, cars: np.ndarray, over: str) -> None:
        self.nominal = Objective(model, p, spec)
        self.spec = self.nominal.spec
        self.members = [Objective(model, np.ascontiguousarray(c), self.spec) for c in cars]
        self.over = over
        self.evaluations = 0

    def __call__(self, g: float, tau: float) -> float:
        self.evaluations += 1
        values = [J(g, tau) for J in self.members]
        if self.over == "worst":
            return max([self.nominal(g, tau), *values])
        return float(np.mean(values))

    def worst(self, point: Sequence[float]) -> tuple[float, float]:
        """The nominal car's worst speed (for the report)."""
        return self.nominal.worst(point)


@dataclass(frozen=True)
class SweepCheck:
    """A verifying sweep at one point: stable cars (abscissa <= -margin) of ``samples``, and the 95 % interval."""

    stable: int
    samples: int
    ci95: tuple[float, float]
    failing: np.ndarray = field(repr=False)  # parameter rows of the worst failing cars

    @property
    def probability(self) -> float:
        return self.stable / self.samples


def verify_by_sweep(model_ref: str, p: np.ndarray, specs: Sequence, g: float, tau: float, margin: float,
                    samples: int, seed: int, client: object | None = None) -> SweepCheck:
    """Sweep ``samples`` cars of the set at ``(g, tau)`` (``halfcar_sym.sweep.run``, on ``client`` if given)."""
    from halfcar_sym.sweep.run import SweepConfig, read_results, run_sweep
    from halfcar_sym.sweep.sampling import parameter_rows
    from halfcar_sym.sweep.summary import clopper_pearson

    config = SweepConfig(model=model_ref, nominal=tuple(float(v) for v in p), vary=tuple(specs), samples=int(samples),
                         gain=float(g), delay=float(tau), seed=int(seed), analysis=VERIFY_ANALYSIS, fmt="csv")
    with tempfile.TemporaryDirectory(prefix="halfcar-robust-") as folder:
        run_sweep(config, folder, client, shared_folder=True, histograms=False)  # it reads the chunks only
        table = read_results(folder, ["spectral_abscissa", *config.varied])
    a = np.asarray(table["spectral_abscissa"], dtype=float)
    ok = np.isfinite(a) & (a <= -margin)
    k, n = int(np.sum(ok)), int(a.size)
    bad = np.flatnonzero(~ok)
    bad = bad[np.argsort(-np.nan_to_num(a[bad], nan=np.inf))][:ADD_PER_ROUND]
    values = np.column_stack([np.asarray(table[name], dtype=float)[bad] for name in config.varied])
    rows = parameter_rows(p, [s.index for s in specs], values) if bad.size else np.zeros((0, p.size))
    return SweepCheck(k, n, clopper_pearson(k, n), rows)


@dataclass(frozen=True)
class RobustResult:
    """The robust and the nominal optimum, each with its sweep, and what was asked."""

    robust: OptimumResult
    nominal: OptimumResult
    robust_check: SweepCheck
    nominal_check: SweepCheck
    cars: RobustSet
    objective_over: str
    requested: float
    rounds: int

    @property
    def meets_request(self) -> bool:
        return self.robust_check.ci95[0] >= self.requested

    def as_json(self, model: Model) -> dict:
        def optimum(r: OptimumResult, check: SweepCheck) -> dict:
            return {"gain": r.gain, "delay": r.delay, "controls": {model.gain_names[0]: r.gain,
                                                                    model.delay_names[0]: r.delay},
                    "objective": r.objective, "spectral_abscissa": r.spectral_abscissa,
                    "stable_probability": check.probability, "ci95": list(check.ci95),
                    "improvement_percent": r.improvement_percent}

        rob, nom = self.robust, self.nominal
        return {
            "robust": optimum(rob, self.robust_check), "nominal": optimum(nom, self.nominal_check),
            "stable_probability": self.robust_check.probability, "ci95": list(self.robust_check.ci95),
            "samples": self.robust_check.samples, "requested_probability": self.requested,
            "meets_request": self.meets_request, "objective_over": self.objective_over,
            "price_of_robustness": {"nominal_objective": nom.objective, "robust_objective": rob.objective,
                                    "percent": 100.0 * (rob.objective - nom.objective) / nom.objective},
            "robust_set": self.cars.as_json(), "rounds": self.rounds, "margin": rob.margin,
            "norm": rob.norm, "outputs": list(rob.spec.outputs), "weights": list(rob.spec.weights),
            "gain_bounds": list(rob.settings.gain_bounds), "delay_bounds": list(rob.settings.delay_bounds),
            "seed": rob.settings.seed,
        }


def _search(model: Model, p: np.ndarray, spec: ObjectiveSpec, settings: SearchSettings, cars: RobustSet,
            over: str, limits_and_excitation: tuple) -> OptimumResult:
    rows = cars.cars
    J = None if over == "nominal" else SetObjective(
        model, p, spec, cars.samples if over == "mean" else rows, over)
    return optimise(model, p, spec, settings, None, *limits_and_excitation, cars=rows, objective=J, compiled=True)


def nominal_optimum(model: Model, p: np.ndarray, spec: ObjectiveSpec | None = None,
                    settings: SearchSettings | None = None, design_limits: Sequence = (),
                    excitation=None) -> OptimumResult:
    """The nominal car's optimum as ``optimise_robust`` finds it (pass it back as its ``nominal``)."""
    return _nominal(model, p, (spec or ObjectiveSpec()).for_model(model), settings or SearchSettings(),
                    (tuple(design_limits), excitation))


def _nominal(model: Model, p: np.ndarray, spec: ObjectiveSpec, settings: SearchSettings,
             limits_and_excitation: tuple) -> OptimumResult:
    return optimise(model, p, spec, settings, None, *limits_and_excitation, compiled=True)  # the rounds compile anyway


def optimise_robust(model: Model, p: np.ndarray, model_ref: str, specs: Sequence, spec: ObjectiveSpec | None = None,
                    settings: SearchSettings | None = None, objective_over: str = "nominal",
                    samples: int = DEFAULT_SAMPLES, verify_samples: int = DEFAULT_VERIFY_SAMPLES,
                    probability: float = DEFAULT_PROBABILITY, rounds: int = DEFAULT_ROUNDS,
                    client: object | None = None, design_limits: Sequence = (), excitation=None,
                    nominal: OptimumResult | None = None) -> RobustResult:
    """The robust optimum over the set ``specs`` and the nominal one, both verified by a sweep (module docstring).

    ``nominal``: the ``nominal_optimum`` of the same car, objective, settings, limits and excitation, found
    before (a caller with several sets of one car searches it once); None: searched here.
    """
    if not model.single_loop:
        raise ModelError(f"robust: the exact chart covers single-loop models only; model {model.name} has the "
                         f"controls {', '.join(model.control_names)}")
    if objective_over not in OVER:
        raise InputError(f"objective_over {objective_over!r}: choose one of {', '.join(OVER)}")
    if not (0.0 < probability < 1.0):
        raise ParameterError(f"stable_probability {probability:g}: need 0 < P < 1")
    settings = settings or SearchSettings()
    spec = (spec or ObjectiveSpec()).for_model(model)
    extra = (tuple(design_limits), excitation)
    if nominal is None:
        nominal = _nominal(model, p, spec, settings, extra)
    seed, margin = int(settings.seed), settings.margin
    nominal_check = verify_by_sweep(model_ref, p, specs, nominal.gain, nominal.delay, margin, verify_samples,
                                    seed + 1, client)
    cars = robust_set(p, specs, samples, seed)
    for done in range(1, int(rounds) + 1):
        robust = _search(model, p, spec, settings, cars, objective_over, extra)
        check = verify_by_sweep(model_ref, p, specs, robust.gain, robust.delay, margin, verify_samples, seed + done,
                                client)  # a fresh sample each round: the cars added before are never the judges
        if check.ci95[0] >= probability or check.failing.shape[0] == 0 or done == rounds:
            break
        cars = cars.with_added(check.failing)
    return RobustResult(robust, nominal, check, nominal_check, cars, objective_over, float(probability), done)


__all__ = ["OVER", "RobustResult", "RobustSet", "SetObjective", "nominal_optimum", "optimise_robust", "robust_set"]
