"""The derived series of a 3-D run (:mod:`iadsim.dynamics3d`): angles, rates, flight
condition and the moment breakdown about the aeroshell CM, per axis.

The non-rolling frame shares the aeroshell's axis and has no angular velocity about it, so
the body frame is it rolled by phi_nr, with d(phi_nr)/dt = p (the state ``roll_nr_rad``):
the complex angle of attack beta_nr + i alpha_nr of that frame is the one whose epicyclic
modes are circles.
"""

import numpy as np

from iadsim import rotations as rot
from iadsim.constants import DEG
from iadsim.dynamics3d import (
    HINGE,
    QUATERNION,
    RATES,
    ROLL_NR,
    VELOCITY,
    EquationsOfMotion3D,
    _vec,
    inertia_times,
    total_alpha,
)

_AXES = ("x", "y", "z")
_MOMENTS = {
    "aero": "aeroshell aerodynamic moment about its CM",
    "interface": "interface moment (the hinge couple) on the aeroshell",
    "iad_force": "moment of the IAD force transmitted through C",
    "thrust": "moment of the virtual thrust about the aeroshell CM",
    "total": "total moment about the aeroshell CM",
}

#: Derived series of a 3-D run: name -> (units, long name).  Body angles are at C.
DERIVED_3D = {
    "alpha_deg": ("deg", "aeroshell angle of attack atan2(w, u)"),
    "beta_deg": ("deg", "aeroshell sideslip asin(v / V)"),
    "total_alpha_deg": ("deg", "aeroshell total angle of attack"),
    "alpha_nr_deg": ("deg", "angle of attack in the non-rolling frame"),
    "beta_nr_deg": ("deg", "sideslip in the non-rolling frame"),
    "alpha_iad_deg": ("deg", "IAD angle of attack"),
    "beta_iad_deg": ("deg", "IAD sideslip"),
    "total_alpha_iad_deg": ("deg", "IAD total angle of attack"),
    "delta_theta_deg": ("deg", "relative pitch bend (hinge phi_y)"),
    "delta_psi_deg": ("deg", "relative yaw bend (hinge phi_z)"),
    "bend_deg": ("deg", "total bend: the angle between the two bodies' axes"),
    "twist_deg": ("deg", "relative twist (hinge phi_x)"),
    "p_rate_deg_s": ("deg/s", "aeroshell roll rate"),
    "q_rate_deg_s": ("deg/s", "aeroshell pitch rate"),
    "r_rate_deg_s": ("deg/s", "aeroshell yaw rate"),
    "p_rate_iad_deg_s": ("deg/s", "IAD roll rate (IAD axes)"),
    "q_rate_iad_deg_s": ("deg/s", "IAD pitch rate (IAD axes)"),
    "r_rate_iad_deg_s": ("deg/s", "IAD yaw rate (IAD axes)"),
    "theta_deg": ("deg", "aeroshell pitch angle (3-2-1 Euler)"),
    "psi_deg": ("deg", "aeroshell heading angle (3-2-1 Euler)"),
    "phi_deg": ("deg", "aeroshell roll angle (3-2-1 Euler)"),
    "mach": ("1", "Mach number"),
    "speed_m_s": ("m/s", "airspeed of C"),
    "altitude_m": ("m", "altitude"),
    "downrange_m": ("m", "downrange distance"),
    "crossrange_m": ("m", "crossrange distance"),
    "dynamic_pressure_pa": ("Pa", "free-stream dynamic pressure"),
    "density_kg_m3": ("kg/m^3", "atmospheric density"),
    "flight_path_angle_deg": ("deg", "flight-path angle (velocity above the horizon)"),
    "heading_deg": ("deg", "velocity heading from downrange"),
    **{f"moment_{part}_cm_{axis}_nm": ("N m", f"{text}, {axis} axis")
       for part, text in _MOMENTS.items() for axis in _AXES},
}


def _non_rolling(velocity, roll, xp=np):
    """(v, w) of the non-rolling frame: the body's rotated by the roll angle."""
    _, v, w = velocity
    cos_r, sin_r = xp.cos(roll), xp.sin(roll)
    return v * cos_r - w * sin_r, v * sin_r + w * cos_r


