"""The 4-DOF equations of motion against an independent derivation with Kane's method.

sympy.physics.mechanics builds the same planar system from scratch in an *inertial* frame:
generalised coordinates X_C, h_C (inertial position of the attachment point C), theta and
theta'; two rigid bodies with their mass and pitch inertia about their own centre of mass
at (x_cm, z_cm) of their own frame; gravity at each centre of mass; a generic force per
body (given in that body's axes) at that body's moment reference point P (x_P on its axis,
C itself when x_P = 0); the aerodynamic pitching moments about P plus M_R on the aeroshell
and minus M_R on the IAD.  Nothing in the reference side uses iadsim's mass matrix, its
transport terms, its frame rotations, its moment transfer or its load functions: the
aerodynamic loads fed to both sides are recomputed here from the test's own aerodynamic
model and the inertial velocity of P (v_C + omega x r_CP, in inertial components).

The reference accelerations are solved in 40-digit arithmetic (mpmath) and converted from
the inertial acceleration a of C to body-axis rates with du/dt = a.x - Q w,
dw/dt = a.z + Q u, so the measured difference is iadsim's own float64 round-off.

Inertial frame of the sympy model: N.x horizontal (downrange X), N.z down (h = -N.z
coordinate), N.y = N.z x N.x; a body pitched nose-up by theta is N rotated by theta about
N.y, which gives body x = (cos theta, sin theta) and body z = (sin theta, -cos theta) in
(X, h), the convention of iadsim.dynamics.
"""

import functools
import math
from dataclasses import dataclass, replace

import mpmath
import numpy as np
import pytest
import sympy as sp
from sympy.physics import mechanics as me

from iadsim.aero.linear import LinearAero
from iadsim.dynamics import EquationsOfMotion
from iadsim.vehicle import Body, Interface, Vehicle

#: Relative tolerance of the comparison (the brief's requirement).
RTOL = 1.0e-10
#: Number of random states per test (each with its own random vehicle).
N_STATES = 60
#: Working precision of the reference solve [decimal digits].
REFERENCE_DPS = 40


# ---------------------------------------------------------------------------------------
# Test-side models whose coefficients the test controls.


@dataclass(frozen=True)
class PolynomialAero:
    """Aerodynamics with random slopes, Mach dependence and an alpha-dependent C_mQ."""

    ca0: float
    ca2: float
    ca_mach: float
    cn1: float
    cn3: float
    cm0: float
    cm1: float
    cmq0: float
    cmq1: float
    cnq0: float = 0.0
    moment_reference_x_m: float = 0.0

    def coefficients(self, alpha_rad, mach, xp=np):
        c_a = self.ca0 + self.ca2 * alpha_rad**2 + self.ca_mach * mach
        c_n = self.cn1 * alpha_rad + self.cn3 * alpha_rad**3
        c_m = self.cm0 + self.cm1 * alpha_rad
        return c_a, c_n, c_m

    def pitch_damping(self, alpha_rad, mach, xp=np):
        return self.cmq0 + self.cmq1 * alpha_rad

    def normal_force_damping(self, alpha_rad, mach, xp=np):
        return self.cnq0 + 0.0 * alpha_rad


@dataclass(frozen=True)
class SimpleAtmosphere:
    """rho = rho0 exp(-h / H), a = a0 + slope h: simple enough to recompute here."""

    rho0: float = 0.02
    scale_height_m: float = 10_000.0
    a0_m_s: float = 240.0
    a_slope_s: float = -0.001

    def density(self, altitude_m, xp=np):
        return self.rho0 * xp.exp(-altitude_m / self.scale_height_m)

    def speed_of_sound(self, altitude_m, xp=np):
        return self.a0_m_s + self.a_slope_s * altitude_m


ZERO_AERO = LinearAero(ca_max=0.0, cn_alpha_per_rad=0.0, cm_alpha_per_rad=0.0, cmq_per_rad=0.0)


