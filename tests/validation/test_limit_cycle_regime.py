"""Nonlinear pitch damping grows the oscillation to a limit cycle and keeps it there.

The locked pair (``[vehicle] rigid = true``) at constant velocity (the paper's
constant-velocity case), the aeroshell's C_mq(alpha) = c0 + c2 alpha^2 (alpha in rad,
c0 = 1.2, c2 = -444: destabilising near alpha = 0, stabilising beyond) from a table, the
IAD's pitch damping neutral (its own Table 2 C_mQ' = -0.311 would damp the pair from the
start: the run then decays to 4e-10 deg), 160 s from alpha0 = 1 deg.

First-order averaging over a cycle alpha = A sin(omega t), weighted by alpha'^2 as the
damping work is, gives the aeroshell an effective C_mq(A) = c0 + c2 A^2 / 4; the envelope
grows at sigma(A) = B(C_mq(A)), the linear decay constant of the pair with that constant
C_mq, and settles where B = 0: A* = 7.998 deg (the issue's 8.0).  Measured: the run
settles at 7.9949 deg (mean |alpha| of the extrema over its last ten cycles; the issue's
7.996 over its last 20 s), and the simulated sigma follows sigma(A) to 4.9e-5 1/s along
the whole approach.
"""

import dataclasses

import numpy as np
import pytest

from iadsim import config, presets, simulate
from iadsim.analysis.growth import envelope_growth
from iadsim.analysis.modes import linear_modes
from iadsim.analysis.regime import classify_regime

C0, C2 = 1.2, -444.0  # C_mq(alpha) = C0 + C2 alpha^2, alpha in rad (the issue's)
AVERAGED_AMPLITUDE_DEG = 8.0  # the first-order averaging
AEROSHELL = presets.paper_aero("aeroshell", "stable")
IAD_NEUTRAL = {"model": "linear", "ca_max": 0.7675, "cn_alpha_per_rad": 0.7786,
               "cm_alpha_per_rad": -0.3881, "cmq_per_rad": 0.0}


def aeroshell_table() -> dict:
    """Table 2's aeroshell (C_A,max cos^2 alpha, linear C_N and C_m) with C_mq(alpha)."""
    alpha_deg = np.arange(0.0, 30.01, 0.5)
    alpha = np.radians(alpha_deg)

    def column(values):
        return [[float(v)] for v in values]  # one Mach: no Mach dependence

    return {"model": "table", "alpha_deg": alpha_deg.tolist(), "mach": [4.5],
            "ca": column(AEROSHELL.ca_max * np.cos(alpha) ** 2),
            "cn": column(AEROSHELL.cn_alpha_per_rad * alpha),
            "cm": column(AEROSHELL.cm_alpha_per_rad * alpha),
            "cmq": column(C0 + C2 * alpha**2)}


def locked_pair(duration_s: float, cmq: str = "stable", **aero):
    """The paper's locked pair at constant velocity from 1 deg; ``aero``: a body's aero
    table by body name (Table 2 otherwise)."""
    bodies = {body: {"aero": table} for body, table in aero.items()}
    return config.from_dict({
        "vehicle": {"preset": "paper", "cmq": cmq, "rigid": True, **bodies},
        "interface": {"kappa_hat": 3.0, "eta_hat": 2.0},
        "case": {"preset": "constant-velocity", "duration_s": duration_s,
                 "initial": {"alpha_deg": 1.0}}})


def averaged_rate(run):
    """sigma(A) = B(c0 + c2 A^2 / 4): the pair's linear decay constant is affine in the
    aeroshell's constant C_mq, so two of them give it everywhere."""
    def decay(cmq):
        vehicle = dataclasses.replace(run.vehicle, aeroshell=dataclasses.replace(
            run.vehicle.aeroshell, aero=dataclasses.replace(AEROSHELL, cmq_per_rad=cmq)))
        (pitch,) = [m for m in linear_modes(vehicle, run.environment, run.case)
                    if m.oscillatory]
        return pitch.decay_per_s

    at_zero, at_c0 = decay(0.0), decay(C0)
    return lambda amplitude_rad: at_zero + (at_c0 - at_zero) / C0 * (
        C0 + C2 * amplitude_rad**2 / 4.0)


def test_nonlinear_pitch_damping_settles_on_the_averaged_limit_cycle():
    run = locked_pair(160.0, aeroshell=aeroshell_table(), iad=IAD_NEUTRAL)
    trajectory = simulate(run.vehicle, run.environment, run.case)
    assert trajectory.ok and trajectory.termination == "duration"
    growth = envelope_growth(trajectory.time_s, trajectory["alpha_deg"])
    result = classify_regime(trajectory.time_s, trajectory["alpha_deg"],
                             trajectory.termination, growth)
    assert result.regime == "limit-cycle", result.explanation
    assert result.limit_cycle_amplitude_deg == pytest.approx(AVERAGED_AMPLITUDE_DEG, rel=0.01)
    assert result.settled_growth_per_cycle < 1e-6  # measured 5.7e-8 after 160 s

    rate = averaged_rate(run)
    # A* where sigma(A*) = 0 (sigma is affine in A^2: rate(0) + (rate(1) - rate(0)) A^2)
    a_star = np.degrees(np.sqrt(-rate(0.0) / (rate(1.0) - rate(0.0))))
    assert a_star == pytest.approx(AVERAGED_AMPLITUDE_DEG, rel=1e-3)  # 7.998
    assert result.limit_cycle_amplitude_deg == pytest.approx(a_star, rel=2e-3)  # 4e-4
    # the whole approach, window by window: sigma(t) = sigma(A(t))
    assert growth.unfitted_count == 0
    predicted = rate(np.radians(growth.amplitude_deg))
    np.testing.assert_allclose(growth.growth_rate_per_s, predicted, rtol=0, atol=1e-4)
    assert growth.growth_rate_per_s[0] > 0.07  # it grew: the linear rate at 1 deg


@pytest.mark.parametrize(("cmq", "regime"), [("stable", "stable"),
                                             ("neutral", "dynamically-unstable")])
def test_linear_pitch_damping_decays_or_grows_without_settling(cmq, regime):
    """Table 2's constant C_mQ (the paper's vehicle): the locked pair decays (stable C_mQ,
    B = -0.208 1/s) or grows (neutral, B = +0.034 1/s) at its linear rate, window after
    window; neither settles, so neither is a limit cycle."""
    run = locked_pair(20.0, cmq)
    trajectory = simulate(run.vehicle, run.environment, run.case)
    growth = envelope_growth(trajectory.time_s, trajectory["alpha_deg"])
    result = classify_regime(trajectory.time_s, trajectory["alpha_deg"],
                             trajectory.termination, growth)
    assert result.regime == regime
    assert np.isnan(result.limit_cycle_amplitude_deg)
    (pitch,) = [m for m in linear_modes(run.vehicle, run.environment, run.case)
                if m.oscillatory]
    # 1-deg start: the C_A cos^2 alpha nonlinearity moves it little (measured 1.4e-5, 7.6e-5)
    np.testing.assert_allclose(growth.growth_rate_per_s, pitch.decay_per_s, rtol=1e-3)
    assert result.settled_growth_per_cycle == pytest.approx(
        abs(pitch.decay_per_s) * 2 * np.pi / pitch.omega_rad_s, rel=2e-3)
    assert result.settled_growth_per_cycle > 10 * 1e-3
