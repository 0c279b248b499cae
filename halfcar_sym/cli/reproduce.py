"""``halfcar reproduce``: the paper's claims beside ours, as a Markdown report with figures."""

from __future__ import annotations

import argparse

from halfcar_sym.cli.common import add_json_option, print_json
from halfcar_sym.report.reproduce import DEFAULT_WORKERS, MODEL_CHOICES, WORKER_CHOICES, reproduce


def run(args: argparse.Namespace) -> int:
    """Write the report; print where, and the summary's verdicts (or JSON)."""
    claims = reproduce(args.out, args.model, quiet=args.json, workers=args.workers)
    if args.json:
        print_json({"out": str(args.out), "claims": [c.as_json() for c in claims]})
        return 0
    width = max(len(c.claim) for c in claims)
    for c in claims:
        print(f"{c.model:<14} {c.claim:<{width}}  {c.verdict}")
    print(f"wrote {args.out}/README.md")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``reproduce`` to the subcommands."""
    parser = sub.add_parser("reproduce", help="recompute every claim of the paper into a Markdown report")
    parser.add_argument("--out", default="report", metavar="DIR", help="report folder (default %(default)s)")
    parser.add_argument("--model", choices=tuple(MODEL_CHOICES), default="both",
                        help="which model(s) to report on (default %(default)s)")
    parser.add_argument("--workers", type=int, choices=WORKER_CHOICES, default=DEFAULT_WORKERS,
                        help="processes: 2 computes the robust design section beside the others, 1 every section "
                             "in this one; the report is the same (default %(default)s on this machine)")
    add_json_option(parser)
    parser.set_defaults(run=run)
