"""ISO 2631-1 weightings against the standard's tables, closed-form asymptotes and a time-domain filter."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from halfcar_sym.core.errors import InputError
from halfcar_sym.response import weighting as w

#: Nominal one-third-octave band centres 0.1-80 Hz (ISO 2631-1:1997 Tables 3 and 4).
BANDS = (0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0,
         5.0, 6.3, 8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0)
#: Motion-sickness bands of Wf, 0.02-4 Hz (Table 3).
BANDS_WF = (0.02, 0.025, 0.0315, 0.04, 0.05, 0.063, 0.08, 0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5,
            0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0)

# Weighting factors x 1000 as printed in ISO 2631-1:1997 Table 3 (principal weightings Wk, Wd, Wf) and
# Table 4 (additional weightings Wc, We, Wj), one-third-octave bands; kept as printed so each value's
# last digit sets its own tolerance.  Transcribed from a public copy of the tables.
TABLE = {
    "Wk": "31.2 48.6 79.0 121 182 263 352 418 459 477 482 484 494 531 631 804 967 1039 1054 1036 988 902 768 636 "
          "513 405 314 246 186 132",
    "Wd": "62.4 97.3 158 243 365 530 713 853 944 992 1011 1008 968 890 776 642 512 409 323 253 212 161 125 100 "
          "80.0 63.2 49.4 38.8 29.5 21.1",
    "Wc": "62.4 97.2 158 243 364 527 708 843 929 972 991 1000 1007 1012 1017 1022 1024 1013 974 891 776 647 512 409 "
          "325 256 199 156 118 84.4",
    "We": "62.5 97.5 159 245 368 536 723 862 939 941 880 772 632 512 409 323 253 202 160 125 100 80.1 62.5 50.0 "
          "39.9 31.6 24.7 19.4 14.8 10.5",
    "Wj": "31.0 48.3 78.5 120 181 262 351 417 458 478 484 485 483 482 489 524 528 793 946 1017 1030 1026 1018 1012 "
          "1007 1001 991 972 931 843",
    "Wf": "24.2 37.7 59.7 97.1 157 267 461 695 895 1006 992 854 619 384 224 116 53.0 23.5 9.98 3.77 1.55 0.64 "
          "0.25 0.097",
}
#: Printed entries off the smooth curve by far more than rounding (both neighbours agree with the
#: filter to the printed digits): misprints, left out.  Wd at 10 Hz prints 212 (filter 201.7,
#: 1/f from its neighbours 253 and 161 gives ~202); Wj at 4 Hz prints 528 (filter 628.1).
MISPRINTS = {("Wd", 10.0), ("Wj", 4.0)}
#: Where the printed last digit is one below the filter's rounded value: Wk 484.55 -> 484, 768.70 -> 768.
ONE_DIGIT_OFF = {("Wk", 1.25), ("Wk", 16.0)}


def _half_unit(printed: str) -> float:
    """Half a unit in the last printed digit: the rounding error of a correctly rounded entry."""
    decimals = len(printed.partition(".")[2])
    return 0.5 * 10.0 ** (-decimals)


def _table_cases():
    for name, row in TABLE.items():
        bands = BANDS_WF if name == "Wf" else BANDS
        values = row.split()
        assert len(values) == len(bands)
        for f, printed in zip(bands, values):
            if (name, f) not in MISPRINTS:
                yield name, f, printed


@pytest.mark.parametrize(("name", "f", "printed"), list(_table_cases()))
def test_factor_matches_table(name, f, printed):
    """|W(f)| x 1000 at the nominal band frequency rounds to the printed value (ISO 2631-1:1997 Tables 3, 4)."""
    value = 1000.0 * abs(complex(w.weighting_response(name, f)))
    unit = 2.0 * _half_unit(printed)
    tolerance = unit if (name, f) in ONE_DIGIT_OFF else 0.5 * unit
    assert abs(value - float(printed)) <= tolerance + 1e-9, (name, f, value, printed)


def test_off_by_one_entries_are_within_one_digit_and_only_those():
    """The two entries allowed one unit really need it (else the exception list would be stale)."""
    for name, f in ONE_DIGIT_OFF:
        printed = TABLE[name].split()[BANDS.index(f)]
        value = 1000.0 * abs(complex(w.weighting_response(name, f)))
        assert 0.5 < abs(value - float(printed)) < 1.0


def test_table_is_at_nominal_not_exact_band_frequencies():
    """At the exact centres 10^(n/10) Hz most entries miss the table (e.g. Wk 3.15 Hz: 807.1 against 804)."""
    for name in ("Wk", "We"):
        printed = TABLE[name].split()
        misses = 0
        for n, value in zip(range(-10, 20), printed):  # band n has exact centre 10^(n/10) Hz
            exact = 1000.0 * abs(complex(w.weighting_response(name, 10.0 ** (n / 10.0))))
            misses += abs(exact - float(value)) > _half_unit(value)
        assert misses >= 15, (name, misses)


def test_band_limiting_is_butterworth():
    """|Hh Hl|^2 = 1 / ((1 + (f1/f)^4) (1 + (f/f2)^4)): the closed form of two 2-pole Butterworth stages."""
    f = np.geomspace(0.01, 1e4, 57)
    got = np.abs(w.band_limiting(f, 0.4, 100.0)) ** 2
    want = 1.0 / ((1.0 + (0.4 / f) ** 4) * (1.0 + (f / 100.0) ** 4))
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_wk_asymptotes():
    """Wk: (f/f1)^2 (f5/f6)^2 far below f1; f2^2 f4^2 / (f3 f^3) far above f2 (low-pass and velocity slope)."""
    p = w.WEIGHTINGS["Wk"]
    f_low = 1e-3
    low = abs(complex(w.weighting_response("Wk", f_low)))
    assert low == pytest.approx((f_low / p.f1) ** 2 * (p.f5 / p.f6) ** 2, rel=1e-3)
    f_high = 1e4
    high = abs(complex(w.weighting_response("Wk", f_high)))
    assert high == pytest.approx(p.f2**2 * p.f4**2 / (p.f3 * f_high**3), rel=1e-4)


def test_we_is_velocity_proportional_and_has_no_upward_step():
    """We ~ f4^2 / (f3 f) = (1 Hz)/f between f4 = 1 Hz and f2 = 100 Hz; (f/f1)^2 far below f1, no (f5/f6)^2."""
    f = 10.0
    # Corrections at 10 Hz: transition (f4/f)^2-terms ~ 0.3 %, low-pass (f/f2)^4 / 2 ~ 5e-5.
    assert abs(complex(w.weighting_response("We", f))) * f == pytest.approx(1.0, rel=5e-3)
    f_a, f_b = 8.0, 12.5
    slope = math.log(abs(complex(w.weighting_response("We", f_b))) / abs(complex(w.weighting_response("We", f_a))))
    assert slope / math.log(f_b / f_a) == pytest.approx(-1.0, abs=0.01)
    f_low = 1e-3
    assert abs(complex(w.weighting_response("We", f_low))) == pytest.approx((f_low / 0.4) ** 2, rel=1e-3)


def _analog(name: str) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator in s (descending powers), multiplied out here from Annex A's stages."""
    p = w.WEIGHTINGS[name]
    w1, w2 = 2 * np.pi * p.f1, 2 * np.pi * p.f2
    q = 1 / math.sqrt(2)
    num = np.polymul([1, 0, 0], [w2**2])
    den = np.polymul([1, w1 / q, w1**2], [1, w2 / q, w2**2])
    if math.isfinite(p.f3):
        num = np.polymul(num, [1 / (2 * np.pi * p.f3), 1])
    if math.isfinite(p.f4):
        w4 = 2 * np.pi * p.f4
        den = np.polymul(den, [1 / w4**2, 1 / (p.q4 * w4), 1])
    if math.isfinite(p.f5):
        w5, w6 = 2 * np.pi * p.f5, 2 * np.pi * p.f6
        num = np.polymul(num, [1, w5 / p.q5, w5**2])
        den = np.polymul(den, [1, w6 / p.q6, w6**2])
    return num, den


