"""The report's sections, one function per claim group of the paper.

Each section computes through the same Python API the commands use, writes
its figures, returns its Markdown and adds its rows to the summary.  None
computes anything of its own: it only calls the analyses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from halfcar_sym import paper
from halfcar_sym.analysis.chart import ChartResult, chart
from halfcar_sym.analysis.crossing import static_boundary
from halfcar_sym.analysis.feasibility import feasibility
from halfcar_sym.analysis.frf import frequency_grid, frequency_response
from halfcar_sym.analysis.objective import NORMS, OBJECTIVE_OUTPUTS, ObjectiveSpec, weighted_amplitude
from halfcar_sym.analysis.optimise import OptimumResult, optimise
from halfcar_sym.analysis.roots import rightmost_roots
from halfcar_sym.analysis.routh import format_polynomial, routh_analysis
from halfcar_sym.analysis.simulate import Comparison, compare, table_rows
from halfcar_sym.commands.coefficients import coefficients
from halfcar_sym.commands.routh import routh_json
from halfcar_sym.io import save_figure
from halfcar_sym.kernels import Model
from halfcar_sym.report.claims import Claim, Source
from halfcar_sym.report.markdown import interval, num, table

#: The Fig. 2 window: gains (N/m) and delays (s) as ``halfcar scan`` arguments, and the grid.
CHART_GAIN = (-250000.0, 250000.0)
CHART_DELAY = (0.0, 0.12)
CHART_GRID = (501, 241)
#: Gains at the corners of the paper's Fig. 2 axes (N/m); on the chart grid above.
FIG2_CORNERS = (-240000.0, -80000.0, 80000.0, 240000.0)
#: Fig. 3's split: the paper says the reduction is mostly below this frequency (Hz).
FIG3_SPLIT_HZ = 2.0
#: A published RMS value counts as reproduced within this relative difference.
RMS_TOLERANCE = 0.10


def _arg(value: float) -> str:
    return repr(float(value))


@dataclass
class Context:
    """One model's report state: where figures go, the summary rows so far, the optima found."""

    model: Model
    p: np.ndarray
    folder: Path
    claims: list[Claim] = field(default_factory=list)
    optima: dict[str, OptimumResult] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.model.name

    def argv(self, command: str, *args: str) -> tuple[str, ...]:
        """The ``halfcar`` arguments of a command on this model, with ``--json``."""
        return (command, "--model", self.name, *args, "--json")

    def claim(self, claim: str, paper_text: str, ours: str, reproduced: bool, why: str, sources: list[Source]) -> None:
        verdict = "reproduced" if reproduced else "differs"
        self.claims.append(Claim(self.name, claim, paper_text, ours, verdict, why, sources))

    def save(self, fig: object, stem: str) -> str:
        """Save a figure as ``<model>-<stem>.png`` in the report folder; its file name."""
        name = f"{self.name}-{stem}.png"
        save_figure(fig, self.folder / name)
        return name


def characteristic_section(ctx: Context) -> str:
    """P and Q coefficients (what the paper left in Maple) and the degree the paper claims."""
    data = coefficients(ctx.model, ctx.p)
    k = ctx.model.kernels
    deg_p, deg_q = data["degree"]["P"], data["degree"]["Q"]
    rows = []
    for power in range(deg_p, -1, -1):
        p_val = data["P"][deg_p - power]
        q_val = data["Q"][deg_q - power] if power <= deg_q else None
        rows.append([f"s^{power}", num(p_val, 10), num(q_val, 10)])
    symbolic = "\n".join(f"P[s^{deg_p - i}] = {c}" for i, c in enumerate(k.P_SYMBOLIC))
    symbolic += "\n" + "\n".join(f"Q[s^{deg_q - i}] = {c}" for i, c in enumerate(k.Q_SYMBOLIC))
    src = ctx.argv("coefficients")
    ctx.claim(
        "Characteristic equation degree",
        f"a10 s^10 + ... + a0 + b e^(-tau s) (degree {paper.CLAIMED_DEGREE}, constant b)",
        f"det A = P(s) + g e^(-s tau) Q(s), deg P = {deg_p}, deg Q = {deg_q}",
        deg_p == paper.CLAIMED_DEGREE,
        "a 3x3 matrix quadratic in s has a degree-6 determinant, and the delay enters through column 1 only, "
        "so e^(-s tau) multiplies a degree-4 polynomial, not a constant",
        [Source(src, ("degree", "P"), deg_p), Source(src, ("degree", "Q"), deg_q)],
    )
    return (
        "### Characteristic polynomial\n\n"
        f"`det A(s) = P(s) + g e^(-s tau) Q(s)` for Table 1's parameters (`halfcar coefficients --model {ctx.name}`):"
        "\n\n"
        + table(["power", "P", "Q"], rows)
        + f"\nThe paper calls the equation degree {paper.CLAIMED_DEGREE} with a constant `b` before `e^(-tau s)`. "
        f"The determinant of the 3x3 matrix has degree {deg_p} (each diagonal entry is quadratic in `s`), and "
        f"since only column 1 carries `g e^(-s tau)` the delayed part is `g Q(s)` with `deg Q = {deg_q}`. "
        "(The paper's eqs. (4) and (6) also write `det(A55)`, a 5x5 matrix that its 3-DOF model does not have.)\n\n"
        "<details><summary>Symbolic coefficients (SymPy)</summary>\n\n```text\n" + symbolic + "\n```\n\n</details>\n"
    )