def random_aero(rng, references: bool = False) -> PolynomialAero:
    """Random coefficients; with ``references`` about a point P up to 3 m from C (either
    side) and with a C_NQ."""
    aero = PolynomialAero(
        ca0=rng.uniform(0.3, 1.8), ca2=rng.uniform(-1.0, 0.0), ca_mach=rng.uniform(-0.05, 0.05),
        cn1=rng.uniform(-0.5, 1.5), cn3=rng.uniform(-1.0, 1.0), cm0=rng.uniform(-0.02, 0.02),
        cm1=rng.uniform(-0.6, 0.1), cmq0=rng.uniform(-0.8, 0.4), cmq1=rng.uniform(-0.5, 0.5),
    )
    if not references:
        return aero
    return replace(aero, cnq0=rng.uniform(-1.0, 1.0),
                   moment_reference_x_m=rng.uniform(-3.0, 3.0))


def random_vehicle(rng, aerodynamics: bool, references: bool = False) -> Vehicle:
    """Non-paper mass properties, CM offsets with non-zero z for both bodies."""
    def body(mass, inertia, x_cm, z_cm, area, length):
        aero = random_aero(rng, references) if aerodynamics else ZERO_AERO
        return Body(mass_kg=mass, inertia_kg_m2=inertia, x_cm_m=x_cm, z_cm_m=z_cm,
                    reference_area_m2=area, reference_length_m=length, aero=aero)

    shell = body(rng.uniform(500.0, 5000.0), rng.uniform(500.0, 8000.0), rng.uniform(-1.5, 0.5),
                 rng.uniform(-0.4, 0.4), rng.uniform(5.0, 30.0), rng.uniform(2.0, 6.0))
    iad = body(rng.uniform(10.0, 400.0), rng.uniform(50.0, 1500.0), rng.uniform(-4.0, -0.5),
               rng.uniform(-0.6, 0.6), rng.uniform(30.0, 120.0), rng.uniform(6.0, 14.0))
    joint = Interface(kappa_nm_per_rad=10.0 ** rng.uniform(3.0, 7.0),
                      eta_nms_per_rad=10.0 ** rng.uniform(1.0, 4.0))
    return Vehicle(aeroshell=shell, iad=iad, interface=joint)


def random_state(rng, locked: bool = False) -> np.ndarray:
    speed = rng.uniform(80.0, 1500.0)
    alpha = rng.uniform(-0.5, 0.5)
    theta = rng.uniform(-math.pi, math.pi)
    delta_theta = rng.uniform(-0.5, 0.5)
    q_rate = rng.uniform(-2.0, 2.0)
    q_iad = q_rate if locked else rng.uniform(-2.0, 2.0)
    return np.array([speed * math.cos(alpha), speed * math.sin(alpha), q_rate, q_iad, theta,
                     theta - delta_theta, rng.uniform(5_000.0, 40_000.0), rng.uniform(-1e5, 1e5)])


# ---------------------------------------------------------------------------------------
# Independent loads, computed from the inertial velocity of C.


def body_axes(theta):
    """Unit vectors of a body's x and z axes in inertial (X, h) components."""
    return (np.array([math.cos(theta), math.sin(theta)]),
            np.array([math.sin(theta), -math.cos(theta)]))


def inertial_velocity_of_c(y) -> np.ndarray:
    x_hat, z_hat = body_axes(y[4])
    return y[0] * x_hat + y[1] * z_hat


def reference_x(body) -> float:
    return float(getattr(body.aero, "moment_reference_x_m", 0.0))


def independent_loads(vehicle: Vehicle, atmosphere: SimpleAtmosphere, y, virtual_thrust: bool):
    """(F_x, F_z) of each body in its own axes, acting at its reference point P, aero
    moments about P, inertial thrust at C."""
    v_c = inertial_velocity_of_c(y)
    speed = math.hypot(*v_c)
    density = float(atmosphere.density(y[6]))
    sound = float(atmosphere.speed_of_sound(y[6]))
    out = {}
    thrust = np.zeros(2)
    for name, body, theta, rate in (("shell", vehicle.aeroshell, y[4], y[2]),
                                    ("iad", vehicle.iad, y[5], y[3])):
        x_hat, z_hat = body_axes(theta)
        # d(x_hat)/dt = theta-dot (-sin, cos) = -rate z_hat: the velocity of P = C + x_P x_hat.
        v_p = v_c - reference_x(body) * rate * z_hat
        speed_p = math.hypot(*v_p)
        alpha = math.atan2(v_p @ z_hat, v_p @ x_hat)  # velocity of P in this body's axes
        mach = speed_p / sound
        c_a, c_n, c_m = body.aero.coefficients(alpha, mach, np)
        c_mq = body.aero.pitch_damping(alpha, mach, np)
        c_nq = body.aero.normal_force_damping(alpha, mach, np) \
            if hasattr(body.aero, "normal_force_damping") else 0.0
        qs = 0.5 * density * speed_p**2 * body.reference_area_m2
        rate_hat = rate * body.reference_length_m / (2.0 * speed_p)
        force = (-c_a * qs, -(c_n + c_nq * rate_hat) * qs)
        moment = (c_m + c_mq * rate_hat) * qs * body.reference_length_m
        out[name] = (force, moment)
        if virtual_thrust:  # cancel this body's drag: its force component along v_C
            force_inertial = force[0] * x_hat + force[1] * z_hat
            thrust -= (force_inertial @ v_c) / speed**2 * v_c
    return out, thrust


