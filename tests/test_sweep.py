"""Robustness sweeps on a real dask.distributed LocalCluster (2 worker processes, 1 thread each).

Each test checks numbers against an independent source: the serial in-process
run, the spectral abscissa and the root count at the nominal parameters,
closed forms (the ``s = 0`` boundary ``g = -ke``, binomial tails, the crossing
curve ``|P(i w) / Q(i w)|`` on a dense grid) or SciPy's own statistics.
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy.stats import binom, rankdata, spearmanr

from halfcar_sym import load_model
from halfcar_sym.cli import main as cli_main
from halfcar_sym.core.errors import OutputError
from halfcar_sym.core.params import ParameterError
from halfcar_sym.stability import chart, roots
from halfcar_sym.sweep import sensitivity
from halfcar_sym.sweep.chunk import ChunkTask, chunk_values
from halfcar_sym.sweep.cluster import connect  # dask.distributed is a test dependency: no skip
from halfcar_sym.sweep.files import chunk_name, intervals_column, read_chunk, write_chunk
from halfcar_sym.sweep.run import SweepConfig, read_results, run_chunk, run_sweep
from halfcar_sym.sweep.sampling import draw_samples, parse_vary
from halfcar_sym.sweep.summary import clopper_pearson
from tests.cli_helpers import run_cli

MODEL = load_model("halfcar")
P0 = MODEL.defaults
# Below -ke = -150000 N/m a real root crosses s = 0, so with ke varied +-20 % the verdict is mixed.
GAIN, DELAY = -140000.0, 0.01
VARY = ["ke=+-20%", "me=+-20%", "mc=+-10%"]


def config(samples: int = 48, chunk: int = 6, vary=VARY, gain=GAIN, delay=DELAY, fmt="parquet", seed=0,
           design="sobol"):
    specs = parse_vary(vary, MODEL, P0)
    return SweepConfig("halfcar", tuple(P0), specs, samples, gain, delay, seed=seed, chunk=chunk, fmt=fmt,
                       design=design)


@pytest.fixture(scope="module")
def client():
    """One 2-worker LocalCluster for the module."""
    with connect(workers=2) as c:
        yield c


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    """The reference: the same sweep run serially in this process."""
    out = tmp_path_factory.mktemp("serial")
    return run_sweep(config(), out)


def chunk_bytes(out, cfg) -> list[bytes]:
    return [(out / chunk_name(i, cfg.fmt)).read_bytes() for i in range(cfg.n_chunks)]


def test_distributed_equals_serial(client, serial_run, tmp_path):
    cfg = config()
    res = run_sweep(cfg, tmp_path, client)
    assert sorted(res.computed) == list(range(cfg.n_chunks)) and res.skipped == []
    ref, got = read_results(serial_run.out), read_results(tmp_path)
    for name in ref:
        if name == "stable_delay_intervals":
            assert all(np.array_equal(a, b) for a, b in zip(ref[name], got[name]))
        else:
            np.testing.assert_array_equal(got[name], ref[name], err_msg=name)
    assert chunk_bytes(tmp_path, cfg) == chunk_bytes(serial_run.out, cfg)  # identical files, byte for byte
    for key in ("samples", "stable_probability", "ci95", "gain_bound", "sensitivity", "spectral_abscissa"):
        assert res.summary[key] == serial_run.summary[key]
    # The mixture is real: some samples stable, some not, and both verdicts agree on each.
    assert 0 < res.summary["stable_samples"] < cfg.samples
    assert res.summary["verdict_disagreements"] == 0


def test_workers_write_their_own_chunk_files(client, serial_run, tmp_path):
    """With a shared folder each worker writes its chunks; the files are still the serial run's, byte for byte."""
    cfg = config()
    res = run_sweep(cfg, tmp_path / "sobol", client, shared_folder=True)
    assert chunk_bytes(tmp_path / "sobol", cfg) == chunk_bytes(serial_run.out, cfg)
    assert res.summary["sensitivity"] == serial_run.summary["sensitivity"]
    # A Latin hypercube depends on the sample count as a whole: the driver draws it once and each task carries
    # its rows; the serial run's values are those of draw_samples (a test of their own in test_sampling).
    lhs = config(design="lhs")
    serial = run_sweep(lhs, tmp_path / "lhs-serial")
    run_sweep(lhs, tmp_path / "lhs-dist", client, shared_folder=True)
    assert chunk_bytes(tmp_path / "lhs-dist", lhs) == chunk_bytes(serial.out, lhs)
    t = read_results(serial.out)
    np.testing.assert_array_equal(np.column_stack([t[name] for name in lhs.varied]),
                                  draw_samples(lhs.vary, lhs.samples, lhs.seed, "lhs"))


