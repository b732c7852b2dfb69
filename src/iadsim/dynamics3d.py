"""3-D equations of motion: a 6-DOF aeroshell with the IAD on a bending hinge at C
(docs/theory-3d.md).

State (:data:`STATE_NAMES_3D`, 20 components): the velocity of C in aeroshell axes
(u, v, w), the aeroshell body rates (p, q, r), the hinge rates dphi/dt, the aeroshell
attitude quaternion (body to inertial), the hinge rotation vector phi, the position
(downrange, crossrange, altitude) and the roll angle of the non-rolling frame.

The hinge: the aeroshell's attitude relative to the IAD is R_IB = exp([phi]x) with
phi = (twist, Delta theta, Delta psi) in aeroshell (= IAD) axes, so the IAD's rate is
omega' = omega - J_r(phi) dphi/dt.  The planar model's Delta theta is phi_y.  Twist is
locked (phi_x = 0) unless ``vehicle.interface.twist_free``; a locked hinge
(``vehicle.rigid``) has phi = 0.  The spring-damper acts on phi: the generalised forces
are -kappa phi_bend - eta dphi_bend/dt (isotropic in bending), and the twist spring's on
phi_x.

Gravity and the position kinematics are the planet's (:mod:`iadsim.planet`).

The generalised accelerations come from Kane's equations, M(phi) a = f, with the
generalised speeds s = (v_C, omega, dphi/dt): M is the kinetic-energy matrix
sum_k m_k A_k^T A_k + W_k^T I_k W_k of the partial velocities A_k (of each body's centre
of mass) and W_k (of its angular velocity), and f the generalised active forces minus the
velocity-dependent inertia terms.  Locked speeds are left out of the system.
"""

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from iadsim import rotations as rot
from iadsim import scalar_math
from iadsim.aero.axisymmetric import axisymmetric_load, body_flow
from iadsim.planet import FlatPlanet
from iadsim.vehicle import Body, Vehicle

STATE_NAMES_3D = (
    "u_m_s", "v_m_s", "w_m_s",
    "p_rad_s", "q_rad_s", "r_rad_s",
    "twist_rate_rad_s", "delta_theta_rate_rad_s", "delta_psi_rate_rad_s",
    "quat_0", "quat_1", "quat_2", "quat_3",
    "twist_rad", "delta_theta_rad", "delta_psi_rad",
    "downrange_m", "crossrange_m", "altitude_m",
    "roll_nr_rad",
)
#: Slices of the state.
VELOCITY, RATES, HINGE_RATES = slice(0, 3), slice(3, 6), slice(6, 9)
QUATERNION, HINGE, POSITION, ROLL_NR = slice(9, 13), slice(13, 16), slice(16, 19), 19
ALTITUDE = 18

def _vec(y, part: slice):
    return tuple(y[i] for i in range(part.start, part.stop))


def free_speeds(vehicle: Vehicle) -> tuple[int, ...]:
    """Indices of the generalised speeds that move: all but the locked hinge rates."""
    if vehicle.rigid:
        return (0, 1, 2, 3, 4, 5)
    return (0, 1, 2, 3, 4, 5, 6, 7, 8) if vehicle.interface.twist_free else (
        0, 1, 2, 3, 4, 5, 7, 8)


def inertia_times(body: Body, w):
    """I w for the body's axisymmetric inertia about its CM, in its own axes."""
    return (body.roll_inertia_kg_m2 * w[0], body.inertia_kg_m2 * w[1],
            body.inertia_kg_m2 * w[2])


class Kinematics(NamedTuple):
    """What the state says about the two bodies, in aeroshell axes."""

    velocity: tuple  # of C
    rates: tuple  # aeroshell omega
    hinge: tuple  # phi
    hinge_rates: tuple  # dphi/dt
    iad_rates: tuple  # omega' = omega - J_r dphi/dt
    shell_cm: tuple  # r of the aeroshell CM from C
    iad_cm: tuple  # r of the IAD CM from C
    attitude: tuple  # rows of R_NB
    hinge_rotation: rot.RotationVector  # phi with its series
    iad_inertia: tuple  # rows of the IAD's inertia about its CM, in aeroshell axes


