"""``halfcar optimise --robust NAME=SPEC ...``: the optimum stable with the margin for every car of a set.

The search and its verification are ``halfcar_sym.response.robust``; the
verifying sweeps run on dask as ``halfcar sweep`` does (``--workers``,
``--scheduler``).  Exit 3 when the robust optimum's sweep does not reach the
requested probability (``--stable-probability``, checked with the lower end
of the Clopper-Pearson 95 % interval), with the JSON still printed.
"""

from __future__ import annotations

import argparse
import sys

from halfcar_sym.cli.common import CliError, model_reference, non_negative_int, positive_int, print_json, table
from halfcar_sym.response.optimise import LimitsNotMet, NoFeasiblePoint
from halfcar_sym.response.robust import (
    DEFAULT_PROBABILITY,
    DEFAULT_SAMPLES,
    DEFAULT_VERIFY_SAMPLES,
    OVER,
    VERIFY_ANALYSIS,
    RobustResult,
    optimise_robust,
)

#: The verifying sweep must be this large at least (the issue asks for 10 000 cars; smaller only for trials).
MIN_VERIFY_SAMPLES = 1000


def add_robust_options(parser: argparse.ArgumentParser) -> None:
    """``--robust`` and the options of its set, its verifying sweeps and what is minimised."""
    group = parser.add_argument_group("robust stability (single-loop models)")
    group.add_argument("--robust", action="append", metavar="NAME=SPEC",
                       help="an uncertain parameter, as sweep --vary: +-10%%, +-ABS, LO:HI or normal:MEAN:SD "
                       "(repeatable); the margin must hold for every car of the set")
    group.add_argument("--robust-samples", type=positive_int, default=DEFAULT_SAMPLES, metavar="N",
                       help="seeded sample enforced besides the box's vertices (default %(default)d)")
    group.add_argument("--verify-samples", type=positive_int, default=DEFAULT_VERIFY_SAMPLES, metavar="N",
                       help=f"cars of the verifying sweep, at least {MIN_VERIFY_SAMPLES} (default %(default)d)")
    group.add_argument("--stable-probability", type=float, default=DEFAULT_PROBABILITY, metavar="P",
                       help="requested probability of stability with the margin (default %(default)g)")
    group.add_argument("--objective-over", choices=OVER, default="nominal",
                       help="what is minimised: J of the nominal car, its worst or mean over the set "
                       "(default %(default)s)")
    group.add_argument("--robust-rounds", type=non_negative_int, default=3, metavar="K",
                       help="searches at most, each adding the sweep's failing cars to the set (default %(default)d)")
    where = group.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, metavar="K",
                       help="LocalCluster workers of the verifying sweeps (default: the machine's cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing dask cluster, e.g. tcp://host:8786")


def _report(r: RobustResult, unit: str) -> str:
    head = ["optimum", f"g ({unit})", "tau (s)", "J", "abscissa (1/s)", "stable probability", "95% CI"]
    rows = [[name, f"{o.gain:.6g}", f"{o.delay:.6g}", f"{o.objective:.6g}", f"{o.spectral_abscissa:.4g}",
             f"{c.probability:.4g}", f"[{c.ci95[0]:.4g}, {c.ci95[1]:.4g}]"]
            for name, o, c in (("robust", r.robust, r.robust_check), ("nominal", r.nominal, r.nominal_check))]
    s = r.cars.as_json()
    spec = ", ".join(f"{v['name']} {v['spec']}" for v in s["vary"])
    price = 100.0 * (r.robust.objective - r.nominal.objective) / r.nominal.objective
    return "\n".join([
        f"robust over {spec}: every root at Re s <= -{r.robust.margin:g} 1/s for the nominal car, {s['vertices']} "
        f"vertices, {s['samples']} sampled and {s['added']} added cars; J over {r.objective_over}",
        table(rows, head),
        f"verified by sweeps of {r.robust_check.samples} other cars (Clopper-Pearson 95 % intervals); "
        f"{r.rounds} search round(s)",
        f"price of robustness: J {price:+.2f} % against the nominal optimum",
        f"requested stable probability {r.requested:g}: {'met' if r.meets_request else 'NOT met'} "
        "(lower end of the interval)",
    ])


def run_robust(args: argparse.Namespace, model, p, spec, settings, design_limits, excitation) -> int:
    """The robust and nominal optima, their sweeps, the report (or JSON); exit 3 if the request is not met."""
    from halfcar_sym.cli.sweep import DEFAULT_DELAY_MAX
    from halfcar_sym.sweep.cluster import SchedulerUnreachable, WarmKernels, WorkerSetupError, connect, start_warming
    from halfcar_sym.sweep.config import sweep_compiled
    from halfcar_sym.sweep.run import module_text
    from halfcar_sym.sweep.sampling import parse_vary

    if args.verify_samples < MIN_VERIFY_SAMPLES:
        raise CliError(f"--verify-samples {args.verify_samples}: at least {MIN_VERIFY_SAMPLES}")
    specs = tuple(s for s in parse_vary(args.robust, model, p))
    ref = model_reference(args, model)
    try:
        with connect(args.workers, args.scheduler) as client:
            # the searches take seconds: the workers compile the verifying sweeps' kernels meanwhile
            plugin = WarmKernels(ref, VERIFY_ANALYSIS, 0.0, 0.0, DEFAULT_DELAY_MAX, module_text(ref),
                                 sweep_compiled(VERIFY_ANALYSIS, args.verify_samples))
            warming = start_warming(client, plugin, one_first=args.scheduler is None)
            result = optimise_robust(model, p, ref, specs, spec, settings,
                                     args.objective_over, args.robust_samples, args.verify_samples,
                                     args.stable_probability, max(args.robust_rounds, 1), client, design_limits,
                                     excitation)
            del warming  # held until here: dask cancels a task whose future is released
    except (SchedulerUnreachable, WorkerSetupError) as exc:
        raise CliError(str(exc)) from None
    except (LimitsNotMet, NoFeasiblePoint) as exc:
        raise CliError(f"robust: {exc}", code=3) from None
    if args.json:
        print_json({"model": model.name, **result.as_json(model)})
    else:
        print(_report(result, model.kernels.GAIN_UNIT))
    if not result.meets_request:
        sys.stdout.flush()
        lo = result.robust_check.ci95[0]
        raise CliError(f"robust: the optimum's sweep gives {result.robust_check.probability:.4g} (95 % interval from "
                       f"{lo:.4g}), below the requested {result.requested:g}; enforce more cars (--robust-samples) "
                       "or more rounds", code=3)
    return 0