def test_a_sobol_task_carries_no_parameter_rows():
    """What the driver sends per chunk is the sweep's arguments and an index, whatever the chunk's size."""
    big = config(samples=200_000, chunk=10_000)
    task = ChunkTask(big, 3)
    assert task.values is None
    assert len(pickle.dumps(task)) < len(pickle.dumps(big)) + 200 < 10_000  # not one byte per sample
    np.testing.assert_array_equal(chunk_values(big, 3), draw_samples(big.vary, big.samples, 0)[30_000:40_000])


def test_serial_results_against_independent_checks(serial_run):
    t = read_results(serial_run.out)
    # s = 0 is a root when g = -P(0)/Q(0) = -ke; with only that real root unstable here, stable <=> ke > -g.
    np.testing.assert_array_equal(t["stable"], t["ke"] > -GAIN)
    np.testing.assert_array_equal(t["stable"], t["unstable_roots"] == 0)
    np.testing.assert_array_equal(t["sample"], np.arange(48))
    for i in (0, 7, 31):
        p = MODEL.parameters(ke=t["ke"][i], me=t["me"][i], mc=t["mc"][i])
        # The gain bound: the minimum of |P(i w) / Q(i w)| on a dense frequency grid (a second method).
        P, Q = MODEL.kernels.char_coeffs(p)
        w = np.linspace(1e-3, 400.0, 400_001)
        dense = np.min(np.abs(np.polyval(P, 1j * w) / np.polyval(Q, 1j * w)))
        assert t["gain_bound"][i] == pytest.approx(dense, rel=1e-6)
        assert t["gain_bound"][i] <= dense
        # Stable delay intervals: the spectral abscissa is negative inside, positive between them.
        ivs = t["stable_delay_intervals"][i]
        for a, b in ivs:
            assert roots.spectral_abscissa(MODEL, p, GAIN, 0.5 * (a + b)) < 0
        for (_, b), (a2, _) in zip(ivs[:-1], ivs[1:]):
            assert roots.spectral_abscissa(MODEL, p, GAIN, 0.5 * (b + a2)) > 0
        if t["stable"][i]:
            assert t["delay_interval_lo"][i] <= DELAY < t["delay_interval_hi"][i]
        else:
            assert np.isnan(t["delay_interval_lo"][i])
    # Sensitivity = Spearman's rho, as SciPy computes it; ke (the s = 0 boundary) matters most, and a
    # larger ke is more stable (negative rho with the spectral abscissa).
    rho = serial_run.summary["sensitivity"]
    for name in ("ke", "me", "mc"):
        assert rho[name] == pytest.approx(spearmanr(t[name], t["spectral_abscissa"]).statistic, abs=1e-12)
    assert list(rho)[0] == "ke" and rho["ke"] < -0.5
    k, n = int(t["stable"].sum()), t["stable"].size
    assert serial_run.summary["ci95"] == list(clopper_pearson(k, n))


def _rerun_keys(dask_scheduler) -> dict:
    """Sweep task keys that the scheduler sent to a worker more than once."""
    counts: dict = {}
    for record in dask_scheduler.transition_log:
        key, finish = record[0], record[2]
        if isinstance(key, str) and key.startswith("halfcar-sweep-") and finish == "processing":
            counts[key] = counts.get(key, 0) + 1
    return {k: n for k, n in counts.items() if n > 1}


@pytest.mark.parametrize("shared_folder", [False, True], ids=["driver-writes", "workers-write"])
def test_killed_worker_still_gives_every_sample_once(client, tmp_path, shared_folder):
    cfg = config(samples=1600, chunk=200)  # chunks of about 0.1 s, so both workers are busy when one dies
    serial = run_sweep(cfg, tmp_path / "serial")
    pids = client.run(os.getpid)
    victim = next(iter(pids.values()))
    killed = []

    def kill_after_first(done, total):
        if not killed:
            os.kill(victim, signal.SIGKILL)  # a worker process dies with chunks in flight
            killed.append(done)

    before = set(client.run_on_scheduler(_rerun_keys))
    res = run_sweep(cfg, tmp_path / "dist", client, progress=kill_after_first, window=4, shared_folder=shared_folder)
    assert killed and sorted(res.computed) == list(range(cfg.n_chunks))
    assert not [p.name for p in (tmp_path / "dist").iterdir() if p.name.endswith(".tmp")]  # no half-written file
    assert set(client.run_on_scheduler(_rerun_keys)) - before  # the dead worker's work was run again
    t = read_results(tmp_path / "dist")
    np.testing.assert_array_equal(t["sample"], np.arange(cfg.samples))  # every sample, exactly once
    assert chunk_bytes(tmp_path / "dist", cfg) == chunk_bytes(serial.out, cfg)
    client.wait_for_workers(2, timeout=60)
    assert victim not in client.run(os.getpid).values()  # the nanny replaced the dead worker


