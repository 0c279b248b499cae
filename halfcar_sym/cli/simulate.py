"""``halfcar simulate``: time histories under the excitation ``F cos(omega t)``, passive against delayed feedback.

Writes ``simulation.csv`` (histories) and one PNG per output (for the
half-car like the paper's Figs. 4-8) into ``--out``, and prints the RMS table
(like Table 2, in its row order).  The scenario defaults to the paper's:
``300 cos(50 t)`` in the model's excitation unit over 0-5 s.
If ``(g, tau)`` is unstable a warning with the spectral abscissa goes to stderr
first; the run still goes on, and if the state leaves the bound it stops
there, reports the time and exits 3.
Engine orders at one speed (``--rpm R`` with ``--cylinders`` or ``--orders``)
replace the cosine by the sum of the orders' cosines, integrated as one input.
``--weighting iso2631`` adds the ISO 2631-1 weighted RMS of every acceleration
output over the record and their combined value.
"""

from __future__ import annotations

import argparse
import sys
from types import ModuleType

import numpy as np

from halfcar_sym.cli.common import (
    CliError,
    add_json_option,
    add_model_options,
    add_point_options,
    model_and_params,
    number,
    print_json,
    table,
    warn_about_stability,
)
from halfcar_sym.cli.controls import controls_json, gain_and_delay, point_controls
from halfcar_sym.cli.excitation import add_engine_options, add_weighting_option, excitation_from_args
from halfcar_sym.core import limits
from halfcar_sym.core.errors import InputError
from halfcar_sym.core.io import check_output_folder, output_folder, save_figure, write_csv
from halfcar_sym.report import paper
from halfcar_sym.response import comfort
from halfcar_sym.response.excitation import Excitation
from halfcar_sym.stability.feasibility import feasibility
from halfcar_sym.timedomain.simulate import (
    DEFAULT_BOUND,
    DEFAULT_RATE,
    Comparison,
    check_steps,
    compare,
    sample_count,
    table_rows,
)

DEFAULT_OUT = "simulation"
#: Exit code of a run that left the bound.
EXIT_DIVERGED = 3


def _positive(value: float, what: str) -> float:
    if not value > 0:
        raise CliError(f"{what} {value:g} must be > 0")
    return value


def _fmt(value: float | None, spec: str = ".4g") -> str:
    return "-" if value is None else format(value, spec)


def _csv(comparison: Comparison) -> tuple[list[str], list[np.ndarray]]:
    c, base = comparison.controlled, comparison.passive
    count = c.t.size if base is None else min(c.t.size, base.t.size)
    header = ["time_s"] + [f"{n}_{u.replace('/', '_per_').replace('^', '')}" for n, u in zip(c.output_names,
                                                                                          c.output_units)]
    columns = [c.t[:count]] + [c.outputs[:count, j] for j in range(len(c.output_names))]
    if base is not None:
        header += [f"passive_{h}" for h in header[1:]]
        columns += [base.outputs[:count, j] for j in range(len(base.output_names))]
    return header, columns


def _rows(comparison: Comparison) -> list[tuple[str, str, float | None, float | None, float | None]]:
    """The RMS table's rows: the paper's Table 2 order first (outputs the model has), then the model's others."""
    return table_rows(comparison, tuple(paper.TABLE_2))


def _report(comparison: Comparison, kernels: ModuleType) -> str:
    c = comparison.controlled
    unit = kernels.GAIN_UNIT
    excitation = f"{kernels.EXCITATION} = {c.excitation_text()} {kernels.EXCITATION_UNIT}"
    head = ["output", "unit", "passive RMS", "feedback RMS", "reduction %"]
    rows = [[n, u, _fmt(a), _fmt(b), _fmt(r, ".1f")] for n, u, a, b, r in _rows(comparison)]
    state = "stable" if comparison.stable else "UNSTABLE"
    delay_steps = f"tau/{c.steps_per_delay}" if c.steps_per_delay else "tau = 0"
    lines = [
        f"model {c.model}: g = {c.gain:g} {unit}, tau = {c.delay:g} s ({state}, spectral abscissa "
        f"{comparison.verdict.spectral_abscissa:.4g} 1/s); {excitation}, "
        f"0-{c.t_end:g} s, zero initial history",
        f"RK4 step {c.step:.4g} s ({delay_steps}); RMS = sqrt((1/T) int_0^T x^2 dt) of the solution",
        table(rows, head),
    ]
    return "\n".join(lines)


def drive(excitation: Excitation) -> tuple[np.ndarray, np.ndarray]:
    """``(forces, omegas)`` of the lines at the excitation's one speed (rad/s)."""
    f, a = excitation.table(excitation.speed_grid())
    return a[0], 2.0 * np.pi * f[0]


def _comfort_axes(args: argparse.Namespace, model, rate: float, omegas: np.ndarray):
    """The weighted outputs, or ``None`` without ``--weighting``; the rate must resolve every line."""
    if not args.weighting:
        return None
    top = float(np.max(omegas)) / (2.0 * np.pi)
    if rate <= 2.0 * top:
        raise InputError(f"--rate {rate:g} Hz: the weighting needs more than twice the highest line frequency "
                         f"({top:.4g} Hz)")
    return comfort.comfort_axes(model)


