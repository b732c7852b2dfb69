"""Linearised modes against the eq-28 fit of simulated constant-velocity runs, and the
Jacobian against independent references (jax, the vacuum relative mode, free flight)."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from iadsim import config, nondim, presets, simulate
from iadsim.analysis.fit import fit_decay, is_oscillatory
from iadsim.analysis.growth import envelope_growth
from iadsim.analysis.modes import (
    B_ABSOLUTE_TOLERANCE_PER_S,
    B_RELATIVE_TOLERANCE,
    compare_fit,
    frozen_envelope,
    frozen_modes_along,
    linear_modes,
    linearise,
    matching_mode,
    trim_state,
)
from iadsim.analysis.rigid_body import half_swings
from iadsim.errors import InputError
from iadsim.simulate import equations_for

#: (kappa_hat, eta_hat) across Fig 6: stiff (unstable), moderate, undamped, soft, mid, and
#: the 32 x 32 map's cell (16, 23) (kappa_hat 1.25, eta_hat 1.52), whose fit has a slow pole
#: that dies in 0.1 s beside the pitch mode.
POINTS = [(1000.0, 2.0), (30.0, 1.0), (3.0, 2.0), (3.0, 0.05), (0.1, 0.5), (0.001, 2.0),
          (10.0 ** (-3.0 + 6.0 * 16 / 31), 0.05 * 100.0 ** (23 / 31))]


@pytest.fixture(scope="module", params=POINTS, ids=lambda p: f"k{p[0]:.3g}-e{p[1]:.3g}")
def constant_velocity(request):
    kappa_hat, eta_hat = request.param
    scenario = presets.paper_scenario("constant-velocity", kappa_hat, eta_hat)
    trajectory = simulate(scenario.vehicle, scenario.environment, scenario.case)
    fit = fit_decay(trajectory.time_s, trajectory["alpha_deg"])
    modes = linear_modes(scenario.vehicle, scenario.environment, scenario.case)
    return scenario, trajectory, fit, modes


def test_fitted_b_agrees_with_the_eigenvalue(constant_velocity):
    _, _, fit, modes = constant_velocity
    assert fit.accepted, fit.reason
    mode = matching_mode(modes, fit.omega1_rad_s if fit.b1_per_s == fit.b_long_per_s
                         else fit.omega2_rad_s)
    assert mode.kind == "aeroshell-pitch"
    allowed = max(B_RELATIVE_TOLERANCE * abs(mode.decay_per_s), B_ABSOLUTE_TOLERANCE_PER_S)
    assert abs(fit.b_long_per_s - mode.decay_per_s) <= allowed
    # measured: within 0.2 % of the eigenvalue at every point (5 deg initial alpha)
    assert fit.b_long_per_s == pytest.approx(mode.decay_per_s, rel=0.005)
    comparison = compare_fit(fit, modes)
    assert comparison.agree and comparison.reason == ""
    assert comparison.mode == mode


def test_fitted_frequency_is_the_pitch_mode_frequency(constant_velocity):
    _, _, fit, modes = constant_velocity
    pitch = [m for m in modes if m.kind == "aeroshell-pitch"]
    assert len(pitch) == 1
    long_omega = fit.omega1_rad_s if fit.b1_per_s == fit.b_long_per_s else fit.omega2_rad_s
    assert long_omega == pytest.approx(pitch[0].omega_rad_s, rel=1e-3)


#: The points of POINTS whose fit has an oscillatory second mode (at the others it is a
#: real exponential, or a transient gone in a fraction of its period: at kappa_hat 1.25,
#: -43 + 0.85i 1/s fitted for the -40 + 10.6i hinge root).
SECOND_MODE_POINTS = [(3.0, 0.05), (0.1, 0.5), (0.001, 2.0)]


@pytest.mark.parametrize("constant_velocity", SECOND_MODE_POINTS, indirect=True,
                         ids=lambda p: f"k{p[0]:.3g}-e{p[1]:.3g}")
def test_fit_second_mode_is_an_eigenvalue(constant_velocity):
    # the short-period component the paper's eq 28 allows for: the hinge mode.  (An
    # aperiodic second component is a blend of the two overdamped hinge roots, which a
    # single real exponential cannot separate, so only oscillatory ones are compared.)
    _, trajectory, fit, modes = constant_velocity
    other = (fit.b2_per_s, fit.omega2_rad_s) if fit.b1_per_s == fit.b_long_per_s \
        else (fit.b1_per_s, fit.omega1_rad_s)
    assert fit.n_modes == 2 and is_oscillatory(*other, trajectory.final_time_s)
    nearest = min(modes, key=lambda m: abs(complex(m.decay_per_s - other[0],
                                                   m.omega_rad_s - other[1])))
    assert nearest.kind == "relative"
    assert abs(complex(nearest.decay_per_s, nearest.omega_rad_s) - complex(*other)) < \
        0.01 * abs(nearest.eigenvalue)


def test_modes_account_for_every_dynamic_coordinate(constant_velocity):
    scenario, _, _, modes = constant_velocity
    eom = equations_for(scenario.vehicle, scenario.environment, scenario.case)
    linear = linearise(eom, trim_state(scenario.environment, scenario.case))
    # no gravity, constant density: theta, h, X are ignorable and not reported
    assert linear.coordinates == ("speed_m_s", "alpha_rad", "q_rad_s", "q_iad_rad_s",
                                  "delta_theta_rad")
    assert linear.equilibrium
    assert sum(2 if m.oscillatory else 1 for m in modes) == len(linear.coordinates)
    # the only zero eigenvalue is the speed, neutral because the thrust cancels the drag
    zero = [m for m in modes if m.eigenvalue == 0]
    assert [m.kind for m in zero] == ["speed"]


def test_paper_sign_of_b_at_the_named_points():
    signs = {}
    for kappa_hat, eta_hat in [(1000.0, 2.0), (3.0, 2.0)]:
        scenario = presets.paper_scenario("constant-velocity", kappa_hat, eta_hat)
        modes = linear_modes(scenario.vehicle, scenario.environment, scenario.case)
        signs[kappa_hat] = [m for m in modes if m.kind == "aeroshell-pitch"][0].decay_per_s
    assert signs[1000.0] > 0.0 > signs[3.0]


@pytest.mark.parametrize("kappa_hat, eta_hat", [(3.0, 0.05), (1000.0, 2.0)])
def test_spectrum_matches_jax_forward_mode(kappa_hat, eta_hat):
    # Exact derivatives of the same EquationsOfMotion (xp = jax.numpy) in the raw 8-state
    # coordinates.  At a trim the spectrum does not depend on the coordinates: it is the
    # reduced one plus three zeros (common pitch, altitude, downrange are ignorable here).
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    scenario = presets.paper_scenario("constant-velocity", kappa_hat, eta_hat)
    eom = equations_for(scenario.vehicle, scenario.environment, scenario.case)
    reference = trim_state(scenario.environment, scenario.case)
    full = np.asarray(jax.jacfwd(lambda y: eom(0.0, y, xp=jnp))(jnp.asarray(reference)))
    exact = np.linalg.eigvals(full)
    scale = np.abs(exact).max()
    zeros = np.abs(exact) < 1e-9 * scale
    assert zeros.sum() == 4  # the three ignorable coordinates and the neutral speed
    reduced = np.linalg.eigvals(linearise(eom, reference).jacobian)
    reduced = reduced[np.abs(reduced) >= 1e-9 * scale]
    exact = exact[~zeros]
    exact = exact[np.lexsort((exact.imag, exact.real))]
    reduced = reduced[np.lexsort((reduced.imag, reduced.real))]
    np.testing.assert_allclose(reduced, exact, rtol=1e-7, atol=1e-9 * scale)


def test_stiff_relative_mode_is_the_vacuum_hinge_mode():
    # At kappa_hat = 1e4 the aerodynamic stiffness is 1e-4 of the spring's: the relative
    # mode's frequency and damping ratio are those of the pinned pair in vacuum,
    # omega^2 = kappa e^T M^-1 e (iadsim.nondim, true inertia with parallel-axis terms).
    scenario = presets.paper_scenario("constant-velocity", 1e4, 0.02)
    vehicle = scenario.vehicle
    modes = linear_modes(vehicle, scenario.environment, scenario.case)
    relative = [m for m in modes if m.kind == "relative"]
    assert len(relative) == 1
    inertia = nondim.relative_mode_inertia(vehicle)
    omega_n = math.sqrt(vehicle.interface.kappa_nm_per_rad / inertia)
    assert abs(relative[0].eigenvalue) == pytest.approx(omega_n, rel=1e-3)
    assert relative[0].damping_ratio == pytest.approx(
        nondim.relative_mode_damping_ratio(vehicle), rel=0.02)


def test_locked_hinge_has_no_hinge_coordinates():
    scenario = presets.paper_scenario("constant-velocity", 3.0, 2.0, rigid=True)
    modes = linear_modes(scenario.vehicle, scenario.environment, scenario.case)
    assert sorted(m.kind for m in modes) == ["aeroshell-pitch", "speed"]


def test_free_flight_keeps_gravity_and_altitude_coordinates():
    scenario = presets.paper_scenario("free-flight", 3.0, 2.0)
    eom = equations_for(scenario.vehicle, scenario.environment, scenario.case)
    linear = linearise(eom, trim_state(scenario.environment, scenario.case))
    assert "theta_rad" in linear.coordinates and "altitude_m" in linear.coordinates
    assert not linear.equilibrium  # drag decelerates the frozen point
    # without gravity theta still matters through dh/dt (the path angle changes the
    # altitude, hence the density); at constant density as well, theta and h are ignorable
    no_gravity = presets.paper_scenario("free-flight", 3.0, 2.0, gravity=False)
    eom = equations_for(no_gravity.vehicle, no_gravity.environment, no_gravity.case)
    assert "theta_rad" in linearise(eom, trim_state(no_gravity.environment,
                                                    no_gravity.case)).coordinates
    held = dataclasses.replace(eom, atmosphere=presets.environment(
        "mars-constant-density").atmosphere)
    linear = linearise(held, trim_state(no_gravity.environment, no_gravity.case))
    assert "theta_rad" not in linear.coordinates and "altitude_m" not in linear.coordinates


@pytest.fixture(scope="module", params=[(1000.0, 2.0, "neutral"), (1000.0, 2.0, "stable"),
                                        (3.0, 2.0, "neutral")],
                ids=lambda p: f"k{p[0]:g}-e{p[1]:g}-{p[2]}")
def free_flight(request):
    kappa_hat, eta_hat, cmq = request.param
    scenario = presets.paper_scenario("free-flight", kappa_hat, eta_hat, cmq)
    case = dataclasses.replace(scenario.case, initial=dataclasses.replace(
        scenario.case.initial, alpha_deg=1.0))  # small: linear
    trajectory = simulate(scenario.vehicle, scenario.environment, case)
    points = frozen_modes_along(trajectory, scenario.vehicle, scenario.environment, case,
                                every_s=0.1)
    return request.param, trajectory, points


def test_frozen_frequency_is_the_local_oscillation_frequency(free_flight):
    _, trajectory, points = free_flight
    start, end, _ = half_swings(trajectory.time_s, trajectory["alpha_deg"])
    local = math.pi / (end - start)
    middle = 0.5 * (start + end)
    frozen = np.interp(middle, [p.time_s for p in points],
                       [p.pitch_mode().omega_rad_s for p in points])
    # the omega falls from ~10.7 to ~6.4 rad/s along the flight; measured error <= 4e-4
    assert np.abs(local[2:] / frozen[2:] - 1.0).max() < 2e-3


def test_frozen_envelope_predicts_the_amplitude(free_flight):
    (kappa_hat, _, _), trajectory, points = free_flight
    times, ratio = frozen_envelope(points, trajectory)
    start, end, swing = half_swings(trajectory.time_s, trajectory["alpha_deg"])

    def envelope(t):
        return np.interp(t, times, ratio)

    predicted = (envelope(start[-1]) + envelope(end[-1])) / (envelope(start[0])
                                                              + envelope(end[0]))
    simulated = swing[-1] / swing[0]
    # stiff hinge: the pair is rigid and the frozen modes + (q0/q)^(1/4) are the WKB
    # solution (measured 2e-4, 7e-4); flexible kappa_hat = 3: the mode shape changes with q
    # as well (measured 3 %).
    tolerance = 0.005 if kappa_hat >= 1000 else 0.05
    assert predicted == pytest.approx(simulated, rel=tolerance)
    # without the (q0/q)^(1/4) factor the frozen decay alone is far off (by ~sqrt(2))
    decay_only = ratio / (np.interp(times, trajectory.time_s,
                                    trajectory["dynamic_pressure_pa"])[0]
                          / np.interp(times, trajectory.time_s,
                                      trajectory["dynamic_pressure_pa"])) ** 0.25
    alone = (np.interp(end[-1], times, decay_only) / np.interp(start[0], times, decay_only))
    assert abs(alone / simulated - 1.0) > 0.2


def test_local_growth_rate_is_the_frozen_decay_plus_the_wkb_term(free_flight):
    """sigma(t) = d ln A / dt of the simulated envelope against the frozen pitch mode's
    Re lambda(t) plus the slowly-varying-amplitude term of (q0 / q)^(1/4), -q'/(4q).

    Measured over all 25-27 windows of each flight (1 deg start): stiff hinge, neutral
    C_mQ, 7.3e-4 relative (2.2e-5 1/s); stiff, stable C_mQ, 1.5e-3 (1.9e-4 1/s); kappa_hat
    3, 3.5 % (8.7e-3 1/s: the flexible pair's mode shape changes with q as well, as for
    the envelope above).  The frozen Re lambda alone misses sigma by 36-39 % (stiff,
    neutral) and 8-10 % (stiff, stable).
    """
    (kappa_hat, _, _), trajectory, points = free_flight
    growth = envelope_growth(trajectory.time_s, trajectory["alpha_deg"])
    assert growth.unfitted_count == 0
    frozen_time = np.array([p.time_s for p in points])
    decay = np.array([p.pitch_mode().decay_per_s for p in points])
    q = np.interp(frozen_time, trajectory.time_s, trajectory["dynamic_pressure_pa"])
    predicted = decay - 0.25 * np.gradient(np.log(q), frozen_time)
    chosen = [int(np.argmin(np.abs(growth.window_time_s - t))) for t in (2.0, 6.0, 10.0, 15.0)]
    centre = growth.window_time_s[chosen]
    sigma = growth.growth_rate_per_s[chosen]
    expected = np.interp(centre, frozen_time, predicted)
    tolerance = 3e-3 if kappa_hat >= 1000 else 0.05
    np.testing.assert_allclose(sigma, expected, rtol=tolerance)
    if kappa_hat >= 1000:  # the WKB term is what makes them agree
        alone = np.interp(centre, frozen_time, decay)
        assert np.all(np.abs(sigma / alone - 1.0) > 0.05)


def test_fit_of_a_free_flight_does_not_match_one_frozen_eigenvalue():
    scenario = presets.paper_scenario("free-flight", 1000.0, 2.0)
    trajectory = simulate(scenario.vehicle, scenario.environment, scenario.case)
    fit = fit_decay(trajectory.time_s, trajectory["alpha_deg"])
    modes = linear_modes(scenario.vehicle, scenario.environment, scenario.case)
    comparison = compare_fit(fit, modes)
    assert not comparison.agree and comparison.reason


def test_matching_mode_refuses_without_oscillation():
    scenario = presets.paper_scenario("constant-velocity", 1000.0, 2.0)
    modes = [m for m in linear_modes(scenario.vehicle, scenario.environment, scenario.case)
             if not m.oscillatory]
    with pytest.raises(InputError, match="modes"):
        matching_mode(modes, 11.0)
    with pytest.raises(InputError, match="omega_rad_s"):
        matching_mode(modes, float("nan"))


#: The Fig 6 range of the full study: 9 kappa_hat x 8 eta_hat, C_mQ neutral.
FIG6_KAPPA_HAT = np.logspace(-3, 3, 9).tolist()
FIG6_ETA_HAT = (0.01, 0.05, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)

#: The CI-sized subset: 12 (kappa_hat, eta_hat) indices into that grid, every kappa_hat and
#: every eta_hat of it at least once, holding the points nearest failing in the full study
#: (measured, as a fraction of compare_fit's allowance): (6, 7) and (2, 7), the largest
#: |B_fit - Re lambda| / allowed (0.063, 0.062), (2, 7) also the largest omega error (0.052
#: of its 5 %); (0, 4) and (6, 6), the next (0.048, 0.043; at (6, 6) B has changed sign,
#: -0.011 1/s); (3, 0) and (0, 1), the largest relative differences (2.9e-2 at |B| =
#: 1.9e-3 1/s, 1.6e-2 at 2.2e-3 1/s); (5, 2), B = +6e-3 1/s next to the B = 0 boundary;
#: (1, 7), B = -14 1/s, a heavily damped pitch mode (an e-fold in 0.07 s); (8, 0), the
#: stiffest and least damped (the slowest run); (3, 6), (4, 5), (7, 3) for the rest.
FIG6_CI_POINTS = [(0, 1), (0, 4), (1, 7), (2, 7), (3, 0), (3, 6), (4, 5), (5, 2), (6, 6),
                  (6, 7), (7, 3), (8, 0)]


def _assert_fit_agrees_with_eigenvalues(kappa_hat, eta_hat):
    # compare_fit's own tolerances (B within max(2 % |Re lambda|, 2e-3 1/s), omega within
    # 5 %), as iadsim's reports apply them: the claim is that the eq-28 fit agrees with the
    # linearised modes by that rule at every point.
    scenario = presets.paper_scenario("constant-velocity", kappa_hat, eta_hat)
    trajectory = simulate(scenario.vehicle, scenario.environment, scenario.case)
    fit = fit_decay(trajectory.time_s, trajectory["alpha_deg"])
    modes = linear_modes(scenario.vehicle, scenario.environment, scenario.case)
    comparison = compare_fit(fit, modes)
    assert comparison.agree, (kappa_hat, eta_hat, comparison.reason)


@pytest.mark.slow
@pytest.mark.parametrize("kappa_hat", FIG6_KAPPA_HAT)
def test_fig6_grid_fit_agrees_with_eigenvalues(kappa_hat):
    # The Fig 6 range, 9 x 8 points: measured, every point agrees (largest 2.9e-2 relative
    # at |B| = 1.9e-3 1/s, i.e. 5e-5 1/s absolute; elsewhere <= 1.6e-2).
    for eta_hat in FIG6_ETA_HAT:
        _assert_fit_agrees_with_eigenvalues(kappa_hat, eta_hat)


@pytest.mark.parametrize("kappa_hat, eta_hat",
                         [(FIG6_KAPPA_HAT[i], FIG6_ETA_HAT[j]) for i, j in FIG6_CI_POINTS],
                         ids=lambda v: f"{v:.3g}")
def test_fig6_subset_fit_agrees_with_eigenvalues(kappa_hat, eta_hat):
    """The CI-sized part of the study above: 12 of its 72 points (``FIG6_CI_POINTS``)."""
    _assert_fit_agrees_with_eigenvalues(kappa_hat, eta_hat)


def _example_run(name):
    return config.load(Path(__file__).parents[2] / "examples" / name)


@pytest.mark.parametrize("scenario", [
    presets.paper_scenario("constant-velocity", 3.0, 2.0),
    presets.paper_scenario("constant-velocity", 3.0, 2.0, rigid=True),
    presets.paper_scenario("free-flight", 3.0, 2.0),
    presets.paper_scenario("free-flight", 3.0, 2.0, "unstable", gravity=False),
    _example_run("mars-newtonian.toml"),  # Newtonian geometry, exponential atmosphere
    _example_run("earth-hiad.toml"),  # US Standard Atmosphere 1976
], ids=["cv", "cv-rigid", "ff", "ff-no-gravity", "mars-newtonian", "earth-hiad"])
def test_the_jacobians_points_in_one_call_are_each_points_equations_bit_for_bit(scenario):
    """linearise evaluates all its difference points in one call (a batch of states along
    the last axis); each column must be that state's own evaluation, to the last bit, for
    its Jacobian to be the one of the point-by-point differences."""
    eom = equations_for(scenario.vehicle, scenario.environment, scenario.case)
    trim = trim_state(scenario.environment, scenario.case)
    rng = np.random.default_rng(7)
    scale = np.array([1.0, 1.0, 0.1, 0.1, 0.05, 0.05, 100.0, 1.0])
    states = trim[:, None] * (1.0 + 1e-3 * rng.normal(size=(8, 15))) + \
        scale[:, None] * rng.normal(size=(8, 15)) * 1e-2
    together = eom(0.0, states)
    assert together.shape == (8, 15)
    for k in range(states.shape[1]):
        assert np.array_equal(together[:, k], eom(0.0, states[:, k])), k