@pytest.mark.parametrize("name", sorted(w.WEIGHTINGS))
def test_response_equals_multiplied_out_polynomials(name):
    """The stage-by-stage product equals the rational function SciPy evaluates from the polynomials."""
    f = np.geomspace(0.01, 1000.0, 41)
    _, h = signal.freqs(*_analog(name), worN=2 * np.pi * f)
    np.testing.assert_allclose(w.weighting_response(name, f), h, rtol=1e-10)


def _sines(t, f, a, phase):
    return sum(ai * np.cos(2 * np.pi * fi * t + pi) for fi, ai, pi in zip(f, a, phase))


LINES_F = np.array([0.7, 2.0, 4.8, 25.3, 61.7])  # Hz, whole periods in 10 s
LINES_A = np.array([0.5, 1.0, 0.8, 0.3, 0.2])  # m/s^2 (rad/s^2 for We)
LINES_PHASE = np.array([0.3, 1.1, -0.7, 2.0, -2.5])  # rad


@pytest.mark.parametrize("name", ["Wk", "We", "Wd"])
def test_history_rms_equals_line_formula_on_whole_periods(name):
    """Time-domain weighted r.m.s. of a sum of sines = sqrt(sum |a W|^2 / 2), to 1e-9 relative.

    Every line is a whole number of periods in the record, so both sides are exact; what is left
    is floating-point rounding of the FFT (~1e-15), far inside 1e-9.
    """
    dt = 1e-3
    t = np.arange(10_000) * dt
    x = _sines(t, LINES_F, LINES_A, LINES_PHASE)
    lines = w.weighted_rms(name, LINES_F, LINES_A * np.exp(1j * LINES_PHASE))
    assert w.weighted_rms_history(name, x, dt) == pytest.approx(lines, rel=1e-9)


