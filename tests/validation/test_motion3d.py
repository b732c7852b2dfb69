"""The 3-D model (docs/theory-3d.md): conservation in vacuum, the energy balance of the
hinge damper, the planar limit, and the symmetries of an axisymmetric vehicle.

Energy and angular momentum are computed here from the state with SciPy's rotations
(``scipy.spatial.transform.Rotation``: the quaternion and the hinge rotation vector), not
through iadsim's own rotation code or mass matrix.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from iadsim import presets
from iadsim.aero.linear import LinearAero
from iadsim.atmosphere import ConstantAtmosphere
from iadsim.dynamics3d import EquationsOfMotion3D
from iadsim.rotations import quaternion_from_euler
from iadsim.simulate import SolverOptions, simulate
from iadsim.vehicle import Interface

ZERO_AERO = LinearAero(ca_max=0.0, cn_alpha_per_rad=0.0, cm_alpha_per_rad=0.0, cmq_per_rad=0.0)
ATMOSPHERE = ConstantAtmosphere(density_kg_m3=2.78e-3, speed_of_sound_m_s=229.0)
#: Roll inertias of the paper vehicle in 3-D (estimates, src/iadsim/presets).
ROLL = {"aeroshell": 3400.0, "iad": 588.0}
TIGHT = SolverOptions(method="DOP853", rtol=1e-12, atol=1e-12, samples_per_s=20.0)


def three_d(vehicle, shell_offset=(0.0, 0.0), iad_offset=(0.0, 0.0)):
    """The vehicle with roll inertias and optional (y, z) CM offsets of each body."""
    return replace(
        vehicle,
        aeroshell=replace(vehicle.aeroshell, roll_inertia_kg_m2=ROLL["aeroshell"],
                          y_cm_m=shell_offset[0], z_cm_m=shell_offset[1]),
        iad=replace(vehicle.iad, roll_inertia_kg_m2=ROLL["iad"], y_cm_m=iad_offset[0],
                    z_cm_m=iad_offset[1]))


def _bodies(vehicle, y):
    """Per body: (mass, inertia about CM in inertial axes, CM position, CM velocity,
    angular velocity), all inertial, from the state alone."""
    attitude = Rotation.from_quat([y[10], y[11], y[12], y[9]])  # scalar last in SciPy
    hinge = Rotation.from_rotvec(y[13:16])  # R_IB: aeroshell components -> IAD components
    omega_b = y[3:6]
    # IAD rate from the hinge kinematics, by finite differences of the relative rotation
    # (independent of the closed-form right Jacobian): omega_B/I = log(R(t)^T R(t + h)) / h.
    h = 1e-6
    ahead = Rotation.from_rotvec(y[13:16] + h * y[6:9])
    behind = Rotation.from_rotvec(y[13:16] - h * y[6:9])
    relative = (behind.inv() * ahead).as_rotvec() / (2 * h)  # in aeroshell axes
    omega_i = omega_b - relative
    c = np.array([y[16], y[17], -y[18]])
    v_c = attitude.apply(y[0:3])
    out = []
    for name, omega, frame in (("aeroshell", omega_b, Rotation.identity()),
                               ("iad", omega_i, hinge.inv())):
        body = getattr(vehicle, name)
        r = frame.apply([body.x_cm_m, body.y_cm_m, body.z_cm_m])  # in aeroshell axes
        inertia_own = np.diag([body.roll_inertia_kg_m2, body.inertia_kg_m2,
                               body.inertia_kg_m2])
        to_inertial = (attitude * frame).as_matrix()
        inertia = to_inertial @ inertia_own @ to_inertial.T
        position = c + attitude.apply(r)
        velocity = v_c + attitude.apply(np.cross(omega, r))
        out.append((body.mass_kg, inertia, position, velocity, attitude.apply(omega)))
    return out


def energy(vehicle, y, gravity):
    total = 0.0
    for mass, inertia, position, velocity, omega in _bodies(vehicle, y):
        total += 0.5 * mass * velocity @ velocity + 0.5 * omega @ inertia @ omega
        total += mass * gravity * (-position[2])
    joint = vehicle.interface
    return total + 0.5 * (joint.kappa_nm_per_rad * (y[14] ** 2 + y[15] ** 2)
                          + joint.twist_kappa_nm_per_rad * y[13] ** 2)


def angular_momentum(vehicle, y):
    return sum(mass * np.cross(position, velocity) + inertia @ omega
               for mass, inertia, position, velocity, omega in _bodies(vehicle, y))


def tumbling_state(twist: bool) -> np.ndarray:
    quaternion = quaternion_from_euler(0.3, -0.4, 0.7)
    return np.array([3.0, 0.8, -0.5, 1.1, 0.4, -0.3, 0.6 if twist else 0.0, 0.9, -0.7,
                     *quaternion, 0.05 if twist else 0.0, 0.12, -0.08, 0.0, 0.0, 0.0, 0.0])


def rotational_energy(vehicle, y):
    """The energy scale of the check: kinetic energy relative to the system's CM plus the
    spring's (the CM's own translation and fall are trivially conserved)."""
    bodies = _bodies(vehicle, y)
    total_mass = sum(b[0] for b in bodies)
    v_cm = sum(b[0] * b[3] for b in bodies) / total_mass
    return energy(vehicle, y, 0.0) - 0.5 * total_mass * v_cm @ v_cm


def _vacuum(twist: bool, eta: float, eta_twist: float = 0.0):
    vehicle = three_d(presets.paper_vehicle().with_aero(ZERO_AERO, ZERO_AERO),
                      shell_offset=(0.04, -0.03), iad_offset=(-0.02, 0.05))
    joint = Interface(kappa_nm_per_rad=5.0e3, eta_nms_per_rad=eta, twist_free=twist,
                      twist_kappa_nm_per_rad=2.0e4 if twist else 0.0,
                      twist_eta_nms_per_rad=eta_twist)
    return vehicle.with_interface(joint)


@pytest.mark.parametrize(("twist", "gravity"), [(True, 0.0), (False, 3.71)],
                         ids=["twist free, no gravity", "twist locked, gravity"])
def test_vacuum_conserves_energy_and_angular_momentum(twist, gravity):
    """Spring on, damper off, no aerodynamics: E constant within 1e-9 over 20 s, and the
    three components of H about a fixed point too when there is no gravity (uniform
    gravity exerts a torque about a fixed point).  The twist-locked hinge without gravity
    is the same check on fewer speeds (its equations are those of
    test_eom3d_symbolic.py)."""
    vehicle = _vacuum(twist, eta=0.0)
    eom = EquationsOfMotion3D(vehicle, ATMOSPHERE, gravity, False)
    y0 = tumbling_state(twist)
    sol = solve_ivp(eom.one_state, (0.0, 20.0), y0, method="DOP853", rtol=1e-12,
                    atol=1e-12, t_eval=np.linspace(0.0, 20.0, 21))
    assert sol.status == 0
    e0, scale = energy(vehicle, y0, gravity), rotational_energy(vehicle, y0)
    drift = max(abs(energy(vehicle, y, gravity) - e0) for y in sol.y.T) / scale
    assert drift < 1e-9
    if gravity == 0.0:
        h0 = angular_momentum(vehicle, y0)
        worst = max(np.max(np.abs(angular_momentum(vehicle, y) - h0)) for y in sol.y.T)
        assert worst < 1e-9 * np.linalg.norm(h0)
    # The relative motion is not trivial: the hinge swings through several degrees.
    assert np.ptp(sol.y[14]) > 0.1 and np.ptp(sol.y[15]) > 0.1


def test_vacuum_energy_is_not_conserved_by_a_wrong_inertia_term():
    """The check can fail: the same run with the IAD's transverse inertia misstated in the
    energy (as a wrong I' R rotation would) drifts far above 1e-9."""
    vehicle = _vacuum(True, eta=0.0)
    eom = EquationsOfMotion3D(vehicle, ATMOSPHERE, 0.0, False)
    y0 = tumbling_state(True)
    sol = solve_ivp(eom.one_state, (0.0, 5.0), y0, method="DOP853", rtol=1e-12, atol=1e-12,
                    t_eval=np.linspace(0.0, 5.0, 6))
    wrong = replace(vehicle, iad=replace(vehicle.iad, inertia_kg_m2=1.01 * 294.0))
    values = [energy(wrong, y, 0.0) for y in sol.y.T]
    assert (max(values) - min(values)) / rotational_energy(vehicle, y0) > 1e-5


@pytest.mark.parametrize("twist", [False, True], ids=["twist locked", "twist free"])
def test_damper_energy_balance_closes(twist):
    """Damper on: E(t) + the work the dampers dissipated, integrated alongside as
    int eta |dphi_bend/dt|^2 + eta_t (dphi_x/dt)^2 dt, stays at E(0)."""
    vehicle = _vacuum(twist, eta=150.0, eta_twist=80.0 if twist else 0.0)
    eom = EquationsOfMotion3D(vehicle, ATMOSPHERE, 3.71, False)
    joint = vehicle.interface

    def rhs(t, z):
        y = z[:-1]
        rates = y[6:9]
        power = joint.eta_nms_per_rad * (rates[1] ** 2 + rates[2] ** 2) + \
            joint.twist_eta_nms_per_rad * rates[0] ** 2
        return np.append(eom.one_state(t, y), power)

    y0 = tumbling_state(twist)
    sol = solve_ivp(rhs, (0.0, 10.0), np.append(y0, 0.0), method="DOP853", rtol=1e-12,
                    atol=1e-12, t_eval=np.linspace(0.0, 10.0, 11))
    e0, scale = energy(vehicle, y0, 3.71), rotational_energy(vehicle, y0)
    lost = sol.y[-1, -1]
    assert lost > 0.1 * scale  # the damper did dissipate
    balance = max(abs(energy(vehicle, z[:-1], 3.71) + z[-1] - e0) for z in sol.y.T)
    assert balance < 1e-9 * scale


# ----------------------------------------------------------------------------- planar limit


def _pair(case_name, kappa_hat, eta_hat=1.0, cmq="stable", **initial):
    scenario = presets.paper_scenario(case_name, kappa_hat, eta_hat, cmq)
    case3 = replace(scenario.case, motion="3d", initial=replace(scenario.case.initial,
                                                                  **initial))
    return scenario, three_d(scenario.vehicle), case3


#: The default LSODA at rtol 1e-8: the two models differ by below 1e-6 deg.
PLANAR_OPTIONS = SolverOptions()


@pytest.mark.parametrize("case_name", ["constant-velocity", "free-flight"])
@pytest.mark.parametrize("kappa_hat", [0.01, 3.0, 1000.0])
def test_planar_limit_reproduces_the_planar_model(case_name, kappa_hat):
    """beta0 = 0, p = r = 0: alpha, alpha' and Delta theta of the 3-D model equal the
    planar model's within 1e-5 deg, and the lateral motion stays exactly zero."""
    scenario, vehicle3, case3 = _pair(case_name, kappa_hat)
    planar = simulate(scenario.vehicle, scenario.environment, scenario.case, PLANAR_OPTIONS)
    spatial = simulate(vehicle3, scenario.environment, case3, PLANAR_OPTIONS)
    assert planar.ok and spatial.ok and planar.termination == spatial.termination
    assert planar.time_s.size == spatial.time_s.size
    for name in ("alpha_deg", "alpha_iad_deg", "delta_theta_deg"):
        np.testing.assert_allclose(spatial[name], planar[name], rtol=0, atol=1e-5)
    for name in ("beta_deg", "delta_psi_deg", "p_rate_deg_s", "r_rate_deg_s"):
        assert np.all(spatial[name] == 0.0)


# ----------------------------------------------------------------------------- symmetry


def test_a_start_in_the_yaw_plane_is_the_planar_motion_turned_into_it():
    """alpha0 = 0, beta0 = 5 deg (constant velocity: no gravity, uniform density): beta(t)
    is the planar alpha(t) of alpha0 = 5 deg, alpha stays 0, and the yaw bend is minus the
    planar pitch bend (a rotation by -90 deg about the axis takes z to y and q to -r)."""
    scenario, vehicle3, case3 = _pair("constant-velocity", 3.0, alpha_deg=0.0, beta_deg=5.0)
    planar = simulate(scenario.vehicle, scenario.environment,
                      replace(scenario.case, duration_s=3.0), PLANAR_OPTIONS)
    spatial = simulate(vehicle3, scenario.environment, replace(case3, duration_s=3.0),
                       PLANAR_OPTIONS)
    np.testing.assert_allclose(spatial["beta_deg"], planar["alpha_deg"], rtol=0, atol=1e-5)
    np.testing.assert_allclose(spatial["delta_psi_deg"], -planar["delta_theta_deg"], rtol=0,
                               atol=1e-5)
    np.testing.assert_allclose(spatial["r_rate_deg_s"], -planar["q_rate_deg_s"], rtol=0,
                               atol=1e-4)
    assert np.all(spatial["alpha_deg"] == 0.0) and np.all(spatial["delta_theta_deg"] == 0.0)


def _rotated_initial(roll_deg):
    """Body-axis initial conditions (cross-flow, rates, bends) rotated about the axis by
    ``roll_deg``: a vector (y, z) -> (y cos - z sin, y sin + z cos)."""
    c, s = math.cos(math.radians(roll_deg)), math.sin(math.radians(roll_deg))
    speed_dir = np.array([math.cos(math.radians(4.0)), 0.0, math.sin(math.radians(4.0))])
    v, w = speed_dir[1] * c - speed_dir[2] * s, speed_dir[1] * s + speed_dir[2] * c
    q, r = 6.0 * c - (-3.0) * s, 6.0 * s + (-3.0) * c  # (q, r) = (6, -3) deg/s rotated
    # A hinge vector (0, d_theta, d_psi) = (0, 1.5, 0.5) deg rotated the same way.
    d_theta, d_psi = 1.5 * c - 0.5 * s, 1.5 * s + 0.5 * c
    return dict(alpha_deg=math.degrees(math.atan2(w, speed_dir[0])),
                beta_deg=math.degrees(math.asin(v)), q_deg_s=q, q_iad_deg_s=q, r_deg_s=r,
                delta_theta_deg=d_theta, delta_psi_deg=d_psi, p_deg_s=40.0)


def test_rotating_the_initial_condition_about_the_axis_rotates_the_non_rolling_motion():
    """An axisymmetric vehicle without gravity in uniform air: body-axis initial conditions
    rotated by 70 deg about the axis give the non-rolling complex angle
    beta_nr + i alpha_nr rotated by 70 deg at every time."""
    base = None
    for roll in (0.0, 70.0):
        scenario, vehicle3, case3 = _pair("constant-velocity", 3.0, **_rotated_initial(roll))
        run = simulate(vehicle3, scenario.environment, replace(case3, duration_s=3.0),
                       PLANAR_OPTIONS)
        # The non-rolling cross-flow v_nr + i w_nr = (v + i w) e^(i phi_nr), from the states.
        xi = (run["v_m_s"] + 1j * run["w_m_s"]) * np.exp(1j * run["roll_nr_rad"])
        speed = run["speed_m_s"]
        np.testing.assert_allclose(run["alpha_nr_deg"],
                                   np.degrees(np.arctan2(xi.imag, run["u_m_s"])), atol=1e-9)
        np.testing.assert_allclose(run["beta_nr_deg"],
                                   np.degrees(np.arcsin(xi.real / speed)), atol=1e-9)
        if base is None:
            base = xi
            continue
        expected = base * np.exp(1j * math.radians(roll))
        assert np.abs(base).max() > 10.0  # a cross-flow of several m/s to rotate
        np.testing.assert_allclose(xi, expected, rtol=0, atol=1e-6 * np.abs(base).max())