def routh_section(ctx: Context) -> str:
    """Routh-Hurwitz at tau = 0 with g symbolic, against the paper's bound."""
    result = routh_analysis(ctx.model, ctx.p)
    data = routh_json(ctx.model, result)
    intervals = data["intervals"]
    src = ctx.argv("routh")
    lo, hi = (intervals[0] if intervals else (None, None))
    reproduced = (
        len(intervals) == 1
        and lo is not None
        and math.isclose(lo, paper.ROUTH_LOWER_BOUND, rel_tol=1e-9)
        and hi is None
    )
    ours = ", ".join(interval(a, b) for a, b in intervals) or "none"
    bounding = []
    for end_lo, end_hi in result.ends:
        for end in (end_lo, end_hi):
            if end is not None:
                bounding.append(f"g = {num(end.gain, 8)} N/m: {', '.join(end.conditions)} = 0, {end.meaning}")
    ctx.claim(
        "Routh-Hurwitz at tau = 0",
        f"stable for g > {paper.ROUTH_LOWER_BOUND:g} N/m",
        f"stable for g in {ours} N/m",
        reproduced,
        "the lower end is the s = 0 boundary g = -P(0)/Q(0) = -ke; no Hurwitz determinant bounds g from above"
        if reproduced
        else "the exact Routh intervals differ from the printed bound",
        [Source(src, ("intervals", 0, 0), lo), Source(src, ("intervals", 0, 1), hi)],
    )
    rows = [[c.name, format_polynomial(c.coefficients), c.meaning] for c in result.conditions]
    array = "\n".join(
        f"s^{result.degree - k}: "
        + " | ".join(f"({format_polynomial(np.asarray(c))})" for c in row if np.any(np.asarray(c) != 0))
        + (f"   all over ({format_polynomial(np.asarray(result.denominators[k]))})" if k > 1 else "")
        for k, row in enumerate(result.numerators)
    )
    return (
        "### Routh-Hurwitz at tau = 0\n\n"
        f"Stability of `P(s) + g Q(s)` with `g` kept symbolic (`halfcar routh --model {ctx.name}`): each condition "
        "below must be positive.\n\n"
        + table(["condition", "polynomial in g (N/m)", "meaning"], rows)
        + "\n<details><summary>Routh array (entry = numerator / the row's denominator, polynomials in g)</summary>"
        "\n\n```text\n" + array + "\n```\n\n</details>\n"
        + f"\nStable for `g` in {ours} N/m. "
        + ("Bounded by " + "; ".join(bounding) + ". " if bounding else "")
        + f"The paper states `g > {paper.ROUTH_LOWER_BOUND:g} N/m`.\n"
    )


def _first_critical_delay(result: ChartResult, gain: float) -> float | None:
    """End of the stable delay interval that starts at tau = 0 in the column of ``gain`` (``None`` if none)."""
    i = int(np.argmin(np.abs(result.gains - gain)))
    ivs = result.stable_delay_intervals(i)
    return ivs[0][1] if ivs and ivs[0][0] == 0.0 else None


