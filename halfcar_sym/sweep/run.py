"""Robustness sweeps: the controller ``(g, tau)`` against many sampled vehicles, chunk by chunk.

The work of one chunk is a pure function, ``run_chunk(model name, parameter
rows, g, tau, analysis, delay_max)``, of plain values: it loads the generated
kernels by name (numpy, scipy and numba only; no SymPy) and returns a table of
per-sample results.  The same function runs serially in-process
(``client=None``) or as one dask task per chunk (``client`` a
``distributed.Client``), so the two give bit-identical results.

Analyses (per sample, parameters ``p``):

* ``stability`` at the sweep's ``(g, tau)``: ``spectral_abscissa`` (1/s, the
  rightmost root), ``rightmost_frequency`` (its imaginary part, rad/s, >= 0),
  ``unstable_roots`` (the count of roots in ``Re s >= 0`` by D-subdivision,
  which the roots are checked against), ``stable`` (that count is 0); ``gain_bound`` (N/m,
  the delay-independent bound: the smallest ``|g|`` on a crossing curve); the
  ``stable_delay_intervals`` at ``g`` up to ``delay_max`` (s; default
  ``max(0.2 s, 2 tau)``) and the one that holds ``tau`` (``delay_interval_lo`` .. ``delay_interval_hi``, ``nan`` if
  none).
* ``optimise``: ``(g, tau)`` re-optimised for the sample
  (``optimise.optimise`` with the sweep's ``objective``, by default the
  library's, and the default search settings): ``gain``, ``delay``,
  ``objective``, ``passive_objective``, ``improvement_percent``,
  ``spectral_abscissa`` at the optimum, ``stable`` (a verified optimum was
  found), and ``gain_bound``.

A chunk's ``stability`` rows are computed in one compiled pass
(``sweep_stability.stability_rows``: roots followed from the delay-free limit
and verified by exact counts); a sample that pass cannot verify goes through
``stability_row`` (collocation, ``roots.rightmost_roots``), with the same
results to rounding.

A sample whose analysis fails (roots that do not converge, no feasible
optimum) gets ``nan`` results and ``stable = false``; the summary counts them
as ``failed_samples``.

Files.  ``DIR/sweep.json`` holds the sweep's arguments; ``DIR/chunk-NNNNNN.parquet``
(or ``.csv``) holds samples ``N*M .. N*M + M - 1`` with the columns ``sample``,
every varied parameter under its own name, then the analysis' results.  Each
chunk file is written atomically as its chunk finishes, so a file on disk is
complete; a rerun with the same arguments and ``DIR`` computes only the chunks
that are missing.  At the end ``summary.json`` and ``hist_*.png`` are written.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import tempfile
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from halfcar_sym import __version__
from halfcar_sym.core import limits
from halfcar_sym.core.errors import ComputationError, OutputError
from halfcar_sym.core.io import write_text
from halfcar_sym.core.loader import Model, load_model
from halfcar_sym.core.params import ParameterError
from halfcar_sym.response.objective import ObjectiveSpec
from halfcar_sym.stability import chart, crossing, roots
from halfcar_sym.sweep import summary as sweep_summary
from halfcar_sym.sweep.files import Schema, Table, chunk_name, intervals_column, read_chunks, write_chunk
from halfcar_sym.sweep.sampling import VarySpec, draw_samples, parameter_rows
from halfcar_sym.sweep.stability import holding_interval, stability_rows

ANALYSES = ("stability", "optimise")
DEFAULT_CHUNK = 1000
DEFAULT_DELAY_MAX = 0.2  # s
MANIFEST = "sweep.json"
SUMMARY = "summary.json"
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
SENSITIVITY_OUTPUT = {"stability": "spectral_abscissa", "optimise": "objective"}
#: Histograms written at the end: column -> axis label.
HISTOGRAMS = {
    "stability": {"spectral_abscissa": "spectral abscissa (1/s)", "gain_bound": "delay-independent gain bound (N/m)"},
    "optimise": {
        "gain": "re-optimised gain g (N/m)",
        "delay": "re-optimised delay tau (s)",
        "objective": "objective J at the optimum",
        "gain_bound": "delay-independent gain bound (N/m)",
    },
}
#: Exceptions that mark one sample as failed instead of stopping the sweep.
SAMPLE_FAILURES: tuple[type[BaseException], ...] = (ComputationError, np.linalg.LinAlgError)


# ----------------------------------------------------------------------------------------------
# Per-sample and per-chunk work (pure; what a worker runs)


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


def optimise_row(model: Model, p: np.ndarray, g: float, tau: float, delay_max: float,
                 objective: ObjectiveSpec | None = None) -> dict:
    """The ``optimise`` results of one sample: ``(g, tau)`` re-optimised for ``objective`` (``g``, ``tau`` unused)."""
    from halfcar_sym.response import optimise

    bound = gain_bound(model, p)
    try:
        best = optimise.optimise(model, p, objective)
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


ROW_FUNCTIONS: dict[str, Callable[..., dict]] = {"stability": stability_row, "optimise": optimise_row}


def _failed(analysis: str) -> dict:
    blank = {"float": math.nan, "bool": False, "int": -1, "intervals": []}
    return {name: blank[kind] for name, kind in RESULT_COLUMNS[analysis]}


def run_chunk(
    model_name: str, rows: np.ndarray, g: float, tau: float, analysis: str = "stability",
    delay_max: float = DEFAULT_DELAY_MAX, objective: ObjectiveSpec | None = None,
) -> Table:
    """Results of ``analysis`` for every parameter row (``rows``: samples x model parameters).

    A pure function of its arguments; the columns are ``RESULT_COLUMNS[analysis]``.
    ``objective`` is the ``optimise`` analysis' J (``None``: the library's default).
    """
    model = load_model(model_name)
    row_fn = ROW_FUNCTIONS[analysis]
    if analysis == "optimise":
        row_fn = functools.partial(row_fn, objective=objective)
    rows = np.asarray(rows, dtype=np.float64)
    if analysis == "stability":  # one compiled pass; rows it cannot verify go through stability_row
        out = stability_rows(model, rows, g, tau, delay_max,
                             lambda p: _sample(row_fn, model, p, g, tau, delay_max, analysis))
    else:
        out = [_sample(row_fn, model, np.ascontiguousarray(r), g, tau, delay_max, analysis) for r in rows]
    table: Table = {}
    for name, kind in RESULT_COLUMNS[analysis]:
        values = [o[name] for o in out]
        if kind == "intervals":
            table[name] = intervals_column(values)
        else:
            table[name] = np.array(values, dtype={"float": np.float64, "bool": np.bool_, "int": np.int64}[kind])
    return table


def _sample(row_fn: Callable[..., dict], model: Model, p: np.ndarray, g: float, tau: float, delay_max: float,
            analysis: str) -> dict:
    try:
        return row_fn(model, p, g, tau, delay_max)
    except SAMPLE_FAILURES:
        return _failed(analysis)


def warm_up(model_name: str, analysis: str, g: float, tau: float, delay_max: float) -> None:
    """Compile (or load from numba's cache) every kernel ``analysis`` uses, with one nominal sample."""
    model = load_model(model_name)
    run_chunk(model_name, model.defaults[None, :], g, tau, analysis, delay_max)


# ----------------------------------------------------------------------------------------------
# The sweep's arguments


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
    chunk: int = DEFAULT_CHUNK
    delay_max: float | None = None  # s; None: max(DEFAULT_DELAY_MAX, 2 * delay)
    fmt: str = "parquet"
    objective: ObjectiveSpec | None = None  # J of the optimise analysis (None: the library's default)

    def __post_init__(self) -> None:
        if self.delay_max is None:
            object.__setattr__(self, "delay_max", max(DEFAULT_DELAY_MAX, 2.0 * float(self.delay)))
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
            "gain": self.gain if self.analysis == "stability" else None,
            "delay": self.delay if self.analysis == "stability" else None,
            "delay_max": self.delay_max if self.analysis == "stability" else None,
            "chunk": self.chunk,
            "format": self.fmt,
            "columns": [list(c) for c in self.schema],
        }
        if self.analysis == "optimise":
            manifest["objective"] = (self.objective or ObjectiveSpec()).for_model(model).as_json()
        return manifest


