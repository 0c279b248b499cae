"""``halfcar``: the command-line front door; each subcommand lives in ``halfcar_sym.cli``.

Every command is a thin layer over the Python API.  Bad input prints one
line on stderr and exits 2; a simulation that diverges exits 3.  A library
message that starts with an argument name is printed with the command's
option of that name (``gain_bounds`` becomes ``--gain-bounds``).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from halfcar_sym import __version__
from halfcar_sym.cli.common import OneLineParser, in_option_terms
from halfcar_sym.core.errors import HalfcarError

#: Subcommand modules in ``halfcar_sym.cli``, in help order.
COMMANDS = (
    "models",
    "generate",
    "coefficients",
    "routh",
    "roots",
    "scan",
    "delay-margin",
    "frf",
    "optimise",
    "tune",
    "sweep",
    "simulate",
    "reproduce",
)


def named_command(argv: list[str]) -> str | None:
    """The subcommand ``argv`` starts with, or None (no command, a misspelt one, or a top-level option such as
    ``--help`` first, which the top-level parser answers with every command)."""
    return argv[0] if argv and argv[0] in COMMANDS else None


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The top-level parser with every subcommand registered, or only the subcommand ``only``.

    A command's module imports what the command computes with (numba, SciPy, matplotlib): registering one
    command, as ``main`` does when ``argv`` names one, starts it without importing every other command's.
    """
    parser = OneLineParser(
        prog="halfcar",
        description="Half-car suspension with delayed feedback: stability, response, optimisation, simulation.",
    )
    parser.add_argument("--version", action="version", version=f"halfcar-sym {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for name in COMMANDS if only is None else (only,):
        importlib.import_module(f"halfcar_sym.cli.{name.replace('-', '_')}").register(sub)
    for command in sub.choices.values():
        command.set_defaults(option_strings=command.option_strings())
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``halfcar``; return the exit code."""
    parser = build_parser(named_command(sys.argv[1:] if argv is None else argv))
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except HalfcarError as exc:
        print(f"halfcar {args.command}: error: {in_option_terms(exc, args.option_strings)}", file=sys.stderr)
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
