"""Shared fixtures: models and their default parameters."""

from __future__ import annotations

import pytest

from halfcar_sym import load_model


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
