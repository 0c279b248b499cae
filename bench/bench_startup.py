"""Cold start: every command at its default arguments, with an empty numba cache and then warm, side by side.

Each run is a fresh ``halfcar`` process in a fresh empty working directory
(output folders at their defaults land there).  ``cold`` runs with
``NUMBA_CACHE_DIR`` pointing at a new empty folder, so every kernel the command
calls is compiled (and ``HALFCAR_CACHE`` at another, so ``generate`` derives its
model file with SymPy); ``warm`` repeats the command with the caches that run left.
The difference is the compile overhead; targets (issue 15): under 4 s for
each command, under 10 s for ``reproduce``, and ``reproduce`` (``make demo``)
under 20 s in all from an empty cache.  Medians of ``REPEAT`` cold/warm pairs.
"""

from __future__ import annotations

import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPEAT = int(os.environ.get("BENCH_STARTUP_REPEAT", "3"))
GAIN, DELAY = "-155000", "0.02"  # the paper's optimum
MODEL_FILE = str(Path(__file__).resolve().parents[1] / "examples" / "quarter_car_pd.toml")
#: (label, arguments): each command with only its required arguments.
COMMANDS = (
    ("models", ["models"]),
    ("coefficients", ["coefficients"]),
    ("routh", ["routh"]),
    ("generate (a model file)", ["generate", MODEL_FILE]),
    ("roots", ["roots", "--gain", GAIN, "--delay", DELAY]),
    ("scan", ["scan", "--gain", "-2.5e5", "2.5e5", "--delay", "0", "0.12"]),
    ("delay-margin", ["delay-margin", "--gain", GAIN]),
    ("frf", ["frf", "--gain", GAIN, "--delay", DELAY]),
    ("optimise", ["optimise"]),
    ("tune", ["tune", "--model", "delayed-resonator", "--output", "engine_displacement", "--frequency", "25"]),
    ("simulate", ["simulate", "--gain", GAIN, "--delay", DELAY]),
    ("sweep (64 samples, 1 worker)", ["sweep", "--vary", "ke=+-10%", "--samples", "64", "--workers", "1"]),
    ("reproduce", ["reproduce"]),
)
TARGET = {"reproduce": 10.0}
DEFAULT_TARGET = 4.0
DEMO_TARGET = 20.0


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(args: list[str], cache: str, models: str) -> tuple[float, float, int, int]:
    """Wall and CPU time (s) of one ``halfcar ARGS`` in a fresh working directory, the cache entries it saved,
    and how many of those were saved more than once (a kernel two processes compiled; ``cache``: numba's cache
    folder; ``models``: the model-file cache, ``HALFCAR_CACHE``)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, HALFCAR_CACHE=models, NUMBA_DEBUG_CACHE="1", MPLBACKEND="Agg")
    with tempfile.TemporaryDirectory(prefix="halfcar-startup-") as cwd:
        cpu0, t0 = _children_cpu(), time.perf_counter()
        res = subprocess.run([sys.executable, "-m", "halfcar_sym.cli", *args], cwd=cwd, env=env,
                             capture_output=True, text=True)
        wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
    if res.returncode != 0:
        tail = (res.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise RuntimeError(f"halfcar {' '.join(args)} exited {res.returncode}: {tail}")
    saved = re.findall(r"data saved to (.+)$", res.stdout + res.stderr, re.MULTILINE)
    return wall, cpu, len(set(saved)), len(saved) - len(set(saved))


def cold_warm(args: list[str]) -> dict[str, float]:
    """Wall and CPU s, cold and warm, and the cache entries each saved, of one pair on a new empty cache."""
    with tempfile.TemporaryDirectory(prefix="halfcar-numba-") as cache, \
            tempfile.TemporaryDirectory(prefix="halfcar-models-") as models:
        cold, cold_cpu, saved_cold, twice = run_once(args, cache, models)
        warm, warm_cpu, saved_warm, _ = run_once(args, cache, models)
    return {"cold": cold, "warm": warm, "diff": cold - warm, "cold_cpu": cold_cpu, "warm_cpu": warm_cpu,
            "diff_cpu": cold_cpu - warm_cpu, "saved_cold": saved_cold, "saved_warm": saved_warm, "twice": twice}


#: The machine's speed at compiling, to compare runs by: 20 one-loop kernels, each compiled from empty.
REFERENCE_KERNELS = 20
_REFERENCE = """
import sys, time
from numba import njit

def make(k):
    def f(a):
        s = 0.0
        for i in range(a.shape[0]):
            s += a[i] * k
        return s
    return njit(f)

import numpy as np
a = np.ones(5)
make(0.0)(a)  # numba's own first-compile set-up, not counted
t0 = time.perf_counter()
for k in range(1, N + 1):
    make(float(k))(a)
print((time.perf_counter() - t0) / N)
"""


def reference_compile() -> float:
    """Seconds numba takes for one small kernel here (a fresh interpreter, nothing cached)."""
    code = _REFERENCE.replace("N + 1", str(REFERENCE_KERNELS + 1)).replace("/ N", f"/ {REFERENCE_KERNELS}")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(res.stdout.strip())


def main() -> None:
    """Print cold, warm, their difference and its target for every command (wall clock; CPU beside)."""
    print(f"each command at its default arguments, fresh process; median of {REPEAT} cold/warm pairs "
          f"(cold: empty numba cache); wall clock, CPU seconds (all processes) in brackets; "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores at the start")
    print(f"  {'command':30s} {'cold':>16s} {'warm':>16s} {'cold - warm':>16s} {'target':>8s}  compiled")
    rows: dict[str, list[dict[str, float]]] = {}
    for _ in range(REPEAT):  # pairs interleaved over the commands, so a burst of load spreads over all
        for label, args in COMMANDS:
            rows.setdefault(label, []).append(cold_warm(args))

    def med(label: str, key: str) -> float:
        return statistics.median(p[key] for p in rows[label])

    for label, _ in COMMANDS:
        cells = [f"{med(label, k):6.2f} s ({med(label, k + '_cpu'):5.2f})" for k in ("cold", "warm", "diff")]
        target = TARGET.get(label, DEFAULT_TARGET)
        recompiled = max(p["saved_warm"] for p in rows[label])
        note = f"{rows[label][0]['saved_cold']:.0f} kernels"
        twice = max(p["twice"] for p in rows[label])
        note += "" if twice == 0 else f" ({twice:.0f} compiled by two processes)"
        note += "" if recompiled == 0 else f"; RECOMPILED {recompiled:.0f} when warm"
        verdict = "OK" if med(label, "diff") < target else "MISSED"
        print(f"  {label:30s} {cells[0]:>16s} {cells[1]:>16s} {cells[2]:>16s} {'< ' + format(target, 'g') + ' s':>8s}"
              f"  {note} [{verdict}]")
    demo = med("reproduce", "cold")
    print(f"  `make demo` from an empty cache (reproduce, cold): {demo:.2f} s, CPU {med('reproduce', 'cold_cpu'):.2f} s"
          f" (target < {DEMO_TARGET:g} s) [{'OK' if demo < DEMO_TARGET else 'MISSED'}]")
    print(f"  load average at the end {os.getloadavg()[0]:.2f}; numba compiled a one-loop reference kernel in "
          f"{1e3 * reference_compile():.0f} ms (the machine's speed at compiling, to compare runs by)")


if __name__ == "__main__":
    main()
