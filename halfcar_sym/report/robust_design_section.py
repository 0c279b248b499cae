"""Report section "Design for a real car: comfort at idle, limits and robust stability".

The paper's car, optimised two ways: the paper's objective (``halfcar
optimise``, the default peak norm) and a design objective an engineer would
set, the ISO 2631-1 comfort value ``a_v`` (``Wk`` on the body's vertical
acceleration, ``We`` on its pitch) under the engine orders at idle, with an
engine-travel and an actuator-force limit, robust over an uncertain set of
cars (``halfcar optimise --robust``).  Every number is from the calls that
``halfcar optimise`` makes (``response.optimise.optimise``,
``response.robust.optimise_robust`` and ``verify_by_sweep``), split into five independent
jobs (``section_jobs``) that ``halfcar reproduce`` may share with a second process
(``report.shared_work``); each job's sweeps run serially in the process that runs it, sized
for the report's time budget.
"""

from __future__ import annotations

import functools
from pathlib import Path

from matplotlib.figure import Figure

from halfcar_sym.core.io import save_figure
from halfcar_sym.core.loader import Model, load_model
from halfcar_sym.report import paper
from halfcar_sym.report.markdown import num, table
from halfcar_sym.response.constraints import parse_limits
from halfcar_sym.response.engine_orders import EngineExcitation, parse_orders, parse_rpm
from halfcar_sym.response.excitation import Excitation
from halfcar_sym.response.frf import DEFAULT_BAND_HZ, DEFAULT_POINTS
from halfcar_sym.response.objective import LINES, Objective, ObjectiveSpec
from halfcar_sym.response.optimise import OptimumResult, SearchSettings, optimise
from halfcar_sym.response.robust import (
    VERIFY_ANALYSIS,
    RobustResult,
    SweepCheck,
    nominal_optimum,
    optimise_robust,
    verify_by_sweep,
)

MODEL = "halfcar"
RPM = "750"
ORDERS = "2=150,4=30"
WEIGHTING = "iso2631"
#: Engine travel no larger than the passive car's (0.112 mm at 25 Hz), and a small actuator.
LIMITS = ("engine_displacement=1.1e-4", "actuator_force=20")
GAIN_BOUNDS = (-200000.0, 100000.0)  # N/m
DELAY_BOUNDS = (0.0, 0.08)  # s
#: The uncertain set of the robustness issue: ke, me, mc within WIDTH %, ce within twice that.
WIDTH = 10.0
ROBUST_SAMPLES = 64  # the command's default
VERIFY_SAMPLES = 2000
#: The trade-off figure's other widths, each a smaller run of the same command.
FIGURE_WIDTHS = (2.5, 5.0, 7.5)
FIGURE_SAMPLES = 16
FIGURE_VERIFY = 1000
FIGURE_ROUNDS = 1
FIGURE = "design-robust-tradeoff.png"


def robust_options(width: float) -> tuple[str, ...]:
    """``--robust`` items of the set of ``width`` % (``ce`` twice as wide)."""
    return tuple(f"{name}=+-{w:g}%" for name, w in (("ke", width), ("me", width), ("mc", width), ("ce", 2 * width)))


def robust_specs(model: Model, width: float) -> tuple:
    """The sweep's specs of the set of ``width`` %, as ``optimise --robust`` parses them."""
    from halfcar_sym.sweep.sampling import parse_vary

    return tuple(parse_vary(list(robust_options(width)), model, model.parameters()))


def comfort_problem() -> tuple[ObjectiveSpec, SearchSettings, tuple, Excitation]:
    """Objective, bounds, limits and excitation of ``optimise --rpm 750 --orders 2=150,4=30 --weighting iso2631``."""
    speeds = parse_rpm(RPM)
    excitation = Excitation.engine_orders(EngineExcitation(parse_orders(ORDERS), speeds.lo, False), speeds)
    spec = ObjectiveSpec(norm=LINES, band_hz=DEFAULT_BAND_HZ, omega0=paper.OMEGA, outputs=None, weights=None,
                         points=DEFAULT_POINTS, excitation=excitation, weighting=WEIGHTING)
    settings = SearchSettings(gain_bounds=GAIN_BOUNDS, delay_bounds=DELAY_BOUNDS)
    return spec, settings, parse_limits(LIMITS), excitation


