"""``halfcar frf``: amplitude and phase of each displacement output and of the objective, with the passive beside.

Writes ``frf.csv`` and ``frf.png`` (for the half-car like the paper's Fig. 3)
into ``--out``.  Amplitudes are in each output's unit per the excitation's
unit (m/N, rad/N for the half-car); dB is ``20 log10`` of that.
With engine orders (``--rpm``) or ``--weighting iso2631`` it also gives every
output's steady state under the excitation's lines (``--force`` at
``--omega``, or the orders; worst case over an rpm range) and, weighted, the
ISO 2631-1 RMS of the acceleration outputs with their combined value; engine
orders widen the band to hold their frequencies.
If ``(g, tau)`` is unstable the closed-loop response is only formal: a
warning goes to stderr and the JSON has ``"stable": false``.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass

import numpy as np

from halfcar_sym.cli.common import (
    CliError,
    add_json_option,
    add_model_options,
    add_objective_options,
    add_point_options,
    model_and_params,
    number,
    objective_terms,
    print_json,
    table,
    warn_about_stability,
)
from halfcar_sym.cli.controls import gain_and_delay, point_controls, point_json
from halfcar_sym.cli.excitation import add_engine_options, add_weighting_option, excitation_from_args
from halfcar_sym.core import limits
from halfcar_sym.core.io import check_output_folder, output_folder, save_figure, write_csv
from halfcar_sym.report import paper
from halfcar_sym.response import comfort
from halfcar_sym.response.excitation import Excitation
from halfcar_sym.response.frf import (
    FrequencyResponse,
    amplitude_db,
    displacement_outputs,
    frequency_grid,
    frequency_response,
    phase_deg,
    system_response,
)
from halfcar_sym.response.lines import ComfortResponse, LineResponse, comfort_response, line_response
from halfcar_sym.response.objective import LINES, Objective, ObjectiveSpec, objective_curve, single_loop_transfer
from halfcar_sym.stability.feasibility import Feasibility, feasibility

DEFAULT_OUT = "frf"


def _outputs_json(resp: FrequencyResponse, outputs: tuple[str, ...]) -> dict:
    return {n: {"amplitude": resp.amplitude(n), "phase_deg": resp.phase_deg(n)} for n in outputs}


def _csv_columns(
    closed: FrequencyResponse, passive: FrequencyResponse, outputs: tuple[str, ...], obj, obj_passive
) -> tuple[list[str], list[np.ndarray]]:
    header = ["frequency_hz", "omega_rad_s"]
    columns = [closed.frequency_hz, closed.omega]
    for prefix, resp, j in (("", closed, obj), ("passive_", passive, obj_passive)):
        for n in outputs:
            amp = resp.amplitude(n)
            header += [f"{prefix}{n}_amplitude", f"{prefix}{n}_amplitude_db", f"{prefix}{n}_phase_deg"]
            columns += [amp, amplitude_db(amp), phase_deg(resp.of(n))]
        if j is not None:
            header += [f"{prefix}objective", f"{prefix}objective_db"]
            columns += [j, amplitude_db(j)]
    return header, columns


def _summary(closed, passive, outputs, obj, obj_passive, verdict: Feasibility, unit: str) -> str:
    f = closed.frequency_hz
    rows = []
    items = [(n, closed.amplitude(n), passive.amplitude(n)) for n in outputs]
    if obj is not None:
        items.append(("objective J", obj, obj_passive))
    for name, a, b in items:
        ka, kb = int(np.nanargmax(a)), int(np.nanargmax(b))
        rows.append([name, f"{a[ka]:.4g}", f"{f[ka]:.3g}", f"{b[kb]:.4g}", f"{f[kb]:.3g}"])
    head = ["response (per unit of excitation)", "peak, feedback", "at Hz", "peak, passive", "at Hz"]
    state = "stable" if verdict.feasible else "UNSTABLE (closed-loop response only formal)"
    lines = [
        f"g = {closed.gain:g} {unit}, tau = {closed.delay:g} s: {state}; "
        f"spectral abscissa {verdict.spectral_abscissa:.6g} 1/s",
        table(rows, head),
    ]
    return "\n".join(lines)


@dataclass(frozen=True)
class LineSection:
    """The steady state under the excitation's lines, feedback and passive, and its ISO 2631-1 weighting."""

    excitation: Excitation
    closed: LineResponse
    passive: LineResponse
    objective: tuple[tuple[float, float], tuple[float, float]]  # ((rpm, J) feedback, (rpm, J) passive)
    comfort: tuple[ComfortResponse, ComfortResponse] | None
    units: tuple[str, ...]  # of the outputs, in the model's order

    def as_json(self) -> dict:
        (rc, jc), (rp, jp) = self.objective
        out = {"excitation": self.excitation.as_json(), "lines": self.closed.as_json(),
               "passive_lines": self.passive.as_json(),
               "lines_objective": {"value": jc, "worst_rpm": rc, "passive": jp, "passive_worst_rpm": rp}}
        if self.comfort is not None:
            out["comfort"] = {"feedback": self.comfort[0].as_json(), "passive": self.comfort[1].as_json()}
        return out