def nominal_optimum(model: Model, p: np.ndarray, objective: ObjectiveSpec | None = None) -> tuple[float, float]:
    """The default ``(g, tau)`` of a sweep: ``optimise`` of ``objective`` at the nominal parameters."""
    from halfcar_sym.response import optimise

    best = optimise.optimise(model, p, objective)
    return float(best.gain), float(best.delay)


# ----------------------------------------------------------------------------------------------
# The driver


@dataclass
class SweepResult:
    """A finished sweep: the summary, the files, and which chunks this run computed or found on disk."""

    summary: dict
    files: list[Path]
    computed: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    out: Path | None = None


def check_folder(out: str | Path, config: SweepConfig) -> None:
    """``OutputError`` or ``ParameterError`` unless ``out`` is new, empty, or holds this very sweep (which resumes)."""
    _prepare_folder(Path(out), config.manifest(), create=False)


def _own_names(manifest: dict) -> set[str]:
    """The names a sweep with ``manifest`` writes into its folder."""
    n_chunks = -(-int(manifest["samples"]) // int(manifest["chunk"]))
    names = {MANIFEST, SUMMARY, *(chunk_name(i, manifest["format"]) for i in range(n_chunks))}
    return names | {f"hist_{column}.png" for column in HISTOGRAMS[manifest["analysis"]]}


def _leftover(name: str, own: set[str]) -> bool:
    """Whether ``name`` is the temporary file of an atomic write of ``own`` that a killed run left behind."""
    return name.startswith(".") and name.endswith(".tmp") and name[1:].rsplit(".", 2)[0] in own


def _prepare_folder(folder: Path, manifest: dict, create: bool = True) -> None:
    """Create ``folder`` with its manifest, or check that the folder holds this sweep and nothing else.

    With ``create``, temporary files that a killed run left behind are removed.
    """
    path = folder / MANIFEST
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"out {folder} is not a folder")
    if path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ParameterError(f"out {folder}: unreadable {MANIFEST} ({exc})") from None
        if old != manifest:
            diff = sorted(k for k in set(old) | set(manifest) if old.get(k) != manifest.get(k))
            raise ParameterError(
                f"out {folder} holds a different sweep ({', '.join(diff)} differ); use another out folder or remove it"
            )
        own = _own_names(manifest)
        names = sorted(p.name for p in folder.iterdir())
        foreign = [n for n in names if n not in own and not _leftover(n, own)]
        if foreign:
            more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
            raise OutputError(f"out {folder} holds {foreign[0]}{more}, which this sweep did not write; "
                              "move it away or use another out folder")
        if create:
            for name in names:
                if name not in own:
                    (folder / name).unlink(missing_ok=True)
        return
    if folder.exists() and any(folder.iterdir()):
        raise OutputError(f"out {folder} exists, is not empty and holds no {MANIFEST}; use another folder")
    if create:
        write_text(path, json.dumps(manifest, indent=2) + "\n")