def _comfort(axes, comparison: Comparison, rate: float) -> dict | None:
    """ISO 2631-1 weighted RMS over the record of each weighted output, feedback and passive, and ``a_v``."""
    runs = {"feedback": comparison.controlled, "passive": comparison.passive}
    if any(r is not None and r.stopped_at is not None for r in runs.values()):
        return None
    values = {key: comfort.history_rms(axes, [r.of(a.output) for a in axes], 1.0 / rate)
              for key, r in runs.items() if r is not None}
    joint = comfort.combined_defined(axes)
    out = {"standard": comfort.STANDARD, "method": "the sampled record weighted in the frequency domain (FFT), "
           "taken as one period", "outputs": {}, "formula": comfort.combined_formula(axes) if joint else None}
    for i, a in enumerate(axes):
        out["outputs"][a.output] = {"weighting": a.weighting, "axis": a.axis, "factor": a.factor,
                                    **{f"{key}_rms": v[i] for key, v in values.items()}}
    for key, v in values.items():
        out[f"{key}_combined"] = comfort.combined_value(axes, v) if joint else None
    return out


def _comfort_text(weighted: dict) -> str:
    passive = "passive_combined" in weighted
    head = ["ISO 2631-1 weighted RMS", "weighting", "axis", "k", "feedback"] + (["passive"] if passive else [])
    rows = [[n, o["weighting"], o["axis"], f"{o['factor']:g}", f"{o['feedback_rms']:.4g}"]
            + ([f"{o['passive_rms']:.4g}"] if passive else []) for n, o in weighted["outputs"].items()]
    if weighted["formula"] is not None:
        rows.append(["a_v (m/s^2)", "", "", "", f"{weighted['feedback_combined']:.4g}"]
                    + ([f"{weighted['passive_combined']:.4g}"] if passive else []))
    tail = weighted["formula"] or "no combined value: two outputs share an axis"
    return "\n".join([table(rows, head), f"{tail}; {weighted['method']}"])


def run(args: argparse.Namespace) -> int:
    """Simulate, write CSV and PNGs, print the RMS table (or JSON); exit 3 if a run diverged."""
    model, p = model_and_params(args, general=True)
    c = point_controls(args, model)
    if not model.single_loop:
        from halfcar_sym.cli.simulate_general import run_general

        return run_general(args, model, p, c)
    g, tau = gain_and_delay(model, c)
    t_end = _positive(args.t_end, "--t-end")
    rate = _positive(args.rate, "--rate")
    bound = _positive(args.bound, "--bound")
    check_output_folder(args.out, "simulate")
    excitation = excitation_from_args(args, args.force, args.omega, ranges=False)
    forces, omegas = drive(excitation)
    axes = _comfort_axes(args, model, rate, omegas)
    runs = 1 if args.no_passive else 2
    limits.simulation(sample_count(t_end, rate), 0, runs, name=f"--t-end {t_end:g} at --rate {rate:g}")
    check_steps(model, p, g, tau, t_end, omegas)
    verdict = feasibility(model, p, g, tau, strict=True, compiled=False)
    warn_about_stability("simulate", verdict, model.kernels.GAIN_UNIT, "the response grows; simulating anyway")
    comparison = compare(model, p, g, tau, t_end=t_end, force=forces, omega=omegas, rate=rate,
                         passive=not args.no_passive, bound=bound, verdict=verdict)
    weighted = _comfort(axes, comparison, rate) if axes is not None else None
    from halfcar_sym.plotting.simulation import figure_name, history_figure  # matplotlib: only when drawing

    header, columns = _csv(comparison)
    k = model.kernels
    names = [r[0] for r in _rows(comparison)]
    with output_folder(args.out, "simulate") as staged:
        files = [write_csv(staged.path / "simulation.csv", header, columns)]
        for name in names:
            fig = history_figure(name, comparison.controlled, comparison.passive, comparison.stable, k.GAIN_UNIT,
                                 (k.EXCITATION, k.EXCITATION_UNIT))
            files.append(save_figure(fig, staged.path / figure_name(name)))
        files = [staged.final(f) for f in files]
    stopped = comparison.stopped_at
    if args.json:
        result = comparison.as_json()
        result["controls"] = controls_json(model, c)
        if excitation.engine is not None:
            result["excitation"] = excitation.as_json()
        if weighted is not None:
            result["comfort"] = weighted
        print_json(result)
    else:
        print(_report(comparison, k))
        if weighted is not None:
            print(_comfort_text(weighted))
        print("wrote " + ", ".join(str(f) for f in files))
    if stopped is not None:
        which = "feedback" if comparison.controlled.stopped_at is not None else "passive"
        print(
            f"halfcar simulate: the {which} run diverged: stopped at t = {stopped:.6g} s, where a state component "
            f"left |y| <= {bound:g} (SI units); no RMS reported",
            file=sys.stderr,
        )
        return EXIT_DIVERGED
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``simulate`` to the subcommands."""
    parser = sub.add_parser("simulate", help="time histories and RMS table (passive against delayed feedback)")
    add_point_options(parser)
    parser.add_argument("--t-end", type=number, default=paper.T_END, metavar="S",
                        help="duration in s (default %(default)g, the paper's)")
    parser.add_argument("--force", type=number, default=paper.FORCE, metavar="F",
                        help="excitation amplitude, in the model's excitation unit (default %(default)g, the paper's "
                        "N on the engine)")
    parser.add_argument("--omega", type=number, default=paper.OMEGA, metavar="RAD_S",
                        help="excitation frequency in rad/s (default %(default)g, the paper's)")
    parser.add_argument("--rate", type=number, default=DEFAULT_RATE, metavar="HZ",
                        help="sampling rate of the histories in Hz (default %(default)g); RMS does not depend on it")
    parser.add_argument("--bound", type=number, default=DEFAULT_BOUND, metavar="B",
                        help="stop when a state component (m, rad, m/s, rad/s) exceeds B in size (default %(default)g)")
    add_engine_options(parser, ranges=False)
    add_weighting_option(parser, "over the record")
    parser.add_argument("--no-passive", action="store_true", help="skip the passive (g = 0) run")
    parser.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                        help="folder for simulation.csv and the figures (default %(default)s)")
    add_model_options(parser)
    add_json_option(parser)
    parser.set_defaults(run=run)