def chart_section(ctx: Context) -> str:
    """The stability chart of Fig. 2 and the paper's three statements about it."""
    gains = np.linspace(*CHART_GAIN, CHART_GRID[0])
    delays = np.linspace(*CHART_DELAY, CHART_GRID[1])
    result = chart(ctx.model, ctx.p, gains, delays, 0.0)
    from halfcar_sym.analysis.plot_chart import chart_figure

    fig_name = ctx.save(chart_figure(ctx.model, ctx.p, result, (paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY)), "fig2-chart")
    src = ctx.argv(
        "scan",
        "--gain", _arg(CHART_GAIN[0]), _arg(CHART_GAIN[1]),
        "--delay", _arg(CHART_DELAY[0]), _arg(CHART_DELAY[1]),
        "--grid", str(CHART_GRID[0]), str(CHART_GRID[1]),
    )
    bound, bound_w = result.delay_independent_gain, result.delay_independent_frequency
    stable = result.counts == 0
    inside = np.abs(gains) < (bound or 0.0)
    ctx.claim(
        "Fig. 2: stable for every delay below some |g|",
        "when |g| is below a certain value the system is stable whatever tau",
        f"no crossing for |g| < {num(bound, 6)} N/m (tangency at w = {num(bound_w, 4)} rad/s)",
        bound is not None and bool(np.all(stable[inside])),
        "|P(i w)| > |g Q(i w)| for every w there, and the system is stable at tau = 0",
        [Source(src, ("delay_independent_gain",), bound)],
    )
    mirrored = stable[::-1]
    asym = float(np.mean(stable != mirrored))
    s0 = static_boundary(ctx.model, ctx.p)
    ctx.claim(
        "Fig. 2: stable region symmetric about the delay axis",
        "symmetric in g, since g appears squared",
        f"curves g = +-G(w) are symmetric, the region is not: g < {num(s0, 6)} N/m is unstable for every tau; "
        f"{100 * asym:.1f} % of the window's cells differ from their mirror image",
        asym == 0.0,
        "the squared gain only enters |P|^2 = g^2 |Q|^2; the crossing delays and the s = 0 root "
        "(g = -P(0)/Q(0), any tau) depend on the sign of g",
        [Source(src, ("static_boundary_gain",), s0)],
    )
    corners = {g: _first_critical_delay(result, g) for g in FIG2_CORNERS}
    corner_sources = []
    for g in FIG2_CORNERS:
        i = int(np.argmin(np.abs(gains - g)))
        if corners[g] is not None:
            corner_sources.append(Source(src, ("columns", i, "stable_delay_intervals", 0, 1), corners[g]))
    t_lo, t_hi = paper.FIG2_DELAY_RANGE
    in_range = all(v is not None and t_lo * 0.9 <= v <= t_hi * 1.1 for v in corners.values())
    corner_text = "; ".join(
        f"g = {g:+.1e}: {'unstable for every tau' if v is None else f'{num(v, 4)} s'}" for g, v in corners.items()
    )
    ctx.claim(
        "Fig. 2: critical curves over |g| 0.8e5-2.4e5 N/m, tau 0.02-0.11 s",
        f"curves drawn for |g| in {paper.FIG2_GAIN_RANGE[0]:.1e}-{paper.FIG2_GAIN_RANGE[1]:.1e} N/m, "
        f"tau {t_lo:g}-{t_hi:g} s",
        f"first critical delay at {corner_text}",
        in_range,
        "within 10 % of the paper's delay axis at all four corner gains" if in_range
        else "the first critical delay leaves the paper's delay axis at the corner gains shown",
        corner_sources,
    )
    rows = []
    for g in (-240000.0, -155000.0, -150000.0, -120000.0, -80000.0, 0.0, 80000.0, 120000.0, 240000.0):
        i = int(np.argmin(np.abs(gains - g)))
        ivs = result.stable_delay_intervals(i)
        text = ", ".join(f"[{num(a, 4)}, {num(b, 4)})" for a, b in ivs) if ivs else "none"
        rows.append([num(float(gains[i]), 6), text])
    return (
        "### Stability chart (Fig. 2)\n\n"
        f"D-subdivision over g in [{CHART_GAIN[0]:g}, {CHART_GAIN[1]:g}] N/m and tau in [{CHART_DELAY[0]:g}, "
        f"{CHART_DELAY[1]:g}] s (`halfcar scan --model {ctx.name} --gain {CHART_GAIN[0]:g} {CHART_GAIN[1]:g} "
        f"--delay {CHART_DELAY[0]:g} {CHART_DELAY[1]:g} --grid {CHART_GRID[0]} {CHART_GRID[1]}`); every verdict "
        "is checked against the rightmost characteristic roots in the test suite.\n\n"
        f"![stability chart]({fig_name})\n\n"
        + table(["gain (N/m)", f"stable delay intervals within [0, {CHART_DELAY[1]:g}] s"], rows)
        + f"\nStable fraction of the window: {result.stable_fraction:.4f}. "
        f"No crossing for |g| < {num(bound, 6)} N/m: delay-independent stability below it. "
        f"At g = {num(s0, 6)} N/m a real root passes through s = 0 for every delay, so the whole half-plane "
        "g < -P(0)/Q(0) is unstable, and the paper's optimum lies in it. Larger |g| on the positive side is "
        "stable only for short delays (the stable intervals above), with stability switches for |g| a little "
        "above the delay-independent bound.\n"
    )


