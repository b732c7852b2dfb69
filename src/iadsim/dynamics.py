"""Planar 4-DOF equations of motion of the aeroshell + IAD pair (docs/theory.md).

State y = (u, w, Q, Q', theta, theta', h, X): velocity of the attachment point C in the
aeroshell axes, the two pitch rates, the two pitch angles, altitude and downrange.

The generalised accelerations (u', w', Q', Q'' with dots) come from one 4x4 linear system
M(Delta theta) a = f(y): the two translational rows are Newton's law for the whole pair
(the hinge force cancels), the two rotational rows are each body's moment equation about C.
M is symmetric and is the kinetic-energy matrix of the pair.  Everything here is a pure
function of arrays; ``xp`` is the array namespace (numpy or jax.numpy).
"""

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from iadsim import scalar_math
from iadsim.aero import optional
from iadsim.case import Case, initial_state_vector
from iadsim.environment import Environment
from iadsim.errors import InputError
from iadsim.vehicle import Body, Vehicle

STATE_NAMES = (
    "u_m_s",
    "w_m_s",
    "q_rad_s",
    "q_iad_rad_s",
    "theta_rad",
    "theta_iad_rad",
    "altitude_m",
    "downrange_m",
)


class Flow(NamedTuple):
    """Free-stream quantities seen at C (shared by both bodies: v_C = v_C')."""

    speed_m_s: object
    density_kg_m3: object
    dynamic_pressure_pa: object
    mach: object
    alpha_rad: object  # aeroshell
    alpha_iad_rad: object
    u_iad_m_s: object
    w_iad_m_s: object


class Loads(NamedTuple):
    """External loads, all in aeroshell axes; moments about C, positive nose-up."""

    aero_force: tuple  # aeroshell aerodynamic force (x, z)
    aero_moment: object
    iad_aero_force: tuple  # IAD aerodynamic force, rotated into aeroshell axes
    iad_aero_moment: object
    thrust_force: tuple  # virtual thrust on the aeroshell
    iad_thrust_force: tuple  # virtual thrust on the IAD (aeroshell axes)
    gravity_force: tuple  # on the aeroshell
    gravity_moment: object
    iad_gravity_force: tuple
    iad_gravity_moment: object
    interface_moment: object  # M_R, acting on the aeroshell (minus on the IAD)


def iad_axes(delta_theta, xp=np):
    """Unit vectors x', z' of the IAD frame in aeroshell axes (Delta theta = theta - theta')."""
    cos_d, sin_d = xp.cos(delta_theta), xp.sin(delta_theta)
    return (cos_d, sin_d), (-sin_d, cos_d)


def to_aeroshell_axes(vector_iad, delta_theta, xp=np):
    """Rotate a vector given in IAD axes into aeroshell axes."""
    (xx, xz), (zx, zz) = iad_axes(delta_theta, xp)
    return (vector_iad[0] * xx + vector_iad[1] * zx, vector_iad[0] * xz + vector_iad[1] * zz)


def iad_cm_position(iad: Body, delta_theta, xp=np):
    """IAD centre of mass relative to C, in aeroshell axes."""
    return to_aeroshell_axes((iad.x_cm_m, iad.z_cm_m), delta_theta, xp)


def flow_at_c(y, atmosphere, xp=np) -> Flow:
    u, w = y[0], y[1]
    delta_theta = y[4] - y[5]
    speed = xp.sqrt(u * u + w * w)
    density = atmosphere.density(y[6], xp)
    cos_d, sin_d = xp.cos(delta_theta), xp.sin(delta_theta)
    u_iad = u * cos_d + w * sin_d  # eq (13)
    w_iad = -u * sin_d + w * cos_d  # eq (14)
    return Flow(
        speed_m_s=speed,
        density_kg_m3=density,
        dynamic_pressure_pa=0.5 * density * speed * speed,
        mach=speed / atmosphere.speed_of_sound(y[6], xp),
        alpha_rad=xp.arctan2(w, u),
        alpha_iad_rad=xp.arctan2(w_iad, u_iad),
        u_iad_m_s=u_iad,
        w_iad_m_s=w_iad,
    )


