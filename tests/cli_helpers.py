"""Run the ``halfcar`` CLI in a subprocess, as a user would."""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run ``halfcar ARGS`` in a subprocess; capture text output."""
    return subprocess.run(
        [sys.executable, "-m", "halfcar_sym.cli", *args], capture_output=True, text=True, cwd=cwd or ROOT
    )


def run_inline(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``run_cli`` in this process (no interpreter start-up and imports, about 0.8 s a call): the same entry
    point, exit code and output, in ``cwd`` (default the project's root)."""
    with contextlib.chdir(cwd or ROOT):
        code, out, err = run_main(list(args))
    return subprocess.CompletedProcess(["halfcar", *args], code, out, err)


def run_main(argv: list[str]) -> tuple[int, str, str]:
    """``halfcar ARGV`` in this process (fast, as property tests need): exit code, stdout, stderr."""
    from halfcar_sym.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(argv))
        except SystemExit as exc:  # argparse's own refusals
            code = exc.code if isinstance(exc.code, int) else 2
    return int(code), out.getvalue(), err.getvalue()


def run_args(*argv: str) -> tuple[int, str, str]:
    """``run_main`` with the arguments spread out: ``run_args("roots", "--json")``."""
    return run_main(list(argv))
