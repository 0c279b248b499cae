"""Robustness sweeps: the controller ``(g, tau)`` against many sampled vehicles, chunk by chunk (the driver).

``run_sweep`` runs a sweep in named steps:

1. ``plan_sweep``: prepare the folder (``sweep.folder``) and find the chunks
   already on disk (a rerun with the same arguments resumes);
2. ``chunk_tasks``: one small ``ChunkTask`` per missing chunk.  A Sobol sweep
   sends only the chunk's index (each worker draws its own rows, bit for bit
   those of the whole sequence); a Latin hypercube is drawn once here and
   each task carries its rows;
3. ``sweep_results``: the tasks run serially in-process (``client=None``) or
   as dask tasks (``client`` a ``distributed.Client``, a bounded window in
   flight; ``sweep.cluster``), both through ``chunk.run_task``, so the two
   give byte-identical files;
4. ``collect``: each result's file is written (by the worker itself when it
   shares the folder, ``shared_folder``; else here, from the bytes it sent)
   and its summary columns are stored (``summary.ColumnStore``);
5. ``finish``: the summary statistics and histograms from the stored columns,
   and ``summary.json``.

The driver never holds a whole result table: per sample it keeps only the
summary columns (``SweepConfig.summary_columns``; ``stability``: the varied
values, the spectral abscissa, the gain bound and the root count at 8 bytes
each, and ``stable``: ``8 (d + 3) + 1`` bytes for ``d`` varied parameters, 57 MB
for a million samples of 4), plus, for a Latin hypercube only, the sampled
values (``8 d`` bytes).  The summary at the end needs about as much again for
a moment (the ranks of one column at a time, the histograms' finite values).

Files.  ``DIR/sweep.json`` holds the sweep's arguments; ``DIR/chunk-NNNNNN.parquet``
(or ``.csv``) holds samples ``N*M .. N*M + M - 1`` with the columns ``sample``,
every varied parameter under its own name, then the analysis' results
(``chunk`` module).  Each chunk file is written atomically as its chunk
finishes, so a file on disk is complete; a rerun with the same arguments and
``DIR`` computes only the chunks that are missing.  At the end
``summary.json`` and ``hist_*.png`` are written.
"""

from __future__ import annotations

import contextlib
import json
import math
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from halfcar_sym.core.io import write_bytes, write_text
from halfcar_sym.core.loader import Model, load_model
from halfcar_sym.core.params import ParameterError
from halfcar_sym.response.objective import ObjectiveSpec
from halfcar_sym.sweep import summary as sweep_summary
from halfcar_sym.sweep.chunk import (
    SEEKABLE_DESIGNS,
    ChunkResult,
    ChunkTask,
    run_chunk,
    run_task,
    stability_row,
    warm_up,
)
from halfcar_sym.sweep.config import (
    ANALYSES,
    DEFAULT_DELAY_MAX,
    HISTOGRAMS,
    POINT_ANALYSES,
    RESULT_COLUMNS,
    SENSITIVITY_OUTPUT,
    SweepConfig,
    default_chunk,
)
from halfcar_sym.sweep.files import Schema, Table, chunk_name, read_chunk, read_chunks
from halfcar_sym.sweep.folder import MANIFEST, SUMMARY, prepare_folder, remove_leftovers, sweep_folder
from halfcar_sym.sweep.sampling import draw_samples


def nominal_optimum(model: Model, p: np.ndarray, objective: ObjectiveSpec | None = None) -> tuple[float, float]:
    """The default ``(g, tau)`` of a sweep: ``optimise`` at the nominal parameters (its defaults)."""
    from halfcar_sym.response import optimise

    best = optimise.optimise(model, p, objective)
    return float(best.gain), float(best.delay)


def check_folder(out: str | Path, config: SweepConfig) -> None:
    """``OutputError`` or ``ParameterError`` unless ``out`` is new, empty, or holds this very sweep (which resumes)."""
    prepare_folder(Path(out), config.manifest(), create=False)


