"""Cold start: every command at its default arguments, with an empty numba cache and then warm, side by side.

Each run is a fresh ``halfcar`` process in a fresh empty working directory
(output folders at their defaults land there).  ``cold`` runs with
``NUMBA_CACHE_DIR`` pointing at a new empty folder, so every kernel the command
calls is compiled; ``warm`` repeats the command with the cache that run left.
The difference is the compile overhead; targets (issue 15): under 4 s for
each command, under 10 s for ``reproduce``, and ``reproduce`` (``make demo``)
under 20 s in all from an empty cache.  Medians of ``REPEAT`` cold/warm pairs.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time

REPEAT = int(os.environ.get("BENCH_STARTUP_REPEAT", "3"))
GAIN, DELAY = "-155000", "0.02"  # the paper's optimum
#: (label, arguments): each command with only its required arguments.
COMMANDS = (
    ("models", ["models"]),
    ("coefficients", ["coefficients"]),
    ("routh", ["routh"]),
    ("roots", ["roots", "--gain", GAIN, "--delay", DELAY]),
    ("scan", ["scan", "--gain", "-2.5e5", "2.5e5", "--delay", "0", "0.12"]),
    ("frf", ["frf", "--gain", GAIN, "--delay", DELAY]),
    ("optimise", ["optimise"]),
    ("simulate", ["simulate", "--gain", GAIN, "--delay", DELAY]),
    ("sweep (64 samples, 1 worker)", ["sweep", "--vary", "ke=+-10%", "--samples", "64", "--workers", "1"]),
    ("reproduce", ["reproduce"]),
)
TARGET = {"reproduce": 10.0}
DEFAULT_TARGET = 4.0
DEMO_TARGET = 20.0


def run_once(args: list[str], cache: str) -> tuple[float, int]:
    """Wall time (s) of one ``halfcar ARGS`` in a fresh working directory, and the cache entries it saved."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, NUMBA_DEBUG_CACHE="1", MPLBACKEND="Agg")
    with tempfile.TemporaryDirectory(prefix="halfcar-startup-") as cwd:
        t0 = time.perf_counter()
        res = subprocess.run([sys.executable, "-m", "halfcar_sym.cli", *args], cwd=cwd, env=env,
                             capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if res.returncode != 0:
        tail = (res.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise RuntimeError(f"halfcar {' '.join(args)} exited {res.returncode}: {tail}")
    return wall, (res.stdout + res.stderr).count("data saved")


def cold_warm(args: list[str]) -> tuple[float, float, int, int]:
    """(cold s, warm s, entries compiled cold, entries compiled warm) of one pair on a new empty cache."""
    with tempfile.TemporaryDirectory(prefix="halfcar-numba-") as cache:
        cold, saved_cold = run_once(args, cache)
        warm, saved_warm = run_once(args, cache)
    return cold, warm, saved_cold, saved_warm


def main() -> None:
    """Print cold, warm, their difference and its target for every command."""
    print(f"each command at its default arguments, fresh process; median of {REPEAT} cold/warm pairs "
          f"(cold: empty numba cache)")
    print(f"  {'command':30s} {'cold':>8s} {'warm':>8s} {'cold-warm':>10s} {'target':>8s}  compiled")
    rows = {}
    for _ in range(REPEAT):  # pairs interleaved over the commands, so a burst of load spreads over all
        for label, args in COMMANDS:
            rows.setdefault(label, []).append(cold_warm(args))
    for label, _ in COMMANDS:
        pairs = rows[label]
        cold = statistics.median(p[0] for p in pairs)
        warm = statistics.median(p[1] for p in pairs)
        diff = statistics.median(p[0] - p[1] for p in pairs)
        target = TARGET.get(label, DEFAULT_TARGET)
        recompiled = max(p[3] for p in pairs)
        note = f"{pairs[0][2]} kernels" + ("" if recompiled == 0 else f"; RECOMPILED {recompiled} when warm")
        verdict = "OK" if diff < target else "MISSED"
        print(f"  {label:30s} {cold:7.2f}s {warm:7.2f}s {diff:9.2f}s {'< ' + format(target, 'g') + ' s':>8s}  "
              f"{note} [{verdict}]")
    demo = statistics.median(p[0] for p in rows["reproduce"])
    print(f"  `make demo` from an empty cache (reproduce, cold): {demo:.2f} s (target < {DEMO_TARGET:g} s) "
          f"[{'OK' if demo < DEMO_TARGET else 'MISSED'}]")


if __name__ == "__main__":
    main()