def _line_section(args: argparse.Namespace, model, p: np.ndarray, point: tuple[float, float],
                  spec: ObjectiveSpec) -> LineSection:
    excitation = excitation_from_args(args, args.force, args.omega)
    transfer = single_loop_transfer(model, p)
    names = tuple(model.output_names)
    closed, passive = (line_response(transfer, x, excitation, names) for x in (point, (0.0, 0.0)))
    J = Objective(model, p, ObjectiveSpec(norm=LINES, outputs=spec.outputs, weights=spec.weights,
                                          excitation=excitation))
    section = (J.worst(point), J.worst((0.0, 0.0)))
    weighted = None
    if args.weighting:
        axes = comfort.comfort_axes(model)
        rows = [model.output_index(a.output) for a in axes]
        weighted = tuple(comfort_response(transfer, x, excitation, axes, rows) for x in (point, (0.0, 0.0)))
    return LineSection(excitation, closed, passive, section, weighted, tuple(model.kernels.OUTPUT_UNITS))


def _rpm(value: float) -> str:
    return "-" if not np.isfinite(value) else f"{value:.5g}"


def _line_text(section: LineSection, spec: ObjectiveSpec, unit: str) -> str:
    c, b = section.closed, section.passive
    rows = [[n, u, f"{c.worst_rms[n]:.4g}", _rpm(c.worst_rpm[n]), f"{b.worst_rms[n]:.4g}", _rpm(b.worst_rpm[n])]
            for n, u in zip(c.output_names, section.units)]
    (rc, jc), (rp, jp) = section.objective
    rows.append([f"J = {spec.formula().replace('|', '')}", "", f"{jc:.4g}", _rpm(rc), f"{jp:.4g}", _rpm(rp)])
    head = ["steady-state RMS", "unit", "feedback", "at rpm", "passive", "at rpm"]
    lines = [f"under {section.excitation.describe(unit)}:", table(rows, head)]
    if section.comfort is not None:
        lines.append(_comfort_text(*section.comfort))
    return "\n".join(lines)


def _comfort_text(closed: ComfortResponse, passive: ComfortResponse) -> str:
    rows = [[a.output, a.weighting, a.axis, f"{a.factor:g}", f"{np.max(closed.weighted_rms[i]):.4g}",
             f"{np.max(passive.weighted_rms[i]):.4g}"] for i, a in enumerate(closed.axes)]  # largest over the speeds
    if closed.combined is not None:
        rows.append(["a_v (m/s^2)", "", "", "", f"{closed.worst:.4g}", f"{passive.worst:.4g}"])
    head = ["ISO 2631-1 weighted RMS", "weighting", "axis", "k", "feedback", "passive"]
    return "\n".join([table(rows, head), closed.formula()])


