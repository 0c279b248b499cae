"""``halfcar sweep``: robustness of ``(g, tau)`` over sampled vehicle parameters, on dask.distributed.

A thin layer over ``halfcar_sym.sweep.run``; the JSON summary is that
API's summary.  dask and pyarrow are imported only when the command runs.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from halfcar_sym.cli import controls
from halfcar_sym.cli.common import (
    CliError,
    add_json_option,
    add_model_options,
    add_point_options,
    model_and_params,
    model_reference,
    non_negative_int,
    objective_terms,
    positive_int,
    positive_number,
    print_json,
    table,
)

DEFAULT_CONNECT_TIMEOUT = 3.0  # s
# The API's values (halfcar_sym.sweep.run), repeated so that ``halfcar --help`` need not import scipy.stats.
ANALYSES = ("stability", "abscissa", "optimise")
POINT_ANALYSES = ("stability", "abscissa")
CHUNK_RANGE = (1000, 10_000)
DEFAULT_DELAY_MAX = 0.2  # s


def _imports(fmt: str, distributed: bool) -> None:
    """One-line errors for the optional dependencies this run needs."""
    needed = [("pyarrow", fmt == "parquet"), ("distributed", distributed)]
    for module, wanted in needed:
        if wanted:
            try:
                __import__(module)
            except ImportError:
                hint = " or use --format csv" if module == "pyarrow" else ""
                raise CliError(f"{module} is not installed: pip install 'halfcar-sym[sweep]'{hint}") from None


def needs_optimum(args: argparse.Namespace) -> bool:
    """Whether the sweep's point is the nominal optimum, still to be found (no ``--gain``/``--control``)."""
    return args.analysis in POINT_ANALYSES and not controls.given(args)


def check_options(args: argparse.Namespace) -> tuple:
    """Every check of the options that needs no computation (sizes, ``--vary`` specs, combinations):
    ``(model, parameters, specs, objective)``.  ``run`` calls it before any cluster is started."""
    from halfcar_sym.core import limits
    from halfcar_sym.response.objective import ObjectiveSpec
    from halfcar_sym.sweep.sampling import DESIGNS, parse_vary

    limits.sweep(args.samples, len(args.vary), "--samples")
    model, p = model_and_params(args)
    specs = parse_vary(args.vary, model, p)
    outputs, weights = objective_terms(model)  # as ``halfcar optimise`` by default
    objective = ObjectiveSpec(outputs=outputs, weights=weights)
    if (args.gain is None) != (args.delay is None):
        raise CliError("give both --gain and --delay, or neither (then the nominal optimum is used)")
    if args.analysis == "optimise" and controls.given(args):
        raise CliError("--analysis optimise re-optimises (g, tau) per sample: drop --gain and --delay (and --control)")
    if args.analysis != "stability" and args.delay_max is not None:
        raise CliError(f"--delay-max is the window of the stable delay intervals, which --analysis {args.analysis} "
                       "does not compute: drop it")
    if args.design not in DESIGNS:  # argparse choices already check; kept for API callers
        raise CliError(f"unknown design {args.design!r}")
    return model, p, specs, objective


def build_config(args: argparse.Namespace, before_optimum: Callable[[str], None] | None = None):
    """The ``SweepConfig`` the options ask for (the nominal optimum is computed if no ``--gain``).

    ``before_optimum(model_reference)`` is called when every option has been checked and the optimum is
    about to be searched for (the workers start their warm-up then)."""
    from halfcar_sym.sweep.run import SweepConfig, nominal_optimum

    model, p, specs, objective = check_options(args)
    if args.analysis == "optimise":
        gain, delay = 0.0, 0.0
    elif controls.given(args):
        gain, delay = controls.gain_and_delay(model, controls.point_controls(args, model))
    else:
        from halfcar_sym.response.optimise import NoFeasiblePoint

        if before_optimum is not None:
            before_optimum(model_reference(args, model))
        try:
            gain, delay = nominal_optimum(model, p, objective)
        except NoFeasiblePoint as exc:
            raise CliError(f"no nominal optimum to sweep at ({exc}); give --gain and --delay") from None
    return SweepConfig(
        model=model_reference(args, model),
        nominal=tuple(float(v) for v in p),
        vary=specs,
        samples=args.samples,
        gain=gain,
        delay=delay,
        seed=args.seed,
        design=args.design,
        analysis=args.analysis,
        chunk=args.chunk,
        delay_max=args.delay_max,
        fmt=args.format,
        objective=objective,
    )


def _print_summary(summary: dict, unit: str) -> None:
    n, k = summary["samples"], summary["stable_samples"]
    lo, hi = summary["ci95"]
    where = (
        f"at g = {summary['gain']:.6g} {unit}, tau = {summary['delay']:.6g} s"
        if summary["analysis"] in POINT_ANALYSES
        else "with (g, tau) re-optimised per sample"
    )
    print(f"sweep of {summary['model']}: {n} samples ({summary['design']}, seed {summary['seed']}) {where}")
    what = "stable" if summary["analysis"] in POINT_ANALYSES else "feasible optimum"
    print(f"{what}: {k} / {n} = {summary['stable_probability']:.4g}, 95% CI [{lo:.4g}, {hi:.4g}] "
          f"({summary['ci_method']})")
    if summary.get("verdict_disagreements"):
        print(f"warning: the two stability verdicts disagree on {summary['verdict_disagreements']} samples")
    if summary["failed_samples"]:
        print(f"failed samples (counted as not stable): {summary['failed_samples']}")

    def fmt(v: float | None) -> str:
        return "-" if v is None else f"{v:.6g}"

    print(table([[name, *(fmt(summary[name][q]) for q in ("min", "median", "max"))]
                 for name in ("gain_bound", "spectral_abscissa") if name in summary], ["", "min", "median", "max"]))
    print(f"sensitivity ({summary['sensitivity_method']}):")
    print(table([[name, fmt(v)] for name, v in summary["sensitivity"].items()], ["parameter", "rho"]))
    if summary["files"]:
        print(f"files: {len(summary['files'])} in {summary['out']}")
    print(f"chunks: {summary['computed_chunks']} computed, {summary['skipped_chunks']} already on disk; "
          f"{summary['seconds']:.2f} s")


