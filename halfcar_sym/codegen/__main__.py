"""``python -m halfcar_sym.codegen [OUTDIR]`` (``make generate``): write every model's kernel module.

Writes ``OUTDIR/<model>.py`` for each definition in ``halfcar_sym.definitions`` and
``OUTDIR/__init__.py`` listing them (default ``OUTDIR``: ``generated``), and
removes the generated modules of models no longer defined.  A definition the
generator cannot handle prints one line on stderr and exits 2, writing nothing.
"""

from __future__ import annotations

import sys
from pathlib import Path

from halfcar_sym.codegen.writer import write_all
from halfcar_sym.core.errors import HalfcarError

PROG = "python -m halfcar_sym.codegen"


def main(argv: list[str]) -> int:
    """Generate into the folder given (default ``generated``); the exit status."""
    if argv in (["-h"], ["--help"]):
        print(f"usage: {PROG} [OUTDIR]\n\n{__doc__.strip()}")
        return 0
    if len(argv) > 1 or (argv and argv[0].startswith("-")):
        print(f"usage: {PROG} [OUTDIR]", file=sys.stderr)
        return 2
    out = Path(argv[0]) if argv else Path("generated")
    try:
        result = write_all(out)
    except HalfcarError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except OSError as exc:
        where = f": {exc.filename}" if exc.filename else ""
        print(f"{PROG}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    for path in result.written:
        print(f"wrote {path}")
    for path in result.removed:
        print(f"removed {path} (its model is no longer defined)")
    if not result.written and not result.removed:
        print(f"{out}: up to date")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
