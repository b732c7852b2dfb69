"""Conservation laws, the vacuum relative mode and Galilean invariance of the 4-DOF model.

Every reference number here is computed from first principles in this file, not through
iadsim's mass matrix: energy from the integrated state via ``mechanical_energy`` (checked
against a hand-written kinetic energy below), inertial momenta from the bodies' centre-of-
mass velocities in the inertial (X, h) plane, the relative-mode inertia from the two-body
reduced-mass formula.  The vector field integrated is ``EquationsOfMotion``.

Inertial plane: X horizontal, h up; a body's x axis is (cos theta, sin theta), its z axis
(sin theta, -cos theta); pitch and angular momentum are positive counter-clockwise
(nose-up), so for a planar vector r x v = r_X v_h - r_h v_X.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from iadsim import presets
from iadsim.aero.linear import LinearAero
from iadsim.atmosphere import ConstantAtmosphere
from iadsim.dynamics import EquationsOfMotion, mechanical_energy
from iadsim.nondim import effective_inertia, relative_mode_inertia
from iadsim.vehicle import Interface, Vehicle

ZERO_AERO = LinearAero(ca_max=0.0, cn_alpha_per_rad=0.0, cm_alpha_per_rad=0.0, cmq_per_rad=0.0)
#: Any atmosphere: with zero coefficients the aerodynamic loads vanish.
ATMOSPHERE = ConstantAtmosphere(density_kg_m3=2.78e-3, speed_of_sound_m_s=229.0)
#: Period of the relative (hinge) oscillation chosen for the stiff-spring runs [s].
RELATIVE_PERIOD_S = 0.05
MARS_G_M_S2 = 3.71
RTOL = 1.0e-12
ATOL = 1.0e-14


def vacuum_vehicle(kind: str, kappa: float = 0.0, eta: float = 0.0) -> Vehicle:
    """The paper vehicle with zero aerodynamics; 'offset' also moves both CMs off the axis."""
    vehicle = presets.paper_vehicle().with_aero(ZERO_AERO, ZERO_AERO)
    if kind == "offset":
        vehicle = replace(vehicle, aeroshell=replace(vehicle.aeroshell, z_cm_m=0.12),
                          iad=replace(vehicle.iad, z_cm_m=-0.35))
    return vehicle.with_interface(Interface(kappa_nm_per_rad=kappa, eta_nms_per_rad=eta))


def reduced_relative_inertia(vehicle: Vehicle) -> float:
    """Inertia of the free pair's relative mode at Delta theta = 0, from first principles.

    With zero total momentum, v_i - v_cm involves only v_1 - v_2 = w1 k x r1 - w2 k x r2
    (v_C cancels), so the kinetic energy of the rotations is
    T = 1/2 [I1 + mu r1^2] w1^2 + 1/2 [I2 + mu r2^2] w2^2 - mu (r1 . r2) w1 w2,
    mu = m1 m2 / (m1 + m2).  The spring acts on theta1 - theta2 only, so
    1 / I_rel = e^T K^-1 e with e = (1, -1), i.e. I_rel = det K / (K11 + K22 + 2 K12).
    """
    s, i = vehicle.aeroshell, vehicle.iad
    mu = s.mass_kg * i.mass_kg / (s.mass_kg + i.mass_kg)
    r1, r2 = np.array([s.x_cm_m, s.z_cm_m]), np.array([i.x_cm_m, i.z_cm_m])
    k11 = s.inertia_kg_m2 + mu * r1 @ r1
    k22 = i.inertia_kg_m2 + mu * r2 @ r2
    k12 = -mu * r1 @ r2
    return (k11 * k22 - k12**2) / (k11 + k22 + 2.0 * k12)


def stiff_kappa(vehicle: Vehicle) -> float:
    """kappa [N m/rad] giving the relative mode the period RELATIVE_PERIOD_S."""
    return (2.0 * math.pi / RELATIVE_PERIOD_S) ** 2 * reduced_relative_inertia(vehicle)


def integrate(eom, y0, t_end, **kwargs):
    """DOP853 at RTOL, ATOL; an ``EquationsOfMotion`` is evaluated as the reference path does
    (``one_state``: the bits of ``eom(t, y)``, tests/unit/test_scalar_math.py)."""
    field = eom.one_state if isinstance(eom, EquationsOfMotion) else eom
    solution = solve_ivp(field, (0.0, t_end), np.asarray(y0, dtype=float), method="DOP853",
                         rtol=RTOL, atol=ATOL, **kwargs)
    assert solution.status == 0, solution.message
    return solution


def state(u, w, q, q_iad, theta, theta_iad, h=0.0, x=0.0):
    return np.array([u, w, q, q_iad, theta, theta_iad, h, x], dtype=float)


# ---------------------------------------------------------------------------------------
# Inertial quantities computed from the state, independently of iadsim.dynamics.


def axes(theta):
    return (np.array([np.cos(theta), np.sin(theta)]),
            np.array([np.sin(theta), -np.cos(theta)]))


def perp(r):
    """k x r in the (X, h) plane (rotation by +90 degrees, counter-clockwise)."""
    return np.array([-r[1], r[0]])


def cross(r, v):
    return r[0] * v[1] - r[1] * v[0]


def centre_of_mass_kinematics(vehicle: Vehicle, y):
    """[(mass, inertia, rate, position, velocity)] of each body, inertial (X, h) axes."""
    u, w, q, q_iad, theta, theta_iad, h, x = y
    x_hat, z_hat = axes(theta)
    r_c = np.array([x, h])
    v_c = u * x_hat + w * z_hat
    out = []
    for body, pitch, rate in ((vehicle.aeroshell, theta, q), (vehicle.iad, theta_iad, q_iad)):
        bx, bz = axes(pitch)
        arm = body.x_cm_m * bx + body.z_cm_m * bz
        out.append((body.mass_kg, body.inertia_kg_m2, rate, r_c + arm, v_c + rate * perp(arm)))
    return out


def linear_momentum(vehicle, y):
    return sum(m * v for m, _, _, _, v in centre_of_mass_kinematics(vehicle, y))


def angular_momentum(vehicle, y, point):
    """About a fixed inertial point: sum of m (r - point) x v + I w."""
    return sum(m * cross(r - point, v) + inertia * rate
               for m, inertia, rate, r, v in centre_of_mass_kinematics(vehicle, y))


def kinetic_energy(vehicle, y):
    return sum(0.5 * m * v @ v + 0.5 * inertia * rate**2
               for m, inertia, rate, _, v in centre_of_mass_kinematics(vehicle, y))


# ---------------------------------------------------------------------------------------
# Energy.


@pytest.mark.parametrize("kind", ["paper", "offset"])
def test_mechanical_energy_matches_inertial_kinetic_energy(kind):
    """The energy function used below is the kinetic energy computed in inertial axes."""
    vehicle = vacuum_vehicle(kind, kappa=2.0e6)
    rng = np.random.default_rng(3)
    for _ in range(20):
        y = state(*rng.uniform(-5.0, 5.0, 4), *rng.uniform(-1.0, 1.0, 2), 0.0, 0.0)
        spring = 0.5 * 2.0e6 * (y[4] - y[5]) ** 2
        assert mechanical_energy(vehicle, y) == pytest.approx(
            kinetic_energy(vehicle, y) + spring, rel=1e-13)


@pytest.mark.parametrize("kind", ["paper", "offset"])
def test_energy_conserved_without_aero_damping_gravity(kind):
    vehicle = vacuum_vehicle(kind)
    vehicle = vehicle.with_interface(Interface(kappa_nm_per_rad=stiff_kappa(vehicle),
                                               eta_nms_per_rad=0.0))
    eom = EquationsOfMotion(vehicle, ATMOSPHERE, 0.0, False)
    y0 = state(u=5.0, w=1.0, q=0.3, q_iad=-0.5, theta=0.2, theta_iad=0.25)
    solution = integrate(eom, y0, 5.0)
    energy = mechanical_energy(vehicle, solution.y)
    spring_share = 0.5 * vehicle.interface.kappa_nm_per_rad * 0.05**2 / energy[0]
    assert spring_share > 0.1  # the hinge carries a real share of the energy
    drift = np.max(np.abs(energy - energy[0])) / energy[0]
    print(f"{kind}: energy drift over 5 s (100 relative periods) = {drift:.2e}")
    assert drift <= 1e-8


def test_energy_conserved_with_gravity():
    """Gravity on: kinetic + spring + potential is constant; the fall is 46 m in 5 s."""
    vehicle = vacuum_vehicle("offset")
    vehicle = vehicle.with_interface(Interface(kappa_nm_per_rad=stiff_kappa(vehicle),
                                               eta_nms_per_rad=0.0))
    eom = EquationsOfMotion(vehicle, ATMOSPHERE, MARS_G_M_S2, False)
    y0 = state(u=5.0, w=1.0, q=0.3, q_iad=-0.5, theta=0.2, theta_iad=0.25, h=0.0)
    solution = integrate(eom, y0, 5.0)
    energy = mechanical_energy(vehicle, solution.y, MARS_G_M_S2)
    moving = mechanical_energy(vehicle, solution.y)  # kinetic + spring, no potential
    # The potential energy exchanged is ~10x the initial energy; normalise by the largest
    # kinetic + spring energy reached, the size of the terms that cancel.
    assert np.max(moving) > 5.0 * moving[0]
    drift = np.max(np.abs(energy - energy[0])) / np.max(moving)
    print(f"gravity: energy drift over 5 s = {drift:.2e}")
    assert drift <= 1e-8


def test_damper_dissipates_exactly_its_power():
    """With eta > 0: E(t) + integral of eta (Q - Q')^2 dt stays equal to E(0)."""
    vehicle = vacuum_vehicle("offset")
    kappa = stiff_kappa(vehicle)
    eta = 0.05 * 2.0 * math.sqrt(kappa * reduced_relative_inertia(vehicle))  # 5 % of critical
    vehicle = vehicle.with_interface(Interface(kappa_nm_per_rad=kappa, eta_nms_per_rad=eta))
    eom = EquationsOfMotion(vehicle, ATMOSPHERE, 0.0, False)

    def augmented(t, z):
        return np.append(eom.one_state(t, z[:8]), eta * (z[2] - z[3]) ** 2)

    y0 = state(u=5.0, w=1.0, q=0.3, q_iad=-0.5, theta=0.2, theta_iad=0.25)
    solution = integrate(augmented, np.append(y0, 0.0), 1.0)
    energy = mechanical_energy(vehicle, solution.y[:8])
    dissipated = solution.y[8]
    assert dissipated[-1] > 0.1 * energy[0]  # the damper really took energy out
    balance = np.max(np.abs(energy + dissipated - energy[0])) / energy[0]
    print(f"damped: energy balance error = {balance:.2e}")
    assert balance <= 1e-8


# ---------------------------------------------------------------------------------------
# Momentum.


@pytest.mark.parametrize("kind", ["paper", "offset"])
def test_momenta_conserved_without_external_force(kind):
    vehicle = vacuum_vehicle(kind)
    kappa = stiff_kappa(vehicle)
    eta = 0.05 * 2.0 * math.sqrt(kappa * reduced_relative_inertia(vehicle))
    vehicle = vehicle.with_interface(Interface(kappa_nm_per_rad=kappa, eta_nms_per_rad=eta))
    eom = EquationsOfMotion(vehicle, ATMOSPHERE, 0.0, False)
    y0 = state(u=3.0, w=-1.0, q=0.4, q_iad=-0.6, theta=0.3, theta_iad=0.2, h=-1.0, x=2.0)
    solution = integrate(eom, y0, 5.0)
    point = np.array([0.0, 0.0])
    momenta = np.array([linear_momentum(vehicle, y) for y in solution.y.T])
    spins = np.array([angular_momentum(vehicle, y, point) for y in solution.y.T])
    p_drift = np.max(np.linalg.norm(momenta - momenta[0], axis=1)) / np.linalg.norm(momenta[0])
    l_drift = np.max(np.abs(spins - spins[0])) / abs(spins[0])
    # The motion is not trivial: the damper took energy out and the hinge angle moved.
    energy = mechanical_energy(vehicle, solution.y)
    assert energy[-1] < 0.99 * energy[0]
    assert np.ptp(solution.y[4] - solution.y[5]) > 0.05
    print(f"{kind}: momentum drift {p_drift:.2e}, angular momentum drift {l_drift:.2e}"
          f" (L0 = {spins[0]:.1f} kg m^2/s)")
    assert p_drift <= 1e-9
    assert l_drift <= 1e-9


# ---------------------------------------------------------------------------------------
# Vacuum relative mode.


def measured_relative_frequency(vehicle, y0, periods=20):
    """Angular frequency of Delta theta(t) from a least-squares line through its zeros."""
    eom = EquationsOfMotion(vehicle, ATMOSPHERE, 0.0, False)
    guess = math.sqrt(vehicle.interface.kappa_nm_per_rad / reduced_relative_inertia(vehicle))

    def hinge_angle(t, y):
        return y[4] - y[5]

    solution = integrate(eom, y0, periods * 2.0 * math.pi / guess, events=hinge_angle)
    crossings = solution.t_events[0]
    crossings = crossings[crossings > 0.0]
    assert len(crossings) >= 2 * periods - 1
    half_period = np.polyfit(np.arange(len(crossings)), crossings, 1)[0]
    return math.pi / half_period


def test_reduced_inertia_formula_agrees_with_nondim():
    """nondim.relative_mode_inertia (from the mass matrix) = the reduced-mass formula."""
    for kind in ("paper", "offset"):
        vehicle = vacuum_vehicle(kind)
        assert relative_mode_inertia(vehicle) == pytest.approx(
            reduced_relative_inertia(vehicle), rel=1e-12)


@pytest.mark.parametrize("kind", ["paper", "offset"])
def test_vacuum_relative_frequency(kind):
    vehicle = vacuum_vehicle(kind)
    kappa = stiff_kappa(vehicle)
    vehicle = vehicle.with_interface(Interface(kappa_nm_per_rad=kappa, eta_nms_per_rad=0.0))
    y0 = state(u=100.0, w=0.0, q=0.0, q_iad=0.0, theta=0.001, theta_iad=0.0)
    measured = measured_relative_frequency(vehicle, y0)
    predicted = math.sqrt(kappa / relative_mode_inertia(vehicle))
    error = abs(measured - predicted) / predicted
    # Also against the reduced-mass formula, which does not go through iadsim's mass matrix.
    by_hand = math.sqrt(kappa / reduced_relative_inertia(vehicle))
    assert abs(measured - by_hand) / by_hand <= 1e-4
    paper = math.sqrt(kappa / effective_inertia(vehicle))  # eq (27), I_eff = I I'/(I + I')
    paper_error = abs(paper - measured) / measured
    print(f"{kind}: omega measured {measured:.6f}, sqrt(kappa/I_rel) {predicted:.6f} "
          f"(rel. error {error:.1e}); sqrt(kappa/I_eff) {paper:.4f} (off by {paper_error:.1%});"
          f" I_rel {relative_mode_inertia(vehicle):.2f}, I_eff {effective_inertia(vehicle):.2f}")
    assert error <= 1e-4
    # The test discriminates: the paper's I_eff predicts a frequency far outside 1e-4.
    assert paper_error > 100 * 1e-4


# ---------------------------------------------------------------------------------------
# Galilean invariance.


def test_relative_motion_independent_of_flight_speed():
    """With aero and gravity off, a boost of the initial velocity leaves Delta theta(t)."""
    vehicle = vacuum_vehicle("offset")
    kappa = stiff_kappa(vehicle)
    eta = 0.05 * 2.0 * math.sqrt(kappa * reduced_relative_inertia(vehicle))
    vehicle = vehicle.with_interface(Interface(kappa_nm_per_rad=kappa, eta_nms_per_rad=eta))
    eom = EquationsOfMotion(vehicle, ATMOSPHERE, 0.0, False)
    times = np.linspace(0.0, 1.0, 401)
    hinge = {}
    for speed in (50.0, 500.0):
        y0 = state(u=speed, w=3.0, q=0.4, q_iad=-0.3, theta=0.1, theta_iad=0.08)
        solution = integrate(eom, y0, times[-1], t_eval=times)
        hinge[speed] = solution.y[4] - solution.y[5]
    amplitude = np.max(np.abs(hinge[50.0]))
    assert amplitude > 0.01
    difference = np.max(np.abs(hinge[500.0] - hinge[50.0])) / amplitude
    print(f"Galilean: max |Delta theta(500) - Delta theta(50)| / amplitude = {difference:.1e}")
    assert difference <= 1e-8
