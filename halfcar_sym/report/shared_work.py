"""Independent jobs shared between this process and one spawned helper process.

On two cores the report's robust design (five independent searches and sweeps) runs
beside the paper's sections: the helper takes jobs from the front of the list as soon
as it starts, this process takes what is left from the back once its own sections are
done, so neither waits while the other has work.  The helper is spawned (a fresh
interpreter: nothing is shared but numba's on-disk cache) and runs the same code with
the same seeds, so the results do not depend on which process ran a job
(``tests/test_shared_work.py`` compares a report job's results from both to the last bit).
Leaving the ``with`` block ends the helper, also early (an error, Ctrl-C: before the
caller's staging folder is removed); a helper that cannot be started leaves every job
to this process.
"""

from __future__ import annotations

import multiprocessing
import queue
from collections.abc import Callable, Sequence
from types import TracebackType
from typing import Any

from halfcar_sym.core.errors import ComputationError, InputError

Job = tuple[Callable[..., Any], tuple]
#: Seconds between checks that the helper is still alive while waiting for its results.
POLL_SECONDS = 1.0


def _claim(lock: Any, front: Any, back: Any, from_front: bool) -> int | None:
    """The index of the next job nobody has taken (from the front or the back), or None."""
    with lock:
        if front.value >= back.value:
            return None
        if from_front:
            front.value += 1
            return front.value - 1
        back.value -= 1
        return back.value


def _helper(jobs: Sequence[Job], prepare: Callable[[], None] | None, lock: Any, front: Any, back: Any,
            results: Any) -> None:
    """The helper process: ``prepare()``, then jobs from the front until none is left; each result (or the
    exception it raised) is put on ``results`` as ``(index, ok, value)``."""
    try:
        if prepare is not None:
            prepare()
    except BaseException as error:  # noqa: BLE001 - handed to the parent, raised there
        results.put((-1, False, error))
        return
    while (i := _claim(lock, front, back, True)) is not None:
        fn, args = jobs[i]
        try:
            results.put((i, True, fn(*args)))
        except BaseException as error:  # noqa: BLE001 - handed to the parent, raised there
            results.put((i, False, error))
            return


class SharedJobs:
    """``with SharedJobs(jobs, helpers) as work: ...; work.results()``: each ``fn(*args)`` of ``jobs`` once.

    ``helpers=1`` starts the helper process on entering (``prepare``, if given, runs there first);
    ``helpers=0`` runs every job in this process, in order, when ``results()`` is called.  Functions and
    arguments must be picklable (module-level functions); an exception of a job is raised again by
    ``results()``.
    """

    def __init__(self, jobs: Sequence[Job], helpers: int, prepare: Callable[[], None] | None = None) -> None:
        if helpers not in (0, 1):
            raise InputError(f"helpers {helpers!r}: 0 or 1")
        self._jobs, self._helpers, self._prepare = tuple(jobs), helpers, prepare
        self._process: Any = None

    def __enter__(self) -> SharedJobs:
        if self._helpers:
            ctx = multiprocessing.get_context("spawn")
            self._lock = ctx.Lock()
            self._front, self._back = ctx.RawValue("i", 0), ctx.RawValue("i", len(self._jobs))
            self._queue = ctx.Queue()
            self._process = ctx.Process(target=_helper, daemon=True, name="halfcar-report-helper",
                                        args=(self._jobs, self._prepare, self._lock, self._front, self._back,
                                              self._queue))
            try:
                self._process.start()
            except OSError:  # no process to be had (a limit on processes): every job runs here
                self._helpers, self._process = 0, None
        return self

    @property
    def helpers(self) -> int:
        """1 if a helper process was started, 0 if every job runs in this process (also when none could start)."""
        return self._helpers

    def helper_taken(self) -> int:
        """How many jobs the helper has taken so far (0 without one)."""
        if not self._helpers:
            return 0
        with self._lock:
            return int(self._front.value)

    def results(self, done: Callable[[int, int], None] | None = None) -> list[Any]:
        """Every job's value, in the order of ``jobs``: this process runs those the helper has not taken.

        ``done(k, n)`` is called as each job's value arrives (``k`` of the ``n`` jobs have).
        """
        values: dict[int, Any] = {}

        def arrived(i: int, value: Any) -> None:
            values[i] = value
            if done is not None:
                done(len(values), len(self._jobs))

        if not self._helpers:
            for i, (fn, args) in enumerate(self._jobs):
                arrived(i, fn(*args))
            return [values[i] for i in range(len(self._jobs))]

        def receive(timeout: float) -> bool:
            """One value from the helper if it comes within ``timeout`` s (0: only if it is there)."""
            try:
                i, ok, value = self._queue.get(timeout=timeout) if timeout else self._queue.get_nowait()
            except queue.Empty:
                return False
            if not ok:
                raise value
            arrived(i, value)
            return True

        while receive(0.0):  # what the helper has finished so far
            pass
        while (i := _claim(self._lock, self._front, self._back, False)) is not None:
            fn, args = self._jobs[i]
            arrived(i, fn(*args))
            while receive(0.0):  # and meanwhile
                pass
        while len(values) < len(self._jobs):
            if receive(POLL_SECONDS) or self._process.is_alive():
                continue
            if not receive(POLL_SECONDS):  # what it put on the queue just before it ended has come by now
                raise ComputationError(f"the helper process ended (exit code {self._process.exitcode}) before "
                                       "handing back its results")
        return [values[i] for i in range(len(self._jobs))]

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        if self._process is None:
            return
        if self._process.is_alive():  # after results() it has handed back all it took: nothing is lost
            self._process.terminate()
        self._process.join()
        self._queue.close()
