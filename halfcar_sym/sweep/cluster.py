"""The dask.distributed side of a sweep: the cluster, the per-worker warm-up, chunks in flight.

A ``LocalCluster`` is started with one thread per worker process and
``NUMBA_NUM_THREADS=1`` (and single-threaded BLAS) in each worker's
environment, so ``K`` workers use ``K`` cores and no more, and with the dask
settings of ``LOCAL_CLUSTER_CONFIG`` (no profiler in the workers, slower
monitors).  On an existing cluster (``scheduler=ADDRESS``) nothing about the
cluster is changed; the warm-up plugin sets numba's thread count to 1 in each
worker it runs on.  This module imports the worker side (``sweep.chunk``),
never the driver (``sweep.run``).

``map_chunks`` keeps a bounded window of chunk tasks in flight and yields each
result as it finishes.  A worker that dies is replaced (by its nanny); the
scheduler reruns its tasks elsewhere, and every chunk's result is yielded
exactly once, whatever ran twice.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import os
import signal
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import dask
from distributed import Client, LocalCluster, WorkerPlugin, as_completed

#: Environment of every LocalCluster worker process: one thread for numba and BLAS.
WORKER_ENV = {
    "NUMBA_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}


#: dask settings of a LocalCluster (scheduler and nannies in this process, workers in their own): no
#: statistical profiler in the workers (it takes the GIL every 10 ms beside the running chunk, about 15 % of
#: a worker's time here), and the event-loop tick, system and memory monitors at a slower pace.  Measured on
#: 2 cores: the driver's idle CPU drops from 5-6 % of a core to 1.3-1.6 %, a sample from 69-74 us to 57-59 us.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}


class SchedulerUnreachable(OSError):
    """The scheduler at the given address did not answer within the connect timeout."""


class WorkerSetupError(RuntimeError):
    """The cluster's workers could not load halfcar-sym's kernels (e.g. the package is not installed there)."""


class WarmKernels(WorkerPlugin):
    """Per worker, once (and again on a replacement worker): one thread, kernels compiled or loaded."""

    name = "halfcar-sweep-warm-kernels"

    def __init__(self, model: str, analysis: str, gain: float, delay: float, delay_max: float,
                 module_text: str | None = None, compiled: bool = True) -> None:
        self.model, self.analysis = model, analysis
        self.gain, self.delay, self.delay_max = gain, delay, delay_max
        self.module_text = module_text  # a model file's generated module, installed into each worker's cache
        self.compiled = compiled  # False: the sweep's passes run interpreted, nothing to compile

    def setup(self, worker: Any = None) -> None:
        import numba

        numba.set_num_threads(1)
        from halfcar_sym.sweep.chunk import warm_up

        if self.module_text is not None:
            from halfcar_sym.core.cache import install_module

            install_module(self.model, self.module_text)

        warm_up(self.model, self.analysis, self.gain, self.delay, self.delay_max, self.compiled)
        with contextlib.suppress(ImportError):  # the Parquet writer, imported once here rather than in a task
            import pyarrow.parquet  # noqa: F401


def dask_setup(worker: Any = None) -> None:
    """Preload of every LocalCluster worker: ignore Ctrl-C.

    Ctrl-C in a terminal reaches the whole process group; the command that
    started the cluster handles it and shuts the workers down, so they need
    not (and would only print tracebacks).  Preloads run in the worker
    process's main thread, where a signal handler can be set.
    """
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def connect(workers: int | None = None, scheduler: str | None = None, timeout: float = 5.0) -> Iterator[Client]:
    """A client of an existing scheduler (``scheduler``) or of a LocalCluster with ``workers`` processes.

    The LocalCluster is started here and shut down on exit; an existing cluster
    is left running.  ``SchedulerUnreachable`` if ``scheduler`` does not answer
    within ``timeout`` seconds.
    """
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise SchedulerUnreachable(
                f"cannot reach the scheduler at {scheduler} within {timeout:g} s: {reason}"
            ) from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    with dask.config.set(LOCAL_CLUSTER_CONFIG):  # read when the scheduler and the nannies start
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            scheduler_kwargs={"dashboard_address": ":0"},  # HTTP endpoint on a free port (no clash on 8787)
            silence_logs=logging.ERROR,
            env=dict(WORKER_ENV),
            preload=[__name__],
            # A nanny hands its config to every worker it starts, a replacement too; its own copy is shallow
            # (it would see the settings undone when this block ends), so give it a deep one.
            config=copy.deepcopy(dask.config.config),
        )
    try:
        client = Client(cluster, set_as_default=False)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def warm_workers(client: Client, plugin: WarmKernels) -> None:
    """Register the warm-up plugin (it runs on every worker now and on every worker that joins later)."""
    try:
        client.register_plugin(plugin)
    except Exception as exc:  # whatever a worker raised while importing or running the kernels
        with contextlib.suppress(Exception):
            client.unregister_worker_plugin(plugin.name)
        raise WorkerSetupError(
            f"the cluster's workers could not run the {plugin.model} kernels ({type(exc).__name__}: {exc}); "
            "is halfcar-sym installed on them?"
        ) from None


def _warm_after(_first: None, plugin: WarmKernels) -> None:
    """``plugin.setup()`` once the first worker's warm-up (the argument) is done."""
    plugin.setup()


