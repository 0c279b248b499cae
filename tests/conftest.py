"""Shared fixtures: models and their default parameters; a cache of model files of the test run's own."""

from __future__ import annotations

import os

import pytest

from halfcar_sym import load_model

#: Files that take longest (a full report, clusters, searches): run first, so that with ``-n 2 --dist loadfile``
#: neither process is left with a long file at the end while the other waits.
LONGEST_FIRST = ("test_reproduce.py", "test_sweep.py", "test_optimise_general.py", "test_cli_core.py",
                 "test_codegen.py", "test_optimise_robust.py", "test_docs.py")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The longest files first (in ``LONGEST_FIRST``'s order), the rest as collected."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


@pytest.fixture(scope="session", autouse=True)
def model_cache(tmp_path_factory):
    """``HALFCAR_CACHE`` in a folder of this run (subprocesses inherit it): tests never write the user's cache."""
    old = os.environ.get("HALFCAR_CACHE")
    os.environ["HALFCAR_CACHE"] = str(tmp_path_factory.mktemp("halfcar-cache"))
    yield os.environ["HALFCAR_CACHE"]
    if old is None:
        del os.environ["HALFCAR_CACHE"]
    else:
        os.environ["HALFCAR_CACHE"] = old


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