def test_history_rms_off_bin_frequencies_within_leakage():
    """Off-bin lines (not whole periods in 60 s): agreement to 2e-3, the leakage of ~40 periods of 0.7 Hz."""
    dt = 1e-3
    t = np.arange(60_000) * dt
    f = LINES_F + np.array([0.013, 0.017, 0.011, 0.007, 0.019])
    x = _sines(t, f, LINES_A, LINES_PHASE)
    for name in ("Wk", "We"):
        lines = w.weighted_rms(name, f, LINES_A * np.exp(1j * LINES_PHASE))
        assert w.weighted_rms_history(name, x, dt) == pytest.approx(lines, rel=2e-3)


def test_history_is_the_steady_state_of_the_analog_filter():
    """The weighted history equals a state-space simulation of the analog Wk (SciPy lsim) once started up.

    Lines at 0.7-4.8 Hz sampled at 2 kHz: lsim's linear interpolation of the input costs ~(w dt)^2/8
    < 1e-5 of the amplitude; 20 s of start-up decay the slowest pole (0.4 Hz high-pass, 1.8 s^-1) by e^-35.
    """
    dt = 5e-4
    t = np.arange(60_000) * dt
    f, a, ph = LINES_F[:3], LINES_A[:3], LINES_PHASE[:3]
    x = _sines(t, f, a, ph)
    _, y_sim, _ = signal.lsim(_analog("Wk"), x, t)
    y_fft = w.weighted_history("Wk", x, dt)
    tail = t >= 20.0
    assert np.max(np.abs(y_fft[tail] - y_sim[tail])) < 1e-4 * np.max(np.abs(y_fft))


def test_weighted_history_of_one_sine_is_gain_and_phase():
    """A single line on a bin comes out as |W| A cos(w t + phi + arg W), sample by sample."""
    dt, f, a, phase = 1e-3, 5.0, 2.0, 0.4
    t = np.arange(4000) * dt
    h = complex(w.weighting_response("Wk", f))
    want = abs(h) * a * np.cos(2 * np.pi * f * t + phase + np.angle(h))
    np.testing.assert_allclose(w.weighted_history("Wk", a * np.cos(2 * np.pi * f * t + phase), dt), want,
                               atol=1e-12)


def test_vibration_total_value():
    """a_v = sqrt((k_z a_wz)^2 + (k_ry a_wry)^2) with k_z = 1, k_ry = 0.40 m/rad (seat surface, comfort)."""
    assert w.SEAT_COMFORT_AXES["z"] == ("Wk", 1.0)
    assert w.SEAT_COMFORT_AXES["ry"] == ("We", 0.40)
    assert w.vibration_total_value({"z": 0.3, "ry": 1.0}) == pytest.approx(math.hypot(0.3, 0.4), rel=1e-15)
    assert w.vibration_total_value({"z": 0.5}) == 0.5


@pytest.mark.parametrize(
    ("call", "needle"),
    [
        (lambda: w.weighting_response("Wx", 1.0), "weighting 'Wx'"),
        (lambda: w.weighting_response("Wk", np.nan), "f_hz"),
        (lambda: w.weighted_rms("Wk", [1.0, 1.0], [1.0, 2.0]), "distinct"),
        (lambda: w.weighted_rms("Wk", [1.0, 2.0], [1.0]), "f_hz and amplitudes"),
        (lambda: w.weighted_rms("Wk", [], []), "no lines"),
        (lambda: w.weighted_rms("Wk", [-1.0], [1.0]), ">= 0 Hz"),
        (lambda: w.weighted_rms("Wk", [1.0], [np.inf]), "amplitudes"),
        (lambda: w.weighted_history("Wk", [1.0], 1e-3), "acceleration"),
        (lambda: w.weighted_history("Wk", [1.0, np.nan], 1e-3), "acceleration"),
        (lambda: w.weighted_history("Wk", [1.0, 2.0], 0.0), "dt"),
        (lambda: w.vibration_total_value({}), "no axis"),
        (lambda: w.vibration_total_value({"pitch": 1.0}), "unknown axis"),
        (lambda: w.vibration_total_value({"z": -1.0}), "weighted_by_axis"),
    ],
)
def test_bad_input_is_input_error(call, needle):
    """Each bad argument raises InputError naming it."""
    with pytest.raises(InputError, match=needle):
        call()


def test_zero_and_negative_frequencies():
    """W(0) = 0 (every weighting has the band-limiting high-pass) and W(-f) = conj W(f) (a real filter)."""
    f = np.geomspace(0.05, 500.0, 13)
    for name in w.WEIGHTINGS:
        assert w.weighting_response(name, 0.0) == 0
        np.testing.assert_allclose(w.weighting_response(name, -f), np.conj(w.weighting_response(name, f)), rtol=1e-14)


def test_names_are_case_insensitive():
    """``wk`` and ``WK`` are Wk."""
    np.testing.assert_array_equal(w.weighting_response("wk", 3.0), w.weighting_response("Wk", 3.0))
