"""``report.shared_work``: jobs shared with a spawned helper run once each, results in order, the same in
either process; errors come back; leaving early ends the helper."""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import pytest

from halfcar_sym.core.errors import ComputationError, InputError
from halfcar_sym.report.robust_design_section import paper_nominal_job
from halfcar_sym.report.shared_work import SharedJobs

WAIT_SECONDS = 120.0  # a spawned interpreter on a loaded machine: generous


def _once(marker: str, seconds: float) -> int:
    """Create ``marker`` (fails if a job ran twice), sleep, return this process's id."""
    Path(marker).open("x").close()
    time.sleep(seconds)
    return os.getpid()


def _until(condition, what: str) -> None:
    end = time.monotonic() + WAIT_SECONDS
    while not condition():
        assert time.monotonic() < end, what
        time.sleep(0.05)


def test_every_job_once_in_order_and_both_processes_work(tmp_path):
    jobs = [(_once, (str(tmp_path / f"job{i}"), 0.2)) for i in range(12)] + [(math.factorial, (20,))]
    arrived = []
    with SharedJobs(jobs, 1) as work:
        assert work.helpers == 1
        _until(lambda: work.helper_taken() >= 1, "the helper took no job")
        values = work.results(lambda k, n: arrived.append((k, n)))
    assert arrived == [(k, 13) for k in range(1, 14)]
    assert values[-1] == 2432902008176640000
    pids = set(values[:-1])
    assert os.getpid() in pids and len(pids) == 2  # this process took jobs from the back, the helper from the front
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"job{i}" for i in range(12))


def test_without_a_helper_every_job_runs_here(tmp_path):
    jobs = [(_once, (str(tmp_path / f"job{i}"), 0.0)) for i in range(3)]
    arrived = []
    with SharedJobs(jobs, 0) as work:
        assert work.helpers == 0 and work.helper_taken() == 0
        assert work.results(lambda k, n: arrived.append((k, n))) == [os.getpid()] * 3
    assert arrived == [(1, 3), (2, 3), (3, 3)]
    with pytest.raises(InputError):
        SharedJobs(jobs, 2)


def test_an_error_of_a_job_is_raised_wherever_it_ran(tmp_path):
    jobs = [(math.factorial, (-1,)), (_once, (str(tmp_path / "slow"), 1.0))]
    with pytest.raises(ValueError, match="negative"):
        with SharedJobs(jobs, 1) as work:
            work.results()


def test_leaving_early_ends_the_helper(tmp_path):
    jobs = [(_once, (str(tmp_path / f"long{i}"), 600.0)) for i in range(2)]
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        with SharedJobs(jobs, 1) as work:
            _until(lambda: work.helper_taken() >= 1, "the helper took no job")
            raise KeyboardInterrupt
    assert time.monotonic() - start < WAIT_SECONDS
    assert not work._process.is_alive()


def test_the_report_job_gives_the_same_numbers_in_the_helper():
    """The robust design section's nominal row (a search and a 2000-car sweep): the helper's result (job 0) and
    this process's (job 1) are equal to the last bit, so the report does not depend on where a job ran."""
    with SharedJobs([(paper_nominal_job, ())] * 2, 1) as work:
        _until(lambda: work.helper_taken() >= 1, "the helper took no job")
        (there, there_check), (here, here_check) = work.results()
    assert (there.gain, there.delay, there.objective, there.spectral_abscissa) == \
        (here.gain, here.delay, here.objective, here.spectral_abscissa)
    assert (there_check.stable, there_check.samples, there_check.ci95) == \
        (here_check.stable, here_check.samples, here_check.ci95)
    assert there_check.failing.tobytes() == here_check.failing.tobytes()


def _die() -> None:
    os._exit(7)  # as an out-of-memory kill would: no exception, no result


def test_a_helper_that_dies_is_a_computation_error(tmp_path):
    jobs = [(_die, ()), (_once, (str(tmp_path / "here"), 0.0))]
    with pytest.raises(ComputationError, match="exit code 7"):
        with SharedJobs(jobs, 1) as work:
            _until(lambda: work.helper_taken() >= 1, "the helper took no job")  # job 0: the helper's
            work.results()