def kinematics(vehicle: Vehicle, y) -> Kinematics:
    shell, iad = vehicle.aeroshell, vehicle.iad
    phi, phi_rate = _vec(y, HINGE), _vec(y, HINGE_RATES)
    if vehicle.rigid:  # a locked hinge does not move, whatever the state's hinge rates
        phi_rate = rot.scale(0.0, phi_rate)
    omega = _vec(y, RATES)
    hinge = rot.rotation_vector(phi)
    r_ib = rot.rotation_rows(hinge)
    own = (iad.roll_inertia_kg_m2, iad.inertia_kg_m2, iad.inertia_kg_m2)
    iad_inertia = tuple(tuple(r_ib[0][j] * own[0] * r_ib[0][n] + r_ib[1][j] * own[1] * r_ib[1][n]
                              + r_ib[2][j] * own[2] * r_ib[2][n] for n in range(3))
                        for j in range(3))  # R_BI diag(I') R_IB
    return Kinematics(
        velocity=_vec(y, VELOCITY), rates=omega, hinge=phi, hinge_rates=phi_rate,
        iad_rates=rot.sub(omega, rot.right_jacobian_of(hinge, phi_rate)),
        shell_cm=(shell.x_cm_m, shell.y_cm_m, shell.z_cm_m),
        iad_cm=rot.rotate_back(hinge, (iad.x_cm_m, iad.y_cm_m, iad.z_cm_m)),
        attitude=rot.quaternion_matrix(_vec(y, QUATERNION)), hinge_rotation=hinge,
        iad_inertia=iad_inertia)


def _materialise(xp, tree):
    """``tree`` through ``xp.materialise`` where the namespace has one (the compiled
    backend's: shared intermediates computed once, :mod:`iadsim.backends.jax_linalg`),
    unchanged otherwise."""
    materialise = getattr(xp, "materialise", None)
    return tree if materialise is None else materialise(tree)


def inertia_about_c(inertia_rows, mass: float, r):
    """A body's inertia about C in aeroshell axes: its own about its CM (rows) plus
    m (|r|^2 I - r r^T), r its CM from C (parallel axes)."""
    x, y, z = r
    s = x * x + y * y + z * z
    offset = ((s - x * x, -x * y, -x * z), (-x * y, s - y * y, -y * z),
              (-x * z, -y * z, s - z * z))
    return tuple(tuple(inertia_rows[j][n] + mass * offset[j][n] for n in range(3))
                 for j in range(3))


def _cross_rows(r):
    """Rows of [r]x, the matrix of r x ."""
    x, y, z = r
    return ((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0))


def iad_inertia_times(k: Kinematics, w):
    """I' w with the IAD's inertia in aeroshell axes: R_BI I' R_IB w."""
    return rot.matvec(k.iad_inertia, w)


class Loads3D(NamedTuple):
    """External loads, all in aeroshell axes; moments about C."""

    aero_force: tuple
    aero_moment: tuple
    iad_aero_force: tuple
    iad_aero_moment: tuple
    thrust_force: tuple
    iad_thrust_force: tuple
    gravity: tuple  # gravitational acceleration in aeroshell axes
    hinge_forces: tuple  # generalised forces of the spring-damper on (phi_x, phi_y, phi_z)


class Flow3D(NamedTuple):
    speed_m_s: object
    density_kg_m3: object
    dynamic_pressure_pa: object
    mach: object


def drag_cancelling_thrust(force, velocity):
    """Thrust at C equal and opposite to the part of ``force`` along ``velocity``."""
    along = rot.dot(force, velocity) / rot.dot(velocity, velocity)
    return rot.scale(-along, velocity)


