"""The envelope's local growth rate sigma(t) = d ln A / dt on signals whose envelope is known."""

import math

import numpy as np
import pytest

from iadsim.analysis.growth import AMPLITUDE_FLOOR, MIN_R2, envelope_growth
from iadsim.errors import InputError

TIME = np.arange(4001) / 200.0  # a 20 s free-flight record at 200 /s


@pytest.mark.parametrize("sigma", [-0.3, -1e-3, 0.0, 2e-4, 0.04])
def test_a_damped_sinusoid_gives_its_rate_exactly(sigma):
    omega, offset = 10.7, 0.01
    alpha = 3.0 * np.exp(sigma * TIME) * np.sin(omega * TIME + 0.3) + offset
    growth = envelope_growth(TIME, alpha)
    assert growth.unfitted_count == 0 and len(growth.reasons) >= 28
    # every window, to rounding: 1e-12 of the frequency (a relative 1e-6 of sigma would
    # allow 4e-8 1/s at sigma = 0.04; the fit does 3e-15)
    np.testing.assert_allclose(growth.growth_rate_per_s, sigma, rtol=0, atol=1e-12 * omega)
    np.testing.assert_allclose(growth.omega_rad_s, omega, rtol=1e-12)
    np.testing.assert_allclose(growth.chirp_rad_s2, 0.0, atol=1e-11)
    np.testing.assert_allclose(growth.offset_deg, offset, rtol=0, atol=1e-12)
    np.testing.assert_allclose(growth.amplitude_deg,
                               3.0 * np.exp(sigma * growth.window_time_s), rtol=1e-12)
    np.testing.assert_allclose(growth.growth_per_cycle, sigma * 2 * math.pi / omega,
                               rtol=0, atol=1e-11)
    # windows of two cycles, one cycle apart (where the offset, which moves the crossings of
    # a changing envelope, is small against the swing)
    large = growth.amplitude_deg > 100 * offset
    np.testing.assert_allclose((growth.window_end_s - growth.window_start_s)[large],
                               4 * math.pi / omega, rtol=1e-3)
    np.testing.assert_allclose(np.diff(growth.window_start_s)[large[1:]], 2 * math.pi / omega,
                               rtol=1e-3)
    assert growth.at_stop_per_s == pytest.approx(sigma, abs=1e-12 * omega)
    assert growth.stop_reason == ""


def test_a_chirp_gives_the_local_rate():
    """A free flight's shape: sigma rising linearly from -0.2 to +0.1 1/s and the frequency
    falling from 10.7 to 6.4 rad/s in 20 s.

    The chirp of the frequency alone is modelled and cancels to rounding.  The rate's own
    change leaves a second-order error (the e^{sigma tau} weighting of a window whose ln A
    curves by sigma' tau^2 / 2): measured at most 2.1e-4 1/s, 1.2 % of the rate's change
    across one window (sigma' x its 2 periods, 0.018-0.029 1/s).
    """
    rate0, rate1 = -0.2, 0.3 / 20.0  # sigma(t) = rate0 + rate1 t
    omega0, omega1 = 10.7, 4.3 / 20.0  # omega(t) = omega0 - omega1 t
    phase = omega0 * TIME - 0.5 * omega1 * TIME**2
    chirp_only = 4.0 * np.exp(-0.1 * TIME) * np.sin(phase)
    growth = envelope_growth(TIME, chirp_only)
    centre = growth.window_time_s
    np.testing.assert_allclose(growth.growth_rate_per_s, -0.1, rtol=0, atol=1e-13)
    np.testing.assert_allclose(growth.omega_rad_s, omega0 - omega1 * centre, rtol=1e-13)
    np.testing.assert_allclose(growth.chirp_rad_s2, -omega1, rtol=1e-10)

    both = 4.0 * np.exp(rate0 * TIME + 0.5 * rate1 * TIME**2) * np.sin(phase)
    growth = envelope_growth(TIME, both)
    assert growth.unfitted_count == 0
    centre = growth.window_time_s
    error = growth.growth_rate_per_s - (rate0 + rate1 * centre)
    across_window = rate1 * (growth.window_end_s - growth.window_start_s)
    assert np.max(np.abs(error) / across_window) < 0.02
    assert np.max(np.abs(error)) < 3e-4
    # the envelope itself at each centre, to the curvature of ln A over the window
    # (sigma' tau^2 / 2, up to 3.6e-3 at the windows' ends; measured 2.0e-3)
    np.testing.assert_allclose(growth.amplitude_deg,
                               4.0 * np.exp(rate0 * centre + 0.5 * rate1 * centre**2),
                               rtol=3e-3)


def test_a_steady_distorted_oscillation_reads_zero():
    """A periodic swing with a quadrature third harmonic (what a rate-dependent damping
    makes of a limit cycle) has a constant envelope: the third harmonic is part of the model,
    so it does not leak into sigma (a pure-sinusoid fit read -6e-4 1/s off the 8-degree
    limit cycle of tests/validation/test_limit_cycle_regime.py)."""
    omega = 11.2
    alpha = 8.0 * np.sin(omega * TIME) + 0.03 * np.cos(3 * omega * TIME) \
        + 0.002 * np.sin(5 * omega * TIME)
    growth = envelope_growth(TIME, alpha)
    assert growth.unfitted_count == 0
    assert np.max(np.abs(growth.growth_per_cycle)) < 1e-6


def test_windows_that_cannot_be_fitted_say_why():
    # decays 1e7-fold: the last windows are below the amplitude floor
    alpha = np.exp(-0.8 * TIME) * np.sin(10.0 * TIME)
    growth = envelope_growth(TIME, alpha)
    reasons = np.array(growth.reasons)
    below = np.char.startswith(reasons.astype(str), "swing")
    assert below.any() and not below[0] and np.all(below[np.argmax(below):])
    assert np.all(np.isnan(growth.growth_rate_per_s[below]))
    np.testing.assert_allclose(growth.growth_rate_per_s[~below], -0.8, atol=1e-9)
    assert f"{AMPLITUDE_FLOOR:g}" in growth.stop_reason
    assert math.isnan(growth.at_stop_per_s)
    assert growth.extreme(np.max) == pytest.approx(-0.8, abs=1e-9)
    # two modes of equal size: no single damped sinusoid describes a window
    beat = np.sin(10.0 * TIME) + np.sin(14.0 * TIME)
    growth = envelope_growth(TIME, beat)
    assert growth.unfitted_count > 0
    assert all(f"not above {MIN_R2}" in r or "not the window's" in r
               for r in growth.reasons if r)


def test_a_record_without_two_cycles_has_no_window_and_says_so():
    alpha = np.cos(10.0 * TIME[:200])  # 1 s: 3 crossings
    growth = envelope_growth(TIME[:200], alpha)
    assert len(growth.reasons) == 0 and growth.window_time_s.size == 0
    assert growth.record_reason == "3 zero crossings: a two-cycle window needs 5"
    assert growth.stop_reason == growth.record_reason
    assert math.isnan(growth.at_stop_per_s) and math.isnan(growth.extreme(np.min))
    assert growth.as_dict()["record_reason"] == growth.record_reason


def test_bad_input_is_refused():
    with pytest.raises(InputError, match="time_s"):
        envelope_growth(TIME[::-1], np.sin(TIME))
    with pytest.raises(InputError, match="alpha_deg"):
        envelope_growth(TIME, np.full(TIME.size, np.nan))