def run(args: argparse.Namespace) -> int:
    """Run the sweep; print the summary (or JSON)."""
    from halfcar_sym.core.io import Progress

    _imports(args.format, distributed=True)
    from halfcar_sym.sweep.cluster import SchedulerUnreachable, WarmKernels, WorkerSetupError, connect, start_warming
    from halfcar_sym.sweep.config import sweep_compiled
    from halfcar_sym.sweep.run import check_folder, module_text, run_sweep

    if needs_optimum(args):
        check_options(args)  # bad options fail at once; the optimum is searched once the workers are starting
        config = None
    else:
        config = build_config(args)
    if config is not None and args.out is not None:
        check_folder(args.out, config)
    bar = None
    try:
        with connect(args.workers, args.scheduler, args.connect_timeout) as client:
            if config is None:  # the optimum takes seconds: the workers compile their kernels meanwhile
                warming: list = []

                def warm(model: str) -> None:
                    warming.extend(start_warming(client, WarmKernels(
                        model, args.analysis, 0.0, 0.0, DEFAULT_DELAY_MAX, module_text(model),
                        sweep_compiled(args.analysis, args.samples)), one_first=args.scheduler is None))

                config = build_config(args, before_optimum=warm)
                if args.out is not None:
                    check_folder(args.out, config)
            bar = Progress(config.n_chunks, "sweep", enabled=sys.stderr.isatty())
            result = run_sweep(config, args.out, client, progress=lambda done, total: bar.update(done),
                               shared_folder=args.scheduler is None)  # a LocalCluster shares this machine's disk
    except (SchedulerUnreachable, WorkerSetupError) as exc:
        raise CliError(str(exc)) from None
    finally:
        if bar is not None:
            bar.close()
    summary = dict(result.summary)
    summary["out"] = str(args.out) if args.out is not None else None
    if args.json:
        print_json(summary)
    else:
        from halfcar_sym.core.loader import load_model

        _print_summary(summary, load_model(config.model).kernels.GAIN_UNIT)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``sweep`` to the subcommands."""
    parser = sub.add_parser(
        "sweep",
        help="robustness sweep over uncertain parameters on dask.distributed",
        description="Probability of stability of (g, tau) over sampled parameters, a sensitivity ranking, "
        "per-chunk result files (resumable).",
    )
    add_model_options(parser)
    group = parser.add_argument_group("samples")
    group.add_argument("--vary", action="append", required=True, metavar="NAME=SPEC",
                       help="vary a parameter: +-10%%, +-ABS, LO:HI (uniform) or normal:MEAN:SD (repeatable)")
    group.add_argument("--samples", type=positive_int, required=True, metavar="N", help="number of samples")
    group.add_argument("--seed", type=non_negative_int, default=0, metavar="S", help="seed of the sequence (default 0)")
    group.add_argument("--design", choices=("sobol", "lhs"), default="sobol",
                       help="scrambled Sobol or Latin hypercube (default sobol)")
    group = parser.add_argument_group("analysis")
    group.add_argument("--analysis", choices=ANALYSES, default="stability",
                       help="stability: abscissa, count, gain bound and stable delay intervals at (g, tau); "
                       "abscissa: the abscissa and the count only (fewer kernels, faster); optimise: (g, tau) "
                       "re-optimised per sample (default %(default)s)")
    add_point_options(group, default="default: the nominal optimum")
    group.add_argument("--delay-max", type=positive_number, metavar="T",
                       help="window top for the stable delay intervals (stability analysis only), s "
                       f"(default max({DEFAULT_DELAY_MAX}, 2 tau))")
    group = parser.add_argument_group("execution")
    where = group.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, metavar="K",
                       help="LocalCluster worker processes (default: the machine's cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="use an existing cluster, e.g. tcp://host:8786")
    group.add_argument("--connect-timeout", type=positive_number, default=DEFAULT_CONNECT_TIMEOUT, metavar="S",
                       help="seconds to wait for --scheduler (default %(default)s)")
    group.add_argument("--chunk", type=positive_int, metavar="M",
                       help="samples per task and per file (default: N/10 rounded up to a multiple of 1000, "
                       f"within {CHUNK_RANGE[0]}..{CHUNK_RANGE[1]})")
    group = parser.add_argument_group("output")
    group.add_argument("--out", metavar="DIR", help="folder for chunk files, summary and histograms (resumable)")
    group.add_argument("--format", choices=("parquet", "csv"), default="parquet", help="chunk files (default parquet)")
    add_json_option(parser)
    parser.set_defaults(run=run)