def test_resume_skips_finished_chunks(client, serial_run, tmp_path):
    cfg = config()

    def stop_after_three(done, total):
        if done == 3:
            raise KeyboardInterrupt  # as if the user pressed Ctrl-C

    with pytest.raises(KeyboardInterrupt):
        run_sweep(cfg, tmp_path, client, progress=stop_after_three)
    first = sorted(tmp_path.glob("chunk-*.parquet"))
    assert len(first) == 3 and not (tmp_path / "summary.json").exists()
    stamps = {p.name: p.stat().st_mtime_ns for p in first}
    time.sleep(0.01)
    res = run_sweep(cfg, tmp_path, client)
    done_first = sorted(int(p.stem.split("-")[1]) for p in first)
    assert res.skipped == done_first
    assert sorted(res.computed) == [i for i in range(cfg.n_chunks) if i not in done_first]
    assert {p.name: p.stat().st_mtime_ns for p in first} == stamps  # not rewritten
    assert chunk_bytes(tmp_path, cfg) == chunk_bytes(serial_run.out, cfg)
    assert res.summary["skipped_chunks"] == 3 and res.summary["computed_chunks"] == cfg.n_chunks - 3
    # The summary of the resumed run (3 chunks read back from disk, the rest from the workers) is the serial one.
    for key in ("samples", "stable_samples", "ci95", "gain_bound", "sensitivity", "spectral_abscissa",
                "failed_samples", "verdict_disagreements"):
        assert res.summary[key] == serial_run.summary[key], key
    # A third run finds everything on disk and computes nothing.
    again = run_sweep(cfg, tmp_path, None)
    assert again.computed == [] and again.summary["stable_probability"] == res.summary["stable_probability"]


def test_resume_refuses_a_different_sweep(serial_run):
    with pytest.raises(ParameterError, match="holds a different sweep .*seed"):
        run_sweep(config(seed=1), serial_run.out)


