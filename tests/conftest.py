"""Shared fixtures: models and their default parameters."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from halfcar_sym import load_model

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session", params=["halfcar", "halfcar-paper", "oscillator"])
def any_model(request):
    """Each generated model in turn."""
    return load_model(request.param)


@pytest.fixture(scope="session")
def halfcar():
    """The Lagrangian half-car."""
    return load_model("halfcar")


@pytest.fixture(scope="session")
def halfcar_paper():
    """The half-car as printed in the paper."""
    return load_model("halfcar-paper")


@pytest.fixture(scope="session")
def oscillator():
    """The 1-DOF delayed oscillator."""
    return load_model("oscillator")


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run ``halfcar ARGS`` in a subprocess; capture text output."""
    env = dict(os.environ)
    return subprocess.run(
        [sys.executable, "-m", "halfcar_sym.cli", *args], capture_output=True, text=True, cwd=cwd or ROOT, env=env
    )