def optimum_section(ctx: Context) -> str:
    """The optimum under each norm, and the paper's point evaluated the same way."""
    rows = []
    for norm in NORMS:
        result = optimise(ctx.model, ctx.p, ObjectiveSpec(norm=norm))
        ctx.optima[norm] = result
        rows.append([
            norm, num(result.gain, 6), num(result.delay, 5), num(result.objective, 5), num(result.passive_objective, 5),
            f"{result.improvement_percent:.1f}", num(result.spectral_abscissa, 4),
            num(result.paper_point.objective, 5), "yes" if result.paper_point.feasible else "no",
        ])
    best = ctx.optima["peak"]
    pp = best.paper_point
    roots = rightmost_roots(ctx.model, ctx.p, paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY)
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
    rsrc = ctx.argv("roots", "--gain", _arg(paper.OPTIMUM_GAIN), "--delay", _arg(paper.OPTIMUM_DELAY))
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
    return weighted_amplitude(resp.of(OBJECTIVE_OUTPUTS[0]), resp.of(OBJECTIVE_OUTPUTS[1]), paper.WEIGHTS)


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
    )
    fig_name = ctx.save(fig, "fig3-objective")
    share = below_split_share(f, passive, ours)
    below = f <= FIG3_SPLIT_HZ
    with np.errstate(divide="ignore"):
        db = 20.0 * np.log10(passive / ours)
    src = ctx.argv("frf", "--gain", _arg(best.gain), "--delay", _arg(best.delay))
    ctx.claim(
        "Fig. 3: the reduction is mostly below 2 Hz",
        "large reduction of J at 0-2 Hz, little above (amplitudes small there)",
        f"{100 * share:.0f} % of the reduction area int (J_passive - J) df lies below 2 Hz at our optimum; "
        f"in dB the reduction is even ({np.mean(db[below]):.1f} dB mean below 2 Hz, "
        f"{np.mean(db[~below]):.1f} dB above)",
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
        "says; measured in dB, though, the reduction is about the same at every frequency. The curve at the paper's "
        "point is drawn for comparison only: that closed loop is unstable, so it has no steady response.\n"
    )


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


def time_section(ctx: Context) -> str:
    """Figs. 4-8 and Table 2: passive, the paper's point, our optima (peak and at-50-rad/s norms)."""
    points = [("paper's point", paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY)]
    for norm in ("peak", "at"):
        r = ctx.optima[norm]
        points.append((f"our optimum ({norm})", r.gain, r.delay))
    scenarios = [(label, compare(ctx.model, ctx.p, g, tau, verdict=feasibility(ctx.model, ctx.p, g, tau)))
                 for label, g, tau in points]
    passive = scenarios[1][1]
    from halfcar_sym.report.figures import histories_figure

    figures = []
    for label, comp in scenarios:
        state = "stable" if comp.stable else f"UNSTABLE, spectral abscissa {comp.verdict.spectral_abscissa:.3g} 1/s"
        runs = [("passive (g = 0)", comp.passive, "k-"),
                (f"{label}: g = {comp.controlled.gain:.6g} N/m, tau = {comp.controlled.delay:.4g} s", comp.controlled,
                 "C3-" if not comp.stable else "C0-")]
        title = f"{ctx.name}: {label} ({state}); 300 cos(50 t) N on the engine, zero initial history"
        stem = "figs4-8-" + label.replace("'", "").replace("(", "").replace(")", "").replace(" ", "-")
        figures.append(ctx.save(histories_figure(runs, title), stem))
    best = scenarios[1][1]
    src = ctx.argv("simulate", "--gain", _arg(ctx.optima["peak"].gain), "--delay", _arg(ctx.optima["peak"].delay))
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
    header = ["indicator", "paper passive", "ours passive", "ours / paper", "paper feedback"]
    for k, (label, _) in enumerate(scenarios):
        header += [f"{label} RMS", f"{label} reduction %"] + (["paper's point / paper feedback"] if k == 0 else [])
    header.append("paper reduction %")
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
