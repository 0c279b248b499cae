"""``python -m halfcar_sym.codegen [OUTDIR]``: write every model's kernel module.

Writes ``OUTDIR/<model>.py`` for each definition in ``halfcar_sym.models`` and
``OUTDIR/__init__.py`` listing them (default ``OUTDIR``: ``generated``).
"""

from __future__ import annotations

import sys
from pathlib import Path

from halfcar_sym.codegen.writer import write_all


def main(argv: list[str]) -> int:
    """Generate into the folder given (default ``generated``)."""
    out = Path(argv[0]) if argv else Path("generated")
    for path in write_all(out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