def _general_verdict(model, p: np.ndarray, c: np.ndarray) -> Feasibility:
    """The stability verdict of any model at ``c`` (``spectrum.stability_verdict``), in the single-loop shape."""
    from halfcar_sym.stability.spectrum import stability_verdict

    v = stability_verdict(model.system(p, c))
    counted = v.roots.counted if v.roots is not None else -1
    return Feasibility(math.nan, math.nan, 0.0, counted, v.abscissa, v.stable, True)


def run(args: argparse.Namespace) -> int:
    """Compute, write CSV and PNG, print the summary (or JSON)."""
    model, p = model_and_params(args, general=True)
    c = point_controls(args, model)
    if not model.single_loop:
        return run_general(args, model, p, c)
    g, tau = gain_and_delay(model, c)
    terms, weights = objective_terms(model, args.outputs, args.weights)
    band = excitation_from_args(args, args.force, args.omega).band_with_lines(tuple(args.band))
    spec = ObjectiveSpec(band_hz=band, outputs=terms, weights=weights, points=args.points)
    spec = spec.for_model(model)
    limits.frf_points(args.points, "--points")
    f = frequency_grid(band, args.points)
    check_output_folder(args.out, "frf")
    closed = frequency_response(model, p, g, tau, f)
    passive = frequency_response(model, p, 0.0, 0.0, f)
    outputs = displacement_outputs(model)
    obj, obj_passive = objective_curve(closed, spec), objective_curve(passive, spec)
    verdict = feasibility(model, p, g, tau, margin=0.0, strict=True, compiled=False)
    unit = model.kernels.GAIN_UNIT
    warn_about_stability("frf", verdict, unit, "the closed-loop response is only formal")
    section = _line_section(args, model, p, (g, tau), spec) if args.rpm or args.weighting else None
    from halfcar_sym.plotting.frf import frf_figure  # matplotlib is slow to import: only when drawing

    header, columns = _csv_columns(closed, passive, outputs, obj, obj_passive)
    if section is not None and section.comfort is not None:
        _weighted_columns(section.comfort[0].axes, closed, passive, header, columns)
    fig = frf_figure(closed, passive, outputs, obj, obj_passive, spec.formula(), verdict.feasible, unit)
    with output_folder(args.out, "frf") as staged:
        csv_path = staged.final(write_csv(staged.path / "frf.csv", header, columns))
        png_path = staged.final(save_figure(fig, staged.path / "frf.png"))
    if args.json:
        print_json(
            {
                "model": model.name,
                **point_json(model, c),
                "objective_outputs": list(spec.outputs),
                "weights": list(spec.weights),
                "frequency_hz": f,
                "outputs": _outputs_json(closed, outputs),
                "objective": obj,
                "passive": {"outputs": _outputs_json(passive, outputs), "objective": obj_passive},
                "stable": verdict.feasible,
                "spectral_abscissa": verdict.spectral_abscissa,
                "files": {"csv": str(csv_path), "png": str(png_path)},
                **(section.as_json() if section is not None else {}),
            }
        )
        return 0
    print(_summary(closed, passive, outputs, obj, obj_passive, verdict, unit))
    if section is not None:
        print(_line_text(section, spec, model.kernels.EXCITATION_UNIT))
    print(f"wrote {csv_path} and {png_path}")
    return 0