class PointFlow(NamedTuple):
    """The flow seen by a body's moment reference point P (its own axes)."""

    x_m: object  # P's x relative to C (forward)
    alpha_rad: object
    speed_m_s: object
    dynamic_pressure_pa: object
    mach: object


def flow_at_reference(body: Body, u, w, pitch_rate, flow: Flow, xp=np) -> PointFlow:
    """Angle of attack, speed, dynamic pressure and Mach at the body's reference point P.

    ``u``, ``w``: velocity of C in the body's axes; ``pitch_rate``: the body's Q.

    Notes
    -----
    P is on the body's axis at r_CP = (x_P, 0), so v_P = v_C + omega x r_CP has
    u_P = u and w_P = w - Q x_P (a nose-up rate lifts a point ahead of C).  Density and
    speed of sound are those at C.  |v_P| is written as |v_C| times the exact ratio
    sqrt(1 + (w_P^2 - w^2) / |v_C|^2), which is 1 to the bit when P = C: a vehicle without
    reference points gets the numbers it had before they existed.
    """
    x_p = optional.moment_reference_x_m(body.aero)
    w_p = w - pitch_rate * x_p
    ratio = xp.sqrt(1.0 + (w_p - w) * (w_p + w) / (flow.speed_m_s * flow.speed_m_s))
    speed = flow.speed_m_s * ratio
    return PointFlow(x_m=x_p, alpha_rad=xp.arctan2(w_p, u), speed_m_s=speed,
                     dynamic_pressure_pa=0.5 * flow.density_kg_m3 * speed * speed,
                     mach=flow.mach * ratio)


def aero_load(body: Body, u, w, pitch_rate, flow: Flow, xp=np):
    """Aerodynamic force (x, z) and moment about C of one body, in its own axes (eq 24).

    ``u``, ``w``: velocity of C in the body's axes.  The coefficients are evaluated at the
    body's moment reference point P (:func:`flow_at_reference`); the force is the same at
    every point, and the moment moves to C as M_C = M_P + (r_CP x F)_y = M_P - x_P F_z.
    """
    point = flow_at_reference(body, u, w, pitch_rate, flow, xp)
    c_a, c_n, c_m = body.aero.coefficients(point.alpha_rad, point.mach, xp)
    c_mq = body.aero.pitch_damping(point.alpha_rad, point.mach, xp)
    c_nq = optional.normal_force_damping(body.aero, point.alpha_rad, point.mach, xp)
    qs = point.dynamic_pressure_pa * body.reference_area_m2
    rate = pitch_rate * body.reference_length_m / (2.0 * point.speed_m_s)
    moment = (c_m + c_mq * rate) * qs * body.reference_length_m
    force = (-c_a * qs, -(c_n + c_nq * rate) * qs)
    return force, moment - point.x_m * force[1]


def drag_cancelling_thrust(force, u, w, speed):
    """Thrust at C equal and opposite to the drag part of ``force`` (same axes as u, w)."""
    along = (force[0] * u + force[1] * w) / (speed * speed)
    return (-along * u, -along * w)


def gravity_load(body: Body, position, gravity_m_s2, theta, xp=np):
    """Weight (aeroshell axes) and its moment about C for a body whose CM is at ``position``."""
    g_x = -body.mass_kg * gravity_m_s2 * xp.sin(theta)
    g_z = body.mass_kg * gravity_m_s2 * xp.cos(theta)
    return (g_x, g_z), position[1] * g_x - position[0] * g_z


def interface_moment(vehicle: Vehicle, delta_theta, q_rate, q_rate_iad):
    """M_R = -kappa Delta theta - eta (Q - Q') on the aeroshell (eq 19)."""
    joint = vehicle.interface
    return -joint.kappa_nm_per_rad * delta_theta - joint.eta_nms_per_rad * (q_rate - q_rate_iad)