@contextlib.contextmanager
def _folder(out: str | Path | None) -> Iterator[Path]:
    if out is not None:
        yield Path(out)
        return
    with tempfile.TemporaryDirectory(prefix="halfcar-sweep-") as tmp:
        yield Path(tmp)


def _chunk_tasks(config: SweepConfig, values: np.ndarray, todo: Sequence[int]) -> Iterator[tuple[int, tuple]]:
    nominal = np.array(config.nominal, dtype=np.float64)
    indices = [s.index for s in config.vary]
    for i in todo:
        start, stop = config.chunk_range(i)
        rows = parameter_rows(nominal, indices, values[start:stop])
        yield i, (config.model, rows, config.gain, config.delay, config.analysis, config.delay_max, config.objective)


def _serial(tasks: Iterator[tuple[int, tuple]]) -> Iterator[tuple[int, Table]]:
    for i, args in tasks:
        yield i, run_chunk(*args)


def run_sweep(
    config: SweepConfig,
    out: str | Path | None = None,
    client: object | None = None,
    progress: Callable[[int, int], None] | None = None,
    window: int | None = None,
) -> SweepResult:
    """Run (or resume) a sweep; write chunk files, ``summary.json`` and histograms into ``out``.

    ``client``: a ``distributed.Client`` (one task per chunk; the warm-up
    plugin is registered on it) or ``None`` (serial, in this process).
    ``out=None`` uses a temporary folder that is removed at the end (no files
    are kept).  ``progress(done, total)`` is called after each chunk is written;
    an exception it raises stops the sweep with the finished chunks kept.
    """
    t0 = time.perf_counter()
    values = draw_samples(config.vary, config.samples, config.seed, config.design)
    computed: list[int] = []
    with _folder(out) as folder:
        _prepare_folder(folder, config.manifest())
        paths = [folder / chunk_name(i, config.fmt) for i in range(config.n_chunks)]
        on_disk = {i for i, path in enumerate(paths) if path.exists()}
        todo = [i for i in range(config.n_chunks) if i not in on_disk]
        skipped = sorted(on_disk)
        tasks = _chunk_tasks(config, values, todo)
        if client is None:
            results = _serial(tasks)
        else:
            from halfcar_sym.sweep.cluster import WarmKernels, map_chunks, warm_workers

            warm_workers(client, WarmKernels(config.model, config.analysis, config.gain, config.delay,
                                             config.delay_max))  # type: ignore[arg-type]
            results = map_chunks(client, run_chunk, tasks, f"halfcar-sweep-{uuid.uuid4().hex[:12]}", window)
        done = len(skipped)
        try:
            for i, result in results:
                start, stop = config.chunk_range(i)
                table: Table = {"sample": np.arange(start, stop, dtype=np.int64)}
                for k, name in enumerate(config.varied):
                    table[name] = values[start:stop, k].copy()
                table.update(result)
                write_chunk(paths[i], config.schema, table, config.fmt)
                computed.append(i)
                done += 1
                if progress is not None:
                    progress(done, config.n_chunks)
        finally:
            close = getattr(results, "close", None)
            if close is not None:
                close()
            if client is not None:  # leave an existing cluster as it was found (its workers stay warm)
                with contextlib.suppress(Exception):
                    client.unregister_worker_plugin(WarmKernels.name)  # type: ignore[attr-defined]
        summary, files = _finish(config, folder, paths, keep=out is not None)
    summary.update(
        {
            "computed_chunks": len(computed),
            "skipped_chunks": len(skipped),
            "seconds": time.perf_counter() - t0,
        }
    )
    if out is not None:
        write_text(Path(out) / SUMMARY, json.dumps(_json_ready(summary), indent=2, allow_nan=False) + "\n")
    return SweepResult(summary=summary, files=files, computed=computed, skipped=skipped,
                       out=Path(out) if out is not None else None)


