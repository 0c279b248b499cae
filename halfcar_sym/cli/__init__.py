"""``halfcar``: the command-line front door; each subcommand lives in ``halfcar_sym.cli``.

Every command is a thin layer over the Python API.  Bad input prints one
line on stderr and exits 2; a simulation that diverges exits 3.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from halfcar_sym import __version__
from halfcar_sym.cli.common import OneLineParser
from halfcar_sym.core.errors import HalfcarError

#: Subcommand modules in ``halfcar_sym.cli``, in help order.
COMMANDS = (
    "models",
    "coefficients",
    "routh",
    "roots",
    "scan",
    "frf",
    "optimise",
    "sweep",
    "simulate",
    "reproduce",
)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every subcommand registered."""
    parser = OneLineParser(
        prog="halfcar",
        description="Half-car suspension with delayed feedback: stability, response, optimisation, simulation.",
    )
    parser.add_argument("--version", action="version", version=f"halfcar-sym {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"halfcar_sym.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``halfcar``; return the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except HalfcarError as exc:
        print(f"halfcar {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:
        sys.stderr.close()
        return 0
    except OSError as exc:  # an output folder that cannot be made or written, a file that cannot be read
        where = f": {exc.filename}" if exc.filename else ""
        print(f"halfcar {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"halfcar {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
