"""Regimes from the documented amplitude measure, on signals whose amplitudes are known."""

import math

import numpy as np
import pytest

from iadsim.analysis.oscillation import oscillation_peaks, zero_crossings
from iadsim.analysis.regime import (
    APPROACH_FACTOR,
    REGIMES,
    SETTLED_GROWTH_PER_CYCLE,
    amplitude_windows,
    classify_regime,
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
            "termination", "explanation", "limit_cycle_amplitude_deg",
            "settled_growth_per_cycle"} <= set(data)
    assert data["limit_cycle_amplitude_deg"] is None  # NaN: not a limit cycle


# ----------------------------------------------------------------------------- limit cycle

LONG = np.arange(12001) / 200.0  # 60 s: the limit-cycle rule needs ten settled cycles


def hopf(start_deg, settled_deg, rate_per_s, time=LONG):
    """The envelope of the Hopf normal form dA/dt = r A (1 - A^2 / A*^2) from A0, on a
    sinusoid: the first-order averaged motion of a limit cycle."""
    ratio = (settled_deg / start_deg) ** 2 - 1.0
    amplitude = settled_deg / np.sqrt(1.0 + ratio * np.exp(-2.0 * rate_per_s * time))
    return amplitude * np.sin(OMEGA * time)


@pytest.mark.parametrize("start_deg", [1.0, 20.0])
def test_an_envelope_settling_on_a_finite_amplitude_is_a_limit_cycle(start_deg):
    """Approached from below (grows to it) or from above (decays onto it)."""
    result = classify_regime(LONG, hopf(start_deg, 8.0, 0.2), "duration")
    assert result.regime == "limit-cycle", result.explanation
    # the sampled peaks, parabola-refined, at the settled envelope 8 (1 - 5e-9 left)
    assert result.limit_cycle_amplitude_deg == pytest.approx(8.0, rel=1e-5)
    assert result.settled_growth_per_cycle < 1e-6
    assert "limit cycle at 8 deg" in result.explanation


def test_a_neutral_oscillation_never_approached_anything():
    result = classify_regime(LONG, damped(0.0, time=LONG), "duration")
    assert result.settled_growth_per_cycle < 1e-12  # settled, exactly
    assert result.regime != "limit-cycle"  # (the amplitude measure's, as before)
    assert math.isnan(result.limit_cycle_amplitude_deg)
    assert "never moved" in settled_why(LONG, damped(0.0, time=LONG))


def settled_why(time, alpha):
    from iadsim.analysis.growth import envelope_growth
    from iadsim.analysis.regime import settled_envelope

    return settled_envelope(time, alpha, envelope_growth(time, alpha))[2]


@pytest.mark.parametrize(("peak_s", "rate_per_s", "why"), [
    (50.0, 0.1, "not settled"),  # sigma leaves the settled band within a few cycles
    (50.0, 0.02, "changing sign"),  # slow enough to stay in it: sigma reverses inside it
])
def test_a_transient_peak_of_a_decelerating_flight_is_not_a_limit_cycle(peak_s, rate_per_s,
                                                                        why):
    """The envelope rises 1.6-fold or more, peaks at t = 50 s and falls, sigma =
    rate (1 - t / 50 s), and the run stops at 55 s."""
    time = LONG[:11001]
    log_envelope = rate_per_s * (time - 0.5 * time**2 / peak_s)
    alpha = 2.0 * np.exp(log_envelope) * np.sin(OMEGA * time)
    result = classify_regime(time, alpha, "mach")
    assert result.regime == "dynamically-unstable"
    assert math.isnan(result.limit_cycle_amplitude_deg)
    assert why in settled_why(time, alpha)
    if why == "changing sign":
        assert result.settled_growth_per_cycle < SETTLED_GROWTH_PER_CYCLE


def test_a_limit_cycle_stopped_on_the_angle_limit_is_not_one():
    alpha = hopf(1.0, 8.0, 0.2)
    result = classify_regime(LONG, alpha, "alpha")
    assert result.regime == "dynamically-unstable" and math.isnan(
        result.limit_cycle_amplitude_deg)


def test_approach_factor_separates_settling_from_starting_settled():
    # moved 1.2-fold only: below the factor, not a limit cycle
    result = classify_regime(LONG, hopf(8.0 / 1.2, 8.0, 0.2), "duration")
    assert APPROACH_FACTOR > 1.2 and result.regime == "dynamically-unstable"
    assert "limit-cycle" in REGIMES