def design_command(width: float, samples: int, verify: int, rounds: int | None = None) -> str:
    """The command line that prints the robust design at ``width`` %."""
    parts = ["halfcar optimise", f"--rpm {RPM} --orders {ORDERS} --weighting {WEIGHTING}",
             f"--gain-bounds {GAIN_BOUNDS[0]:g} {GAIN_BOUNDS[1]:g} --delay-bounds {DELAY_BOUNDS[0]:g} "
             f"{DELAY_BOUNDS[1]:g}", *(f"--limit {x}" for x in LIMITS),
             *(f"--robust {x}" for x in robust_options(width))]
    if samples != ROBUST_SAMPLES:
        parts.append(f"--robust-samples {samples}")
    parts.append(f"--verify-samples {verify}")
    if rounds is not None:
        parts.append(f"--robust-rounds {rounds}")
    return " ".join(parts)


def paper_nominal(model: Model) -> tuple[OptimumResult, SweepCheck]:
    """The peak-norm optimum of the paper's J and its sweep over the set (``optimise --robust``'s nominal row)."""
    from halfcar_sym.report.response_sections import paper_objective

    p = model.parameters()
    settings = SearchSettings()
    result = optimise(model, p, paper_objective("peak"), settings, compiled=True)  # one of the report's many
    check = verify_by_sweep(model.name, p, robust_specs(model, WIDTH), result.gain, result.delay, settings.margin,
                            VERIFY_SAMPLES, settings.seed + 1)
    return result, check


@functools.cache
def comfort_nominal(name: str) -> OptimumResult:
    """The comfort design's nominal optimum of model ``name`` (``nominal_optimum``), searched once a process:
    it is the same for every set."""
    spec, settings, limits, excitation = comfort_problem()
    model = load_model(name)
    return nominal_optimum(model, model.parameters(), spec, settings, limits, excitation)


def robust_design(model: Model, width: float, samples: int = ROBUST_SAMPLES, verify: int = VERIFY_SAMPLES,
                  rounds: int = 3) -> RobustResult:
    """The comfort design's nominal and robust optima over the set of ``width`` %, serially swept."""
    spec, settings, limits, excitation = comfort_problem()
    p = model.parameters()
    return optimise_robust(model, p, model.name, robust_specs(model, width), spec, settings, "nominal", samples,
                           verify, 0.99, rounds, None, limits, excitation, nominal=comfort_nominal(model.name))


def _tradeoff_figure(main: RobustResult, runs: list[tuple[float, RobustResult]]) -> Figure:
    """``a_v`` of the robust optimum and both optima's stable probability against the set's width."""
    points = sorted([*runs, (WIDTH, main)], key=lambda t: t[0])
    widths = [0.0] + [w for w, _ in points]
    fig = Figure(figsize=(7.0, 5.2))
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(widths, [main.nominal.objective] + [r.robust.objective for _, r in points], "o-",
             label="robust optimum (width 0: the nominal one)")
    top.axhline(main.nominal.passive_objective, ls="--", color="0.5", label="passive (g = 0)")
    top.set_ylabel("$a_v$ at 750 rpm (m/s$^2$)")
    top.legend(fontsize=8)
    bottom.plot(widths[1:], [r.robust_check.probability for _, r in points], "o-", label="robust optimum")
    bottom.plot(widths[1:], [r.nominal_check.probability for _, r in points], "s--", label="nominal optimum")
    bottom.set_ylim(0.0, 1.05)
    bottom.set_ylabel("stable probability (margin 0.5 1/s)")
    bottom.set_xlabel("set width: ke, me, mc within +-w %, ce within +-2w %")
    bottom.legend(fontsize=8, loc="lower left")
    fig.suptitle("Price of robustness, comfort design with travel and force limits")
    fig.tight_layout()
    return fig


