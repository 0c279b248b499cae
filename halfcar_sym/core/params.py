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

from halfcar_sym.core.errors import ParameterError

__all__ = ["ParameterError", "build_vector", "load_toml", "parse_assignments", "parse_number"]


def parse_number(text: str, what: str | None = None) -> float:
    """A finite float from user text, or ``ParameterError`` (its message begins with ``what``, if given)."""
    prefix = f"{what}: " if what else ""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ParameterError(f"{prefix}{text!r} is not a number") from None
    if not math.isfinite(value):
        raise ParameterError(f"{prefix}{text!r} is not finite")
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
        name = name.strip()
        if not sep or not name:
            raise ParameterError(f"param {item!r}: expected NAME=VALUE")
        if name in values:
            raise ParameterError(f"param {name} given twice")
        values[name] = parse_number(text.strip(), f"parameter {name}")
    return values


def _toml_value(path: Path, key: str, value: object) -> float:
    """One parameter value from a TOML file: an integer or float, finite (``true`` is not a number)."""
    where = f"parameter file {path}: {key}"
    if isinstance(value, bool) or not isinstance(value, int | float):
        shown = repr(value) if isinstance(value, str) else str(value).lower() if isinstance(value, bool) else value
        raise ParameterError(f"{where} = {shown} is not a number")
    try:
        number = float(value)
    except OverflowError:  # a TOML integer beyond the float range
        digits = len(str(abs(value)))
        raise ParameterError(f"{where}: an integer of {digits} digits is beyond the float range") from None
    if not math.isfinite(number):
        raise ParameterError(f"{where} = {number!r} is not finite")
    return number


def load_toml(path: str | Path, names: tuple[str, ...] | None = None) -> dict[str, float]:
    """Parameters from a TOML file: either top-level ``name = value`` keys or one ``[params]`` table.

    A file that mixes the two, holds any other table, or names a parameter
    not in ``names`` (when given) is refused, so that nothing in it is
    silently ignored.  Values must be TOML integers or floats.
    """
    if not str(path):
        raise ParameterError("parameter file: no file name given")
    path = Path(path)
    try:
        with open(path, "rb") as handle:
            data = tomllib.load(handle)
    except OSError as exc:
        raise ParameterError(f"parameter file {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ParameterError(f"parameter file {path}: not valid TOML (not UTF-8 text)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"parameter file {path}: not valid TOML ({exc})") from None
    if "params" in data:
        table = data["params"]
        if not isinstance(table, dict):
            raise ParameterError(f"parameter file {path}: params must be a table ([params]), not a value")
        others = [key for key in data if key != "params"]
        if others:
            raise ParameterError(
                f"parameter file {path}: key {others[0]!r} is outside the [params] table; "
                "put every parameter either at the top level or in [params], not both"
            )
        prefix = "params."
    else:
        table, prefix = data, ""
    values = {}
    for key, value in table.items():
        if isinstance(value, dict):
            raise ParameterError(
                f"parameter file {path}: {prefix}{key} is a table; expected NAME = number "
                "(at the top level or in one [params] table)"
            )
        if names is not None and key not in names:
            raise ParameterError(f"parameter file {path}: unknown parameter {prefix}{key} (known: {', '.join(names)})")
        values[key] = _toml_value(path, prefix + key, value)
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