# ---------------------------------------------------------------------------------------
# Kane's-method models.

_PARAMS = sp.symbols("m1 m2 I1 I2 x1 z1 x2 z2 g kappa eta xP1 xP2")
_LOADS = sp.symbols("Fx1 Fz1 Fx2 Fz2 M1 M2 T_X T_h")


@functools.cache
def two_body_model():
    """Mass matrix and forcing of the hinged pair in (dX/dt, dh/dt, dtheta/dt, dtheta'/dt)."""
    X, h, th, thp = me.dynamicsymbols("X h theta theta_p")
    uX, uh, uq, uqp = me.dynamicsymbols("u_X u_h u_q u_qp")
    m1, m2, I1, I2, x1, z1, x2, z2, g, kappa, eta, xp1, xp2 = _PARAMS
    Fx1, Fz1, Fx2, Fz2, M1, M2, TX, Th = _LOADS

    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", [th, N.y])
    A.set_ang_vel(N, uq * N.y)
    B = N.orientnew("B", "Axis", [thp, N.y])
    B.set_ang_vel(N, uqp * N.y)
    origin = me.Point("O")
    origin.set_vel(N, 0)
    C = origin.locatenew("C", X * N.x - h * N.z)
    C.set_vel(N, uX * N.x - uh * N.z)
    G1 = C.locatenew("G1", x1 * A.x + z1 * A.z)
    G1.v2pt_theory(C, N, A)
    G2 = C.locatenew("G2", x2 * B.x + z2 * B.z)
    G2.v2pt_theory(C, N, B)
    P1 = C.locatenew("P1", xp1 * A.x)
    P1.v2pt_theory(C, N, A)
    P2 = C.locatenew("P2", xp2 * B.x)
    P2.v2pt_theory(C, N, B)
    shell = me.RigidBody("shell", G1, A, m1, (me.inertia(A, 0, I1, 0), G1))
    iad = me.RigidBody("iad", G2, B, m2, (me.inertia(B, 0, I2, 0), G2))

    m_r = -kappa * (th - thp) - eta * (uq - uqp)
    loads = [
        (G1, m1 * g * N.z),
        (G2, m2 * g * N.z),
        (P1, Fx1 * A.x + Fz1 * A.z),
        (P2, Fx2 * B.x + Fz2 * B.z),
        (C, TX * N.x - Th * N.z),
        (A, (M1 + m_r) * A.y),
        (B, (M2 - m_r) * B.y),
    ]
    kane = me.KanesMethod(N, q_ind=[X, h, th, thp], u_ind=[uX, uh, uq, uqp],
                          kd_eqs=[X.diff() - uX, h.diff() - uh, th.diff() - uq,
                                  thp.diff() - uqp])
    kane.kanes_equations([shell, iad], loads)
    plain = sp.symbols("theta theta_p u_X u_h u_q u_qp")
    swap = dict(zip((th, thp, uX, uh, uq, uqp), plain, strict=True))
    mass = me.msubs(kane.mass_matrix, swap)
    forcing = me.msubs(kane.forcing, swap)
    assert not (mass.free_symbols | forcing.free_symbols) - set(plain) - set(_PARAMS) \
        - set(_LOADS)
    args = (*plain, *_PARAMS, *_LOADS)
    return (sp.lambdify(args, mass, modules="mpmath"),
            sp.lambdify(args, forcing, modules="mpmath"))