def _moments_about_cm(eom: EquationsOfMotion3D, y):
    """The aeroshell's moment breakdown about its CM (Newton-Euler of the aeroshell with
    the accelerations of the whole system), each a 3-vector in aeroshell axes."""
    accelerations, k, loads = eom.solve(y)
    shell = eom.vehicle.aeroshell
    rem_a_s, _, _, _ = eom.inertia_remainders(k)
    alpha = tuple(accelerations[3 + i] for i in range(3))
    a_cm = rot.add(rem_a_s, tuple(accelerations[:3]), rot.cross(alpha, k.shell_cm))
    hinge_force = rot.sub(rot.scale(shell.mass_kg, a_cm),
                          rot.add(loads.aero_force, loads.thrust_force,
                                  rot.scale(shell.mass_kg, loads.gravity)))
    to_c = rot.neg(k.shell_cm)
    total = rot.add(inertia_times(shell, alpha),
                    rot.cross(k.rates, inertia_times(shell, k.rates)))
    aero = rot.add(loads.aero_moment, rot.cross(to_c, loads.aero_force))
    iad_force = rot.cross(to_c, hinge_force)
    thrust = rot.cross(to_c, loads.thrust_force)
    interface = rot.sub(total, rot.add(aero, iad_force, thrust))
    return {"aero": aero, "interface": interface, "iad_force": iad_force, "thrust": thrust,
            "total": total}


def derived_quantities_3d(eom: EquationsOfMotion3D, states: np.ndarray) -> dict:
    """Every series of :data:`DERIVED_3D` at each column of ``states`` (20 x N)."""
    if states.shape[1] == 0:
        return {name: np.empty(0) for name in DERIVED_3D}
    y = states
    zero = 0.0 * y[0]
    velocity, phi = _vec(y, VELOCITY), _vec(y, HINGE)
    flow = eom.flow(y)
    u, v, w = velocity
    iad_velocity = rot.rotate_by_vector(phi, velocity)
    rates = _vec(y, RATES)
    iad_rates = rot.rotate_by_vector(phi, rot.sub(rates, rot.right_jacobian(
        phi, tuple(y[i] for i in range(6, 9)))))
    v_nr, w_nr = _non_rolling(velocity, y[ROLL_NR])
    attitude = rot.quaternion_matrix(_vec(y, QUATERNION))
    yaw, pitch, roll = rot.euler_angles(attitude)
    inertial = rot.matvec(attitude, velocity)
    iad_axis = rot.rotate_back_by_vector(phi, (1.0 + zero, zero, zero))
    speed = flow.speed_m_s
    out = {
        "alpha_deg": np.arctan2(w, u) / DEG,
        "beta_deg": np.arcsin(np.clip(v / speed, -1.0, 1.0)) / DEG,
        "total_alpha_deg": total_alpha(velocity) / DEG,
        "alpha_nr_deg": np.arctan2(w_nr, u) / DEG,
        "beta_nr_deg": np.arcsin(np.clip(v_nr / speed, -1.0, 1.0)) / DEG,
        "alpha_iad_deg": np.arctan2(iad_velocity[2], iad_velocity[0]) / DEG,
        "beta_iad_deg": np.arcsin(np.clip(iad_velocity[1] / speed, -1.0, 1.0)) / DEG,
        "total_alpha_iad_deg": total_alpha(iad_velocity) / DEG,
        "delta_theta_deg": phi[1] / DEG,
        "delta_psi_deg": phi[2] / DEG,
        "bend_deg": np.arccos(np.clip(iad_axis[0], -1.0, 1.0)) / DEG,
        "twist_deg": phi[0] / DEG + zero,
        "p_rate_deg_s": rates[0] / DEG,
        "q_rate_deg_s": rates[1] / DEG,
        "r_rate_deg_s": rates[2] / DEG,
        "p_rate_iad_deg_s": iad_rates[0] / DEG,
        "q_rate_iad_deg_s": iad_rates[1] / DEG,
        "r_rate_iad_deg_s": iad_rates[2] / DEG,
        "theta_deg": pitch / DEG,
        "psi_deg": yaw / DEG,
        "phi_deg": roll / DEG,
        "mach": flow.mach,
        "speed_m_s": speed,
        "altitude_m": y[18].copy(),
        "downrange_m": y[16].copy(),
        "crossrange_m": y[17].copy(),
        "dynamic_pressure_pa": flow.dynamic_pressure_pa,
        "density_kg_m3": flow.density_kg_m3 + zero,
        "flight_path_angle_deg": np.arcsin(np.clip(-inertial[2] / speed, -1.0, 1.0)) / DEG,
        "heading_deg": np.arctan2(inertial[1], inertial[0]) / DEG,
    }
    for part, vector in _moments_about_cm(eom, y).items():
        for axis, value in zip(_AXES, vector, strict=True):
            out[f"moment_{part}_cm_{axis}_nm"] = value + zero
    return out
