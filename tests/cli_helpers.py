"""Run the ``halfcar`` CLI in a subprocess, as a user would."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run ``halfcar ARGS`` in a subprocess; capture text output."""
    return subprocess.run(
        [sys.executable, "-m", "halfcar_sym.cli", *args], capture_output=True, text=True, cwd=cwd or ROOT
    )