@functools.cache
def locked_model():
    """One rigid body with the pair's combined mass properties, locked at a fixed Delta theta.

    The combined centre of mass and inertia are built here from the two bodies (the IAD's
    frame is the aeroshell's rotated by -Delta theta about y); gravity acts at the combined
    centre of mass; each body's force at C is given in its own axes; the two aerodynamic
    moments add (M_R is internal).
    """
    X, h, th = me.dynamicsymbols("X h theta")
    uX, uh, uq = me.dynamicsymbols("u_X u_h u_q")
    m1, m2, I1, I2, x1, z1, x2, z2, g, _, _, xp1, xp2 = _PARAMS
    Fx1, Fz1, Fx2, Fz2, M1, M2, TX, Th = _LOADS
    dth = sp.Symbol("delta_theta")

    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", [th, N.y])
    A.set_ang_vel(N, uq * N.y)
    B = A.orientnew("B", "Axis", [-dth, A.y])  # theta' = theta - Delta theta
    r1 = x1 * A.x + z1 * A.z
    r2 = (x2 * B.x + z2 * B.z).express(A)
    total = m1 + m2
    r_c = (m1 * r1 + m2 * r2) / total
    d1, d2 = r1 - r_c, r2 - r_c
    inertia_c = I1 + I2 + m1 * d1.dot(d1) + m2 * d2.dot(d2)

    origin = me.Point("O")
    origin.set_vel(N, 0)
    C = origin.locatenew("C", X * N.x - h * N.z)
    C.set_vel(N, uX * N.x - uh * N.z)
    G = C.locatenew("G", r_c)
    G.v2pt_theory(C, N, A)
    P1 = C.locatenew("P1", xp1 * A.x)
    P1.v2pt_theory(C, N, A)
    P2 = C.locatenew("P2", xp2 * B.x)
    P2.v2pt_theory(C, N, A)  # B is fixed in A
    pair = me.RigidBody("pair", G, A, total, (me.inertia(A, 0, inertia_c, 0), G))
    loads = [
        (G, total * g * N.z),
        (P1, Fx1 * A.x + Fz1 * A.z),
        (P2, Fx2 * B.x + Fz2 * B.z),
        (C, TX * N.x - Th * N.z),
        (A, (M1 + M2) * A.y),
    ]
    kane = me.KanesMethod(N, q_ind=[X, h, th], u_ind=[uX, uh, uq],
                          kd_eqs=[X.diff() - uX, h.diff() - uh, th.diff() - uq])
    kane.kanes_equations([pair], loads)
    plain = sp.symbols("theta u_X u_h u_q")
    swap = dict(zip((th, uX, uh, uq), plain, strict=True))
    mass = me.msubs(kane.mass_matrix, swap)
    forcing = me.msubs(kane.forcing, swap)
    args = (*plain, dth, *_PARAMS, *_LOADS)
    return (sp.lambdify(args, mass, modules="mpmath"),
            sp.lambdify(args, forcing, modules="mpmath"))


def parameter_values(vehicle: Vehicle, gravity_m_s2: float):
    s, i = vehicle.aeroshell, vehicle.iad
    return (s.mass_kg, i.mass_kg, s.inertia_kg_m2, i.inertia_kg_m2, s.x_cm_m, s.z_cm_m,
            i.x_cm_m, i.z_cm_m, gravity_m_s2, vehicle.interface.kappa_nm_per_rad,
            vehicle.interface.eta_nms_per_rad, reference_x(s), reference_x(i))


def load_values(loads, thrust):
    (f1, m1), (f2, m2) = loads["shell"], loads["iad"]
    return (f1[0], f1[1], f2[0], f2[1], m1, m2, thrust[0], thrust[1])


def body_rates_from_inertial(y, a_x, a_h):
    """du/dt = a.x - Q w, dw/dt = a.z + Q u (a: inertial acceleration of C), in mpmath."""
    theta = mpmath.mpf(float(y[4]))
    x_hat = (mpmath.cos(theta), mpmath.sin(theta))
    z_hat = (mpmath.sin(theta), -mpmath.cos(theta))
    u, w, q = (mpmath.mpf(float(v)) for v in y[:3])
    du = a_x * x_hat[0] + a_h * x_hat[1] - q * w
    dw = a_x * z_hat[0] + a_h * z_hat[1] + q * u
    return du, dw


