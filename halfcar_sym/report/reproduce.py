"""``halfcar reproduce``: every claim of the paper computed afresh, written as a Markdown report.

The report (``README.md``, ``summary.json`` and PNG figures) is built in a
temporary folder and renamed into place (``halfcar_sym.core.io.output_folder``), so
an interrupted run leaves no partial report and a folder the package did not
write is refused, not replaced.  Its text depends only on the inputs: two runs give the same
bytes.  Each section (``stability_sections``, ``response_sections``,
``time_sections``) calls the same Python API the commands use, writes its
figures, returns its Markdown and adds its rows to the summary; none computes
anything of its own.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from halfcar_sym.core.errors import InputError
from halfcar_sym.core.io import output_folder, write_text
from halfcar_sym.core.loader import load_model
from halfcar_sym.report import paper
from halfcar_sym.report.claims import Claim
from halfcar_sym.report.context import Context
from halfcar_sym.report.design_sections import design_section
from halfcar_sym.report.markdown import table
from halfcar_sym.report.response_sections import optimum_section, response_section
from halfcar_sym.report.robust_design_section import compile_sweeps, robust_design_section, section_jobs
from halfcar_sym.report.shared_work import SharedJobs
from halfcar_sym.report.stability_sections import characteristic_section, chart_section, routh_section
from halfcar_sym.report.time_sections import time_section
from halfcar_sym.stability.polynomials import routh_count
from halfcar_sym.timedomain.simulate import simulate

#: Processes a report may use: with 2 the robust design's jobs start beside the other sections.
WORKER_CHOICES = (1, 2)


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity where the system keeps one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


#: ``halfcar reproduce``'s default: 2 if this process may run on two cores or more.
DEFAULT_WORKERS = 2 if usable_cores() >= 2 else 1

MODEL_CHOICES = {"halfcar": ("halfcar",), "halfcar-paper": ("halfcar-paper",), "both": ("halfcar", "halfcar-paper")}

#: Sections in report order; the optimum must come before the sections that use it.
SECTIONS: tuple[tuple[str, Callable[[Context], str]], ...] = (
    ("characteristic polynomial", characteristic_section),
    ("Routh-Hurwitz", routh_section),
    ("stability chart", chart_section),
    ("optimum", optimum_section),
    ("frequency response", response_section),
    ("time histories", time_section),
)

INTRO = """# The paper, reproduced

Wang, Ren, Zhang, "Research on time-delay vibration damping control of three degrees half-vehicle
suspension system in idle condition", IJEART 3(4), 2017, recomputed by `halfcar reproduce`.

Conventions: SI units; `g` in N/m with the sign that makes the feedback extra mount stiffness at
`tau = 0` (the reading that agrees with the paper's Routh bound); delays in s. Two models:
`halfcar` derives the equations by Lagrange (mount at `x_c - Le theta`); `halfcar-paper` uses the
characteristic matrix exactly as printed (mount lever `Lf` in rows 1-2, `Le` in row 3). A verdict is
"reproduced" when our number agrees with the paper's within the tolerance its row states, else
"differs", with the reason. Every number in the summary is printed by the `halfcar` command listed in
`summary.json` beside this file.
"""


def _summary(claims: list[Claim]) -> str:
    rows = [[c.model, c.claim, c.paper, c.ours, f"**{c.verdict}**: {c.why}"] for c in claims]
    return "## Summary\n\n" + table(["model", "claim", "paper", "ours", "verdict"], rows)


def prepare_helper() -> None:
    """What the helper process compiles before it takes jobs: the time integrator (a short run of the paper's
    point) and the frequency response, which this process needs later, the Routh count, which both
    processes' kernel trees call, then the verifying sweeps' kernels (``robust_design_section.compile_sweeps``).

    On an empty numba cache this process meanwhile compiles the margin trace of its optimum section and the
    root-isolation and crossing kernels under it, which the sweeps then load from the cache.  The trace is
    in the cache when the helper's searches start, the response and the integrator when this process needs
    them, so neither process compiles what the other does (``bench_startup`` counts any kernel that both
    compile).  On a warm cache the helper only loads them.
    """
    model = load_model("halfcar")
    simulate(model, model.defaults, paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY, 0.05, paper.FORCE, paper.OMEGA)
    model.kernels.frf(np.array([paper.OMEGA]), paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY, model.defaults)
    routh_count(model.kernels.char_coeffs(model.defaults)[0])
    compile_sweeps()


def build_report(folder: Path, models: tuple[str, ...], say: Callable[[str], None], workers: int = 1) -> list[Claim]:
    """Write ``README.md``, ``summary.json`` and the figures into ``folder``; return the summary rows.

    ``workers=2`` shares the robust design's jobs with a second process (``report.shared_work``), which
    starts on them while this one computes the other sections; the bytes written are the same.
    """
    design = "halfcar" in models
    jobs = section_jobs() if design else ()
    with SharedJobs(jobs, workers - 1 if jobs else 0, prepare_helper) as robust:
        claims: list[Claim] = []
        bodies = []
        total = len(models) * len(SECTIONS)
        step = 0
        for name in models:
            model = load_model(name)
            ctx = Context(model, model.defaults, folder)
            parts = [f"## Model `{name}`\n\n{model.kernels.DESCRIPTION}.\n"]
            for label, section in SECTIONS:
                step += 1
                say(f"[{step}/{total}] {name}: {label}")
                parts.append(section(ctx))
            claims.extend(ctx.claims)
            bodies.append("\n".join(parts))
        if design:
            say("design: notch tuning")
            bodies.append(design_section(folder))
            say("design: comfort at idle, limits, robust stability" + (", two processes" if workers > 1 else ""))
            results = robust.results(lambda k, n: say(f"  robust design: {k} of {n} jobs done"))
            bodies.append(robust_design_section(folder, results))
    text = INTRO + "\n" + _summary(claims) + "\n" + "\n".join(bodies)
    write_text(folder / "README.md", text)
    summary = {
        "paper": {"optimum": [paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY], "routh_lower_bound": paper.ROUTH_LOWER_BOUND},
        "claims": [c.as_json() for c in claims],
    }
    write_text(folder / "summary.json", json.dumps(summary, indent=1, allow_nan=False) + "\n")
    return claims


def reproduce(out: str | Path, model: str = "both", quiet: bool = False, workers: int = 1) -> list[Claim]:
    """Build the report into ``out`` (replacing it only when complete); return the summary rows.

    ``out`` must be new, empty, or a report folder written before (see
    ``halfcar_sym.core.io.output_folder``); anything else is ``OutputError``.  ``workers``: 1 computes
    every section in this process; 2 shares the robust design with a spawned process (as ``halfcar reproduce``
    does on two cores or more; a script that asks for it needs the ``if __name__ == "__main__":`` guard).
    """
    if model not in MODEL_CHOICES:
        raise InputError(f"model {model!r}: choose one of {', '.join(MODEL_CHOICES)}")
    if workers not in WORKER_CHOICES:
        raise InputError(f"workers {workers!r}: choose one of {', '.join(map(str, WORKER_CHOICES))}")

    def say(message: str) -> None:
        if not quiet:
            print(message, file=sys.stderr, flush=True)

    with output_folder(out, "reproduce") as staged:
        claims = build_report(staged.path, MODEL_CHOICES[model], say, workers)
    return claims
