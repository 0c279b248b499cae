"""A sweep's arguments (``SweepConfig``), its result columns, and the rules that follow from them.

Both sides import this module: the driver (``sweep.run``) and the workers
(``sweep.chunk``).  It imports neither.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from halfcar_sym import __version__
from halfcar_sym.core import limits
from halfcar_sym.core.interpret import compile_for
from halfcar_sym.core.loader import load_model
from halfcar_sym.core.params import ParameterError
from halfcar_sym.response.objective import ObjectiveSpec
from halfcar_sym.sweep.files import Schema
from halfcar_sym.sweep.sampling import VarySpec
from halfcar_sym.sweep.stability import INTERPRETED_SAMPLE_SECONDS

ANALYSES = ("stability", "abscissa", "optimise")
#: The analyses of one point ``(g, tau)`` (``optimise`` re-optimises it per sample).
POINT_ANALYSES = ("stability", "abscissa")
DEFAULT_DELAY_MAX = 0.2  # s
#: Default chunk size: about ``samples / CHUNK_TASKS``, rounded up to a multiple of CHUNK_STEP, within CHUNK_RANGE.
CHUNK_TASKS = 10
CHUNK_STEP = 1000
CHUNK_RANGE = (1000, 10_000)
LAYOUT_VERSION = 1

#: Result columns of each analysis, after ``sample`` and the varied parameters.
RESULT_COLUMNS: dict[str, Schema] = {
    "stability": (
        ("spectral_abscissa", "float"),
        ("rightmost_frequency", "float"),
        ("stable", "bool"),
        ("unstable_roots", "int"),
        ("gain_bound", "float"),
        ("delay_interval_lo", "float"),
        ("delay_interval_hi", "float"),
        ("stable_delay_intervals", "intervals"),
    ),
    "abscissa": (
        ("spectral_abscissa", "float"),
        ("rightmost_frequency", "float"),
        ("stable", "bool"),
        ("unstable_roots", "int"),
    ),
    "optimise": (
        ("gain", "float"),
        ("delay", "float"),
        ("objective", "float"),
        ("passive_objective", "float"),
        ("improvement_percent", "float"),
        ("spectral_abscissa", "float"),
        ("stable", "bool"),
        ("gain_bound", "float"),
    ),
}
#: The output whose rank correlations with the parameters make the sensitivity ranking.
SENSITIVITY_OUTPUT = {"stability": "spectral_abscissa", "abscissa": "spectral_abscissa", "optimise": "objective"}
#: Histograms written at the end: column -> axis label.
HISTOGRAMS = {
    "stability": {"spectral_abscissa": "spectral abscissa (1/s)", "gain_bound": "delay-independent gain bound (N/m)"},
    "abscissa": {"spectral_abscissa": "spectral abscissa (1/s)"},
    "optimise": {
        "gain": "re-optimised gain g (N/m)",
        "delay": "re-optimised delay tau (s)",
        "objective": "objective J at the optimum",
        "gain_bound": "delay-independent gain bound (N/m)",
    },
}


def sweep_compiled(analysis: str, samples: int) -> bool:
    """Whether a sweep's passes run compiled: a ``stability`` or ``abscissa`` sweep whose samples take at
    most ``core.interpret.INTERPRET_SECONDS`` interpreted runs interpreted (nothing for the workers to
    compile); the ``optimise`` analysis compiles (a search per sample)."""
    return analysis not in POINT_ANALYSES or compile_for(samples * INTERPRETED_SAMPLE_SECONDS[analysis])


def default_chunk(samples: int) -> int:
    """Samples per chunk when none is given: ``samples / 10`` rounded up to a multiple of 1000, in 1000 .. 10 000.

    A chunk costs the driver about 7 ms (one task and its result, through the
    scheduler), 1.4 % of a 10 000-sample chunk's 0.5 s on a worker; 10 chunks
    or more keep 2 workers evenly busy (a larger cluster wants ``--chunk``
    smaller than ``samples / workers``).
    """
    lo, hi = CHUNK_RANGE
    return int(min(hi, max(lo, -(-samples // (CHUNK_TASKS * CHUNK_STEP)) * CHUNK_STEP)))


@dataclass(frozen=True)
class SweepConfig:
    """Everything that determines a sweep's results (and its files)."""

    model: str
    nominal: tuple[float, ...]  # the nominal parameter values, model order
    vary: tuple[VarySpec, ...]  # varied parameters, model order
    samples: int
    gain: float  # N/m (unused by ``optimise``)
    delay: float  # s (unused by ``optimise``)
    seed: int = 0
    design: str = "sobol"
    analysis: str = "stability"
    chunk: int | None = None  # samples per chunk; None: default_chunk(samples)
    delay_max: float | None = None  # s; None: max(DEFAULT_DELAY_MAX, 2 * delay)
    fmt: str = "parquet"
    objective: ObjectiveSpec | None = None  # J of the optimise analysis (None: the library's default)

    @property
    def compiled(self) -> bool:
        """Whether the chunks' passes run compiled (``sweep_compiled``)."""
        return sweep_compiled(self.analysis, self.samples)

    def __post_init__(self) -> None:
        if self.delay_max is None:
            object.__setattr__(self, "delay_max", max(DEFAULT_DELAY_MAX, 2.0 * float(self.delay)))
        if self.chunk is None:
            object.__setattr__(self, "chunk", default_chunk(self.samples))
        if self.analysis not in ANALYSES:
            raise ParameterError(f"unknown analysis {self.analysis!r} (known: {', '.join(ANALYSES)})")
        if self.samples < 1 or self.chunk < 1:
            raise ParameterError(f"need samples >= 1 and chunk >= 1, got {self.samples} and {self.chunk}")
        limits.sweep(self.samples, len(self.vary))
        if not (math.isfinite(self.gain) and math.isfinite(self.delay)) or self.delay < 0:
            raise ParameterError(f"need a finite gain and a finite delay >= 0, got {self.gain!r}, {self.delay!r}")
        if not math.isfinite(self.delay_max) or self.delay_max <= 0:
            raise ParameterError(f"delay_max {self.delay_max!r}: need a finite delay > 0 s")
        if self.analysis == "stability" and self.delay_max < self.delay:
            raise ParameterError(f"delay_max {self.delay_max:g} s is below the delay {self.delay:g} s")
        if self.fmt not in ("parquet", "csv"):
            raise ParameterError(f"unknown format {self.fmt!r} (known: parquet, csv)")
        if not self.vary:
            raise ParameterError("vary: give at least one NAME=SPEC")

    @property
    def varied(self) -> tuple[str, ...]:
        """Names of the varied parameters (model order)."""
        return tuple(s.name for s in self.vary)

    @property
    def n_chunks(self) -> int:
        return -(-self.samples // self.chunk)

    def chunk_range(self, index: int) -> tuple[int, int]:
        """Sample indices ``[start, stop)`` of chunk ``index``."""
        start = index * self.chunk
        return start, min(start + self.chunk, self.samples)

    @property
    def schema(self) -> Schema:
        """Columns of every chunk file."""
        return (("sample", "int"), *((n, "float") for n in self.varied), *RESULT_COLUMNS[self.analysis])

    @property
    def summary_columns(self) -> tuple[str, ...]:
        """The columns the summary and the histograms need (what the driver keeps of every sample)."""
        columns = {name for name, _ in RESULT_COLUMNS[self.analysis]}
        wanted = ["stable", "spectral_abscissa", *(["gain_bound"] if "gain_bound" in columns else []),
                  *self.varied, SENSITIVITY_OUTPUT[self.analysis], *HISTOGRAMS[self.analysis]]
        if self.analysis in POINT_ANALYSES:
            wanted.append("unstable_roots")
        return tuple(dict.fromkeys(wanted))

    def manifest(self) -> dict:
        """The JSON-ready record of the arguments, stored as ``sweep.json``."""
        model = load_model(self.model)
        manifest = {
            "layout_version": LAYOUT_VERSION,
            "package_version": __version__,
            "model": self.model,
            "nominal": dict(zip(model.param_names, self.nominal)),
            "vary": [s.describe() for s in self.vary],
            "samples": self.samples,
            "seed": self.seed,
            "design": self.design,
            "analysis": self.analysis,
            "gain": self.gain if self.analysis in POINT_ANALYSES else None,
            "delay": self.delay if self.analysis in POINT_ANALYSES else None,
            "delay_max": self.delay_max if self.analysis == "stability" else None,
            "chunk": self.chunk,
            "format": self.fmt,
            "columns": [list(c) for c in self.schema],
        }
        if self.analysis == "optimise":
            manifest["objective"] = (self.objective or ObjectiveSpec()).for_model(model).as_json()
        return manifest


__all__ = [
    "ANALYSES",
    "CHUNK_RANGE",
    "DEFAULT_DELAY_MAX",
    "HISTOGRAMS",
    "POINT_ANALYSES",
    "RESULT_COLUMNS",
    "SENSITIVITY_OUTPUT",
    "SweepConfig",
    "default_chunk",
]