# ----------------------------------------------------------------------------------------------
# The steps


@dataclass(frozen=True)
class SweepPlan:
    """Where a sweep's files go and which chunks this run computes."""

    folder: Path
    paths: tuple[Path, ...]  # every chunk file, by chunk index
    todo: tuple[int, ...]  # chunks to compute
    skipped: tuple[int, ...]  # chunks already on disk


@dataclass
class SweepResult:
    """A finished sweep: the summary, the files, and which chunks this run computed or found on disk."""

    summary: dict
    files: list[Path]
    computed: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    out: Path | None = None


def plan_sweep(config: SweepConfig, folder: Path) -> SweepPlan:
    """Create (or check) the folder and find the chunk files already there."""
    prepare_folder(folder, config.manifest())
    paths = tuple(folder / chunk_name(i, config.fmt) for i in range(config.n_chunks))
    on_disk = [path.exists() for path in paths]
    todo = tuple(i for i, there in enumerate(on_disk) if not there)
    return SweepPlan(folder, paths, todo, tuple(i for i, there in enumerate(on_disk) if there))


def chunk_tasks(config: SweepConfig, plan: SweepPlan, workers_write: bool) -> Iterator[tuple[int, tuple]]:
    """``(index, (ChunkTask,))`` for every chunk to compute, made as they are sent."""
    values = None if config.design in SEEKABLE_DESIGNS else draw_samples(config.vary, config.samples, config.seed,
                                                                         config.design)
    for i in plan.todo:
        start, stop = config.chunk_range(i)
        rows = None if values is None else values[start:stop]
        yield i, (ChunkTask(config, i, rows, str(plan.paths[i]) if workers_write else None),)


@contextlib.contextmanager
def sweep_results(
    config: SweepConfig, tasks: Iterator[tuple[int, tuple]], client: object | None, window: int | None
) -> Iterator[Iterator[ChunkResult]]:
    """The results of ``tasks`` as they finish: in this process, or on the cluster of ``client``.

    On a cluster the warm-up plugin is registered first and removed at the
    end; unfinished tasks are cancelled if the caller stops early.
    """
    if client is None:
        yield (run_task(*args) for _, args in tasks)
        return
    from halfcar_sym.sweep.cluster import WarmKernels, map_chunks, unwarm_workers, warm_workers

    plugin = WarmKernels(config.model, config.analysis, config.gain, config.delay, config.delay_max,
                         module_text(config.model), config.compiled)
    warm_workers(client, plugin)  # type: ignore[arg-type]
    results = map_chunks(client, run_task, tasks, f"halfcar-sweep-{uuid.uuid4().hex[:12]}", window)  # type: ignore
    try:
        yield (result for _, result in results)
    finally:
        results.close()
        unwarm_workers(client)  # type: ignore[arg-type]


def module_text(model: str) -> str | None:
    """The generated module of a ``cached:`` model, to ship to the workers (``None`` for a shipped model)."""
    from halfcar_sym.core.cache import CACHED_PREFIX

    if not model.startswith(CACHED_PREFIX):
        return None
    return Path(load_model(model).kernels.__file__).read_text(encoding="utf-8")


def collect(
    config: SweepConfig, plan: SweepPlan, results: Iterator[ChunkResult], store: sweep_summary.ColumnStore,
    progress: Callable[[int, int], None] | None,
) -> list[int]:
    """Write each result's file (unless its worker did) and store its summary columns; the chunks done."""
    computed: list[int] = []
    for result in results:
        if result.data is not None:
            write_bytes(plan.paths[result.index], result.data)
        store.add(config.chunk_range(result.index)[0], result.summary)
        computed.append(result.index)
        if progress is not None:
            progress(len(plan.skipped) + len(computed), config.n_chunks)
    return computed


def store_skipped(config: SweepConfig, plan: SweepPlan, store: sweep_summary.ColumnStore) -> None:
    """Read the summary columns of the chunks already on disk."""
    for i in plan.skipped:
        store.add(config.chunk_range(i)[0], read_chunk(plan.paths[i], config.schema, config.summary_columns))


