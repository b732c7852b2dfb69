"""Regimes from the documented amplitude measure, on signals whose amplitudes are known."""

import math

import numpy as np
import pytest

from iadsim.analysis.regime import (
    amplitude_windows,
    classify_regime,
    oscillation_peaks,
    zero_crossings,
)
from iadsim.errors import InputError

TIME = np.linspace(0.0, 20.0, 4001)  # a free-flight-length record at 200 /s
OMEGA = 11.0  # rad/s, the aeroshell pitch frequency


def damped(b, amplitude=5.0, time=TIME):
    return amplitude * np.exp(b * time) * np.cos(OMEGA * time)


def test_decaying_oscillation_is_stable_with_exact_amplitudes():
    alpha = damped(-0.15)
    result = classify_regime(TIME, alpha, "mach")
    assert result.regime == "stable"
    assert result.crossed_zero
    # first cycle (up to the 2nd crossing) peaks at t = 0; the last window's largest
    # extremum is the first one after the third-last crossing.
    assert result.start_amplitude_deg == pytest.approx(5.0)
    crossings = zero_crossings(alpha)
    assert result.end_window_s[0] == TIME[crossings[-3] + 1]
    peak_times, _ = oscillation_peaks(TIME, alpha)
    first = peak_times[peak_times > result.end_window_s[0]][0]
    # the sampled maximum is within (omega dt)^2 / 2 = 1.5e-3 of the envelope there
    assert result.end_amplitude_deg == pytest.approx(5.0 * math.exp(-0.15 * first), rel=2e-3)
    assert result.amplitude_ratio < 0.06
    assert result.zero_crossings == crossings.size


def test_growing_oscillation_is_dynamically_unstable():
    result = classify_regime(TIME, damped(0.04), "mach")
    assert result.regime == "dynamically-unstable"
    assert result.end_amplitude_deg > result.start_amplitude_deg * math.exp(0.04 * 19)


def test_oscillation_growing_through_the_limit_keeps_both_regime_and_stop():
    # unstable C_mQ at high kappa-hat: grows through 30 deg, the run stops on alpha
    alpha = damped(0.3)
    stop = np.flatnonzero(np.abs(alpha) >= 30.0)[0]
    result = classify_regime(TIME[: stop + 1], alpha[: stop + 1], "alpha")
    assert result.regime == "dynamically-unstable"
    assert result.termination == "alpha"
    assert result.crossed_zero
    assert result.end_amplitude_deg == pytest.approx(abs(alpha[stop]))
    assert "angle limit" in result.explanation


def test_driven_past_the_limit_without_sign_change_is_divergent():
    # the IAD's offset drag pitches the aeroshell up: alpha rises to 30 deg, wiggling
    time = np.linspace(0.0, 1.2, 241)
    alpha = 5.0 + 25.0 * (time / 1.2) ** 2 + 0.5 * np.sin(25.0 * time)
    result = classify_regime(time, alpha, "alpha")
    assert result.regime == "divergent"
    assert not result.crossed_zero and result.zero_crossings == 0
    # fewer than 4 crossings: first and last quarter of the record
    assert result.start_window_s[1] == pytest.approx(0.3, abs=0.01)
    assert result.end_window_s[0] == pytest.approx(0.9, abs=0.01)


def test_no_sign_change_without_the_angle_stop_is_not_divergent():
    time = np.linspace(0.0, 10.0, 2001)
    alpha = 5.0 * np.exp(-time)  # overdamped return to zero: not driven past 30 deg
    result = classify_regime(time, alpha, "mach")
    assert result.regime == "stable"


def test_iad_angle_stop_without_aeroshell_sign_change_is_divergent():
    time = np.linspace(0.0, 1.0, 201)
    result = classify_regime(time, 5.0 + 10.0 * time, "alpha_iad")
    assert result.regime == "divergent" and result.termination == "alpha_iad"


def test_windows_follow_the_definition():
    alpha = damped(-0.1)
    start, end, crossings = amplitude_windows(TIME, alpha)
    assert start.stop == crossings[1] + 1  # first sample through the second crossing
    assert end.start == crossings[-3] + 1  # after the third-last crossing to the end
    assert end.stop == TIME.size
    # the windows hold one full cycle each, at least
    assert TIME[start.stop - 1] - TIME[0] >= math.pi / OMEGA
    assert TIME[-1] - TIME[end.start] >= 2 * math.pi / OMEGA - (TIME[1] - TIME[0])


def test_zero_crossings_with_exact_zeros():
    alpha = np.array([0.0, 1.0, 0.0, -1.0, -2.0, 0.0, 0.0, 3.0])
    assert zero_crossings(alpha).tolist() == [2, 6]
    assert zero_crossings(np.zeros(5)).size == 0


def test_oscillation_peaks_are_refined_to_the_true_extremum():
    alpha = damped(0.0)
    times, values = oscillation_peaks(TIME, alpha)
    assert np.abs(np.abs(values) - 5.0).max() < 1e-5 * 5.0  # sampled peaks miss by 7.6e-3
    np.testing.assert_allclose(times, np.arange(1, times.size + 1) * math.pi / OMEGA,
                               atol=1e-6)


@pytest.mark.parametrize("termination", ["solver-failure", "bogus", ""])
def test_failed_or_unknown_termination_is_refused(termination):
    with pytest.raises(InputError, match="termination"):
        classify_regime(TIME, damped(-0.1), termination)


@pytest.mark.parametrize("time, alpha, field", [
    (TIME[:2], damped(-0.1)[:2], "time_s"),
    (TIME, damped(-0.1)[:-1], "alpha_deg"),
    (TIME, np.where(TIME > 3, np.inf, 1.0), "alpha_deg"),
    (TIME[::-1], damped(-0.1), "time_s"),
])
def test_bad_records_are_refused_with_the_field(time, alpha, field):
    with pytest.raises(InputError, match=field):
        classify_regime(time, alpha, "mach")


def test_as_dict_is_complete():
    data = classify_regime(TIME, damped(-0.1), "mach").as_dict()
    assert {"regime", "start_amplitude_deg", "end_amplitude_deg", "crossed_zero",
            "termination", "explanation"} <= set(data)