def mass_matrix(vehicle: Vehicle, delta_theta, xp=np):
    """Symmetric 4x4 matrix multiplying (du/dt, dw/dt, dQ/dt, dQ'/dt)."""
    shell, iad = vehicle.aeroshell, vehicle.iad
    m, m_iad = shell.mass_kg, iad.mass_kg
    r_x, r_z = shell.x_cm_m, shell.z_cm_m
    p_x, p_z = iad_cm_position(iad, delta_theta, xp)
    total = m + m_iad
    zero = 0.0 * p_x
    return xp.asarray([
        [total + zero, zero, m * r_z + zero, m_iad * p_z],
        [zero, total + zero, -m * r_x + zero, -m_iad * p_x],
        [m * r_z + zero, -m * r_x + zero, shell.inertia_about_c_kg_m2 + zero, zero],
        [m_iad * p_z, -m_iad * p_x, zero, iad.inertia_about_c_kg_m2 + zero],
    ])


@dataclass(frozen=True)
class EquationsOfMotion:
    """The vector field of one flight: vehicle, atmosphere, gravity and the thrust switch.

    Parameters
    ----------
    vehicle
        The two bodies and their interface (``vehicle.rigid`` locks the hinge).
    atmosphere
        Density and speed-of-sound model.
    gravity_m_s2
        Gravitational acceleration; zero switches gravity off.
    virtual_thrust
        Cancel each body's drag with a thrust at C (constant-velocity case).
    """

    vehicle: Vehicle
    atmosphere: object
    gravity_m_s2: float
    virtual_thrust: bool

    state_names = STATE_NAMES
    altitude_index = 6

    def mach(self, y, xp=np):
        """Flight Mach number at C (the Mach stop)."""
        return flow_at_c(y, self.atmosphere, xp).mach

    def attack_angle_rad(self, y, xp=np):
        """|alpha|, the aeroshell's angle of attack at C (the angle stop)."""
        return xp.abs(xp.arctan2(y[1], y[0]))

    def iad_attack_angle_rad(self, y, xp=np):
        """|alpha'|, the IAD's angle of attack (the angle stop)."""
        return xp.abs(flow_at_c(y, self.atmosphere, xp).alpha_iad_rad)

    def loads(self, y, xp=np) -> Loads:
        """Every external load at state ``y`` as named terms."""
        shell, iad = self.vehicle.aeroshell, self.vehicle.iad
        flow = flow_at_c(y, self.atmosphere, xp)
        delta_theta = y[4] - y[5]
        force, moment = aero_load(shell, y[0], y[1], y[2], flow, xp)
        iad_force_own, iad_moment = aero_load(iad, flow.u_iad_m_s, flow.w_iad_m_s, y[3], flow,
                                              xp)
        iad_force = to_aeroshell_axes(iad_force_own, delta_theta, xp)
        scale = 1.0 if self.virtual_thrust else 0.0
        thrust = drag_cancelling_thrust(force, y[0], y[1], flow.speed_m_s)
        iad_thrust = drag_cancelling_thrust(iad_force, y[0], y[1], flow.speed_m_s)
        theta = y[4]
        weight, weight_moment = gravity_load(
            shell, (shell.x_cm_m, shell.z_cm_m), self.gravity_m_s2, theta, xp
        )
        iad_weight, iad_weight_moment = gravity_load(
            iad, iad_cm_position(iad, delta_theta, xp), self.gravity_m_s2, theta, xp
        )
        return Loads(
            aero_force=force,
            aero_moment=moment,
            iad_aero_force=iad_force,
            iad_aero_moment=iad_moment,
            thrust_force=(scale * thrust[0], scale * thrust[1]),
            iad_thrust_force=(scale * iad_thrust[0], scale * iad_thrust[1]),
            gravity_force=weight,
            gravity_moment=weight_moment,
            iad_gravity_force=iad_weight,
            iad_gravity_moment=iad_weight_moment,
            interface_moment=interface_moment(self.vehicle, delta_theta, y[2], y[3]),
        )

    def generalized_forces(self, y, loads: Loads, xp=np):
        """Right-hand side f of M a = f: external loads plus velocity-dependent terms."""
        shell, iad = self.vehicle.aeroshell, self.vehicle.iad
        u, w, q, q_iad = y[0], y[1], y[2], y[3]
        m, m_iad = shell.mass_kg, iad.mass_kg
        r_x, r_z = shell.x_cm_m, shell.z_cm_m
        p_x, p_z = iad_cm_position(iad, y[4] - y[5], xp)
        total = m + m_iad
        force_x, force_z = (
            loads.aero_force[i] + loads.iad_aero_force[i] + loads.thrust_force[i]
            + loads.iad_thrust_force[i] + loads.gravity_force[i] + loads.iad_gravity_force[i]
            for i in (0, 1))
        # Transport and centripetal terms of a_CM = a_C + dQ/dt (y x r) - Q^2 r,
        # with a_C = (du/dt + Q w, dw/dt - Q u) in aeroshell axes.
        f_x = force_x - total * q * w + m * q * q * r_x + m_iad * q_iad * q_iad * p_x
        f_z = force_z + total * q * u + m * q * q * r_z + m_iad * q_iad * q_iad * p_z
        f_q = (loads.aero_moment + loads.interface_moment + loads.gravity_moment
               - m * q * (r_z * w + r_x * u))
        f_q_iad = (loads.iad_aero_moment - loads.interface_moment + loads.iad_gravity_moment
                   - m_iad * q * (p_z * w + p_x * u))
        return xp.stack([f_x, f_z, f_q, f_q_iad])

    def accelerations(self, y, xp=np):
        """(du/dt, dw/dt, dQ/dt, dQ'/dt) from one 4x4 solve (3x3 when the hinge is locked)."""
        loads = self.loads(y, xp)
        matrix = mass_matrix(self.vehicle, y[4] - y[5], xp)
        forces = self.generalized_forces(y, loads, xp)
        if matrix.ndim == 3:  # a batch of states along the last axis (derived quantities)
            matrix, forces = xp.moveaxis(matrix, -1, 0), xp.moveaxis(forces, -1, 0)
        if self.vehicle.rigid:
            # Locked hinge: dQ'/dt = dQ/dt.  Project with P = [e1, e2, e3 + e4]; M_R cancels.
            lock = xp.asarray([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0],
                               [0.0, 0.0, 1.0]])
            reduced = xp.linalg.solve(lock.T @ matrix @ lock, (lock.T @ forces[..., None]))
            solution = (lock @ reduced)[..., 0]
        else:
            solution = xp.linalg.solve(matrix, forces[..., None])[..., 0]
        return xp.moveaxis(solution, -1, 0) if solution.ndim == 2 else solution

    def hinge_force(self, y, loads: Loads, accelerations):
        """Force the IAD exerts on the aeroshell through C, in aeroshell axes (x, z).

        Newton's law for the aeroshell alone: m a_CM minus its own external loads (aero,
        thrust, weight), with a_CM = a_C + dQ/dt (y x r) - Q^2 r and
        a_C = (du/dt + Q w, dw/dt - Q u).  ``loads`` and ``accelerations`` are those of
        :meth:`loads` and :meth:`accelerations` at ``y``.
        """
        du, dw, dq, _ = accelerations
        shell = self.vehicle.aeroshell
        r_x, r_z, m = shell.x_cm_m, shell.z_cm_m, shell.mass_kg
        q, u, w = y[2], y[0], y[1]
        a_cm = (du + q * w + dq * r_z - q * q * r_x, dw - q * u - dq * r_x - q * q * r_z)
        return tuple(
            m * a_cm[i] - loads.aero_force[i] - loads.thrust_force[i] - loads.gravity_force[i]
            for i in range(2)
        )

    def one_state(self, t, y):
        """dy/dt at one state vector ``y``: :meth:`__call__`'s value, evaluated on Python
        floats (:mod:`iadsim.scalar_math`, about twice as fast: SciPy's integrators call
        this), or with numpy where ``math`` raises (an overflowing or non-physical state:
        numpy's inf and NaN are what the caller checks)."""
        return scalar_math.on_floats(self, t, y)

    def __call__(self, t, y, xp=np):
        """dy/dt for state ``y`` (time does not enter explicitly)."""
        du, dw, dq, dq_iad = self.accelerations(y, xp)
        u, w, theta = y[0], y[1], y[4]
        return xp.stack([
            du,
            dw,
            dq,
            dq_iad,
            y[2],  # eq (20)
            y[3],  # eq (21)
            u * xp.sin(theta) - w * xp.cos(theta),  # eq (22)
            u * xp.cos(theta) + w * xp.sin(theta),
        ])


