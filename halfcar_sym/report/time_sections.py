"""Report section on the time domain: Figs. 4-8 and Table 2."""

from __future__ import annotations

import math

from halfcar_sym.report import paper
from halfcar_sym.report.claims import Source
from halfcar_sym.report.context import Context, cli_number
from halfcar_sym.report.markdown import num, table
from halfcar_sym.stability.feasibility import feasibility
from halfcar_sym.timedomain.simulate import Comparison, compare, table_rows

#: A published RMS value counts as reproduced within this relative difference.
RMS_TOLERANCE = 0.10


def _rms_rows(passive: Comparison, scenarios: list[tuple[str, Comparison]]) -> list[list[str]]:
    rows = []
    base = {r[0]: r for r in table_rows(passive)}
    for name, (pub_passive, pub_feedback, pub_red) in paper.TABLE_2.items():
        _, unit, ours_passive, _, _ = base[name]
        row = [f"{name} ({unit})", num(pub_passive, 3), num(ours_passive, 4),
               num(ours_passive / pub_passive if ours_passive else None, 3), num(pub_feedback, 3)]
        for k, (_, comp) in enumerate(scenarios):
            rms = comp.controlled.rms_dict()[name]
            red = comp.reduction()[name]
            row += [num(rms, 4), "-" if red is None else f"{red:.1f}"]
            if k == 0:
                row.append(num(rms / pub_feedback if rms is not None else None, 3))
        row.append(f"{pub_red:.1f}")
        rows.append(row)
    return rows


def _scenarios(ctx: Context) -> tuple[list[tuple[str, str, float, float]], list[tuple[str, Comparison]]]:
    """The points shown (label, figure stem, gain, delay) and their passive-against-feedback comparisons: the
    paper's point, our optima (peak and at-50-rad/s norms)."""
    points = [("paper's point", "papers-point", paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY)]
    for norm in ("peak", "at"):
        r = ctx.optima[norm]
        points.append((f"our optimum ({norm} norm)", f"our-optimum-{norm}", r.gain, r.delay))
    scenarios = [(label, compare(ctx.model, ctx.p, g, tau, paper.T_END, paper.FORCE, paper.OMEGA,
                                 verdict=feasibility(ctx.model, ctx.p, g, tau, compiled=False)))
                 for label, _, g, tau in points]
    return points, scenarios


def _history_figures(ctx: Context, points: list[tuple[str, str, float, float]],
                     scenarios: list[tuple[str, Comparison]]) -> list[str]:
    """Figs. 4-8: one figure of time histories per scenario, passive and with feedback; their file names."""
    from halfcar_sym.report.figures import histories_figure

    figures = []
    for (label, comp), (_, stem, _, _) in zip(scenarios, points):
        state = "stable" if comp.stable else f"UNSTABLE, spectral abscissa {comp.verdict.spectral_abscissa:.3g} 1/s"
        runs = [("passive (g = 0)", comp.passive, "k-"),
                (f"{label}: g = {comp.controlled.gain:.6g} N/m, tau = {comp.controlled.delay:.4g} s", comp.controlled,
                 "C3-" if not comp.stable else "C0-")]
        run = comp.controlled
        title = (f"{ctx.name}: {label}, {state}; {run.force:g} cos({run.omega:g} t) N on the engine, "
                 "zero initial history")
        figures.append(ctx.save(histories_figure(runs, title), f"figs4-8-{stem}"))
    return figures


