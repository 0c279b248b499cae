"""What a worker runs: one chunk of a sweep, from its sample indices to its file and its summary columns.

``run_chunk(model name, parameter rows, g, tau, analysis, delay_max)`` is the
analysis of a chunk, a pure function of plain values: it loads the generated
kernels by name (numpy, scipy and numba only; no SymPy) and returns a table
of per-sample results.  ``run_task(ChunkTask)`` wraps it for the sweep: it
draws the chunk's own samples (Sobol rows by index, so the task carries no
parameter rows), runs the analysis, encodes the chunk file, writes it into
the sweep folder (when the worker shares that folder) or hands its bytes
back, and returns only the columns the summary needs (``ChunkResult``).  The
same function runs serially in-process and on a dask worker, so both give
byte-identical files.

Analyses (per sample, parameters ``p``):

* ``stability`` at the sweep's ``(g, tau)``: ``spectral_abscissa`` (1/s, the
  rightmost root), ``rightmost_frequency`` (its imaginary part, rad/s, >= 0),
  ``unstable_roots`` (the count of roots in ``Re s >= 0`` by D-subdivision,
  which the roots are checked against), ``stable`` (that count is 0);
  ``gain_bound`` (N/m, the delay-independent bound: the smallest ``|g|`` on a
  crossing curve); the ``stable_delay_intervals`` at ``g`` up to ``delay_max``
  (s) and the one that holds ``tau`` (``delay_interval_lo`` ..
  ``delay_interval_hi``, ``nan`` if none).  A chunk is computed in one
  compiled pass (``sweep.stability``); a sample that pass cannot verify goes
  through ``stability_row`` (collocation, ``roots.rightmost_roots``), with the
  same results to rounding.
* ``abscissa`` at the sweep's ``(g, tau)``: the first four of ``stability``
  (``spectral_abscissa``, ``rightmost_frequency``, ``unstable_roots``,
  ``stable``), the same numbers, without the gain bound and the delay
  intervals: what ``optimise --robust`` verifies a design with.  One compiled
  pass too; a sample it cannot verify goes through ``abscissa_row``.
* ``optimise``: ``(g, tau)`` re-optimised for the sample
  (``optimise.optimise`` with the sweep's ``objective``, by default the
  library's, and the default search settings): ``gain``, ``delay``,
  ``objective``, ``passive_objective``, ``improvement_percent``,
  ``spectral_abscissa`` at the optimum, ``stable`` (a verified optimum was
  found), and ``gain_bound``.

A sample whose analysis fails with a ``ComputationError`` (roots that do not
converge, no feasible optimum) gets ``nan`` results and ``stable = false``;
the summary counts them as ``failed_samples``.  Any other exception is a bug
and stops the sweep.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from halfcar_sym.core.errors import ComputationError
from halfcar_sym.core.loader import Model, load_model
from halfcar_sym.response.objective import ObjectiveSpec
from halfcar_sym.stability import chart, crossing, roots
from halfcar_sym.sweep.config import DEFAULT_DELAY_MAX, RESULT_COLUMNS, SweepConfig
from halfcar_sym.sweep.files import Table, encode_chunk, flat_intervals, split_intervals, write_into
from halfcar_sym.sweep.sampling import draw_range, parameter_rows
from halfcar_sym.sweep.stability import abscissa_rows, holding_interval, stability_rows

#: Exceptions that mark one sample as failed instead of stopping the sweep: the numbers cannot be had.
#: (Not ``np.linalg.LinAlgError``: numpy raises it for a non-square or non-finite matrix too, i.e. for a
#: bug; the collocation turns LAPACK's own failure into a ``ConvergenceError``.)
SAMPLE_FAILURES: tuple[type[BaseException], ...] = (ComputationError,)
#: Designs whose rows a worker draws itself, by index (the others are drawn once by the driver).
SEEKABLE_DESIGNS = ("sobol",)


# ----------------------------------------------------------------------------------------------
# Per-sample and per-chunk analysis (pure)


def gain_bound(model: Model, p: np.ndarray) -> float:
    """The delay-independent gain bound (N/m): the smallest ``|g|`` on a crossing curve (``inf`` if none)."""
    return float(crossing.delay_independent_gain(model, p)[0])


def stability_row(model: Model, p: np.ndarray, g: float, tau: float, delay_max: float) -> dict:
    """The ``stability`` results of one sample (see the module docstring)."""
    res = roots.rightmost_roots(model, p, g, tau, count=2)
    intervals = [(float(a), float(b)) for a, b in chart.stable_delay_intervals(model, p, g, delay_max)]
    lo, hi = holding_interval(intervals, tau, delay_max)
    return {
        "spectral_abscissa": res.spectral_abscissa,
        "rightmost_frequency": abs(res.rightmost.imag),
        "stable": res.stable,
        "unstable_roots": res.counted,
        "gain_bound": gain_bound(model, p),
        "delay_interval_lo": lo,
        "delay_interval_hi": hi,
        "stable_delay_intervals": intervals,
    }


def abscissa_row(model: Model, p: np.ndarray, g: float, tau: float, delay_max: float) -> dict:
    """The ``abscissa`` results of one sample (``delay_max`` unused)."""
    res = roots.rightmost_roots(model, p, g, tau, count=2)
    return {"spectral_abscissa": res.spectral_abscissa, "rightmost_frequency": abs(res.rightmost.imag),
            "stable": res.stable, "unstable_roots": res.counted}


def optimise_row(model: Model, p: np.ndarray, g: float, tau: float, delay_max: float,
                 objective: ObjectiveSpec | None = None) -> dict:
    """The ``optimise`` results of one sample: ``(g, tau)`` re-optimised (``g``, ``tau`` unused)."""
    from halfcar_sym.response import optimise

    bound = gain_bound(model, p)
    try:
        best = optimise.optimise(model, p, objective, compiled=True)  # a search per sample
    except optimise.NoFeasiblePoint:
        return {**_failed("optimise"), "gain_bound": bound}
    return {
        "gain": best.gain,
        "delay": best.delay,
        "objective": best.objective,
        "passive_objective": best.passive_objective,
        "improvement_percent": best.improvement_percent,
        "spectral_abscissa": best.spectral_abscissa,
        "stable": True,
        "gain_bound": bound,
    }


ROW_FUNCTIONS: dict[str, Callable[..., dict]] = {"stability": stability_row, "abscissa": abscissa_row,
                                                 "optimise": optimise_row}
#: The analyses computed a chunk at a time: ``(model, rows, g, tau, delay_max, fallback, compiled) -> Table``.
FAST_PASSES: dict[str, Callable[..., Table]] = {"stability": stability_rows, "abscissa": abscissa_rows}
_DTYPES = {"float": np.float64, "bool": np.bool_, "int": np.int64}


def _failed(analysis: str) -> dict:
    blank = {"float": math.nan, "bool": False, "int": -1, "intervals": []}
    return {name: blank[kind] for name, kind in RESULT_COLUMNS[analysis]}


def _sample(row_fn: Callable[..., dict], model: Model, p: np.ndarray, g: float, tau: float, delay_max: float,
            analysis: str) -> dict:
    try:
        return row_fn(model, p, g, tau, delay_max)
    except SAMPLE_FAILURES:
        return _failed(analysis)


def run_chunk(
    model_name: str, rows: np.ndarray, g: float, tau: float, analysis: str = "stability",
    delay_max: float = DEFAULT_DELAY_MAX, objective: ObjectiveSpec | None = None, compiled: bool = True,
) -> Table:
    """Results of ``analysis`` for every parameter row (``rows``: samples x model parameters).

    A pure function of its arguments; the columns are ``RESULT_COLUMNS[analysis]``.
    ``objective`` is the ``optimise`` analysis' J (``None``: the library's default); ``compiled``: the
    ``stability`` or ``abscissa`` pass compiled or interpreted (``SweepConfig.compiled``).
    """
    model = load_model(model_name)
    row_fn = ROW_FUNCTIONS[analysis]
    if analysis == "optimise":
        row_fn = functools.partial(row_fn, objective=objective)
    rows = np.asarray(rows, dtype=np.float64)
    if analysis in FAST_PASSES:  # one compiled pass; rows it cannot verify go through the row function
        return FAST_PASSES[analysis](model, rows, g, tau, delay_max,
                                     lambda p: _sample(row_fn, model, p, g, tau, delay_max, analysis), compiled)
    out = [_sample(row_fn, model, np.ascontiguousarray(r), g, tau, delay_max, analysis) for r in rows]
    table: Table = {}
    for name, kind in RESULT_COLUMNS[analysis]:
        values = [o[name] for o in out]
        table[name] = (split_intervals(*flat_intervals(values)) if kind == "intervals"
                       else np.array(values, dtype=_DTYPES[kind]))
    return table


def warm_up(model_name: str, analysis: str, g: float, tau: float, delay_max: float, compiled: bool = True) -> None:
    """Compile (or load from numba's cache) every kernel ``analysis`` uses, with one nominal sample
    (``compiled=False``: the sweep's passes run interpreted, and this imports what they need, nothing more)."""
    model = load_model(model_name)
    run_chunk(model_name, model.defaults[None, :], g, tau, analysis, delay_max, compiled=compiled)


# ----------------------------------------------------------------------------------------------
# One task of a sweep


@dataclass(frozen=True)
class ChunkTask:
    """One chunk of a sweep as sent to a worker (a few hundred bytes for a Sobol sweep)."""

    config: SweepConfig
    index: int  # the chunk: samples config.chunk_range(index)
    values: np.ndarray | None = None  # the chunk's varied values (samples x varied); None: drawn here by index
    path: str | None = None  # where to write the chunk file; None: hand its bytes back


@dataclass(frozen=True)
class ChunkResult:
    """What comes back from a chunk: its summary columns and, unless the worker wrote it, its file's bytes."""

    index: int
    summary: Table  # config.summary_columns of the chunk's samples
    data: bytes | None  # the chunk file (None: already written at ChunkTask.path)


def chunk_values(config: SweepConfig, index: int) -> np.ndarray:
    """The varied values of chunk ``index``'s samples (``samples x varied``), drawn by index (Sobol only)."""
    start, stop = config.chunk_range(index)
    return draw_range(config.vary, config.samples, start, stop, config.seed)


def chunk_table(config: SweepConfig, index: int, values: np.ndarray) -> Table:
    """The full table of chunk ``index`` (the columns of ``config.schema``) from its varied values."""
    start, stop = config.chunk_range(index)
    rows = parameter_rows(np.array(config.nominal, dtype=np.float64), [s.index for s in config.vary], values)
    table: Table = {"sample": np.arange(start, stop, dtype=np.int64)}
    for k, name in enumerate(config.varied):
        table[name] = values[:, k].copy()
    table.update(run_chunk(config.model, rows, config.gain, config.delay, config.analysis, config.delay_max,
                           config.objective, config.compiled))
    return table


def run_task(task: ChunkTask) -> ChunkResult:
    """Draw, analyse, encode and (with ``task.path``) write one chunk; return its summary columns."""
    config = task.config
    values = task.values if task.values is not None else chunk_values(config, task.index)
    table = chunk_table(config, task.index, values)
    data: bytes | None = encode_chunk(config.schema, table, config.fmt)
    if task.path is not None:
        write_into(Path(task.path), data)
        data = None
    return ChunkResult(task.index, {name: table[name] for name in config.summary_columns}, data)


__all__ = [
    "SAMPLE_FAILURES",
    "SEEKABLE_DESIGNS",
    "ChunkResult",
    "ChunkTask",
    "chunk_table",
    "chunk_values",
    "gain_bound",
    "optimise_row",
    "run_chunk",
    "run_task",
    "stability_row",
    "warm_up",
]