def equations_for(vehicle: Vehicle, environment: Environment, case: Case):
    """The vector field of a case (gravity switched by the case): the planar
    :class:`EquationsOfMotion`, or :class:`iadsim.dynamics3d.EquationsOfMotion3D` when
    ``case.motion`` is "3d"."""
    check_motion(vehicle, case)
    model = EquationsOfMotion
    if case.motion == "3d":
        from iadsim.dynamics3d import EquationsOfMotion3D as model
    return model(
        vehicle=vehicle,
        atmosphere=environment.atmosphere,
        gravity_m_s2=environment.gravity_m_s2 if case.gravity else 0.0,
        virtual_thrust=case.virtual_thrust,
    )


def check_motion(vehicle: Vehicle, case: Case) -> None:
    """A vehicle fit for the case's motion model: in 3-D each body states its roll inertia;
    a planar case has no lateral CM offset and no free twist (they would be ignored)."""
    for name in ("aeroshell", "iad"):
        body = getattr(vehicle, name)
        if case.motion == "3d" and not body.roll_inertia_kg_m2 > 0.0:
            raise InputError(f"vehicle.{name}.roll_inertia_kg_m2",
                             'be given (a positive axial inertia) for case.motion = "3d"',
                             "missing")
        if case.motion == "planar" and body.y_cm_m != 0.0:
            raise InputError(f"vehicle.{name}.y_cm_m", 'be 0 in a planar case (set '
                             'case.motion = "3d" for a lateral CM offset)', body.y_cm_m)
    if case.motion == "planar" and vehicle.interface.twist_free:
        raise InputError("interface.twist_kappa_nm_per_rad", 'not be set in a planar case '
                         '(a twist needs case.motion = "3d")',
                         vehicle.interface.twist_kappa_nm_per_rad)