def _quantities(model: Model, g: float, tau: float) -> tuple[float, dict[str, float]]:
    """``a_v`` and the limited quantities of any ``(g, tau)`` under the idle orders (as ``halfcar frf`` prints)."""
    from halfcar_sym.response.constraints import Constraints, single_loop_limits

    spec, _, limits, excitation = comfort_problem()
    p = model.parameters()
    c = Constraints(model, limits, excitation, single_loop_limits(model, p))
    return Objective(model, p, spec)(g, tau), c.quantities((g, tau))


def _row(label: str, r: OptimumResult, check: SweepCheck, a_v: float, q: dict[str, float]) -> list[str]:
    lo, hi = check.ci95
    return [label, num(r.gain, 6), num(r.delay, 4), f"{a_v:.4g}", f"{1e3 * q['engine_displacement']:.4g}",
            f"{q['actuator_force']:.3g}", f"{r.spectral_abscissa:.3g}", f"{check.stable}/{check.samples}",
            f"[{lo:.4f}, {hi:.4f}]"]


def paper_nominal_job() -> tuple[OptimumResult, SweepCheck]:
    """``paper_nominal`` of the section's model (a job of ``section_jobs``)."""
    return paper_nominal(load_model(MODEL))


def robust_design_job(width: float, samples: int, verify: int, rounds: int) -> RobustResult:
    """``robust_design`` of the section's model (a job of ``section_jobs``)."""
    return robust_design(load_model(MODEL), width, samples, verify, rounds)


def section_jobs() -> tuple[tuple, ...]:
    """The section's independent computations, the longest first: the robust design at ``WIDTH``, the
    paper's nominal optimum, the figure's narrower sets (``report.shared_work`` shares them out)."""
    return ((robust_design_job, (WIDTH, ROBUST_SAMPLES, VERIFY_SAMPLES, 3)), (paper_nominal_job, ()),
            *((robust_design_job, (w, FIGURE_SAMPLES, FIGURE_VERIFY, FIGURE_ROUNDS)) for w in FIGURE_WIDTHS))


def compile_sweeps() -> None:
    """Compile (or load) the verifying sweeps' kernels (``sweep.chunk.warm_up``): what a report's helper
    process prepares before its jobs (``report.reproduce.prepare_helper``)."""
    from halfcar_sym.sweep.chunk import warm_up
    from halfcar_sym.sweep.config import DEFAULT_DELAY_MAX, sweep_compiled

    compiled = sweep_compiled(VERIFY_ANALYSIS, VERIFY_SAMPLES)
    warm_up(MODEL, VERIFY_ANALYSIS, paper.OPTIMUM_GAIN, paper.OPTIMUM_DELAY, DEFAULT_DELAY_MAX, compiled)


