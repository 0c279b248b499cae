"""Parameter tables: defaults from the generated metadata, overrides, validation, TOML.

Values are checked against each parameter's constraint (``> 0`` for masses
and inertias, ``>= 0`` for stiffness, damping and lengths); every failure
raises ``ParameterError`` with a one-line message.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from halfcar_sym.errors import ParameterError

__all__ = ["ParameterError", "build_vector", "load_toml", "parse_assignments", "parse_number"]


def parse_number(text: str, what: str) -> float:
    """A finite float from user text, or ``ParameterError``."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ParameterError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ParameterError(f"{what}: {text!r} is not finite")
    return value


def check_constraint(name: str, value: float, constraint: str, unit: str = "") -> None:
    """Raise ``ParameterError`` if ``value`` breaks ``constraint`` (``> 0``, ``>= 0``, ``real``)."""
    if not math.isfinite(value):
        raise ParameterError(f"parameter {name}: {value!r} is not finite")
    ok = {"> 0": value > 0, ">= 0": value >= 0, "real": True}[constraint]
    if not ok:
        unit_text = f" {unit}" if unit else ""
        raise ParameterError(f"parameter {name} = {value:g}{unit_text} breaks its constraint {name} {constraint}")


def parse_assignments(items: list[str] | None) -> dict[str, float]:
    """``["ke=1.5e5", ...]`` to ``{"ke": 150000.0}``."""
    values: dict[str, float] = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise ParameterError(f"--param {item!r}: expected NAME=VALUE")
        values[name.strip()] = parse_number(text.strip(), f"parameter {name.strip()}")
    return values


def load_toml(path: str | Path) -> dict[str, float]:
    """Parameters from a TOML file: top-level ``name = value`` keys or a ``[params]`` table."""
    try:
        with open(path, "rb") as handle:
            data = tomllib.load(handle)
    except OSError as exc:
        raise ParameterError(f"--params {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"--params {path}: not valid TOML ({exc})") from None
    table = data.get("params", data) if isinstance(data.get("params"), dict) else data
    values = {}
    for name, value in table.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f"--params {path}: parameter {name} = {value!r} is not a number")
        values[name] = parse_number(str(value), f"parameter {name}")
    return values


def build_vector(
    names: tuple[str, ...],
    defaults: tuple[float, ...],
    constraints: tuple[str, ...],
    units: tuple[str, ...],
    overrides: Mapping[str, float],
) -> np.ndarray:
    """The float64 parameter array: defaults, then ``overrides``, validated."""
    unknown = sorted(set(overrides) - set(names))
    if unknown:
        raise ParameterError(f"unknown parameter {unknown[0]!r} (known: {', '.join(names)})")
    values = np.array([float(overrides.get(n, d)) for n, d in zip(names, defaults)], dtype=np.float64)
    for name, value, constraint, unit in zip(names, values, constraints, units):
        check_constraint(name, float(value), constraint, unit)
    return values