def test_resume_refuses_a_foreign_file_and_removes_its_own_leftovers(tmp_path):
    cfg, out = config(samples=4, chunk=2), tmp_path / "s"
    run_sweep(cfg, out)
    files = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(files) == sorted(["sweep.json", "summary.json", "chunk-000000.parquet", "chunk-000001.parquet",
                                    "hist_spectral_abscissa.png", "hist_gain_bound.png"])
    (out / "notes.txt").write_text("mine\n")
    with pytest.raises(OutputError, match="holds notes.txt, which this sweep did not write"):
        run_sweep(cfg, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == {**files, "notes.txt": b"mine\n"}
    # A killed run leaves a chunk missing and the temporary file of its atomic write: the rerun resumes.
    (out / "notes.txt").unlink()
    (out / "chunk-000001.parquet").unlink()
    (out / ".chunk-000001.parquet.k1ll3d_x.tmp").write_bytes(b"half a chunk")
    again = run_sweep(cfg, out)
    assert again.computed == [1] and again.skipped == [0]
    got = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(got) == sorted(files)
    assert got["chunk-000001.parquet"] == files["chunk-000001.parquet"]


@pytest.mark.parametrize(("gain", "delay"), [(GAIN, DELAY), (-160000.0, 0.01), (120000.0, 0.05)])
def test_zero_width_ranges_reproduce_the_nominal_verdict(gain, delay):
    cfg = config(samples=8, chunk=4, vary=["ke=+-0%", "me=60:60", "mc=normal:690:0"], gain=gain, delay=delay)
    res = run_sweep(cfg)
    t = res.summary
    nominal = roots.spectral_abscissa(MODEL, P0, gain, delay)
    stable = chart.is_stable(MODEL, P0, gain, delay)
    assert (nominal < 0) == stable
    # the sweep's compiled pass and the collocation find the same root, to rounding
    assert t["spectral_abscissa"]["min"] == t["spectral_abscissa"]["max"] == pytest.approx(nominal, rel=1e-12)
    assert t["stable_probability"] == (1.0 if stable else 0.0)
    lo, hi = t["ci95"]
    # Clopper-Pearson at k = 0 or k = n has the closed form 1 - (0.025)^(1/n) (or its mirror).
    edge = 0.025 ** (1 / 8)
    assert (lo, hi) == pytest.approx((edge, 1.0) if stable else (0.0, 1.0 - edge), rel=1e-12)
    assert all(v is None or np.isnan(v) for v in t["sensitivity"].values())  # nothing varies


def test_workers_are_single_threaded_and_free_of_sympy(client):
    def probe():
        import numba

        return "sympy" in sys.modules, numba.get_num_threads(), os.environ.get("NUMBA_NUM_THREADS")

    for has_sympy, threads, env in client.run(probe).values():
        assert not has_sympy and threads == 1 and env == "1"
    # and no statistical profiler beside the running chunk (LOCAL_CLUSTER_CONFIG), in a replacement worker too
    # (test_killed_worker_... runs before this one)
    assert set(client.run(lambda: __import__("dask").config.get("distributed.worker.profile.enabled")).values()) == {
        False}
    assert sum(client.nthreads().values()) == 2


def test_the_worker_side_needs_neither_the_driver_nor_plotting():
    """The warm-up and a task import ``sweep.chunk`` only: no cycle back to ``sweep.run`` (nor SymPy, matplotlib)."""
    code = (
        "import sys\n"
        "from halfcar_sym.sweep.cluster import WarmKernels\n"
        "WarmKernels('halfcar', 'stability', -1.4e5, 0.01, 0.2).setup()\n"
        "from halfcar_sym.sweep.chunk import ChunkTask, run_task\n"
        "wrong = ('halfcar_sym.sweep.run', 'halfcar_sym.sweep.summary', 'sympy', 'matplotlib')\n"
        "print(sorted(m for m in wrong if m in sys.modules))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


def test_workers_that_cannot_run_the_kernels_give_one_clear_error(client):
    from halfcar_sym.sweep.cluster import WarmKernels, WorkerSetupError, warm_workers

    with pytest.raises(WorkerSetupError, match="could not run the no-such-model kernels .*ModelError"):
        warm_workers(client, WarmKernels("no-such-model", "stability", GAIN, DELAY, 0.2))
    assert WarmKernels.name not in client.run_on_scheduler(lambda dask_scheduler: list(dask_scheduler.worker_plugins))
    assert sum(client.nthreads().values()) == 2  # the workers are still there


def _flaky(bug: BaseException):
    """A per-sample analysis that raises ``bug`` for the sample with ke = 150000 N/m."""
    from halfcar_sym.sweep.chunk import stability_row

    def row(model, p, g, tau, delay_max):
        if p[MODEL.param_names.index("ke")] == 150000.0:
            raise bug
        return stability_row(model, p, g, tau, delay_max)

    return row


def _three_rows() -> np.ndarray:
    rows = np.repeat(P0[None, :], 3, axis=0)
    rows[:, MODEL.param_names.index("ke")] = [130000.0, 150000.0, 170000.0]
    return rows


def test_a_computation_error_fails_one_sample(monkeypatch):
    from halfcar_sym.core.errors import ConvergenceError
    from halfcar_sym.sweep import chunk, stability

    monkeypatch.setattr(stability, "_chunk", lambda *args: 1 / 0)  # every sample through the per-sample path
    monkeypatch.setitem(chunk.ROW_FUNCTIONS, "stability", _flaky(ConvergenceError("roots did not converge")))
    t = run_chunk("halfcar", _three_rows(), GAIN, DELAY)
    # stable <=> ke > -g (the s = 0 boundary); the failed sample is nan and not stable, the others are computed
    assert list(t["stable"]) == [False, False, True] and list(t["unstable_roots"]) == [1, -1, 0]
    assert np.isnan(t["spectral_abscissa"][1]) and np.isfinite(t["spectral_abscissa"][[0, 2]]).all()


@pytest.mark.parametrize("bug", [TypeError("unsupported operand"), IndexError("index 14 is out of bounds"),
                                 np.linalg.LinAlgError("Last 2 dimensions of the array must be square")])
def test_a_bug_in_one_sample_stops_the_sweep(monkeypatch, bug):
    """Only computation errors mark a sample as failed; anything else is a bug and must not become a nan row."""
    from halfcar_sym.sweep import chunk, stability

    monkeypatch.setattr(stability, "_chunk", lambda *args: 1 / 0)
    monkeypatch.setitem(chunk.ROW_FUNCTIONS, "stability", _flaky(bug))
    with pytest.raises(type(bug)):
        run_chunk("halfcar", _three_rows(), GAIN, DELAY)


def test_lapack_failure_is_a_convergence_error_and_a_bad_matrix_is_a_bug(monkeypatch):
    from halfcar_sym.core.errors import ConvergenceError

    for bad in (np.ones((2, 3)), np.array([[np.nan, 0.0], [0.0, 1.0]])):
        with pytest.raises(np.linalg.LinAlgError):
            roots._eigenvalues(bad)

    def no_convergence(a):
        raise np.linalg.LinAlgError("Eigenvalues did not converge")

    monkeypatch.setattr(np.linalg, "eigvals", no_convergence)
    with pytest.raises(ConvergenceError, match="did not converge"):
        roots._eigenvalues(np.eye(3))
    with pytest.raises(ConvergenceError):  # the delay-free path of the roots goes through it
        roots.rightmost_roots(MODEL, P0, GAIN, 0.0)


def test_default_chunk_follows_the_sample_count():
    from halfcar_sym.sweep.config import default_chunk

    # samples / 10 rounded up to a multiple of 1000, within 1000 .. 10 000
    assert [default_chunk(n) for n in (1, 4096, 10_000, 10_001, 55_000, 100_000, 10**6)] == [
        1000, 1000, 1000, 2000, 6000, 10_000, 10_000]
    cfg = config(samples=50_000, chunk=None)
    assert cfg.chunk == 5000 and cfg.n_chunks == 10 and cfg.manifest()["chunk"] == 5000


def test_a_worker_does_not_recreate_a_removed_folder(tmp_path):
    from halfcar_sym.sweep.files import write_into

    with pytest.raises(OutputError, match="is not a folder"):
        write_into(tmp_path / "gone" / "chunk-000000.parquet", b"data")
    assert list(tmp_path.iterdir()) == []


def test_chunk_is_a_pure_function():
    rows = np.repeat(P0[None, :], 3, axis=0)
    rows[:, 6] = [130000.0, 150000.0, 170000.0]
    a = run_chunk("halfcar", rows, GAIN, DELAY)
    b = run_chunk("halfcar", rows[::-1].copy(), GAIN, DELAY)
    for name in ("spectral_abscissa", "stable", "gain_bound", "delay_interval_hi"):
        np.testing.assert_array_equal(a[name], b[name][::-1])
    assert list(a["stable"]) == [False, True, True]


def test_optimise_analysis_gives_feasible_per_sample_optima(tmp_path):
    from halfcar_sym.response.objective import Objective, ObjectiveSpec
    from halfcar_sym.response.optimise import DEFAULT_MARGIN

    specs = parse_vary(["ke=+-10%", "me=+-10%"], MODEL, P0)
    eq7 = ObjectiveSpec(outputs=("body_displacement", "pitch_angle"), weights=(0.3, 0.7))  # the paper's J
    cfg = SweepConfig("halfcar", tuple(P0), specs, 2, 0.0, 0.0, analysis="optimise", chunk=1, objective=eq7)
    res = run_sweep(cfg, tmp_path)
    t = read_results(tmp_path)
    manifest = json.loads((tmp_path / "sweep.json").read_text())
    assert manifest["objective"]["outputs"] == ["body_displacement", "pitch_angle"]
    assert manifest["objective"]["weights"] == [0.3, 0.7]
    assert res.summary["stable_probability"] == 1.0 and res.summary["gain"] is None
    a = DEFAULT_MARGIN
    for i in range(2):
        p = MODEL.parameters(ke=t["ke"][i], me=t["me"][i])
        g, tau = t["gain"][i], t["delay"][i]
        assert chart.unstable_count(MODEL, p, g, tau, margin=a) == 0
        assert roots.spectral_abscissa(MODEL, p, g, tau) <= -a + 1e-6
        assert t["objective"][i] < t["passive_objective"][i]
        assert t["objective"][i] == pytest.approx(Objective(MODEL, p, eq7)(g, tau), rel=1e-12)  # the sweep's J
        # Each optimum lies on the margin's real-root boundary: s = -a solves P(s) + g e^{-s tau} Q(s) = 0,
        # i.e. g = -P(-a) / (e^{a tau} Q(-a)) -- a closed form that moves with the sample's ke.
        P, Q = MODEL.kernels.char_coeffs(p)
        assert g == pytest.approx(-np.polyval(P, -a) / (np.exp(a * tau) * np.polyval(Q, -a)), rel=1e-6)


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_chunk_files_round_trip_exactly(tmp_path, fmt):
    schema = (("sample", "int"), ("x", "float"), ("stable", "bool"), ("iv", "intervals"))
    table = {
        "sample": np.arange(4, dtype=np.int64),
        "x": np.array([0.1, 1 / 3, np.inf, np.nan]),
        "stable": np.array([True, False, True, False]),
        "iv": intervals_column([[(0.0, 0.1), (0.2, 1 / 7)], [], [(0.0, np.pi)], [(1e-300, 0.2)]]),
    }
    path = write_chunk(tmp_path / chunk_name(0, fmt), schema, table, fmt)
    back = read_chunk(path, schema)
    np.testing.assert_array_equal(back["sample"], table["sample"])
    np.testing.assert_array_equal(back["x"], table["x"])
    np.testing.assert_array_equal(back["stable"], table["stable"])
    assert all(np.array_equal(a, b) for a, b in zip(back["iv"], table["iv"]))
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary file left behind


def test_csv_and_parquet_sweeps_agree(tmp_path):
    a = run_sweep(config(samples=8, chunk=4), tmp_path / "a")
    b = run_sweep(config(samples=8, chunk=4, fmt="csv"), tmp_path / "b")
    ta, tb = read_results(a.out), read_results(b.out)
    for name in ("sample", "ke", "spectral_abscissa", "stable", "gain_bound", "delay_interval_hi"):
        np.testing.assert_array_equal(ta[name], tb[name])
    assert (tmp_path / "b" / "chunk-000001.csv").exists()


@pytest.mark.parametrize(("k", "n"), [(0, 10), (3, 10), (10, 10), (512, 1000), (1, 2)])
def test_clopper_pearson_against_binomial_tails(k, n):
    lo, hi = clopper_pearson(k, n)
    # The exact interval's ends are where the binomial tails equal alpha / 2 = 0.025.
    if k > 0:
        assert binom.sf(k - 1, n, lo) == pytest.approx(0.025, rel=1e-8)
    else:
        assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / n), rel=1e-12)
    if k < n:
        assert binom.cdf(k, n, hi) == pytest.approx(0.025, rel=1e-8)
    else:
        assert hi == 1.0 and lo == pytest.approx(0.025 ** (1 / n), rel=1e-12)


