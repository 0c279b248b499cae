"""Report sections on design: the optimum under each norm (eq. 7) and the objective's amplitude (Fig. 3)."""

from __future__ import annotations

import math

import numpy as np

from halfcar_sym.report import paper
from halfcar_sym.report.claims import Source
from halfcar_sym.report.context import Context, cli_number
from halfcar_sym.report.markdown import num, table
from halfcar_sym.response.frf import frequency_grid, frequency_response
from halfcar_sym.response.objective import NORMS, ObjectiveSpec, objective_curve
from halfcar_sym.response.optimise import optimise
from halfcar_sym.stability.crossing import static_boundary
from halfcar_sym.stability.roots import rightmost_roots

#: Fig. 3's split: the paper says the reduction is mostly below this frequency (Hz).
FIG3_SPLIT_HZ = 2.0
#: The paper's published point, evaluated beside every optimum.
PAPER_POINT = (paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY)


def paper_objective(norm: str = "peak") -> ObjectiveSpec:
    """The objective of eq. (7) under ``norm`` (``at``: at the paper's excitation frequency)."""
    return ObjectiveSpec(norm=norm, omega0=paper.OMEGA, outputs=paper.OBJECTIVE_OUTPUTS, weights=paper.WEIGHTS)


def optimum_section(ctx: Context) -> str:
    """The optimum under each norm, and the paper's point evaluated the same way."""
    rows = []
    for norm in NORMS:
        result = optimise(ctx.model, ctx.p, paper_objective(norm), reference=PAPER_POINT, compiled=True)
        ctx.optima[norm] = result
        rows.append([
            norm, num(result.gain, 6), num(result.delay, 5), num(result.objective, 5), num(result.passive_objective, 5),
            f"{result.improvement_percent:.1f}", num(result.spectral_abscissa, 4),
            num(result.reference_point.objective, 5), "yes" if result.reference_point.feasible else "no",
        ])
    best = ctx.optima["peak"]
    pp = best.reference_point
    roots = rightmost_roots(ctx.model, ctx.p, paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY, compiled=False)
    z = roots.rightmost
    near = [
        n for n, r in ctx.optima.items()
        if math.isclose(r.gain, paper.OPTIMUM_GAIN, rel_tol=0.02) and math.isclose(r.delay, paper.OPTIMUM_DELAY,
                                                                                    rel_tol=0.10)
    ]
    src = ctx.argv("optimise", "--norm", "peak")
    ctx.claim(
        "Optimum (g, tau)",
        f"g = {paper.OPTIMUM_GAIN:g} N/m, tau = {paper.OPTIMUM_DELAY:g} s",
        f"peak norm: g = {num(best.gain, 6)} N/m, tau = {num(best.delay, 4)} s "
        f"(J {best.improvement_percent:.1f} % below passive, every root Re s <= -{best.margin:g} 1/s)",
        bool(near),
        "the published point is unstable, so the constrained optimum cannot be there; ours sits on the "
        "margin boundary just above g = -ke" if not near else f"within 2 % / 10 % under the {near[0]} norm",
        [Source(src, ("gain",), best.gain), Source(src, ("delay",), best.delay),
         Source(src, ("improvement_percent",), best.improvement_percent)],
    )
    rsrc = ctx.argv("roots", "--gain", cli_number(paper.OPTIMUM_GAIN), "--delay", cli_number(paper.OPTIMUM_DELAY))
    ctx.claim(
        "The published optimum is a stable controller",
        "used as the design point (implied stable)",
        f"spectral abscissa {num(roots.spectral_abscissa, 6)} 1/s: unstable",
        roots.stable,
        f"g = {paper.OPTIMUM_GAIN:g} < -ke = {num(static_boundary(ctx.model, ctx.p), 6)} N/m, below the paper's own "
        "Routh bound: P(0) + g Q(0) < 0, so a real root is positive for every delay",
        [Source(rsrc, ("spectral_abscissa",), roots.spectral_abscissa)],
    )
    header = ["norm", "g (N/m)", "tau (s)", "J", "J passive", "improvement %", "spectral abscissa (1/s)",
              "J at paper's point", "paper's point feasible"]
    return (
        "### Optimum (eq. 7)\n\n"
        "`J = 0.3 |H_Xc| + 0.7 |H_theta|` (m/N and rad/N) turned into one number by each norm over 0-10 Hz "
        "(`peak`: largest value; `rms`: root mean square; `at`: value at 50 rad/s), minimised over "
        "g in [-3e5, 3e5] N/m and tau in [0, 0.2] s subject to every root having Re s <= -0.5 1/s "
        f"(`halfcar optimise --model {ctx.name} --norm NORM`):\n\n"
        + table(header, rows)
        + f"\nAt the paper's point (g, tau) = ({paper.OPTIMUM_GAIN:g} N/m, {paper.OPTIMUM_DELAY:g} s) the rightmost "
        f"root is s = {num(z.real, 6)} {'+' if z.imag >= 0 else '-'} {num(abs(z.imag), 4)}i 1/s: the point is "
        f"unstable (J there is only formal: {num(pp.objective, 5)} under the peak norm). It lies below the "
        f"static boundary g = -P(0)/Q(0) = {num(static_boundary(ctx.model, ctx.p), 6)} N/m, where a real root "
        "crosses s = 0 whatever the delay, so no delay can make it stable. The best feasible points of every norm "
        "crowd against that boundary: the objective keeps falling as the feedback softens the engine mount, "
        "and the stability margin is what stops it.\n"
    )


