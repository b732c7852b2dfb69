"""Rigid-body closed forms (docs/theory.md D8, paper Sec. III.A) for the locked-hinge pair,
against the simulation, the linearised modes and a hand transfer of Table 1-2 values."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from iadsim import presets
from iadsim.analysis.modes import linear_modes
from iadsim.analysis.rigid_body import (
    constant_density_amplitude_ratio,
    constant_velocity_decay,
    exponential_descent_alpha,
    locked_coefficients,
    slowly_varying_amplitude_ratio,
)
from iadsim.errors import InputError
from iadsim.validation import AMPLITUDE_RATIO_RTOL, ValidationSettings, validation_table

# Paper Tables 1 and 2 (shared/paper), transcribed for the hand transfer below.
M1, I1, X1, S1, D1 = 2648.0, 2863.0, -0.44, 15.9, 4.5
M2, I2, X2, S2, D2 = 29.0, 294.0, -2.66, 65.5, 10.18
CN1, CM1, CA1, CMQ1 = 0.2761, -0.2007, 1.5498, -0.360
CN2, CM2, CA2, CMQ2 = 0.7786, -0.3881, 0.7675, -0.311


@pytest.fixture(scope="module", params=["neutral", "stable", "unstable"])
def table(request):
    return request.param, validation_table(ValidationSettings(cmq=request.param))


def test_every_closed_form_matches_the_simulation(table):
    cmq, rows = table
    assert len(rows) == 8
    for row in rows:
        assert row.passed, f"{cmq}: {row.quantity}: {row.relative_difference:+.2e}"
        assert row.tolerance == 0.01
    # measured: every row within 1.3e-3 (most within 2e-4); a regression to the 1 %
    # tolerance would mean a missing term, not noise
    assert max(abs(row.relative_difference) for row in rows) < 3e-3


def test_table_names_its_tolerances(table):
    _, rows = table
    names = {row.tolerance_name for row in rows}
    assert names == {"DECAY_CONSTANT_RTOL", "AMPLITUDE_RATIO_RTOL", "ENVELOPE_RTOL",
                     "STIFF_HINGE_RTOL", "DESCENT_RTOL"}
    assert all(set(row.as_dict()) >= {"quantity", "closed_form", "simulated",
                                      "relative_difference", "tolerance", "pass"}
               for row in rows)


def test_neutral_pitch_damping_is_dynamically_unstable_as_a_rigid_body(table):
    cmq, rows = table
    b = rows[0].closed_form
    # zero C_mQ about C is destabilising about the CM (C_mq,CM = -(2l/d) C_m,alpha,CM > 0)
    # and the blunt pair's lift slope is negative: B > 0 unless C_mQ is stable
    assert (b > 0) == (cmq != "stable")


def test_transfer_to_the_pair_cm_by_hand():
    vehicle = presets.paper_vehicle("stable").locked()
    mass = M1 + M2
    x_cm = (M1 * X1 + M2 * X2) / mass
    inertia = I1 + M1 * (X1 - x_cm) ** 2 + I2 + M2 * (X2 - x_cm) ** 2
    offset = -x_cm
    s, d = S1 + S2, D2
    normal = S1 * CN1 + S2 * CN2
    lift = normal - (S1 * CA1 + S2 * CA2)
    moment_c = S1 * D1 * CM1 + S2 * D2 * CM2
    rate_c = (S1 * D1**2 * CMQ1 + S2 * D2**2 * CMQ2) / 2.0
    for thrust, force in ((False, normal), (True, lift)):
        c = locked_coefficients(vehicle, 5.0, virtual_thrust=thrust)
        assert c.mass_kg == mass and c.inertia_kg_m2 == pytest.approx(inertia, rel=1e-12)
        assert c.cm_offset_m == pytest.approx(0.46405, abs=1e-5)
        moment_cm = moment_c + offset * force
        assert c.c_m_alpha == pytest.approx(moment_cm / (s * d), rel=1e-6)
        assert c.c_mq == pytest.approx(2 * (rate_c - offset * moment_cm) / (s * d * d), rel=1e-6)
        assert c.c_l_alpha == pytest.approx(lift / s, rel=1e-6)
        assert c.c_m_alpha < 0.0  # the pair is statically stable about its CM


@pytest.mark.parametrize("cmq", ["neutral", "stable", "unstable"])
def test_locked_pair_eigenvalue_is_minus_half_f1(cmq):
    # The linearised 4x4 equations of the locked pair reduce to alpha'' + f1 alpha' + f2 alpha
    # = 0 up to the lift due to pitch rate (C_LQ = -(2l/d) C_L,alpha), which the closed
    # form leaves out (B: measured 1e-8 relative), and f2's dropped product term
    # (rho V S d^2 C_mq / 4I)(rho V S C_L,alpha / 2m) (omega: measured 2e-5 with C_mQ != 0).
    scenario = presets.paper_scenario("constant-velocity", 1.0, 1.0, cmq, rigid=True)
    h0 = scenario.case.initial.altitude_m
    speed = 4.5 * float(scenario.environment.atmosphere.speed_of_sound(h0))
    coefficients = locked_coefficients(scenario.vehicle, 4.5, virtual_thrust=True)
    b, omega = constant_velocity_decay(coefficients, 2.78e-3, speed)
    pitch = [m for m in linear_modes(scenario.vehicle, scenario.environment, scenario.case)
             if m.kind == "aeroshell-pitch"][0]
    assert pitch.decay_per_s == pytest.approx(b, rel=1e-4)
    assert pitch.omega_rad_s == pytest.approx(omega, rel=1e-4)


def test_thrust_at_c_changes_the_moment_transfer():
    # With the virtual thrust cancelling drag at C only the lift acts there; transferring
    # the normal force instead mispredicts the constant-velocity decay constant.
    scenario = presets.paper_scenario("constant-velocity", 1.0, 1.0, rigid=True)
    speed = 4.5 * float(scenario.environment.atmosphere.speed_of_sound(20000.0))
    pitch = [m for m in linear_modes(scenario.vehicle, scenario.environment, scenario.case)
             if m.kind == "aeroshell-pitch"][0]
    wrong_b, wrong_omega = constant_velocity_decay(
        locked_coefficients(scenario.vehicle, 4.5, virtual_thrust=False), 2.78e-3, speed)
    # measured: B 0.0302 vs 0.0337 1/s (-10 %), omega 10.52 vs 11.24 rad/s (-6 %)
    assert abs(wrong_b / pitch.decay_per_s - 1.0) > 5 * AMPLITUDE_RATIO_RTOL
    assert abs(wrong_omega / pitch.omega_rad_s - 1.0) > 3 * AMPLITUDE_RATIO_RTOL


def test_slowly_varying_law_is_exact_at_constant_density():
    # Along V(t) = V0 / (1 + k V0 t) (drag-only deceleration, k = rho S C_D / 2m) the WKB
    # envelope and the constant-density law are the same function: (V0/V)^(xi / 2 C_D).
    coefficients = locked_coefficients(presets.paper_vehicle("neutral").locked(), 5.0)
    rho, v0 = 2.78e-3, 1145.0
    k = rho * coefficients.reference_area_m2 * coefficients.c_d / (2 * coefficients.mass_kg)
    time = np.linspace(0.0, 20.0, 20001)
    speed = v0 / (1.0 + k * v0 * time)
    wkb = slowly_varying_amplitude_ratio(coefficients, time, np.full_like(time, rho), speed)
    exact = constant_density_amplitude_ratio(coefficients, v0, speed)
    np.testing.assert_allclose(wkb, exact, rtol=1e-7)


def test_slowly_varying_law_reduces_to_constant_velocity_decay():
    coefficients = locked_coefficients(presets.paper_vehicle("stable").locked(), 4.5,
                                       virtual_thrust=True)
    time = np.linspace(0.0, 5.0, 101)
    ratio = slowly_varying_amplitude_ratio(coefficients, time, np.full(101, 2.78e-3),
                                           np.full(101, 1030.0))
    b, _ = constant_velocity_decay(coefficients, 2.78e-3, 1030.0)
    np.testing.assert_allclose(ratio, np.exp(b * time), rtol=1e-12)


def _scalar_equation(coefficients, rho0, speed, k, alpha0, rate0, time, *, terms="full"):
    """alpha'' + f1 alpha' + (f2 + extra) alpha = 0 with f_i = (a, b) rho0 e^{kt}, integrated.

    ``extra``: "full", the rest of the linear rigid-body equation -- the path's turn rate
    f_L' = k a_L rho and the product term a_L a_M rho^2 (a = a_L + a_M); "closed", the
    equation the Bessel form solves exactly -- f_L' and f1^2/4; "plain": nothing.
    """
    a, b = coefficients.f1(1.0, speed), coefficients.f2(1.0, speed)
    a_lift = coefficients.lift_turn_rate(1.0, speed)
    extra = {"full": lambda rho: k * a_lift * rho + a_lift * (a - a_lift) * rho**2,
             "closed": lambda rho: k * a_lift * rho + (a * rho) ** 2 / 4.0,
             "plain": lambda rho: 0.0}[terms]

    def field(t, y):
        rho = rho0 * np.exp(k * t)
        return [y[1], -a * rho * y[1] - (b * rho + extra(rho)) * y[0]]

    solution = solve_ivp(field, (time[0], time[-1]), [alpha0, rate0], t_eval=time,
                         method="DOP853", rtol=1e-12, atol=1e-14)
    return solution.y[0]


@pytest.mark.parametrize("cmq", ["neutral", "stable", "unstable"])
def test_bessel_solution_solves_the_exponential_atmosphere_equation(cmq):
    # Independent check of the J0/Y0 closed form: integrate the scalar equation it solves
    # exactly, then the full linear equation, from which it drops the rho^2 terms:
    # a phase drift of about int (a_L - a_M)^2 rho^2 / (8 omega) dt.
    coefficients = locked_coefficients(presets.paper_vehicle(cmq).locked(), 4.5,
                                       virtual_thrust=True)
    rho0, speed, k = 2.78e-3, 1030.0, 0.09
    time = np.linspace(0.0, 10.0, 4001)
    closed = exponential_descent_alpha(coefficients, time, 1.0, -0.2, rho0, speed, k)
    solved = _scalar_equation(coefficients, rho0, speed, k, 1.0, -0.2, time, terms="closed")
    scale = np.max(np.abs(solved))
    assert np.max(np.abs(closed - solved)) / scale < 1e-8
    direct = _scalar_equation(coefficients, rho0, speed, k, 1.0, -0.2, time)
    rho = rho0 * np.exp(k * time)
    a_lift = coefficients.lift_turn_rate(rho, speed)
    a_moment = coefficients.f1(rho, speed) - a_lift
    omega = np.sqrt(coefficients.f2(rho, speed))
    drift = np.trapezoid((a_lift - a_moment) ** 2 / (8.0 * omega), time)
    assert np.max(np.abs(closed - direct)) / scale < 2.0 * drift + 1e-6
    # and the density growth matters: the constant-density solution is far off by t = 10 s
    b, omega0 = constant_velocity_decay(coefficients, rho0, speed)
    frozen = _scalar_equation(coefficients, rho0, speed, 1e-12, 1.0, -0.2, time,
                              terms="plain")
    assert np.max(np.abs(frozen - direct)) / scale > 0.5
    assert np.max(np.abs(frozen[:400] - np.exp(b * time[:400]) * (
        np.cos(omega0 * time[:400]) + (-0.2 - b) / omega0 * np.sin(omega0 * time[:400])))) \
        < 1e-6


def test_bessel_solution_tends_to_constant_density_as_k_vanishes():
    coefficients = locked_coefficients(presets.paper_vehicle("neutral").locked(), 4.5,
                                       virtual_thrust=True)
    rho0, speed = 2.78e-3, 1030.0
    time = np.linspace(0.0, 3.0, 301)
    b, omega = constant_velocity_decay(coefficients, rho0, speed)
    expected = np.exp(b * time) * np.cos(omega * time) + np.exp(b * time) * (
        -0.2 - b) / omega * np.sin(omega * time)
    # measured 2.8e-3 and 1.9e-4: the k terms (density e^{kt}, frequency x e^{kt/2}:
    # omega t k t / 2 = 5e-3 at k = 1e-4, t = 3 s) down to the floor of the dropped
    # f1^2/4 (9e-6 of omega^2: a phase of 1.5e-4 after omega t = 33 rad)
    for k, tolerance in ((1e-4, 5e-3), (1e-6, 3e-4)):
        closed = exponential_descent_alpha(coefficients, time, 1.0, -0.2, rho0, speed, k)
        assert np.max(np.abs(closed - expected)) < tolerance


def test_descent_run_follows_the_bessel_solution_at_the_pair_cm():
    # At 0.1 deg (linear) with neutral C_mQ: measured 1.1e-3 of the amplitude, the dropped
    # rho^2 terms.  alpha at C instead of the CM is 9e-3 off (Q l / V up to 1.1e-3 deg).
    from iadsim.validation import exponential_descent_comparison

    run = exponential_descent_comparison(ValidationSettings(cmq="neutral", alpha_deg=0.1))
    amplitude = np.max(np.abs(run.simulated_alpha_deg))
    assert np.max(np.abs(run.simulated_alpha_deg - run.closed_alpha_deg)) < 2e-3 * amplitude
    at_c = run.trajectory["alpha_deg"]
    assert np.max(np.abs(at_c - run.closed_alpha_deg)) > 5e-3 * amplitude
    # the density grew e^{kT} as the closed form assumes (straight path, no gravity)
    density = run.trajectory["density_kg_m3"]
    assert density[-1] / density[0] == pytest.approx(
        np.exp(run.density_growth_per_s * run.trajectory.time_s[-1]), rel=1e-5)


def test_bessel_solution_refuses_a_climb():
    coefficients = locked_coefficients(presets.paper_vehicle().locked(), 4.5)
    with pytest.raises(InputError, match="density_growth_per_s"):
        exponential_descent_alpha(coefficients, [0.0, 1.0], 1.0, 0.0, 2.78e-3, 1030.0, -0.1)


def test_off_axis_cm_is_refused():
    from dataclasses import replace

    vehicle = presets.paper_vehicle()
    vehicle = replace(vehicle, aeroshell=replace(vehicle.aeroshell, z_cm_m=0.1))
    with pytest.raises(InputError, match="centreline"):
        locked_coefficients(vehicle, 5.0)


@pytest.mark.parametrize("changes, field", [({"alpha_deg": 4.0}, "alpha_deg"),
                                            ({"cmq": "wobbly"}, "cmq"),
                                            ({"limit_deg": 45.0}, "limit_deg")])
def test_settings_are_validated(changes, field):
    with pytest.raises(InputError, match=field):
        ValidationSettings(**changes)