def reference_accelerations(vehicle, gravity_m_s2, y, loads, thrust):
    mass_fn, forcing_fn = two_body_model()
    with mpmath.workdps(REFERENCE_DPS):
        v_c = inertial_velocity_of_c(y)
        # Generalised speeds of the Kane model: inertial velocity of C, theta-dot, theta'-dot.
        args = [mpmath.mpf(float(v)) for v in (y[4], y[5], v_c[0], v_c[1], y[2], y[3],
                                                *parameter_values(vehicle, gravity_m_s2),
                                                *load_values(loads, thrust))]
        solution = mpmath.lu_solve(mass_fn(*args), forcing_fn(*args))
        du, dw = body_rates_from_inertial(y, solution[0], solution[1])
        return np.array([float(du), float(dw), float(solution[2]), float(solution[3])])


def reference_locked_accelerations(vehicle, gravity_m_s2, y, loads, thrust):
    mass_fn, forcing_fn = locked_model()
    with mpmath.workdps(REFERENCE_DPS):
        v_c = inertial_velocity_of_c(y)
        args = [mpmath.mpf(float(v)) for v in (y[4], v_c[0], v_c[1], y[2], y[4] - y[5],
                                                *parameter_values(vehicle, gravity_m_s2),
                                                *load_values(loads, thrust))]
        solution = mpmath.lu_solve(mass_fn(*args), forcing_fn(*args))
        du, dw = body_rates_from_inertial(y, solution[0], solution[1])
        return np.array([float(du), float(dw), float(solution[2])])


def relative_errors(actual, reference):
    """|error| of each component over the norm of its block, (du, dw) or (dQ, dQ').

    Per block rather than per component: a rate can be small through cancellation (one
    state here has dQ'/dt a thousandth of dQ/dt), where a per-component ratio would measure
    the cancellation, not the equations.  The units within a block agree.
    """
    error = np.abs(np.asarray(actual, dtype=float) - reference)
    translational = np.linalg.norm(reference[:2])
    rotational = np.linalg.norm(reference[2:])
    return error / np.array([translational, translational] + [rotational] * (len(error) - 2))


# ---------------------------------------------------------------------------------------
# Tests.

SCENARIOS = {
    # name: (aerodynamics on, virtual thrust on, coefficients about points P away from C)
    "spring-damper-gravity-only": (False, False, False),
    "aero-spring-damper-gravity": (True, False, False),
    "aero-with-virtual-thrust": (True, True, False),
    "aero-about-reference-points": (True, False, True),
    "aero-about-reference-points-with-virtual-thrust": (True, True, True),
}


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_accelerations_match_kane_derivation(scenario):
    aerodynamics, thrust_on, references = SCENARIOS[scenario]
    rng = np.random.default_rng(20240611 + len(scenario))
    atmosphere = SimpleAtmosphere()
    worst = 0.0
    for _ in range(N_STATES):
        vehicle = random_vehicle(rng, aerodynamics, references)
        gravity = rng.uniform(1.0, 10.0)
        y = random_state(rng)
        eom = EquationsOfMotion(vehicle, atmosphere, gravity, thrust_on)
        loads, thrust = independent_loads(vehicle, atmosphere, y, thrust_on)
        if not aerodynamics:
            assert all(v == 0.0 for v in load_values(loads, thrust))
        expected = reference_accelerations(vehicle, gravity, y, loads, thrust)
        error = relative_errors(eom.accelerations(y), expected)
        worst = max(worst, float(error.max()))
        assert np.all(error < RTOL), (scenario, y, error)
    print(f"{scenario}: max relative error vs Kane = {worst:.2e}")


def test_state_derivative_kinematic_rows():
    """d(theta, theta')/dt = (Q, Q'); d(h, X)/dt from the inertial velocity of C."""
    rng = np.random.default_rng(7)
    atmosphere = SimpleAtmosphere()
    for _ in range(N_STATES):
        vehicle = random_vehicle(rng, aerodynamics=True)
        y = random_state(rng)
        dydt = EquationsOfMotion(vehicle, atmosphere, 3.71, False)(0.0, y)
        v_c = inertial_velocity_of_c(y)
        np.testing.assert_allclose(dydt[4:], [y[2], y[3], v_c[1], v_c[0]], rtol=1e-13,
                                   atol=1e-12)