def _objective_curve(ctx: Context, g: float, tau: float, f: np.ndarray) -> np.ndarray:
    resp = frequency_response(ctx.model, ctx.p, g, tau, f)
    return objective_curve(resp, paper_objective())


def below_split_share(frequency_hz: np.ndarray, passive: np.ndarray, controlled: np.ndarray) -> float:
    """Share (0..1) of the reduction area ``int (J_passive - J) df`` that lies below ``FIG3_SPLIT_HZ``."""
    gain = passive - controlled
    below = frequency_hz <= FIG3_SPLIT_HZ
    total = np.trapezoid(gain, frequency_hz)
    return float(np.trapezoid(gain[below], frequency_hz[below]) / total) if total > 0 else 0.0


def response_section(ctx: Context) -> str:
    """Fig. 3: the objective over 0-10 Hz, passive, at the paper's point and at our optimum."""
    best = ctx.optima["peak"]
    f = frequency_grid()
    passive = _objective_curve(ctx, 0.0, 0.0, f)
    ours = _objective_curve(ctx, best.gain, best.delay, f)
    theirs = _objective_curve(ctx, paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY, f)
    from halfcar_sym.report.figures import objective_figure

    fig = objective_figure(
        f,
        [
            ("passive (g = 0)", passive, "k--"),
            (f"paper's point ({paper.OPTIMUM_GAIN:g} N/m, {paper.OPTIMUM_DELAY:g} s), unstable: formal", theirs, "C3:"),
            (f"our optimum, peak norm ({best.gain:.6g} N/m, {best.delay:.4g} s)", ours, "C0-"),
        ],
        f"{ctx.name}: objective amplitude (Fig. 3)",
        FIG3_SPLIT_HZ,
    )
    fig_name = ctx.save(fig, "fig3-objective")
    share = below_split_share(f, passive, ours)
    below = f <= FIG3_SPLIT_HZ
    with np.errstate(divide="ignore"):
        db = 20.0 * np.log10(passive / ours)
    src = ctx.argv("frf", "--gain", cli_number(best.gain), "--delay", cli_number(best.delay))
    ctx.claim(
        "Fig. 3: the reduction is mostly below 2 Hz",
        "large reduction of J at 0-2 Hz, little above (amplitudes small there)",
        f"{100 * share:.0f} % of the reduction area int (J_passive - J) df lies below 2 Hz at our optimum",
        share > 0.5,
        "the body modes near 1 Hz carry most of J, so most of the absolute reduction is there",
        [Source(src, ("objective",), None), Source(src, ("passive", "objective"), None)],
    )
    peak_i = int(np.argmax(passive))
    return (
        "### Frequency response (Fig. 3)\n\n"
        f"`J(f)` in dB re 1 m/N over 0-10 Hz (`halfcar frf --model {ctx.name} --gain G --delay T`).\n\n"
        f"![objective]({fig_name})\n\n"
        f"The passive objective peaks at {num(float(f[peak_i]), 3)} Hz ({num(float(passive[peak_i]), 4)} m/N). "
        f"At our optimum (peak norm) the peak falls to {num(float(ours.max()), 4)} m/N. "
        f"{100 * share:.0f} % of the area between the passive and controlled curves lies below 2 Hz, as the paper "
        f"says; measured in dB, though, the reduction is about the same at every frequency "
        f"({np.mean(db[below]):.1f} dB mean below 2 Hz, {np.mean(db[~below]):.1f} dB above). The curve at the paper's "
        "point is drawn for comparison only: that closed loop is unstable, so it has no steady response.\n"
    )