def run_general(args: argparse.Namespace, model, p: np.ndarray, c: np.ndarray) -> int:
    """``frf`` for a model with other controls than one gain and one delay: the outputs by linear solves."""
    if args.rpm or args.weighting or args.cylinders:
        raise CliError("engine orders and --weighting in frf cover single-loop models so far; model "
                       f"{model.name} has the controls {', '.join(model.control_names)}")
    terms, weights = objective_terms(model, args.outputs, args.weights)
    spec = ObjectiveSpec(band_hz=tuple(args.band), outputs=terms, weights=weights, points=args.points).for_model(model)
    limits.frf_points(args.points, "--points")
    f = frequency_grid(tuple(args.band), args.points)
    check_output_folder(args.out, "frf")
    point = ", ".join(f"{n} = {v:g}" for n, v in zip(model.control_names, c))
    passive_c = np.array([0.0 if k == "gain" else v for k, v in zip(model.control_kinds, c)])
    closed = system_response(model, p, c, f, point)
    passive = system_response(model, p, passive_c, f, "passive")
    outputs = displacement_outputs(model) or tuple(model.output_names)
    obj, obj_passive = objective_curve(closed, spec), objective_curve(passive, spec)
    verdict = _general_verdict(model, p, c)
    if not verdict.feasible:
        print(f"halfcar frf: warning: {point} is unstable (spectral abscissa {verdict.spectral_abscissa:.4g} 1/s): "
              "the closed-loop response is only formal", file=sys.stderr, flush=True)
    from halfcar_sym.plotting.frf import frf_figure

    header, columns = _csv_columns(closed, passive, outputs, obj, obj_passive)
    fig = frf_figure(closed, passive, outputs, obj, obj_passive, spec.formula(), verdict.feasible)
    with output_folder(args.out, "frf") as staged:
        csv_path = staged.final(write_csv(staged.path / "frf.csv", header, columns))
        png_path = staged.final(save_figure(fig, staged.path / "frf.png"))
    if args.json:
        print_json({
            "model": model.name, **point_json(model, c), "objective_outputs": list(spec.outputs),
            "weights": list(spec.weights), "frequency_hz": f, "outputs": _outputs_json(closed, outputs),
            "objective": obj, "passive": {"outputs": _outputs_json(passive, outputs), "objective": obj_passive},
            "stable": verdict.feasible, "spectral_abscissa": verdict.spectral_abscissa,
            "files": {"csv": str(csv_path), "png": str(png_path)},
        })
        return 0
    print(f"model {model.name}, {point}:")
    print(_summary(closed, passive, outputs, obj, obj_passive, verdict, "").split("\n", 1)[1])
    print(f"{'stable' if verdict.feasible else 'UNSTABLE'}; spectral abscissa {verdict.spectral_abscissa:.6g} 1/s")
    print(f"wrote {csv_path} and {png_path}")
    return 0


def _weighted_columns(axes, closed: FrequencyResponse, passive: FrequencyResponse, header: list[str],
                      columns: list[np.ndarray]) -> None:
    """``{output}_weighted_amplitude`` (|W H| per unit of excitation) of each weighted output, feedback and passive."""
    for prefix, resp in (("", closed), ("passive_", passive)):
        for a in axes:
            header.append(f"{prefix}{a.output}_weighted_amplitude")
            columns.append(np.abs(resp.of(a.output) * a.response(resp.frequency_hz)))


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``frf`` to the subcommands."""
    parser = sub.add_parser("frf", help="frequency response of each output and of the objective, with the passive")
    add_point_options(parser)
    add_objective_options(parser)
    parser.add_argument("--force", type=number, default=paper.FORCE, metavar="F",
                        help="amplitude of the single cosine (and of the firing order of --cylinders) for the steady "
                        "state, in the model's excitation unit (default %(default)g, the paper's N)")
    parser.add_argument("--omega", type=number, default=paper.OMEGA, metavar="RAD_S",
                        help="frequency of the single cosine in rad/s (default %(default)g, the paper's)")
    add_engine_options(parser)
    add_weighting_option(parser, "steady state under the excitation's lines")
    parser.add_argument(
        "--out", default=DEFAULT_OUT, metavar="DIR", help="folder for frf.csv and frf.png (default %(default)s)"
    )
    add_model_options(parser)
    add_json_option(parser)
    parser.set_defaults(run=run)