def moment_about_c(force, moment_p, x_p, ex, ez):
    """M_C = M_P + (r_CP x F)_y in inertial (X, h) components: N = (X, 0, -h) gives
    (r x F)_y = r_X F_h - r_h F_X."""
    r = x_p * ex
    f = force[0] * ex + force[1] * ez
    return moment_p + r[0] * f[1] - r[1] * f[0]


@pytest.mark.parametrize("references", [False, True], ids=["about-c", "about-p"])
def test_loads_of_iadsim_match_independent_loads(references):
    """Localises a failure of the test above: the load terms themselves (aeroshell axes)."""
    rng = np.random.default_rng(11)
    atmosphere = SimpleAtmosphere()
    for _ in range(N_STATES):
        vehicle = random_vehicle(rng, aerodynamics=True, references=references)
        y = random_state(rng)
        loads = EquationsOfMotion(vehicle, atmosphere, 0.0, True).loads(y)
        mine, thrust = independent_loads(vehicle, atmosphere, y, True)
        x_hat, z_hat = body_axes(y[4])
        x_iad, z_iad = body_axes(y[5])
        # Each force to inertial components, for comparison in a common frame.
        def inertial(force, ex, ez):
            return force[0] * ex + force[1] * ez

        np.testing.assert_allclose(inertial(loads.aero_force, x_hat, z_hat),
                                   inertial(mine["shell"][0], x_hat, z_hat), rtol=1e-12)
        np.testing.assert_allclose(inertial(loads.iad_aero_force, x_hat, z_hat),
                                   inertial(mine["iad"][0], x_iad, z_iad), rtol=1e-12)
        expected = [moment_about_c(*mine["shell"], reference_x(vehicle.aeroshell), x_hat,
                                   z_hat),
                    moment_about_c(*mine["iad"], reference_x(vehicle.iad), x_iad, z_iad)]
        np.testing.assert_allclose([loads.aero_moment, loads.iad_aero_moment], expected,
                                   rtol=1e-12)
        total_thrust = inertial(loads.thrust_force, x_hat, z_hat) + inertial(
            loads.iad_thrust_force, x_hat, z_hat)
        np.testing.assert_allclose(total_thrust, thrust, rtol=1e-10,
                                   atol=1e-12 * np.abs(thrust).max())


def test_locked_hinge_matches_single_rigid_body():
    """vehicle.locked(): Kane's model of one body with the pair's combined mass properties."""
    rng = np.random.default_rng(99)
    atmosphere = SimpleAtmosphere()
    worst = 0.0
    for k in range(N_STATES):
        thrust_on = bool(k % 2)
        vehicle = random_vehicle(rng, aerodynamics=True, references=k >= N_STATES // 2).locked()
        gravity = rng.uniform(1.0, 10.0)
        y = random_state(rng, locked=True)
        eom = EquationsOfMotion(vehicle, atmosphere, gravity, thrust_on)
        loads, thrust = independent_loads(vehicle, atmosphere, y, thrust_on)
        expected = reference_locked_accelerations(vehicle, gravity, y, loads, thrust)
        du, dw, dq, dq_iad = eom.accelerations(y)
        error = relative_errors([du, dw, dq], expected)
        worst = max(worst, float(error.max()))
        assert np.all(error < RTOL), (y, error)
        assert dq_iad == pytest.approx(dq, rel=1e-14)
    print(f"locked: max relative error vs Kane = {worst:.2e}")


def test_locked_hinge_differs_from_free_pair():
    """Discrimination: with a soft hinge the free pair's dQ/dt is not the locked one."""
    rng = np.random.default_rng(5)
    vehicle = random_vehicle(rng, aerodynamics=True)
    y = random_state(rng, locked=True)
    atmosphere = SimpleAtmosphere()
    free = EquationsOfMotion(vehicle, atmosphere, 3.71, False).accelerations(y)
    locked = EquationsOfMotion(vehicle.locked(), atmosphere, 3.71, False).accelerations(y)
    assert abs(free[2] - locked[2]) > 1e-3 * abs(locked[2])
