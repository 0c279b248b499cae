"""Frequency response of every output to the excitation, from the generated ``frf`` kernel.

``H[k, j]`` is output ``k``'s steady-state complex amplitude per unit
amplitude of the excitation at ``s = i w[j]``, in the output's unit per the
excitation's unit (``OUTPUT_UNITS`` and ``EXCITATION_UNIT`` of the model;
e.g. m/N and rad/N).  With the delayed feedback the
closed-loop response is only physical when ``(g, tau)`` is stable; otherwise
it is a formal value of the transfer function on the imaginary axis.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from halfcar_sym.core import limits
from halfcar_sym.core.loader import Model
from halfcar_sym.core.params import ParameterError

DEFAULT_BAND_HZ = (0.0, 10.0)
DEFAULT_POINTS = 1001


def check_band(band_hz: tuple[float, float]) -> tuple[float, float]:
    """``(lo, hi)`` in Hz with ``0 <= lo < hi``, finite; else ``ParameterError``."""
    lo, hi = (float(v) for v in band_hz)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ParameterError(f"band {lo:g} {hi:g} Hz: both ends must be finite")
    if lo < 0 or hi <= lo:
        raise ParameterError(f"band {lo:g} {hi:g} Hz: need 0 <= LO < HI")
    return lo, hi


def frequency_grid(band_hz: tuple[float, float] = DEFAULT_BAND_HZ, points: int = DEFAULT_POINTS) -> np.ndarray:
    """``points`` equally spaced frequencies in Hz over ``band_hz``, both ends included."""
    lo, hi = check_band(band_hz)
    if int(points) < 2:
        raise ParameterError(f"points {points}: need at least 2 frequencies")
    limits.frf_points(int(points))
    return np.linspace(lo, hi, int(points))


@functools.lru_cache(maxsize=64)
def _coefficients(kernels: ModuleType, p: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(P, Q, NP, NQ)`` of a generated module at the float64 parameter bytes ``p``, memoised: a search asks
    for the response thousands of times at one car, and the coefficients cost 17 us against 2-3 us for the
    response itself at a few frequencies.  Callers must not write into them."""
    arr = np.frombuffer(p).copy()  # writable, as the kernels were compiled for
    P, Q = kernels.char_coeffs(arr)
    NP, NQ = kernels.transfer_coeffs(arr)
    return P, Q, NP, NQ


def transfer_on_axis(model: Model, p: np.ndarray, g: float, tau: float, omega: np.ndarray) -> np.ndarray:
    """Complex ``H[n_out, n_w]`` at ``s = i omega`` (omega in rad/s) from the vectorised kernel (the generated
    ``frf``, its coefficients kept per car).

    At a point where the characteristic function vanishes on the axis (e.g.
    ``s = 0`` with ``g = -P(0)/Q(0)``) the value is ``nan`` there (the kernel never raises).
    """
    w = np.ascontiguousarray(omega, dtype=np.float64)
    k = model.kernels
    P, Q, NP, NQ = _coefficients(k, np.ascontiguousarray(p, dtype=np.float64).tobytes())
    return k.frf_from_coeffs(w, float(g), float(tau), P, Q, NP, NQ)


def amplitude_db(amplitude: np.ndarray) -> np.ndarray:
    """``20 log10(amplitude)``: dB relative to 1 unit of the output per unit of the excitation; 0 gives ``-inf``."""
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.asarray(amplitude, dtype=float))


def phase_deg(H: np.ndarray) -> np.ndarray:
    """Phase of ``H`` in degrees, principal value in [-180, 180] (not unwrapped)."""
    return np.degrees(np.angle(H))


@dataclass(frozen=True)
class FrequencyResponse:
    """Every output's response on a frequency grid, at one ``(g, tau)``."""

    frequency_hz: np.ndarray  # Hz
    H: np.ndarray  # complex [n_out, n_w]
    output_names: tuple[str, ...]
    gain: float  # the model's gain unit (nan for a model with other controls: see ``point``)
    delay: float  # s
    point: str = ""  # the controls in words, for a model without one gain and one delay

    @property
    def omega(self) -> np.ndarray:
        """Angular frequencies in rad/s."""
        return 2.0 * np.pi * self.frequency_hz

    def of(self, name: str) -> np.ndarray:
        """Complex response of output ``name``."""
        return self.H[self.output_names.index(name)]

    def amplitude(self, name: str) -> np.ndarray:
        """``|H|`` of output ``name`` (its unit per the excitation's unit)."""
        return np.abs(self.of(name))

    def phase_deg(self, name: str) -> np.ndarray:
        """Phase of output ``name`` in degrees, in [-180, 180]."""
        return phase_deg(self.of(name))


def frequency_response(
    model: Model, p: np.ndarray, g: float, tau: float, frequency_hz: np.ndarray
) -> FrequencyResponse:
    """The response of every output at ``(g, tau)`` over ``frequency_hz`` (Hz)."""
    f = np.ascontiguousarray(frequency_hz, dtype=np.float64)
    if f.ndim != 1 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ParameterError("frequencies must be a 1-D array of finite values >= 0 Hz")
    if not (math.isfinite(g) and math.isfinite(tau)) or tau < 0:
        raise ParameterError(f"(g, tau) = ({g:g}, {tau:g}): need finite g and tau >= 0")
    H = transfer_on_axis(model, p, g, tau, 2.0 * np.pi * f)
    return FrequencyResponse(f, H, tuple(model.output_names), float(g), float(tau))


def displacement_outputs(model: Model) -> tuple[str, ...]:
    """Names of the outputs that are coordinates themselves (derivative order 0)."""
    k = model.kernels
    return tuple(n for n, o in zip(k.OUTPUT_NAMES, k.OUTPUT_ORDERS) if o == 0)


def system_response(model: Model, p: np.ndarray, c: np.ndarray, frequency_hz: np.ndarray,
                    point: str = "") -> FrequencyResponse:
    """The response of every output of any model at the controls ``c`` over ``frequency_hz`` (Hz).

    Solves ``Delta(i w) X = b`` at each frequency (``response.general``); ``gain`` and ``delay`` of
    the result are nan (the point is the controls, named in ``point`` for titles).
    """
    from halfcar_sym.response.general import frequency_response_system

    f = np.ascontiguousarray(frequency_hz, dtype=np.float64)
    if f.ndim != 1 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ParameterError("frequencies must be a 1-D array of finite values >= 0 Hz")
    H = frequency_response_system(model.system(p, c), 2.0 * np.pi * f)
    return FrequencyResponse(f, H, tuple(model.output_names), math.nan, math.nan, point)