def initial_state(eom, case: Case, speed_of_sound_m_s: float) -> np.ndarray:
    """The state at t = 0 of ``case`` for the motion model of ``eom``."""
    if eom.state_names == STATE_NAMES:
        return initial_state_vector(case.initial, speed_of_sound_m_s)
    from iadsim.dynamics3d import initial_state_vector_3d

    return initial_state_vector_3d(eom.vehicle, case.initial, speed_of_sound_m_s)


def mechanical_energy(vehicle: Vehicle, y, gravity_m_s2: float = 0.0, xp=np):
    """Kinetic + spring + gravitational potential energy of the pair [J].

    Used to check conservation: it is constant when aerodynamics, damping and thrust are off.
    """
    shell, iad = vehicle.aeroshell, vehicle.iad
    u, w, q, q_iad, theta, theta_iad, h = y[0], y[1], y[2], y[3], y[4], y[5], y[6]
    delta_theta = theta - theta_iad
    p_x, p_z = iad_cm_position(iad, delta_theta, xp)
    v_shell = (u + q * shell.z_cm_m, w - q * shell.x_cm_m)
    v_iad = (u + q_iad * p_z, w - q_iad * p_x)
    kinetic = 0.5 * shell.mass_kg * (v_shell[0] ** 2 + v_shell[1] ** 2)
    kinetic += 0.5 * iad.mass_kg * (v_iad[0] ** 2 + v_iad[1] ** 2)
    kinetic += 0.5 * shell.inertia_kg_m2 * q**2 + 0.5 * iad.inertia_kg_m2 * q_iad**2
    spring = 0.5 * vehicle.interface.kappa_nm_per_rad * delta_theta**2
    # CM heights above C: a body-axes vector (a, b) points up by a sin(theta) - b cos(theta).
    height_shell = shell.x_cm_m * xp.sin(theta) - shell.z_cm_m * xp.cos(theta)
    height_iad = iad.x_cm_m * xp.sin(theta_iad) - iad.z_cm_m * xp.cos(theta_iad)
    potential = gravity_m_s2 * (vehicle.mass_kg * h + shell.mass_kg * height_shell
                                + iad.mass_kg * height_iad)
    return kinetic + spring + potential