def robust_design_section(folder: Path, results: list | None = None) -> str:
    """The section's Markdown from the values of ``section_jobs`` (computed here if None); writes its figure
    into ``folder``."""
    model = load_model(MODEL)
    if results is None:
        results = [fn(*args) for fn, args in section_jobs()]
    main, (peak, peak_check), *figure = results
    runs = list(zip(FIGURE_WIDTHS, figure))
    save_figure(_tradeoff_figure(main, runs), folder / FIGURE)
    peak_av, peak_q = _quantities(model, peak.gain, peak.delay)
    rows = [_row("paper's J, peak norm", peak, peak_check, peak_av, peak_q)]
    for label, r, check in (("comfort, limits", main.nominal, main.nominal_check),
                            (f"comfort, limits, robust +-{WIDTH:g} %", main.robust, main.robust_check)):
        rows.append(_row(label, r, check, r.objective, {k: v["value"] for k, v in r.limits["optimum"].items()}))
    passive_av = main.nominal.passive_objective
    price = 100.0 * (main.robust.objective - main.nominal.objective) / main.nominal.objective
    s = main.cars.as_json()
    head = ["optimum", "g (N/m)", "tau (s)", "a_v (m/s^2)", "engine travel (mm)", "actuator force (N)",
            "abscissa (1/s)", "stable cars", "95 % CI"]
    widths = ", ".join(f"{w:g} %: a_v {r.robust.objective:.4g} m/s^2, robust {r.robust_check.probability:.3g}, "
                       f"nominal {r.nominal_check.probability:.3g}" for w, r in runs)
    peak_cmd = "halfcar optimise " + " ".join(f"--robust {x}" for x in robust_options(WIDTH)) + \
        f" --verify-samples {VERIFY_SAMPLES}"
    return f"""## Design for a real car: comfort at idle, travel and force limits, robust stability

The paper's objective weighs displacements per unit force over 0-10 Hz at one car. A design for
idle asks other things: the comfort value `a_v` of ISO 2631-1 (`Wk` on the body's vertical
acceleration, `We` with factor 0.4 on its pitch; [comfort](../docs/comfort.md)) under the engine
orders of a four-cylinder four-stroke engine at {RPM} rpm (order 2: 150 N at 25 Hz, order 4: 30 N
at 50 Hz), the engine's travel no larger than the passive car's (`{LIMITS[0]}` m; passive
{1e3 * main.nominal.limits['passive']['engine_displacement']['value']:.4g} mm), an actuator of at
most 20 N (`{LIMITS[1]}`), and the margin (every root at `Re s <= -0.5` 1/s) for every car whose
`ke`, `me`, `mc` lie within {WIDTH:g} % and `ce` within {2 * WIDTH:g} % of the nominal. Each optimum's
stable probability is the share of a seeded sweep of {VERIFY_SAMPLES} cars of that set that keep the
margin, with its 95 % Clopper-Pearson interval (`halfcar optimise --robust` verifies with 10 000
by default; {VERIFY_SAMPLES} keep this report fast). Travel and force are each order's amplitude,
the largest of the two orders; `a_v` of the passive car is {passive_av:.4g} m/s^2.

{table(head, rows)}
- paper's J: `{peak_cmd}` (its `nominal` row); its `a_v`:
  `halfcar frf --gain {peak.gain:.6g} --delay {peak.delay:.6g} --rpm {RPM} --orders {ORDERS} --weighting {WEIGHTING}
  --out DIR`, its travel and force as `--limit` evaluates them (`halfcar_sym.response.constraints`).
- both comfort rows: `{design_command(WIDTH, ROBUST_SAMPLES, VERIFY_SAMPLES)}` (robust set: {s['vertices']}
  vertices and {s['samples']} sampled cars enforced exactly, {s['added']} added, {main.rounds} round(s)).

The paper's optimum, like every nominal optimum of this car, cancels the engine mount (`g` just
above `-ke`) and sits on the margin: a car with a slightly softer mount is unstable, and only
{peak_check.probability:.1%} of the set keep the margin. At idle it is worse than passive
(`a_v` {100 * (peak_av / passive_av - 1):+.0f} %) and moves the engine more than the limit allows.
The comfort design alone lands there too
(`a_v` {100 * (1 - main.nominal.objective / passive_av):.0f} % below passive, within both limits) and
is no more robust ({main.nominal_check.probability:.1%}). Asked to keep the margin for the whole
set, the optimiser backs away from `-ke` to g = {num(main.robust.gain, 6)} N/m: every car of the
sweep keeps the margin, at {price:+.1f} % `a_v` ({100 * (1 - main.robust.objective / passive_av):.0f} %
below passive). The figure repeats the robust design for narrower sets ({widths}; each with
{FIGURE_SAMPLES} sampled cars, {FIGURE_VERIFY}-car sweeps and one round: the command above with
`--robust-samples {FIGURE_SAMPLES} --verify-samples {FIGURE_VERIFY} --robust-rounds {FIGURE_ROUNDS}`). The price grows
about linearly with the width, while the nominal optimum keeps the margin for about half of every set.
This is one speed and one set of limits; an idle range (`--rpm 650:850`) and 10 000-car sweeps belong
to the command, not to this report.

![price of robustness]({FIGURE})
"""