def _table_2_claims(ctx: Context, best: Comparison) -> None:
    """The paper's Table 2 claims (passive RMS values, reductions), checked at our peak-norm optimum."""
    peak = ctx.optima["peak"]
    src = ctx.argv("simulate", "--gain", cli_number(peak.gain), "--delay", cli_number(peak.delay))
    ratios = []
    sources = []
    for name, (pub_passive, _, _) in paper.TABLE_2.items():
        value = best.passive.rms_dict()[name]
        ratios.append(value / pub_passive)
        sources.append(Source(src, ("passive_rms", name), value))
    close = all(abs(r - 1.0) <= RMS_TOLERANCE for r in ratios)
    ctx.claim(
        "Table 2: passive RMS values",
        ", ".join(f"{n} {num(v[0], 3)}" for n, v in paper.TABLE_2.items()),
        ", ".join(f"{n} {num(best.passive.rms_dict()[n], 3)}" for n in paper.TABLE_2)
        + f" (ours / paper: {min(ratios):.3g} to {max(ratios):.3g})",
        close,
        "the paper's own table is inconsistent with a 50 rad/s response: see the acceleration-to-displacement "
        "ratios in the time-domain section" if not close else f"within {100 * RMS_TOLERANCE:.0f} %",
        sources,
    )
    reds = best.reduction()
    red_sources = [Source(src, ("reduction_percent", n), reds[n]) for n in paper.TABLE_2]
    ctx.claim(
        "Table 2: RMS reductions 56.8-65.1 % with the delayed feedback",
        ", ".join(f"{n} {v[2]:.1f} %" for n, v in paper.TABLE_2.items()),
        "at our peak-norm optimum: " + ", ".join(f"{n} {reds[n]:.1f} %" for n in paper.TABLE_2),
        all(abs(reds[n] - v[2]) <= 100 * RMS_TOLERANCE * v[2] / 100 for n, v in paper.TABLE_2.items()),
        "the paper's point is unstable (its responses grow), so its reductions cannot be reproduced; "
        "a stable controller still reduces every indicator by about half",
        red_sources,
    )


def _rms_header(scenarios: list[tuple[str, Comparison]]) -> list[str]:
    header = ["indicator", "paper passive", "ours passive", "ours / paper", "paper feedback"]
    for k, (label, _) in enumerate(scenarios):
        header += [f"{label} RMS", f"{label} reduction %"] + (["paper's point / paper feedback"] if k == 0 else [])
    header.append("paper reduction %")
    return header


def time_section(ctx: Context) -> str:
    """Figs. 4-8 and Table 2: passive, the paper's point, our optima (peak and at-50-rad/s norms)."""
    points, scenarios = _scenarios(ctx)
    passive = scenarios[1][1]
    figures = _history_figures(ctx, points, scenarios)
    best = scenarios[1][1]
    _table_2_claims(ctx, best)
    header = _rms_header(scenarios)
    paper_ratio_a = paper.TABLE_2["body_acceleration"][0] / paper.TABLE_2["body_displacement"][0]
    paper_ratio_p = paper.TABLE_2["pitch_acceleration"][0] / paper.TABLE_2["pitch_angle"][0]
    pr = best.passive.rms_dict()
    ours_ratio_a = pr["body_acceleration"] / pr["body_displacement"]
    ours_ratio_p = pr["pitch_acceleration"] / pr["pitch_angle"]
    growth = scenarios[0][1]
    text = (
        "### Time histories and RMS (Figs. 4-8, Table 2)\n\n"
        f"`{paper.FORCE:g} cos({paper.OMEGA:g} t)` N on the engine from rest over 0-{paper.T_END:g} s; RMS is "
        "`sqrt((1/T) int_0^T x^2 dt)` of the integrator's solution "
        f"(`halfcar simulate --model {ctx.name} --gain G --delay T`).\n\n"
        + table(header, _rms_rows(passive, scenarios))
        + "\nThe paper's passive column cannot come from this model under this excitation. For a response "
        f"dominated by the {paper.OMEGA:g} rad/s forcing, RMS acceleration / RMS displacement is close to "
        f"w^2 = {paper.OMEGA**2:g} 1/s^2; ours is {ours_ratio_a:.4g} (body) and {ours_ratio_p:.4g} (pitch), the "
        f"paper's Table 2 gives {paper_ratio_a:.3g} and {paper_ratio_p:.3g}, which would need most of the motion "
        f"at {math.sqrt(paper_ratio_a) / (2 * math.pi):.2g} and {math.sqrt(paper_ratio_p) / (2 * math.pi):.2g} Hz, "
        "where the engine force has no energy.\n\n"
        f"At the paper's point the closed loop is unstable (spectral abscissa "
        f"{growth.verdict.spectral_abscissa:.4g} 1/s): the responses grow like "
        f"e^({growth.verdict.spectral_abscissa:.3g} t), a factor "
        f"{math.exp(growth.verdict.spectral_abscissa * paper.T_END):.3g} over {paper.T_END:g} s, and any RMS "
        "over a window only measures how long one waited.\n\n"
        + "".join(f"![time histories]({name})\n\n" for name in figures)
    )
    return text
