"""Report sections on stability: the characteristic polynomial, Routh-Hurwitz, the chart (Fig. 2)."""

from __future__ import annotations

import math

import numpy as np

from halfcar_sym.report import paper
from halfcar_sym.report.claims import Source
from halfcar_sym.report.context import Context, cli_number
from halfcar_sym.report.markdown import interval, num, table
from halfcar_sym.stability.chart import ChartResult, chart
from halfcar_sym.stability.coefficients import coefficients
from halfcar_sym.stability.crossing import static_boundary
from halfcar_sym.stability.routh import format_polynomial, routh_analysis

#: The Fig. 2 window: gains (N/m) and delays (s) as ``halfcar scan`` arguments, and the grid.
CHART_GAIN = (-250000.0, 250000.0)
CHART_DELAY = (0.0, 0.12)
CHART_GRID = (501, 241)
#: Gains at the corners of the paper's Fig. 2 axes (N/m); on the chart grid above.
FIG2_CORNERS = (-240000.0, -80000.0, 80000.0, 240000.0)


def characteristic_section(ctx: Context) -> str:
    """P and Q coefficients (what the paper left in Maple) and the degree the paper claims."""
    data = coefficients(ctx.model, ctx.p).as_json()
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
    intervals = result.as_json()["intervals"]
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


def _claim_delay_independent(ctx: Context, result: ChartResult, src: tuple[str, ...]) -> None:
    """Fig. 2's first statement: stable for every delay below some |g|."""
    bound, bound_w = result.delay_independent_gain, result.delay_independent_frequency
    inside = np.abs(result.gains) < (bound or 0.0)
    ctx.claim(
        "Fig. 2: stable for every delay below some |g|",
        "when |g| is below a certain value the system is stable whatever tau",
        f"no crossing for |g| < {num(bound, 6)} N/m (tangency at w = {num(bound_w, 4)} rad/s)",
        bound is not None and bool(np.all((result.counts == 0)[inside])),
        "|P(i w)| > |g Q(i w)| for every w there, and the system is stable at tau = 0",
        [Source(src, ("delay_independent_gain",), bound), Source(src, ("delay_independent_frequency",), bound_w)],
    )


def _claim_symmetry(ctx: Context, result: ChartResult, src: tuple[str, ...]) -> float:
    """Fig. 2's second statement: a region symmetric in g; the share of cells that differ from their mirror."""
    stable = result.counts == 0
    asym = float(np.mean(stable != stable[::-1]))
    s0 = static_boundary(ctx.model, ctx.p)
    ctx.claim(
        "Fig. 2: stable region symmetric about the delay axis",
        "symmetric in g, since g appears squared",
        f"curves g = +-G(w) are symmetric, the region is not: g < {num(s0, 6)} N/m is unstable for every tau",
        asym == 0.0,
        "the squared gain only enters |P|^2 = g^2 |Q|^2; the crossing delays and the s = 0 root "
        "(g = -P(0)/Q(0), any tau) depend on the sign of g",
        [Source(src, ("static_boundary_gain",), s0)],
    )
    return asym


def _claim_corners(ctx: Context, result: ChartResult, src: tuple[str, ...]) -> None:
    """Fig. 2's axes: the first critical delay at the corner gains lies on the paper's delay axis."""
    corners = {g: _first_critical_delay(result, g) for g in FIG2_CORNERS}
    corner_sources = []
    for g in FIG2_CORNERS:
        i = int(np.argmin(np.abs(result.gains - g)))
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


def _interval_rows(result: ChartResult) -> list[list[str]]:
    """Stable delay intervals at a few gains of the chart's grid (the nearest grid gain to each)."""
    rows = []
    for g in (-240000.0, -155000.0, -150000.0, -120000.0, -80000.0, 0.0, 80000.0, 120000.0, 240000.0):
        i = int(np.argmin(np.abs(result.gains - g)))
        ivs = result.stable_delay_intervals(i)
        text = ", ".join(f"[{num(a, 4)}, {num(b, 4)})" for a, b in ivs) if ivs else "none"
        rows.append([num(float(result.gains[i]), 6), text])
    return rows


def chart_section(ctx: Context) -> str:
    """The stability chart of Fig. 2 and the paper's three statements about it."""
    gains = np.linspace(*CHART_GAIN, CHART_GRID[0])
    delays = np.linspace(*CHART_DELAY, CHART_GRID[1])
    result = chart(ctx.model, ctx.p, gains, delays, 0.0)
    from halfcar_sym.plotting.chart import chart_figure

    fig = chart_figure(ctx.model, ctx.p, result, (paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY), "paper's optimum")
    fig_name = ctx.save(fig, "fig2-chart")
    src = ctx.argv(
        "scan",
        "--gain", cli_number(CHART_GAIN[0]), cli_number(CHART_GAIN[1]),
        "--delay", cli_number(CHART_DELAY[0]), cli_number(CHART_DELAY[1]),
        "--grid", str(CHART_GRID[0]), str(CHART_GRID[1]),
    )
    _claim_delay_independent(ctx, result, src)
    asym = _claim_symmetry(ctx, result, src)
    _claim_corners(ctx, result, src)
    bound, s0 = result.delay_independent_gain, static_boundary(ctx.model, ctx.p)
    return (
        "### Stability chart (Fig. 2)\n\n"
        f"D-subdivision over g in [{CHART_GAIN[0]:g}, {CHART_GAIN[1]:g}] N/m and tau in [{CHART_DELAY[0]:g}, "
        f"{CHART_DELAY[1]:g}] s (`halfcar scan --model {ctx.name} --gain {CHART_GAIN[0]:g} {CHART_GAIN[1]:g} "
        f"--delay {CHART_DELAY[0]:g} {CHART_DELAY[1]:g} --grid {CHART_GRID[0]} {CHART_GRID[1]}`); every verdict "
        "is checked against the rightmost characteristic roots in the test suite.\n\n"
        f"![stability chart]({fig_name})\n\n"
        + table(["gain (N/m)", f"stable delay intervals within [0, {CHART_DELAY[1]:g}] s"], _interval_rows(result))
        + f"\nStable fraction of the window: {result.stable_fraction:.4f}; {100 * asym:.1f} % of its cells differ "
        "from their mirror image in g. "
        f"No crossing for |g| < {num(bound, 6)} N/m: delay-independent stability below it. "
        f"At g = {num(s0, 6)} N/m a real root passes through s = 0 for every delay, so the whole half-plane "
        "g < -P(0)/Q(0) is unstable, and the paper's optimum lies in it. Larger |g| on the positive side is "
        "stable only for short delays (the stable intervals above), with stability switches for |g| a little "
        "above the delay-independent bound.\n"
    )
