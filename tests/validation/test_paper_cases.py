"""The paper's named free-flight cases (Figs 8-11), stop rules and the locked hinge."""

import numpy as np
import pytest

from iadsim import SolverOptions, presets, simulate
from iadsim.simulate import equations_for
from iadsim.trajectory import derived_quantities


def run(case, kappa_hat, eta_hat, cmq="neutral", **kwargs):
    scenario = presets.paper_scenario(case, kappa_hat, eta_hat, cmq, **kwargs)
    return simulate(scenario.vehicle, scenario.environment, scenario.case)


@pytest.fixture(scope="module")
def named():
    return {key: run("free-flight", *key) for key in [(1000, 2), (3, 2), (3, 0.05), (0.001, 2)]}


def _peak(trajectory, start_s, end_s):
    t = trajectory.time_s
    window = (t >= start_s) & (t <= end_s)
    return np.abs(trajectory["alpha_deg"][window]).max()


def test_fig8_stiff_interface_is_statically_stable_dynamically_unstable(named):
    traj = named[(1000, 2)]
    assert traj.termination == "mach"
    alpha = traj["alpha_deg"]
    assert np.any(alpha < 0) and np.any(alpha > 0)  # oscillates about zero: static stability
    assert _peak(traj, traj.final_time_s - 2, traj.final_time_s) > 1.5 * _peak(traj, 0, 2)
    # "the time history of angle of attack for the aeroshell and IAD are the same"
    assert np.abs(traj["delta_theta_deg"]).max() < 0.01
    np.testing.assert_allclose(traj["alpha_iad_deg"], alpha, atol=0.01)


def test_fig9_moderate_stiffness_with_damping_is_stable(named):
    traj = named[(3, 2)]
    assert traj.termination == "mach"
    assert _peak(traj, traj.final_time_s - 2, traj.final_time_s) < 0.2 * _peak(traj, 0, 2)
    assert np.abs(traj["delta_theta_deg"]).max() > 0.1  # the rate lag that damps the motion


def test_fig10_removing_interface_damping_destabilises(named):
    traj = named[(3, 0.05)]
    assert _peak(traj, traj.final_time_s - 2, traj.final_time_s) > 1.5 * _peak(traj, 0, 2)


def test_fig11_soft_interface_diverges_without_changing_sign(named):
    traj = named[(0.001, 2)]
    assert traj.termination == "alpha"
    assert traj["alpha_deg"][-1] == pytest.approx(30.0, abs=1e-6)  # event on its root
    assert traj.final_time_s < 3.0
    assert traj["alpha_deg"].min() > 0.0  # driven past 30 deg without oscillating
    # the IAD turns into the flow and stays near zero angle of attack
    assert np.abs(traj["alpha_iad_deg"][-20:]).max() < 5.0


def test_mach_stop_lands_on_its_root(named):
    assert named[(3, 2)]["mach"][-1] == pytest.approx(2.5, abs=1e-8)
    mach = named[(3, 2)]["mach"]
    assert np.all(mach[:-1] > 2.5)


def test_fig12_moment_breakdown_sums_to_inertia_times_pitch_acceleration():
    # Euler's equation about the aeroshell CM: total moment = I_cm dQ/dt (no gravity moment
    # about the CM).  dQ/dt is estimated independently by differencing Q(t) sampled at 2 kHz
    # (second-order differences: error ~1e-5 of the moment scale; 200 Hz gives ~3e-3).
    scenario = presets.paper_scenario("free-flight", 0.001, 2.0)
    traj = simulate(scenario.vehicle, scenario.environment, scenario.case,
                    SolverOptions(samples_per_s=2000.0))
    t, q = traj.time_s[:-1], traj["q_rate_deg_s"][:-1] * np.pi / 180
    dq = np.gradient(q, t, edge_order=2)
    total = traj["moment_total_cm_nm"][:-1]
    inertia = presets.paper_vehicle().aeroshell.inertia_kg_m2
    scale = np.abs(total).max()
    assert np.abs(total[2:-2] - inertia * dq[2:-2]).max() < 1e-4 * scale
    # Fig 12a: the moment of the IAD force through C pitches the aeroshell up (divergence).
    assert np.mean(traj["moment_iad_force_cm_nm"][len(t) // 2:]) > 0


def test_locked_hinge_equals_very_stiff_interface():
    flexible = run("constant-velocity", 1e5, 2.0)
    rigid = run("constant-velocity", 1e5, 2.0, rigid=True)
    np.testing.assert_array_equal(flexible.time_s, rigid.time_s)
    assert np.abs(flexible["alpha_deg"] - rigid["alpha_deg"]).max() < 2e-3
    assert np.all(rigid["delta_theta_deg"] == 0.0)
    # and the soft interface is visibly different, so the comparison can fail
    soft = run("constant-velocity", 3.0, 2.0)
    assert np.abs(soft["alpha_deg"] - rigid["alpha_deg"]).max() > 0.5


def test_constant_velocity_keeps_speed_and_has_no_drag():
    traj = run("constant-velocity", 3.0, 2.0)
    speed = traj["speed_m_s"]
    assert np.abs(speed / speed[0] - 1).max() < 2e-3
    scenario = presets.paper_scenario("constant-velocity", 3.0, 2.0)
    loads = equations_for(scenario.vehicle, scenario.environment, scenario.case).loads(
        traj.states)
    u, w = traj.states[0], traj.states[1]
    net = [loads.aero_force[i] + loads.thrust_force[i] for i in range(2)]
    along = (net[0] * u + net[1] * w) / np.hypot(u, w)
    assert np.abs(along).max() < 1e-9 * np.abs(loads.aero_force[0]).max()


def test_gravity_switch():
    with_g = run("free-flight", 3.0, 2.0)
    without = run("free-flight", 3.0, 2.0, gravity=False)
    # gravity bends the path down; without it the flight-path angle stays near -5 deg
    assert without["flight_path_angle_deg"][-1] == pytest.approx(-5.0, abs=0.5)
    assert with_g["flight_path_angle_deg"][-1] < without["flight_path_angle_deg"][-1] - 1.0


def test_derived_quantities_zero_alpha_gives_zero_normal_force():
    scenario = presets.paper_scenario("constant-velocity", 3.0, 2.0)
    eom = equations_for(scenario.vehicle, scenario.environment, scenario.case)
    y = np.array([[1000.0], [0.0], [0.0], [0.0], [0.0], [0.0], [20e3], [0.0]])
    loads = eom.loads(y)
    assert loads.aero_force[1][0] == 0.0 and loads.iad_aero_force[1][0] == 0.0
    assert derived_quantities(eom, y)["alpha_deg"][0] == 0.0