@dataclass(frozen=True)
class EquationsOfMotion3D:
    """The 3-D vector field of one flight (the fields of the planar
    :class:`iadsim.dynamics.EquationsOfMotion`)."""

    vehicle: Vehicle
    atmosphere: object
    gravity_m_s2: float
    virtual_thrust: bool

    state_names = STATE_NAMES_3D
    altitude_index = ALTITUDE

    @property
    def planet(self) -> FlatPlanet:
        """The planet (:mod:`iadsim.planet`): gravity and the position kinematics."""
        return FlatPlanet(self.gravity_m_s2)

    def mach(self, y, xp=np):
        """Flight Mach number at C (the Mach stop)."""
        return self.flow(y, xp).mach

    def attack_angle_rad(self, y, xp=np):
        """The aeroshell's total angle of attack at C (the angle stop)."""
        return total_alpha(_vec(y, VELOCITY), xp)

    def iad_attack_angle_rad(self, y, xp=np):
        """The IAD's total angle of attack at C (the angle stop)."""
        return total_alpha(rot.rotate_by_vector(_vec(y, HINGE), _vec(y, VELOCITY)), xp)

    def flow(self, y, xp=np) -> Flow3D:
        u, v, w = _vec(y, VELOCITY)
        speed = xp.sqrt(u * u + v * v + w * w)
        density = self.atmosphere.density(y[ALTITUDE], xp)
        return Flow3D(speed, density, 0.5 * density * speed * speed,
                      speed / self.atmosphere.speed_of_sound(y[ALTITUDE], xp))

    def loads(self, y, k: Kinematics, xp=np) -> Loads3D:
        shell, iad, joint = self.vehicle.aeroshell, self.vehicle.iad, self.vehicle.interface
        flow = self.flow(y, xp)
        shell_flow = body_flow(shell.aero, k.velocity, k.rates, flow.speed_m_s,
                               flow.density_kg_m3, flow.mach, xp)
        force, moment = axisymmetric_load(shell, shell_flow, k.rates, xp)
        iad_velocity = rot.rotate(k.hinge_rotation, k.velocity)
        iad_rates = rot.rotate(k.hinge_rotation, k.iad_rates)
        iad_flow = body_flow(iad.aero, iad_velocity, iad_rates, flow.speed_m_s,
                             flow.density_kg_m3, flow.mach, xp)
        iad_force, iad_moment = (rot.rotate_back(k.hinge_rotation, part) for part in
                                 axisymmetric_load(iad, iad_flow, iad_rates, xp))
        on = 1.0 if self.virtual_thrust else 0.0
        thrust = rot.scale(on, drag_cancelling_thrust(force, k.velocity))
        iad_thrust = rot.scale(on, drag_cancelling_thrust(iad_force, k.velocity))
        gravity = rot.transpose_matvec(k.attitude, self.planet.gravity(_vec(y, POSITION)))
        phi, rate = k.hinge, k.hinge_rates
        hinge = (-joint.twist_kappa_nm_per_rad * phi[0] - joint.twist_eta_nms_per_rad * rate[0],
                 -joint.kappa_nm_per_rad * phi[1] - joint.eta_nms_per_rad * rate[1],
                 -joint.kappa_nm_per_rad * phi[2] - joint.eta_nms_per_rad * rate[2])
        return Loads3D(force, moment, iad_force, iad_moment, thrust, iad_thrust, gravity,
                       hinge)

    def inertia_remainders(self, k: Kinematics):
        """The velocity-dependent parts of each body's accelerations (a = A s' + rem):
        (rem_a_s, rem_alpha_s, rem_a_i, rem_alpha_i), in aeroshell axes."""
        omega, omega_i, r_s, r_i = k.rates, k.iad_rates, k.shell_cm, k.iad_cm
        jr_rate = rot.right_jacobian_rate_of(k.hinge_rotation, k.hinge_rates)
        rem_a_s = rot.add(rot.cross(omega, k.velocity),
                          rot.cross(omega, rot.cross(omega, r_s)))
        rem_alpha_i = rot.sub(rot.cross(omega, omega_i), jr_rate)
        v_i = rot.add(k.velocity, rot.cross(omega_i, r_i))
        rem_a_i = rot.add(rot.neg(rot.cross(jr_rate, r_i)),
                          rot.cross(omega_i, rot.cross(rot.sub(omega_i, omega), r_i)),
                          rot.cross(omega, v_i))
        return rem_a_s, None, rem_a_i, rem_alpha_i

    def system(self, y, xp=np):
        """(M, f, free speeds, kinematics, loads) at state ``y``: Kane's equations in 3 x 3
        blocks of the speeds (v_C, omega, dphi/dt).  With the partial velocities
        A_s = [I, -[r_s]x, 0], W_s = [0, I, 0], W_i = [0, I, -J], A_i = [I, -[r_i]x, [r_i]x J]
        (J = J_r(phi); r_s, r_i the CMs from C) the kinetic-energy matrix is

            [ m I      -[c]x     m_i [r_i]x J ]    m = m_s + m_i, c = m_s r_s + m_i r_i,
            [  .     K_s + K_i     -K_i J     ]    K_k the inertia of body k about C,
            [  .         .       J^T K_i J    ]

        and the generalised forces f_v = F_C + g_s + g_i, f_omega = T_s + r_s x g_s + T_i',
        f_phi = -J^T T_i' + the hinge's, with g_k = m_k (gravity - rem_a_k) (the
        velocity-dependent accelerations), T_k the aerodynamic moment less the gyroscopic
        one and T_i' = T_i + r_i x g_i (docs/theory-3d.md)."""
        vehicle = self.vehicle
        shell, iad = vehicle.aeroshell, vehicle.iad
        k = _materialise(xp, kinematics(vehicle, y))
        loads = _materialise(xp, self.loads(y, k, xp))
        free = free_speeds(vehicle)
        m_s, m_i = shell.mass_kg, iad.mass_kg
        r_s, r_i = k.shell_cm, k.iad_cm
        jr = rot.right_jacobian_rows(k.hinge_rotation)
        own_s = ((shell.roll_inertia_kg_m2, 0.0, 0.0), (0.0, shell.inertia_kg_m2, 0.0),
                 (0.0, 0.0, shell.inertia_kg_m2))
        k_s = inertia_about_c(own_s, m_s, r_s)
        k_i = inertia_about_c(k.iad_inertia, m_i, r_i)
        k_i_j = rot.matmul(k_i, jr)
        mass = m_s + m_i
        v_omega = _cross_rows(rot.neg(rot.add(rot.scale(m_s, r_s), rot.scale(m_i, r_i))))
        v_phi = rot.matmul(_cross_rows(rot.scale(m_i, r_i)), jr)
        omega_omega = tuple(tuple(k_s[j][n] + k_i[j][n] for n in range(3)) for j in range(3))
        omega_phi = tuple(tuple(-k_i_j[j][n] for n in range(3)) for j in range(3))
        phi_phi = rot.matmul(rot.transpose(jr), k_i_j)
        blocks = {(0, 0): ((mass, 0.0, 0.0), (0.0, mass, 0.0), (0.0, 0.0, mass)),
                  (0, 1): v_omega, (0, 2): v_phi, (1, 1): omega_omega, (1, 2): omega_phi,
                  (2, 2): phi_phi}

        def entry(j, n):  # the upper triangle's blocks, mirrored
            if j > n:
                j, n = n, j
            return blocks[(j // 3, n // 3)][j % 3][n % 3]

        matrix = [[entry(j, n) for n in free] for j in free]
        rem_a_s, _, rem_a_i, rem_alpha_i = _materialise(xp, self.inertia_remainders(k))
        gyro_s = rot.cross(k.rates, inertia_times(shell, k.rates))
        gyro_i = rot.add(iad_inertia_times(k, rem_alpha_i),
                         rot.cross(k.iad_rates, iad_inertia_times(k, k.iad_rates)))
        at_c = rot.add(loads.aero_force, loads.iad_aero_force, loads.thrust_force,
                       loads.iad_thrust_force)
        g_s = rot.scale(m_s, rot.sub(loads.gravity, rem_a_s))
        g_i = rot.scale(m_i, rot.sub(loads.gravity, rem_a_i))
        moment_i = rot.add(rot.sub(loads.iad_aero_moment, gyro_i), rot.cross(r_i, g_i))
        f_phi = rot.sub(loads.hinge_forces, rot.transpose_matvec(jr, moment_i))
        generalised = (*rot.add(at_c, g_s, g_i),
                       *rot.add(rot.sub(loads.aero_moment, gyro_s), rot.cross(r_s, g_s),
                                moment_i),
                       *f_phi)
        forces = [generalised[j] for j in free]
        return matrix, forces, free, k, loads

    def accelerations(self, y, xp=np):
        """ds/dt of all nine generalised speeds (zero for the locked ones)."""
        return self.solve(y, xp)[0]

    def solve(self, y, xp=np):
        """(ds/dt of the nine speeds, the kinematics, the loads) at state ``y``."""
        matrix, forces, free, k, loads = self.system(y, xp)
        zero = 0.0 * y[0]
        matrix = xp.asarray([[entry + zero for entry in row] for row in matrix])
        rhs = xp.stack([f + zero for f in forces])
        if matrix.ndim == 3:  # a batch of states along the last axis (derived quantities)
            matrix, rhs = xp.moveaxis(matrix, -1, 0), xp.moveaxis(rhs, -1, 0)
        solution = xp.linalg.solve(matrix, rhs[..., None])[..., 0]
        if solution.ndim == 2:
            solution = xp.moveaxis(solution, -1, 0)
        values = [zero] * 9
        for index, j in enumerate(free):
            values[j] = solution[index]
        return values, k, loads

    def one_state(self, t, y):
        """dy/dt at one state on Python floats (:mod:`iadsim.scalar_math`)."""
        return scalar_math.on_floats(self, t, y)

    def __call__(self, t, y, xp=np):
        """dy/dt for state ``y`` (time does not enter explicitly)."""
        accelerations, k, _ = self.solve(y, xp)
        quaternion_rate = rot.quaternion_rate(_vec(y, QUATERNION), k.rates)
        position_rate = self.planet.position_rate(_vec(y, POSITION),
                                                  rot.matvec(k.attitude, k.velocity))
        return xp.stack([*accelerations, *quaternion_rate, *k.hinge_rates, *position_rate,
                         k.rates[0]])


def mechanical_energy_3d(vehicle: Vehicle, y, gravity_m_s2: float = 0.0):
    """Kinetic + spring + gravitational potential energy of the pair over a flat planet
    [J]."""
    k = kinematics(vehicle, y)
    shell, iad, joint = vehicle.aeroshell, vehicle.iad, vehicle.interface
    v_s = rot.add(k.velocity, rot.cross(k.rates, k.shell_cm))
    v_i = rot.add(k.velocity, rot.cross(k.iad_rates, k.iad_cm))
    kinetic = 0.5 * (shell.mass_kg * rot.dot(v_s, v_s) + iad.mass_kg * rot.dot(v_i, v_i)
                     + rot.dot(k.rates, inertia_times(shell, k.rates))
                     + rot.dot(k.iad_rates, iad_inertia_times(k, k.iad_rates)))
    phi = k.hinge
    spring = 0.5 * (joint.kappa_nm_per_rad * (phi[1] ** 2 + phi[2] ** 2)
                    + joint.twist_kappa_nm_per_rad * phi[0] ** 2)
    planet = FlatPlanet(gravity_m_s2)
    position = _vec(y, POSITION)
    heights = [planet.height(position, rot.matvec(k.attitude, r))
               for r in (k.shell_cm, k.iad_cm)]
    potential = gravity_m_s2 * (shell.mass_kg * heights[0] + iad.mass_kg * heights[1])
    return kinetic + spring + potential


def angular_momentum_3d(vehicle: Vehicle, y):
    """Total angular momentum about the inertial origin, in inertial axes [kg m^2/s]."""
    k = kinematics(vehicle, y)
    shell, iad = vehicle.aeroshell, vehicle.iad
    c = (y[16], y[17], -y[ALTITUDE])  # C in inertial axes (z down)
    total = (0.0, 0.0, 0.0)
    for body, r, omega, spin in (
            (shell, k.shell_cm, k.rates, inertia_times(shell, k.rates)),
            (iad, k.iad_cm, k.iad_rates, iad_inertia_times(k, k.iad_rates))):
        position = rot.add(c, rot.matvec(k.attitude, r))
        velocity = rot.matvec(k.attitude, rot.add(k.velocity, rot.cross(omega, r)))
        total = rot.add(total, rot.scale(body.mass_kg, rot.cross(position, velocity)),
                        rot.matvec(k.attitude, spin))
    return total


def initial_state_vector_3d(vehicle: Vehicle, initial, speed_of_sound_m_s: float) -> np.ndarray:
    """State (:data:`STATE_NAMES_3D`) at t = 0 from a case's initial conditions [SI].

    u = V cos(alpha) cos(beta), v = V sin(beta), w = V sin(alpha) cos(beta); the attitude is
    yaw 0, pitch theta, roll phi (3-2-1); the hinge phi = (0, Delta theta, Delta psi) with
    the pitch bend rate q - q' (zero on a locked hinge); the non-rolling frame starts as the
    unrolled body frame (its roll angle is phi).
    """
    from iadsim.constants import DEG

    speed = initial.mach * speed_of_sound_m_s
    alpha, beta = initial.alpha_deg * DEG, initial.beta_deg * DEG
    bend_rate = 0.0 if vehicle.rigid else (initial.q_deg_s - initial.q_iad_deg_s) * DEG
    quaternion = rot.quaternion_from_euler(0.0, initial.theta_deg * DEG, initial.phi_deg * DEG)
    return np.array([
        speed * np.cos(alpha) * np.cos(beta), speed * np.sin(beta),
        speed * np.sin(alpha) * np.cos(beta),
        initial.p_deg_s * DEG, initial.q_deg_s * DEG, initial.r_deg_s * DEG,
        0.0, bend_rate, 0.0,
        *quaternion,
        0.0, initial.delta_theta_deg * DEG, initial.delta_psi_deg * DEG,
        0.0, 0.0, initial.altitude_m,
        initial.phi_deg * DEG,
    ])


def total_alpha(velocity, xp=np):
    """atan2(|(v, w)|, u): the total angle of attack of a velocity in body axes."""
    u, v, w = velocity
    return xp.arctan2(xp.sqrt(v * v + w * w), u)
