"""ISO 2631-1:1997 frequency weightings as analog transfer functions, and weighted r.m.s. values.

Each weighting is the product of the stages of the standard's Annex A, with
``s = 2 pi i f`` (f in Hz) and ``w_n = 2 pi f_n``:

* band limiting, a 2-pole Butterworth high-pass at ``f1`` and low-pass at
  ``f2`` (``Q1 = Q2 = 1/sqrt 2``):
  ``Hh = s^2 / (s^2 + s w1/Q1 + w1^2)``, ``Hl = w2^2 / (s^2 + s w2/Q2 + w2^2)``;
* the acceleration-velocity transition
  ``Ht = (1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)^2)`` (proportional to
  acceleration below ``f4``, to velocity above it when ``f3 = f4``);
* the upward step ``Hs = (s^2 + s w5/Q5 + w5^2) / (s^2 + s w6/Q6 + w6^2)``,
  which tends to ``(f5/f6)^2`` at low frequency and to 1 at high frequency.

``math.inf`` stands where the standard writes infinity: that factor of the
stage is 1 (no upward step for ``Wc``, ``Wd``, ``We``; no transition for
``Wj``).  The parameters are those of ISO 2631-1:1997 Annex A, identical to
the table of ISO 8041 (reproduced, with its source, as Table 3.1 of the
Larson Davis HVM200 reference manual).  The standard's tables of weighting
factors (Table 3: ``Wk``, ``Wd``, ``Wf``; Table 4: ``Wc``, ``We``, ``Wj``) are
these functions' magnitudes at the *nominal* one-third-octave frequencies
(1.25, 1.6, 3.15 Hz ...), not at the exact ``10^(n/10)`` Hz; the tests check them.

Units: the input accelerations are in m/s^2 (rotational ones in rad/s^2); a
weighting is dimensionless, so a weighted value has the unit of its input.
The combined value (``vibration_total_value``) multiplies rotational values
by factors in m/rad and so is in m/s^2.

Time histories are weighted in the frequency domain: the record's discrete
Fourier transform is multiplied by the analog weighting at each bin frequency
and transformed back.  That is exact at every bin (no bilinear warping, no
start-up transient of the 0.4 Hz high-pass) for a record that is a whole
number of periods of its content; any other record is taken as one period of
a periodic signal, with the leakage that brings.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from halfcar_sym.core.errors import InputError

#: Quality factor of the band-limiting Butterworth stages (Annex A: ``Q1 = Q2 = 1/sqrt 2``).
Q_BAND = 1.0 / math.sqrt(2.0)


@dataclass(frozen=True)
class WeightingParameters:
    """Annex A parameters of one weighting: frequencies in Hz, ``math.inf`` where a factor is absent."""

    f1: float  # band-limiting high-pass corner
    f2: float  # band-limiting low-pass corner
    f3: float  # transition numerator corner
    f4: float  # transition denominator corner
    q4: float
    f5: float  # upward-step numerator corner
    q5: float
    f6: float  # upward-step denominator corner
    q6: float
    use: str  # what the standard applies it to


_INF = math.inf

#: ISO 2631-1:1997 Annex A parameters (the same as ISO 8041's table).
WEIGHTINGS: dict[str, WeightingParameters] = {
    "Wk": WeightingParameters(0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91,
                              "vertical (z) acceleration: seat surface, standing, feet"),
    "Wd": WeightingParameters(0.4, 100.0, 2.0, 2.0, 0.63, _INF, 1.0, _INF, 1.0,
                              "horizontal (x, y) acceleration: seat surface, standing"),
    "Wf": WeightingParameters(0.08, 0.63, _INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80,
                              "vertical acceleration, motion sickness (0.1-0.5 Hz)"),
    "Wc": WeightingParameters(0.4, 100.0, 8.0, 8.0, 0.63, _INF, 1.0, _INF, 1.0,
                              "fore-and-aft (x) acceleration at the seat back"),
    "We": WeightingParameters(0.4, 100.0, 1.0, 1.0, 0.63, _INF, 1.0, _INF, 1.0,
                              "rotational (roll, pitch, yaw) acceleration, seat surface"),
    "Wj": WeightingParameters(0.4, 100.0, _INF, _INF, 1.0, 3.75, 0.91, 5.32, 0.91,
                              "vertical acceleration under the head, recumbent"),
}

#: Seated person, comfort, seat surface (ISO 2631-1:1997 clause 8.2): each axis's weighting and
#: multiplying factor ``k`` (1 for translations; m/rad for the rotations rx = roll, ry = pitch, rz = yaw).
SEAT_COMFORT_AXES: dict[str, tuple[str, float]] = {
    "x": ("Wd", 1.0),
    "y": ("Wd", 1.0),
    "z": ("Wk", 1.0),
    "rx": ("We", 0.63),
    "ry": ("We", 0.40),
    "rz": ("We", 0.20),
}

_BY_LOWER = {key.lower(): key for key in WEIGHTINGS}


def weighting_parameters(name: str) -> WeightingParameters:
    """The Annex A parameters of weighting ``name`` (``Wk``, ``We``, ... any case); else ``InputError``."""
    key = _BY_LOWER.get(str(name).strip().lower())
    if key is None:
        raise InputError(f"weighting {name!r}: unknown; known: {', '.join(sorted(WEIGHTINGS))}")
    return WEIGHTINGS[key]


def _s_of(f_hz: np.ndarray | float) -> np.ndarray:
    """``s = 2 pi i f`` for finite frequencies in Hz; else ``InputError``."""
    f = np.asarray(f_hz, dtype=float)
    if not np.all(np.isfinite(f)):
        raise InputError("f_hz: every frequency must be finite")
    return 2j * np.pi * f


def band_limiting(f_hz: np.ndarray | float, f1: float, f2: float) -> np.ndarray:
    """Butterworth high-pass at ``f1`` times low-pass at ``f2`` (Hz), complex, at ``f_hz`` (Hz)."""
    s = _s_of(f_hz)
    w1, w2 = 2.0 * np.pi * f1, 2.0 * np.pi * f2
    high = s**2 / (s**2 + s * w1 / Q_BAND + w1**2)
    low = w2**2 / (s**2 + s * w2 / Q_BAND + w2**2)
    return high * low


def transition(f_hz: np.ndarray | float, f3: float, f4: float, q4: float) -> np.ndarray:
    """Acceleration-velocity transition ``(1 + s/w3) / (1 + s/(q4 w4) + (s/w4)^2)``; an infinite corner gives 1."""
    s = _s_of(f_hz)
    num = np.ones_like(s) if math.isinf(f3) else 1.0 + s / (2.0 * np.pi * f3)
    if math.isinf(f4):
        return num
    w4 = 2.0 * np.pi * f4
    return num / (1.0 + s / (q4 * w4) + (s / w4) ** 2)


def upward_step(f_hz: np.ndarray | float, f5: float, q5: float, f6: float, q6: float) -> np.ndarray:
    """Upward step ``(s^2 + s w5/q5 + w5^2) / (s^2 + s w6/q6 + w6^2)``: ``(f5/f6)^2`` low, 1 high; 1 if absent."""
    s = _s_of(f_hz)
    if math.isinf(f5) and math.isinf(f6):
        return np.ones_like(s)
    w5, w6 = 2.0 * np.pi * f5, 2.0 * np.pi * f6
    return (s**2 + s * w5 / q5 + w5**2) / (s**2 + s * w6 / q6 + w6**2)


def weighting_response(name: str, f_hz: np.ndarray | float) -> np.ndarray:
    """Complex weighting ``name`` at frequencies ``f_hz`` (Hz; ``W(-f) = conj W(f)``, ``W(0) = 0``)."""
    p = weighting_parameters(name)
    return (band_limiting(f_hz, p.f1, p.f2) * transition(f_hz, p.f3, p.f4, p.q4)
            * upward_step(f_hz, p.f5, p.q5, p.f6, p.q6))


def weighted_rms(name: str, f_hz: np.ndarray, amplitudes: np.ndarray) -> float:
    """Weighted r.m.s. of ``sum_k Re(a_k e^{2 pi i f_k t})``: ``sqrt(sum_k |a_k W(f_k)|^2 / 2)``.

    ``amplitudes`` are the peak amplitudes (real, or complex phasors) of sinusoids at
    distinct frequencies ``f_hz >= 0`` (Hz), in the unit of the signal (m/s^2, rad/s^2).
    The sinusoids' cross terms average out only for distinct frequencies, hence the rule.
    """
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    a = np.atleast_1d(np.asarray(amplitudes))
    if f.ndim != 1 or a.shape != f.shape:
        raise InputError(f"f_hz and amplitudes: need two 1-D arrays of one length, got shapes {f.shape} and {a.shape}")
    if f.size == 0:
        raise InputError("f_hz: no lines to weight")
    if not np.all(np.isfinite(a)):
        raise InputError("amplitudes: every amplitude must be finite")
    if np.any(f < 0):
        raise InputError("f_hz: frequencies must be >= 0 Hz")
    if np.unique(f).size != f.size:
        raise InputError("f_hz: frequencies must be distinct (add the phasors of equal frequencies first)")
    weighted = np.abs(a * weighting_response(name, f))
    return float(np.sqrt(0.5 * np.sum(weighted**2)))


def _check_history(acceleration: np.ndarray, dt: float) -> tuple[np.ndarray, float]:
    x = np.asarray(acceleration, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise InputError(f"acceleration: need a 1-D history of at least 2 samples, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError("acceleration: every sample must be finite")
    step = float(dt)
    if not (math.isfinite(step) and step > 0):
        raise InputError(f"dt {dt!r}: need a finite sampling interval > 0 s")
    return x, step


def weighted_history(name: str, acceleration: np.ndarray, dt: float) -> np.ndarray:
    """The history ``acceleration`` (sampled every ``dt`` s) through weighting ``name``, same length and unit.

    Applied in the frequency domain: ``irfft(rfft(x) * W(f_bin))``, exact at each bin for a
    record of whole periods (the record is treated as one period; see the module notes).
    """
    x, step = _check_history(acceleration, dt)
    spectrum = np.fft.rfft(x)
    f_bins = np.fft.rfftfreq(x.size, step)
    return np.fft.irfft(spectrum * weighting_response(name, f_bins), n=x.size)


def weighted_rms_history(name: str, acceleration: np.ndarray, dt: float) -> float:
    """R.m.s. of ``weighted_history(name, acceleration, dt)``, in the unit of ``acceleration``."""
    y = weighted_history(name, acceleration, dt)
    return float(np.sqrt(np.mean(y**2)))


def vibration_total_value(weighted_by_axis: Mapping[str, float],
                          axes: Mapping[str, tuple[str, float]] = SEAT_COMFORT_AXES) -> float:
    """``a_v = sqrt(sum_i (k_i a_wi)^2)`` over the axes given (ISO 2631-1:1997 clause 6.5), in m/s^2.

    ``weighted_by_axis`` maps axis names of ``axes`` (default: the seat surface of a seated
    person for comfort, clause 8.2: ``x``, ``y``, ``z`` with k = 1, ``rx``, ``ry``, ``rz``
    with k = 0.63, 0.40, 0.20 m/rad) to weighted r.m.s. values (m/s^2, rotations rad/s^2),
    each already weighted with that axis's weighting.  Axes left out count as zero.
    """
    if not weighted_by_axis:
        raise InputError("weighted_by_axis: no axis given")
    total = 0.0
    for axis, value in weighted_by_axis.items():
        if axis not in axes:
            raise InputError(f"weighted_by_axis: unknown axis {axis!r}; known: {', '.join(axes)}")
        v = float(value)
        if not (math.isfinite(v) and v >= 0):
            raise InputError(f"weighted_by_axis[{axis!r}] {value!r}: need a finite r.m.s. value >= 0")
        total += (axes[axis][1] * v) ** 2
    return math.sqrt(total)
