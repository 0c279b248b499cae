"""The weighted objective ``J(w) = sum_k c_k |H_k(i w)|`` over chosen outputs, and its norms over frequency.

``H_k`` is output ``k``'s response to the excitation (the output's unit per
the excitation's unit, e.g. m/N); ``J`` is the weighted sum of their
amplitudes, the units added as numbers.  The outputs and weights are the
caller's (``ObjectiveSpec.outputs`` and ``.weights``); without them ``J``
takes every displacement output of the model (derivative order 0) with
equal weights that sum to 1 (``default_outputs``).  With outputs but no
weights, the weights are equal too.

A norm turns ``J(w)`` into one number:

* ``peak``: the largest value over the band.  ``J`` is sampled on the uniform
  grid of ``points`` frequencies in Hz (ends included); around the grid maximum
  the two neighbouring cells are sampled again on ``PEAK_REFINE_POINTS`` points
  and the largest of all samples is the peak.
* ``rms``: ``sqrt( (1 / (f_hi - f_lo)) * integral of J(f)^2 df )`` over the band,
  the integral by the trapezoid rule on the same uniform grid in Hz.
* ``at``: ``J`` at the single angular frequency ``omega0`` (rad/s, which this
  norm needs); the band is not used.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from halfcar_sym.core.loader import Model
from halfcar_sym.core.params import ParameterError
from halfcar_sym.response.frf import (
    DEFAULT_BAND_HZ,
    DEFAULT_POINTS,
    FrequencyResponse,
    check_band,
    displacement_outputs,
    frequency_grid,
    transfer_on_axis,
)

NORMS = ("peak", "rms", "at")
DEFAULT_NORM = "peak"
PEAK_REFINE_POINTS = 33


@dataclass(frozen=True)
class ObjectiveSpec:
    """How the objective is built: norm, band (Hz), ``omega0`` (rad/s), outputs, weights and grid size.

    ``outputs`` and ``weights`` may be left ``None`` until the spec meets a
    model (``for_model`` fills them in); ``omega0`` may be ``None`` unless the
    norm is ``at``.
    """

    norm: str = DEFAULT_NORM
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ
    omega0: float | None = None
    outputs: tuple[str, ...] | None = None
    weights: tuple[float, ...] | None = None
    points: int = DEFAULT_POINTS

    def __post_init__(self) -> None:
        if self.norm not in NORMS:
            raise ParameterError(f"norm {self.norm!r}: choose one of {', '.join(NORMS)}")
        object.__setattr__(self, "band_hz", check_band(self.band_hz))
        if self.omega0 is None:
            if self.norm == "at":
                raise ParameterError("omega0: the norm 'at' needs the angular frequency omega0 (rad/s)")
        elif not math.isfinite(self.omega0) or self.omega0 < 0:
            raise ParameterError(f"omega0 {self.omega0:g} rad/s: need a finite value >= 0")
        if self.outputs is not None:
            object.__setattr__(self, "outputs", check_outputs(self.outputs))
        if self.weights is not None:
            object.__setattr__(self, "weights", check_weights(self.weights))
            if self.outputs is not None and len(self.weights) != len(self.outputs):
                raise ParameterError(
                    f"weights: {len(self.weights)} value(s) for {len(self.outputs)} output(s) "
                    f"({', '.join(self.outputs)})"
                )
        if int(self.points) < 2:
            raise ParameterError(f"points {self.points}: need at least 2 frequencies")

    def for_model(self, model: Model) -> ObjectiveSpec:
        """This spec with the outputs and weights filled in for ``model`` (``ModelError`` for an unknown output)."""
        outputs = self.outputs if self.outputs is not None else default_outputs(model)
        for name in outputs:
            model.output_index(name)
        weights = self.weights if self.weights is not None else tuple(1.0 / len(outputs) for _ in outputs)
        return dataclasses.replace(self, outputs=outputs, weights=weights)

    def as_json(self) -> dict:
        """``{"norm", "band_hz", "omega0", "outputs", "weights", "points"}`` (lists, ``None`` where unset)."""
        return {
            "norm": self.norm,
            "band_hz": list(self.band_hz),
            "omega0": self.omega0,
            "outputs": list(self.outputs) if self.outputs is not None else None,
            "weights": list(self.weights) if self.weights is not None else None,
            "points": int(self.points),
        }

    def formula(self) -> str:
        """``J`` as text, e.g. ``0.3 |body_displacement| + 0.7 |pitch_angle|`` (outputs and weights filled in)."""
        return " + ".join(f"{c:g} |{name}|" for name, c in zip(self.outputs, self.weights))


def default_outputs(model: Model) -> tuple[str, ...]:
    """The outputs ``J`` takes when the caller names none: every displacement output (derivative order 0)."""
    outputs = displacement_outputs(model)
    if not outputs:
        raise ParameterError(f"outputs: model {model.name} has no displacement output; name the outputs of J")
    return outputs


def check_outputs(outputs: Sequence[str]) -> tuple[str, ...]:
    """At least one output name, none twice; else ``ParameterError``."""
    names = tuple(str(n) for n in outputs)
    if not names:
        raise ParameterError("outputs: need at least one output")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ParameterError(f"outputs: {', '.join(twice)} given twice")
    return names


def check_weights(weights: Sequence[float]) -> tuple[float, ...]:
    """At least one finite weight, all ``>= 0``, not all zero; else ``ParameterError``."""
    values = tuple(float(v) for v in weights)
    text = " ".join(f"{v:g}" for v in values)
    if not values:
        raise ParameterError("weights: need at least one value")
    if not all(math.isfinite(v) and v >= 0 for v in values) or sum(values) == 0:
        raise ParameterError(f"weights {text}: need finite values >= 0, not all 0")
    return values


def weighted_amplitude(responses: Sequence[np.ndarray], weights: Sequence[float]) -> np.ndarray:
    """``sum_k weights[k] |responses[k]|`` elementwise, added in the given order."""
    total = weights[0] * np.abs(responses[0])
    for c, H in zip(weights[1:], responses[1:]):
        total = total + c * np.abs(H)
    return total


def objective_curve(response: FrequencyResponse, spec: ObjectiveSpec) -> np.ndarray:
    """``J`` on the grid of a computed response; ``spec`` with its outputs and weights filled in."""
    return weighted_amplitude([response.of(n) for n in spec.outputs], spec.weights)


def rms_over_band(values: np.ndarray, frequency_hz: np.ndarray) -> float:
    """``sqrt(integral(values^2 df) / (f[-1] - f[0]))`` by the trapezoid rule over ``frequency_hz``."""
    width = float(frequency_hz[-1] - frequency_hz[0])
    return math.sqrt(float(np.trapezoid(np.square(values), frequency_hz)) / width)


class Objective:
    """``J(g, tau)``: the weighted objective under one norm, for one model and parameter array.

    Calling it costs one vectorised kernel response over the grid (two for
    ``peak``); ``evaluations`` counts the calls.
    """

    def __init__(self, model: Model, p: np.ndarray, spec: ObjectiveSpec | None = None) -> None:
        self.model = model
        self.p = p
        self.spec = (spec or ObjectiveSpec()).for_model(model)  # outputs and weights filled in
        self.weights = self.spec.weights
        self.indices = tuple(model.output_index(n) for n in self.spec.outputs)
        if self.spec.norm == "at":  # omega0 is set for this norm (ObjectiveSpec checks)
            self.frequency_hz = np.array([self.spec.omega0 / (2.0 * math.pi)])
        else:
            self.frequency_hz = frequency_grid(self.spec.band_hz, self.spec.points)
        self.omega = np.ascontiguousarray(2.0 * math.pi * self.frequency_hz)
        self.evaluations = 0

    def curve_at(self, g: float, tau: float, omega: np.ndarray) -> np.ndarray:
        """``J(w)`` at the angular frequencies ``omega`` (rad/s)."""
        H = transfer_on_axis(self.model, self.p, g, tau, omega)
        return weighted_amplitude([H[i] for i in self.indices], self.weights)

    def curve(self, g: float, tau: float) -> np.ndarray:
        """``J(w)`` on this objective's grid (``frequency_hz``)."""
        return self.curve_at(g, tau, self.omega)

    def __call__(self, g: float, tau: float) -> float:
        """The norm of ``J(w)`` at ``(g, tau)`` (``inf`` if the response is not finite)."""
        self.evaluations += 1
        values = self.curve(g, tau)
        if not np.all(np.isfinite(values)):
            return math.inf
        norm = self.spec.norm
        if norm == "at":
            return float(values[0])
        if norm == "rms":
            return rms_over_band(values, self.frequency_hz)
        return self._refined_peak(g, tau, values)

    def _refined_peak(self, g: float, tau: float, values: np.ndarray) -> float:
        k = int(np.argmax(values))
        n = values.shape[0]
        lo, hi = self.omega[max(k - 1, 0)], self.omega[min(k + 1, n - 1)]
        fine = self.curve_at(g, tau, np.linspace(lo, hi, PEAK_REFINE_POINTS))
        if not np.all(np.isfinite(fine)):
            return math.inf
        return float(max(values[k], fine.max()))