def start_warming(client: Client, plugin: WarmKernels, one_first: bool = False) -> list:
    """Start ``plugin``'s warm-up on every worker now, as one task each, and return at once (the futures;
    keep them while the warm-up should go on).

    For the seconds this process spends before the sweep (the nominal optimum): the workers compile or
    load the kernels meanwhile, so the plugin's own warm-up finds them ready.  Compilation depends on the
    argument types only, so any point will do.  ``one_first``: the other workers start when the first is
    done, for workers that share one numba cache (a LocalCluster): they load what it compiled instead of
    compiling it again beside it, and leave the cores to this process meanwhile.  A failure here is left
    to the plugin to report.
    """
    workers = list(client.scheduler_info().get("workers", {}))
    if not one_first or len(workers) < 2:
        return [client.submit(plugin.setup, workers=[w], allow_other_workers=False, pure=False) for w in workers]
    first = client.submit(plugin.setup, workers=[workers[0]], allow_other_workers=False, pure=False)
    return [first, *(client.submit(_warm_after, first, plugin, workers=[w], allow_other_workers=False, pure=False)
                     for w in workers[1:])]


def unwarm_workers(client: Client) -> None:
    """Remove the warm-up plugin again (a cluster that was there before is left as it was found)."""
    with contextlib.suppress(Exception):
        client.unregister_worker_plugin(WarmKernels.name)


def total_threads(client: Client) -> int:
    """Worker threads in the cluster now (at least 1)."""
    return max(1, sum(client.nthreads().values()))


def map_chunks(
    client: Client,
    fn: Callable[..., Any],
    tasks: Iterable[tuple[int, tuple]],
    prefix: str,
    window: int | None = None,
) -> Iterator[tuple[int, Any]]:
    """Run ``fn(*args)`` for each ``(index, args)`` on the cluster; yield ``(index, result)`` as they finish.

    At most ``window`` tasks (default: twice the cluster's threads, at least 4)
    are in flight; task keys are ``f"{prefix}-{index:06d}"`` (make ``prefix`` unique per run).  Unfinished tasks are
    cancelled if the caller stops early.
    """
    window = window or max(4, 2 * total_threads(client))
    pending = iter(tasks)
    live: dict[str, tuple[int, Any]] = {}
    running = as_completed(loop=client.loop)

    def submit_next() -> bool:
        try:
            index, args = next(pending)
        except StopIteration:
            return False
        future = client.submit(fn, *args, key=f"{prefix}-{index:06d}")
        live[future.key] = (index, future)
        running.add(future)
        return True

    for _ in range(window):
        if not submit_next():
            break
    try:
        for future in running:
            index, _ = live.pop(future.key)
            result = future.result()
            future.release()
            yield index, result
            submit_next()
    finally:
        if live:
            client.cancel([future for _, future in live.values()])

__all__ = [
    "LOCAL_CLUSTER_CONFIG",
    "WORKER_ENV",
    "SchedulerUnreachable",
    "WarmKernels",
    "WorkerSetupError",
    "connect",
    "map_chunks",
    "total_threads",
    "start_warming",
    "unwarm_workers",
    "warm_workers",
]