def test_spearman_against_scipy():
    rng = np.random.default_rng(4)
    x = np.column_stack([rng.normal(size=200), rng.integers(0, 5, size=200), np.full(200, 2.0)])
    y = np.exp(x[:, 0]) + 0.3 * rng.normal(size=200)
    rho = sensitivity.spearman(x, y)
    assert rho[0] == pytest.approx(spearmanr(x[:, 0], y).statistic, abs=1e-12)
    assert rho[1] == pytest.approx(spearmanr(x[:, 1], y).statistic, abs=1e-12)  # with ties
    assert np.isnan(rho[2])  # a constant parameter has no correlation
    assert sensitivity.spearman(x[:, :1], np.exp(3 * x[:, 0]))[0] == pytest.approx(1.0, abs=1e-15)
    for column in (x[:, 0], x[:, 1], x[:, 2], np.round(y, 1)):  # average ranks of ties, exactly scipy's
        np.testing.assert_array_equal(sensitivity.ranks(column), rankdata(column))
    assert [n for n, _ in sensitivity.ranking(["a", "b", "c"], np.array([0.1, -0.9, np.nan]))] == ["b", "a", "c"]


# ---------------------------------------------------------------------------------------------- CLI


def main_in_process(*args: str, capsys) -> tuple[int, str, str]:
    """``halfcar ARGS`` through ``halfcar_sym.cli.main`` in this process: (exit code, stdout, stderr)."""
    try:
        code = cli_main(list(args))
    except SystemExit as exc:  # argparse errors exit 2 with one line
        code = int(exc.code)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--vary", "mass=+-10%"], "unknown parameter 'mass'"),
        (["--vary", "me=+-150%"], "breaks the constraint me > 0"),
        (["--vary", "me=normal:60:20"], "checked at MEAN +- 5 SD"),
        (["--vary", "ke=1:2:3"], "expected +-P%"),
        (["--vary", "ke=+-1%", "--gain", "1000"], "give both --gain and --delay"),
        (["--vary", "ke=+-1%", "--analysis", "optimise", "--gain", "1", "--delay", "0"], "drop --gain"),
        (["--vary", "ke=+-1%", "--analysis", "abscissa", "--gain", "1", "--delay", "0", "--delay-max", "1"],
         "--analysis abscissa does not compute"),
        (["--vary", "ke=+-1%", "--analysis", "optimise", "--delay-max", "1"], "--analysis optimise does not compute"),
        (["--vary", "ke=+-1%", "--gain", "1", "--delay", "-1"], "must be >= 0"),
        (["--vary", "ke=+-1%", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not allowed with"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(args, message, capsys):
    code, _, err = main_in_process("sweep", "--samples", "4", *args, capsys=capsys)
    assert code == 2, err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("vary", ["mass=+-10%", "me=+-150%", "ke=1:2:3"])
def test_cli_bad_input_starts_no_cluster(vary, capsys, monkeypatch):
    """Without ``--gain`` (the nominal optimum is to be found) bad options are refused before a cluster starts."""
    import halfcar_sym.sweep.cluster as cluster

    def no_cluster(*args, **kwargs):
        raise AssertionError("a cluster was started for bad input")

    monkeypatch.setattr(cluster, "connect", no_cluster)
    code, _, err = main_in_process("sweep", "--samples", "4", "--vary", vary, capsys=capsys)
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err


def test_cli_bad_vary_in_a_subprocess():
    res = run_cli("sweep", "--samples", "4", "--vary", "me=+-150%", "--gain", "1", "--delay", "0")
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.count("\n") == 1 and "breaks the constraint me > 0" in res.stderr


def test_cli_refuses_a_foreign_out_folder(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    code, _, err = main_in_process("sweep", "--samples", "4", "--vary", "ke=+-1%", "--gain", "1", "--delay", "0",
                                   "--out", str(tmp_path), capsys=capsys)
    assert code == 2 and "holds no sweep.json" in err and err.count("\n") == 1
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_cli_refuses_a_file_as_out_folder(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    code, _, err = main_in_process("sweep", "--samples", "4", "--vary", "ke=+-1%", "--gain", "1", "--delay", "0",
                                   "--out", str(tmp_path / "notes.txt"), capsys=capsys)
    assert code == 2 and "is not a folder" in err and err.count("\n") == 1
    assert [(p.name, p.read_text()) for p in tmp_path.iterdir()] == [("notes.txt", "mine")]


def test_cli_unreachable_scheduler_fails_fast(tmp_path):
    with socket.socket() as s:  # a port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.perf_counter()
    res = run_cli("sweep", "--samples", "4", "--vary", "ke=+-1%", "--gain", "1", "--delay", "0",
                  "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "1", "--out", str(tmp_path / "o"))
    assert res.returncode == 2, res.stderr
    assert "cannot reach the scheduler" in res.stderr and res.stderr.count("\n") == 1
    assert time.perf_counter() - t0 < 15
    assert not (tmp_path / "o").exists()


def test_cli_on_an_existing_cluster(client, serial_run, tmp_path):
    before = sorted(client.nthreads())
    argv = [a for v in VARY for a in ("--vary", v)]
    res = run_cli("sweep", *argv, "--samples", "48", "--chunk", "6", "--gain", str(GAIN), "--delay", str(DELAY),
                  "--scheduler", client.scheduler.address, "--out", str(tmp_path), "--json")
    assert res.returncode == 0, res.stderr
    assert chunk_bytes(tmp_path, config()) == chunk_bytes(serial_run.out, config())
    assert json.loads(res.stdout)["stable_probability"] == serial_run.summary["stable_probability"]
    assert sorted(client.nthreads()) == before  # same workers, still running
    assert "halfcar-sweep-warm-kernels" not in client.run_on_scheduler(lambda dask_scheduler: list(
        dask_scheduler.worker_plugins))


def test_cli_abscissa_analysis_on_a_cluster_is_the_stability_sweep_without_bounds(client, serial_run, tmp_path):
    """``--analysis abscissa``: the stability sweep's first four columns, the same bytes of numbers, its verdicts
    and spread; no gain bound, no intervals, one histogram."""
    argv = [a for v in VARY for a in ("--vary", v)]
    res = run_cli("sweep", *argv, "--samples", "48", "--chunk", "6", "--gain", str(GAIN), "--delay", str(DELAY),
                  "--analysis", "abscissa", "--scheduler", client.scheduler.address, "--out", str(tmp_path),
                  "--json")
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)
    ref = serial_run.summary
    for key in ("stable_samples", "stable_probability", "ci95", "spectral_abscissa", "sensitivity",
                "verdict_disagreements"):
        assert summary[key] == ref[key], key
    assert summary["analysis"] == "abscissa" and "gain_bound" not in summary
    got, full = read_results(tmp_path), read_results(serial_run.out)
    assert set(got) == {"sample", *(v.split("=")[0] for v in VARY), "spectral_abscissa", "rightmost_frequency",
                        "stable", "unstable_roots"}
    for name in got:
        np.testing.assert_array_equal(got[name], full[name], err_msg=name)
    assert sorted(os.path.basename(f) for f in summary["files"])[-2:] == ["hist_spectral_abscissa.png",
                                                                          "summary.json"]
    text = run_cli("sweep", *argv, "--samples", "48", "--chunk", "6", "--gain", str(GAIN), "--delay", str(DELAY),
                   "--analysis", "abscissa", "--scheduler", client.scheduler.address, "--out", str(tmp_path))
    assert text.returncode == 0, text.stderr
    assert f"stable: {ref['stable_samples']} / 48" in text.stdout and "gain_bound" not in text.stdout
    assert "8 already on disk" in text.stdout  # resumed: every chunk was there


def test_cli_json_with_the_nominal_optimum(tmp_path):
    from halfcar_sym.response.objective import ObjectiveSpec
    from halfcar_sym.response.optimise import optimise

    out = tmp_path / "run"
    argv = ["sweep", "--samples", "8", "--chunk", "4", "--vary", "ke=+-5%", "--vary", "ce=+-5%", "--workers", "1",
            "--out", str(out), "--format", "csv", "--json"]
    code = (  # the command's own process must not import SymPy either (the workers are checked above)
        "import sys\n"
        "from halfcar_sym.cli import main\n"
        f"rc = main({argv!r})\n"
        "bad = sorted(m for m in sys.modules if m == 'sympy' or m.startswith('sympy.'))\n"
        "print('SYMPY' if bad else 'CLEAN', file=sys.stderr)\n"
        "sys.exit(rc)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stderr.strip().splitlines()[-1] == "CLEAN"
    summary = json.loads(res.stdout)
    best = optimise(MODEL, P0, ObjectiveSpec(outputs=("body_displacement", "pitch_angle"), weights=(0.3, 0.7)))
    assert (summary["gain"], summary["delay"]) == (best.gain, best.delay)  # as ``halfcar optimise`` by default
    for key in ("samples", "stable_probability", "ci95", "gain_bound", "sensitivity", "files", "seconds"):
        assert key in summary
    t = read_results(out)
    assert summary["samples"] == 8 and summary["stable_probability"] == t["stable"].mean()
    assert summary["gain_bound"]["max"] == t["gain_bound"].max()
    assert set(summary["sensitivity"]) == {"ke", "ce"}
    names = sorted(os.path.basename(f) for f in summary["files"])
    assert names == ["chunk-000000.csv", "chunk-000001.csv", "hist_gain_bound.png", "hist_spectral_abscissa.png",
                     "summary.json"]
    assert json.loads((out / "summary.json").read_text())["stable_probability"] == summary["stable_probability"]
    # The nominal optimum sits just above the s = 0 boundary g = -ke (its rightmost root is the real one at
    # Re s = -margin), so a sample is stable exactly when its ke exceeds -g.
    np.testing.assert_array_equal(t["stable"], t["ke"] > -summary["gain"])
    assert 0 < summary["stable_probability"] < 1


def test_cli_defaults_are_the_api_defaults():
    from halfcar_sym.cli import sweep as cmd
    from halfcar_sym.sweep import config
    from halfcar_sym.sweep import run as api

    assert (cmd.ANALYSES, cmd.POINT_ANALYSES, cmd.CHUNK_RANGE, cmd.DEFAULT_DELAY_MAX) == (
        api.ANALYSES, config.POINT_ANALYSES, config.CHUNK_RANGE, api.DEFAULT_DELAY_MAX)


ONE_LOOP_TOML = """
name = "sweep_oscillator"
description = "unit-mass oscillator with delayed displacement feedback, as a model file"

[coordinates]
x = { unit = "m", description = "displacement" }

[parameters]
k = { default = 1.0, unit = "N/m", constraint = "> 0", description = "stiffness" }
c = { default = 0.1, unit = "N s/m", constraint = ">= 0", description = "damping" }

[controls]
g = { kind = "gain", default = 0.0, unit = "N/m", description = "feedback gain" }
tau = { kind = "delay", default = 0.0, unit = "s", description = "loop delay" }

[energy]
kinetic = "x_dot**2/2"
potential = "k*x**2/2"
dissipation = "c*x_dot**2/2"

[[feedback]]
gain = "g"
delay = "tau"
signal = "x"
order = 0
acts_along = "x"

[excitation]
name = "f"
unit = "N"
acts_along = "x"

[[outputs]]
name = "displacement"
unit = "m"
expression = "x"
"""


def _set_worker_cache(folder: str | None) -> str | None:
    import os

    old = os.environ.get("HALFCAR_CACHE")
    if folder is None:
        os.environ.pop("HALFCAR_CACHE", None)
    else:
        os.environ["HALFCAR_CACHE"] = folder
    return old


def test_a_model_file_reaches_workers_that_do_not_have_it(client, tmp_path):
    """Workers with an empty cache of their own (as on other machines) get the generated module with the sweep."""
    model_file = tmp_path / "sweep_oscillator.toml"
    model_file.write_text(ONE_LOOP_TOML)
    remote = tmp_path / "remote-cache"
    remote.mkdir()
    argv = ["sweep", "--model", str(model_file), "--vary", "k=+-20%", "--vary", "c=+-50%", "--samples", "24",
            "--chunk", "6", "--gain", "0.5", "--delay", "1.0"]
    serial = run_cli(*argv, "--out", str(tmp_path / "serial"), "--json")
    assert serial.returncode == 0, serial.stderr
    old = client.run(_set_worker_cache, str(remote))
    try:
        res = run_cli(*argv, "--scheduler", client.scheduler.address, "--out", str(tmp_path / "dist"), "--json")
    finally:
        for value in set(old.values()):
            client.run(_set_worker_cache, value)
    assert res.returncode == 0, res.stderr
    assert [p.name.startswith("sweep_oscillator-") for p in remote.glob("*.py")] == [True]
    assert json.loads(res.stdout)["stable_probability"] == json.loads(serial.stdout)["stable_probability"]
    manifest = json.loads((tmp_path / "dist" / "sweep.json").read_text())
    assert manifest["model"].startswith("cached:sweep_oscillator-")


@pytest.mark.parametrize("one_first", [False, True], ids=["together", "one-first"])
def test_early_warm_up_compiles_the_chunk_kernels_on_every_worker(client, one_first):
    """``start_warming`` (what ``sweep`` and ``optimise --robust`` do while the driver searches): one task per
    worker, each leaving the stability kernel compiled in that worker (any point: compilation is by type);
    with ``one_first`` (a LocalCluster) the other workers' tasks depend on the first's, nothing else."""
    from halfcar_sym.sweep.cluster import WarmKernels, start_warming

    futures = start_warming(client, WarmKernels("halfcar", "stability", 0.0, 0.0, 0.2), one_first=one_first)
    assert len(futures) == len(client.nthreads())
    assert [f.result(timeout=120) for f in futures] == [None] * len(futures)
    keys = [f.key for f in futures]

    def dependencies(dask_scheduler, keys=keys) -> list[list]:
        return [sorted(d.key for d in dask_scheduler.tasks[k].dependencies) for k in keys]

    expected = [[]] + [[keys[0]] if one_first else [] for _ in keys[1:]]
    assert client.run_on_scheduler(dependencies) == expected

    def compiled_signatures() -> int:
        from halfcar_sym.sweep.stability import _chunk

        return len(_chunk.signatures)

    assert all(n >= 1 for n in client.run(compiled_signatures).values())
