"""Load a model's generated kernel module by name, and its parameter table.

A ``Model`` wraps ``halfcar_sym.generated.<module>`` (numpy and numba only)
with the few conveniences a caller needs; analyses take ``(model, p)`` and
never know which car they study.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from halfcar_sym.core.errors import ModelError
from halfcar_sym.core.params import ParameterError, build_vector
from halfcar_sym.core.ranges import check_range
from halfcar_sym.generated import MODELS

DEFAULT_MODEL = "halfcar"


@dataclass(frozen=True)
class Model:
    """A generated model: its kernels module and its metadata."""

    name: str
    kernels: ModuleType

    @property
    def param_names(self) -> tuple[str, ...]:
        return self.kernels.PARAM_NAMES

    @property
    def defaults(self) -> np.ndarray:
        return np.array(self.kernels.PARAM_DEFAULTS, dtype=np.float64)

    @property
    def output_names(self) -> tuple[str, ...]:
        return self.kernels.OUTPUT_NAMES

    def output_index(self, name: str) -> int:
        """Index of an output by name."""
        try:
            return self.output_names.index(name)
        except ValueError:
            known = ", ".join(self.output_names)
            raise ModelError(f"model {self.name} has no output {name!r} (has: {known})") from None

    def parameters(self, overrides: Mapping[str, float] | None = None, **kwargs: float) -> np.ndarray:
        """Validated float64 parameter array: defaults with ``overrides`` applied.

        Besides each parameter's constraint, the set as a whole must keep the
        characteristic coefficients in float64 range (``halfcar_sym.core.ranges``).
        """
        values = dict(overrides or {})
        values.update(kwargs)
        k = self.kernels
        p = build_vector(k.PARAM_NAMES, k.PARAM_DEFAULTS, k.PARAM_CONSTRAINTS, k.PARAM_UNITS, values)
        check_range(k.PARAM_NAMES, p, self.defaults, k.char_coeffs)
        return p

    def as_dict(self, p: np.ndarray) -> dict[str, float]:
        """``{name: value}`` of a parameter array."""
        return {n: float(v) for n, v in zip(self.param_names, p)}


def model_names() -> tuple[str, ...]:
    """Names of all generated models."""
    return tuple(MODELS)


def load_model(name: str = DEFAULT_MODEL) -> Model:
    """The generated model called ``name`` (e.g. ``halfcar``, ``halfcar-paper``, ``oscillator``)."""
    if name not in MODELS:
        raise ModelError(f"unknown model {name!r} (known: {', '.join(MODELS)})")
    return Model(name, importlib.import_module(f"halfcar_sym.generated.{MODELS[name]}"))


__all__ = ["DEFAULT_MODEL", "Model", "ModelError", "ParameterError", "load_model", "model_names"]