def _finish(config: SweepConfig, folder: Path, paths: list[Path], keep: bool) -> tuple[dict, list[Path]]:
    """Summary statistics over every chunk file, and the histograms."""
    analysis = config.analysis
    wanted = ["stable", "spectral_abscissa", "gain_bound", *config.varied, SENSITIVITY_OUTPUT[analysis]]
    wanted += [c for c in HISTOGRAMS[analysis] if c not in wanted]
    if analysis == "stability":
        wanted.append("unstable_roots")
    table = read_chunks(paths, config.schema, list(dict.fromkeys(wanted)))
    summary = {
        "model": config.model,
        "analysis": analysis,
        "gain": config.gain if analysis == "stability" else None,
        "delay": config.delay if analysis == "stability" else None,
        "vary": [s.describe() for s in config.vary],
        "design": config.design,
        "seed": config.seed,
        "chunks": config.n_chunks,
        **sweep_summary.summarise(table, config.varied, SENSITIVITY_OUTPUT[analysis]),
    }
    if analysis == "stability":
        finite = np.isfinite(table["spectral_abscissa"])
        by_count = table["unstable_roots"] == 0
        summary["verdict_disagreements"] = int(np.count_nonzero(finite & (by_count != table["stable"])))
    files: list[Path] = []
    if keep:
        files = list(paths)
        files += sweep_summary.write_histograms(table, folder, HISTOGRAMS[analysis])
        files.append(folder / SUMMARY)
    summary["files"] = [str(f) for f in files]
    return summary, files


def _json_ready(obj: object) -> object:
    if isinstance(obj, dict):
        return {k: _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_ready(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def read_results(out: str | Path, columns: Sequence[str] | None = None) -> Table:
    """Every chunk table of a sweep folder, concatenated in sample order (from its ``sweep.json``)."""
    folder = Path(out)
    manifest = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    schema: Schema = tuple((str(n), str(k)) for n, k in manifest["columns"])
    n_chunks = -(-int(manifest["samples"]) // int(manifest["chunk"]))
    paths = [folder / chunk_name(i, manifest["format"]) for i in range(n_chunks)]
    missing = [p.name for p in paths if not p.exists()]
    if missing:
        raise ParameterError(f"{folder}: {len(missing)} chunk file(s) missing (first {missing[0]}); rerun to resume")
    return read_chunks(paths, schema, columns)


__all__ = [
    "ANALYSES",
    "DEFAULT_CHUNK",
    "DEFAULT_DELAY_MAX",
    "RESULT_COLUMNS",
    "SweepConfig",
    "SweepResult",
    "check_folder",
    "nominal_optimum",
    "read_results",
    "run_chunk",
    "run_sweep",
    "stability_row",
    "warm_up",
]
