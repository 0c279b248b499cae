"""The weighted objective ``J(w) = c1 |H_Xc(i w)| + c2 |H_theta(i w)|`` and its norms over frequency.

``H_Xc`` (m/N) and ``H_theta`` (rad/N) are the body bounce and pitch responses
to the engine force (the paper's eq. 7, ``c1 = 0.3``, ``c2 = 0.7``); ``J`` is
their weighted sum, in "SI units per N" (the two units are added as numbers,
as the paper does).  A norm turns ``J(w)`` into one number:

* ``peak``: the largest value over the band.  ``J`` is sampled on the uniform
  grid of ``points`` frequencies in Hz (ends included); around the grid maximum
  the two neighbouring cells are sampled again on ``PEAK_REFINE_POINTS`` points
  and the largest of all samples is the peak.
* ``rms``: ``sqrt( (1 / (f_hi - f_lo)) * integral of J(f)^2 df )`` over the band,
  the integral by the trapezoid rule on the same uniform grid in Hz.
* ``at``: ``J`` at the single angular frequency ``omega0`` (rad/s; default
  50 rad/s, the paper's excitation ``300 cos(50 t)``); the band is not used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from halfcar_sym import paper
from halfcar_sym.core.loader import Model
from halfcar_sym.core.params import ParameterError
from halfcar_sym.response.frf import DEFAULT_BAND_HZ, DEFAULT_POINTS, check_band, frequency_grid, transfer_on_axis

NORMS = ("peak", "rms", "at")
DEFAULT_NORM = "peak"
DEFAULT_WEIGHTS = paper.WEIGHTS  # eq. (7): c1 = 0.3, c2 = 0.7
DEFAULT_OMEGA0 = paper.OMEGA  # rad/s, the excitation of the time-domain study
OBJECTIVE_OUTPUTS = ("body_displacement", "pitch_angle")
PEAK_REFINE_POINTS = 33


@dataclass(frozen=True)
class ObjectiveSpec:
    """How the objective is built: norm, band (Hz), ``omega0`` (rad/s), weights and grid size."""

    norm: str = DEFAULT_NORM
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ
    omega0: float = DEFAULT_OMEGA0
    weights: tuple[float, float] = DEFAULT_WEIGHTS
    points: int = DEFAULT_POINTS

    def __post_init__(self) -> None:
        if self.norm not in NORMS:
            raise ParameterError(f"norm {self.norm!r}: choose one of {', '.join(NORMS)}")
        object.__setattr__(self, "band_hz", check_band(self.band_hz))
        object.__setattr__(self, "weights", check_weights(self.weights))
        if not math.isfinite(self.omega0) or self.omega0 < 0:
            raise ParameterError(f"omega0 {self.omega0:g} rad/s: need a finite value >= 0")
        if int(self.points) < 2:
            raise ParameterError(f"points {self.points}: need at least 2 frequencies")


def check_weights(weights: tuple[float, float]) -> tuple[float, float]:
    """Two finite weights ``>= 0``, not both zero; else ``ParameterError``."""
    if len(weights) != 2:
        raise ParameterError(f"weights: need two values c1 c2, got {len(weights)}")
    c1, c2 = (float(v) for v in weights)
    if not (math.isfinite(c1) and math.isfinite(c2)) or c1 < 0 or c2 < 0 or c1 + c2 == 0:
        raise ParameterError(f"weights {c1:g} {c2:g}: need finite c1, c2 >= 0, not both 0")
    return c1, c2


def objective_indices(model: Model) -> tuple[int, int]:
    """Indices of ``body_displacement`` and ``pitch_angle`` among the model's outputs."""
    return model.output_index(OBJECTIVE_OUTPUTS[0]), model.output_index(OBJECTIVE_OUTPUTS[1])


def weighted_amplitude(H_xc: np.ndarray, H_theta: np.ndarray, weights: tuple[float, float]) -> np.ndarray:
    """``c1 |H_xc| + c2 |H_theta|`` elementwise."""
    c1, c2 = weights
    return c1 * np.abs(H_xc) + c2 * np.abs(H_theta)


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
        self.spec = spec or ObjectiveSpec()
        self.i_xc, self.i_theta = objective_indices(model)
        if self.spec.norm == "at":
            self.frequency_hz = np.array([self.spec.omega0 / (2.0 * math.pi)])
        else:
            self.frequency_hz = frequency_grid(self.spec.band_hz, self.spec.points)
        self.omega = np.ascontiguousarray(2.0 * math.pi * self.frequency_hz)
        self.evaluations = 0

    def curve_at(self, g: float, tau: float, omega: np.ndarray) -> np.ndarray:
        """``J(w)`` at the angular frequencies ``omega`` (rad/s)."""
        H = transfer_on_axis(self.model, self.p, g, tau, omega)
        return weighted_amplitude(H[self.i_xc], H[self.i_theta], self.spec.weights)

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