def finish(config: SweepConfig, table: Table, folder: Path, keep: bool, histograms: bool = True
           ) -> tuple[dict, list[Path]]:
    """Summary statistics over every sample (``table``: the summary columns), and (``keep`` and ``histograms``)
    the histograms."""
    analysis = config.analysis
    summary = {
        "model": config.model,
        "analysis": analysis,
        "gain": config.gain if analysis in POINT_ANALYSES else None,
        "delay": config.delay if analysis in POINT_ANALYSES else None,
        "vary": [s.describe() for s in config.vary],
        "design": config.design,
        "seed": config.seed,
        "chunks": config.n_chunks,
        **sweep_summary.summarise(table, config.varied, SENSITIVITY_OUTPUT[analysis]),
    }
    if analysis in POINT_ANALYSES:
        finite = np.isfinite(table["spectral_abscissa"])
        by_count = table["unstable_roots"] == 0
        summary["verdict_disagreements"] = int(np.count_nonzero(finite & (by_count != table["stable"])))
    files: list[Path] = []
    if keep:
        files = [folder / chunk_name(i, config.fmt) for i in range(config.n_chunks)]
        if histograms:
            files += sweep_summary.write_histograms(table, folder, HISTOGRAMS[analysis])
        files.append(folder / SUMMARY)
    summary["files"] = [str(f) for f in files]
    return summary, files


def run_sweep(
    config: SweepConfig,
    out: str | Path | None = None,
    client: object | None = None,
    progress: Callable[[int, int], None] | None = None,
    window: int | None = None,
    shared_folder: bool = False,
    histograms: bool = True,
) -> SweepResult:
    """Run (or resume) a sweep; write chunk files, ``summary.json`` and histograms into ``out``.

    ``client``: a ``distributed.Client`` (one task per chunk; the warm-up
    plugin is registered on it) or ``None`` (serial, in this process).
    ``shared_folder``: the cluster's workers see ``out`` at the same path (a
    ``LocalCluster``, or a shared filesystem), so each writes its own chunk
    files; otherwise they send the files' bytes and this process writes them.
    ``out=None`` uses a temporary folder that is removed at the end (no files
    are kept).  ``progress(done, total)`` is called after each chunk is written;
    an exception it raises stops the sweep with the finished chunks kept
    (with ``shared_folder``, chunks already running may still land, each complete).
    ``histograms=False``: no histogram figures (a caller that reads the chunks only; 0.3-0.6 s a figure).
    """
    t0 = time.perf_counter()
    with sweep_folder(out) as folder:
        plan = plan_sweep(config, folder)
        kinds = dict(config.schema)
        store = sweep_summary.ColumnStore(config.samples, {c: kinds[c] for c in config.summary_columns})
        store_skipped(config, plan, store)
        tasks = chunk_tasks(config, plan, workers_write=client is None or shared_folder)
        with sweep_results(config, tasks, client, window) as results:
            computed = collect(config, plan, results, store, progress)
        remove_leftovers(folder, config.manifest())  # a worker killed while it wrote a chunk file
        summary, files = finish(config, store.table(), folder, keep=out is not None, histograms=histograms)
    summary.update(
        {"computed_chunks": len(computed), "skipped_chunks": len(plan.skipped), "seconds": time.perf_counter() - t0}
    )
    if out is not None:
        write_text(Path(out) / SUMMARY, json.dumps(_json_ready(summary), indent=2, allow_nan=False) + "\n")
    return SweepResult(summary=summary, files=files, computed=computed, skipped=list(plan.skipped),
                       out=Path(out) if out is not None else None)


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
    "DEFAULT_DELAY_MAX",
    "RESULT_COLUMNS",
    "SweepConfig",
    "SweepPlan",
    "SweepResult",
    "check_folder",
    "default_chunk",
    "nominal_optimum",
    "read_results",
    "run_chunk",
    "run_sweep",
    "stability_row",
    "warm_up",
]
