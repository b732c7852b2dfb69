"""The 3-D equations of motion against an independent derivation with Kane's method.

sympy.physics.mechanics builds the hinged pair from scratch in the inertial frame N
(x downrange, y crossrange, z down; uniform gravity along +N.z):

* coordinates: the position of the hinge point C in N, the aeroshell quaternion (frame B
  by ``orient_quaternion``; its kinematic equations are the Hamilton product
  dq/dt = q (x) (0, omega) / 2 of ``sympy.Quaternion``), the free components of the hinge
  rotation vector phi;
* generalised speeds: the velocity of C in B axes, B's angular velocity in B axes and the
  rates dphi/dt of the free hinge components (iadsim's speeds, so the accelerations are
  compared one to one);
* two rigid bodies with their mass, CM offset (x, y, z) in their own axes and axisymmetric
  inertia diag(I_x, I_t, I_t) about their own CM; gravity at each CM; each body's
  aerodynamic force at C and its moment about C on that body (given in the body's own
  axes); the virtual thrust at C (inertial components); the hinge spring-damper added to
  the forcing as the generalised forces -kappa phi_j - eta dphi_j on the phi rows.

The IAD frame I is oriented from B by a direction-cosine matrix D = I.dcm(B) and turns
relative to B with omega_rel = W dphi/dt (I axes), both given to Kane's method as generic
time functions: the derivation needs their time derivatives only as dD/dt = -[omega_rel]x D
(a property of any rotation matrix) and dW/dt.  Their values come from a separate symbolic
computation: D = exp([phi]x) by Rodrigues' formula, omega_rel read off the skew matrix
D d(D^T)/dt that sympy differentiates, W its Jacobian in dphi/dt and dW/dt its derivative
along phi.  (Substituting those expressions into the Kane derivation directly, with
``orient_explicit`` on the Rodrigues matrix of phi(t), gave the same accelerations to the
last bit at three random states when this test was written, but that derivation takes
about a minute instead of one second.)  Nothing in the
reference side uses iadsim's mass matrix, inertia remainders, J_r series, frame rotations
or load functions: the aerodynamic loads are recomputed here from the test's own model,
with the velocity of C and the body rates of each body in its own axes taken from the
sympy kinematics.

The reference accelerations are solved in 40-digit arithmetic (mpmath), so the measured
difference is iadsim's float64 round-off.  A twist-locked hinge (``Interface.twist_free``
false) is a separate Kane model with phi_x = 0 and no dphi_x speed; a rigid vehicle
(``Vehicle.rigid``) one with phi a constant (non-zero here) and no hinge speeds.

Comparison: the state derivative in blocks (dv/dt, domega/dt, d2phi/dt2, dq/dt, dphi/dt,
d(position)/dt, d(roll_nr)/dt), each component's error over the largest magnitude in its
block; 1e-10 for the accelerations, 1e-13 for the kinematic rows.  About 10 s of CPU.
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
from iadsim.atmosphere import mars_exponential
from iadsim.dynamics3d import STATE_NAMES_3D, EquationsOfMotion3D, kinematics
from iadsim.presets import paper_aero, paper_vehicle
from iadsim.vehicle import Body, Interface, Vehicle

#: Relative tolerance of the accelerations (the issue's requirement).
RTOL = 1.0e-10
#: Relative tolerance of the kinematic rows (quaternion, hinge, position and roll rates).
KINEMATIC_RTOL = 1.0e-13
#: Random states per scenario (each with its own random vehicle).
N_STATES = 30
#: Working precision of the reference solve [decimal digits].
REFERENCE_DPS = 40

#: Hinge components that are coordinates in each Kane model.
HINGES = {"free": (0, 1, 2), "locked": (1, 2), "rigid": ()}


# ---------------------------------------------------------------------------------------
# Test-side models whose coefficients the test controls.


@dataclass(frozen=True)
class RollingAero:
    """Random polynomial coefficients at the total angle of attack, with Mach dependence,
    an alpha-dependent C_mQ and C_NQ, roll damping and a moment reference point."""

    ca0: float
    ca2: float
    ca_mach: float
    cn1: float
    cn3: float
    cm0: float
    cm1: float
    cmq0: float
    cmq2: float
    cnq0: float
    cnq2: float
    clp_per_rad: float
    moment_reference_x_m: float

    def coefficients(self, alpha_rad, mach, xp=np):
        c_a = self.ca0 + self.ca2 * alpha_rad**2 + self.ca_mach * mach
        c_n = self.cn1 * alpha_rad + self.cn3 * alpha_rad**3
        c_m = self.cm0 + self.cm1 * alpha_rad
        return c_a, c_n, c_m

    def pitch_damping(self, alpha_rad, mach, xp=np):
        return self.cmq0 + self.cmq2 * alpha_rad**2

    def normal_force_damping(self, alpha_rad, mach, xp=np):
        return self.cnq0 + self.cnq2 * alpha_rad**2


@dataclass(frozen=True)
class SimpleAtmosphere:
    """rho = rho0 exp(-h / H), a = a0 + slope h."""

    rho0: float = 0.02
    scale_height_m: float = 10_000.0
    a0_m_s: float = 240.0
    a_slope_s: float = -0.001

    def density(self, altitude_m, xp=np):
        return self.rho0 * xp.exp(-altitude_m / self.scale_height_m)

    def speed_of_sound(self, altitude_m, xp=np):
        return self.a0_m_s + self.a_slope_s * altitude_m


ZERO_AERO = LinearAero(ca_max=0.0, cn_alpha_per_rad=0.0, cm_alpha_per_rad=0.0, cmq_per_rad=0.0)


def random_rolling_aero(rng) -> RollingAero:
    return RollingAero(
        ca0=rng.uniform(0.3, 1.8), ca2=rng.uniform(-1.0, 0.0), ca_mach=rng.uniform(-0.05, 0.05),
        cn1=rng.uniform(-0.5, 1.5), cn3=rng.uniform(-1.0, 1.0), cm0=rng.uniform(-0.02, 0.02),
        cm1=rng.uniform(-0.6, 0.1), cmq0=rng.uniform(-0.8, 0.4), cmq2=rng.uniform(-0.5, 0.5),
        cnq0=rng.uniform(-1.0, 1.0), cnq2=rng.uniform(-1.0, 1.0),
        clp_per_rad=rng.uniform(-0.3, 0.05), moment_reference_x_m=rng.uniform(-3.0, 3.0))


def random_linear_aero(rng) -> LinearAero:
    """iadsim's own linear model (no roll damping) about a random reference point."""
    return LinearAero(ca_max=rng.uniform(0.3, 1.8), cn_alpha_per_rad=rng.uniform(-0.5, 1.5),
                      cm_alpha_per_rad=rng.uniform(-0.6, 0.1), cmq_per_rad=rng.uniform(-0.8, 0.4),
                      cmq_alpha2_per_rad3=rng.uniform(-0.5, 0.5),
                      cmq_alpha4_per_rad5=rng.uniform(-0.5, 0.5),
                      cnq_per_rad=rng.uniform(-1.0, 1.0),
                      moment_reference_x_m=rng.uniform(-3.0, 3.0))


def random_vehicle(rng, aero: str, hinge: str) -> Vehicle:
    """Non-paper mass properties with CM offsets in y and z for both bodies."""
    def body(mass, inertia, roll_inertia, x_cm, y_cm, z_cm, area, length):
        model = {"rolling": random_rolling_aero, "linear": random_linear_aero,
                 "none": lambda _: ZERO_AERO}[aero](rng)
        return Body(mass_kg=mass, inertia_kg_m2=inertia, x_cm_m=x_cm, z_cm_m=z_cm,
                    reference_area_m2=area, reference_length_m=length, aero=model,
                    roll_inertia_kg_m2=roll_inertia, y_cm_m=y_cm)

    shell = body(rng.uniform(500.0, 5000.0), rng.uniform(500.0, 8000.0),
                 rng.uniform(300.0, 9000.0), rng.uniform(-1.5, 0.5), rng.uniform(-0.3, 0.3),
                 rng.uniform(-0.4, 0.4), rng.uniform(5.0, 30.0), rng.uniform(2.0, 6.0))
    iad = body(rng.uniform(10.0, 400.0), rng.uniform(50.0, 1500.0), rng.uniform(50.0, 3000.0),
               rng.uniform(-4.0, -0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.6, 0.6),
               rng.uniform(30.0, 120.0), rng.uniform(6.0, 14.0))
    joint = Interface(kappa_nm_per_rad=10.0 ** rng.uniform(3.0, 7.0),
                      eta_nms_per_rad=10.0 ** rng.uniform(1.0, 4.0),
                      twist_free=hinge == "free",
                      twist_kappa_nm_per_rad=10.0 ** rng.uniform(2.0, 6.0),
                      twist_eta_nms_per_rad=10.0 ** rng.uniform(1.0, 3.5))
    return Vehicle(aeroshell=shell, iad=iad, interface=joint, rigid=hinge == "rigid")


def paper_like_vehicle(rng, hinge: str) -> Vehicle:
    """The paper's mass properties and Table 2 aerodynamics (stable C_mQ) with roll
    inertias, CM offsets off the axis and reference points moved off C."""
    base = paper_vehicle("stable")
    shell = replace(base.aeroshell, roll_inertia_kg_m2=3400.0, y_cm_m=0.05, z_cm_m=-0.08,
                    aero=replace(paper_aero("aeroshell", "stable"), moment_reference_x_m=0.7))
    iad = replace(base.iad, roll_inertia_kg_m2=588.0, y_cm_m=-0.03, z_cm_m=0.12,
                  aero=replace(paper_aero("iad", "stable"), moment_reference_x_m=-1.2))
    joint = Interface(kappa_nm_per_rad=10.0 ** rng.uniform(3.0, 6.0),
                      eta_nms_per_rad=10.0 ** rng.uniform(1.0, 3.0), twist_free=hinge == "free",
                      twist_kappa_nm_per_rad=2.0e4, twist_eta_nms_per_rad=300.0)
    return Vehicle(aeroshell=shell, iad=iad, interface=joint, rigid=hinge == "rigid")


def random_state(rng, hinge: str) -> np.ndarray:
    """All of (u, v, w), (p, q, r), dphi, phi non-zero where the hinge allows them; a
    quaternion of random norm in half of the draws; |phi| >= 0.05 (Rodrigues' sin t / t)."""
    speed = rng.uniform(80.0, 1500.0)
    alpha_t = rng.uniform(0.02, 0.6)
    roll = rng.uniform(-math.pi, math.pi)
    velocity = speed * np.array([math.cos(alpha_t), math.sin(alpha_t) * math.sin(roll),
                                 math.sin(alpha_t) * math.cos(roll)])
    rates = rng.uniform(-2.0, 2.0, 3)
    quaternion = rng.normal(size=4)
    quaternion /= np.linalg.norm(quaternion)
    if rng.uniform() < 0.5:
        quaternion *= rng.uniform(0.8, 1.25)
    bend = rng.uniform(0.05, 0.5) * np.array([math.cos(a := rng.uniform(0, 2 * math.pi)),
                                              math.sin(a)])
    phi = np.array([rng.uniform(-0.3, 0.3), *bend])
    phi_rate = np.array([rng.uniform(-3.0, 3.0), *rng.uniform(-2.0, 2.0, 2)])
    if hinge == "locked":
        phi[0] = phi_rate[0] = 0.0
    if hinge == "rigid":
        phi_rate[:] = 0.0
    position = [rng.uniform(-1e5, 1e5), rng.uniform(-1e4, 1e4), rng.uniform(5_000.0, 40_000.0)]
    return np.array([*velocity, *rates, *phi_rate, *quaternion, *phi, *position,
                     rng.uniform(-math.pi, math.pi)])


# ---------------------------------------------------------------------------------------
# Symbolic kinematics of the rotation vector and the quaternion.

_PHI = sp.symbols("phi_x phi_y phi_z")
_PHI_RATE = sp.symbols("phi_x_dot phi_y_dot phi_z_dot")
_QUATERNION = sp.symbols("q0:4")
_RATES = sp.symbols("p q r")


def skew(a):
    return sp.Matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


@functools.cache
def rotation_vector_kinematics():
    """D(phi) = exp([phi]x), W(phi) with omega_rel = W dphi/dt (I axes), dW/dphi_k.

    D by Rodrigues' formula; omega_rel from [omega_rel]x = D d(D^T)/dt (the angular
    velocity, in I components, of I relative to B when D maps B components to I ones),
    differentiated by sympy with phi a function of time.
    """
    t = me.dynamicsymbols._t
    phi_t = me.dynamicsymbols("phi_x phi_y phi_z")
    phi = sp.Matrix(phi_t)
    angle = sp.sqrt(phi.dot(phi))
    rodrigues = sp.eye(3) + sp.sin(angle) / angle * skew(phi) \
        + (1 - sp.cos(angle)) / angle**2 * skew(phi) ** 2
    omega_skew = rodrigues * rodrigues.T.diff(t)
    omega = sp.Matrix([omega_skew[2, 1], omega_skew[0, 2], omega_skew[1, 0]])
    plain = {**{f.diff(t): s for f, s in zip(phi_t, _PHI_RATE, strict=True)},
             **dict(zip(phi_t, _PHI, strict=True))}
    omega = me.msubs(omega, plain)
    rodrigues = me.msubs(rodrigues, plain)
    omega_skew = me.msubs(omega_skew, plain)
    jacobian = omega.jacobian(_PHI_RATE)
    derivatives = [jacobian.diff(s) for s in _PHI]
    return (sp.lambdify([_PHI], rodrigues, modules="mpmath", cse=True),
            sp.lambdify([_PHI], jacobian, modules="mpmath", cse=True),
            sp.lambdify([_PHI], derivatives, modules="mpmath", cse=True),
            sp.lambdify([_PHI, _PHI_RATE], omega_skew + omega_skew.T, modules="mpmath"))


@functools.cache
def quaternion_kinematics():
    """R(q) = N.dcm(B) of sympy's ``orient_quaternion`` and dq/dt = q (x) (0, omega) / 2."""
    n, b = me.ReferenceFrame("N"), me.ReferenceFrame("B")
    b.orient_quaternion(n, _QUATERNION)
    product = sp.Quaternion(*_QUATERNION) * sp.Quaternion(0, *_RATES)
    rate = sp.Matrix([product.a, product.b, product.c, product.d]) / 2
    return (sp.lambdify([_QUATERNION], n.dcm(b), modules="mpmath"),
            sp.lambdify([_QUATERNION, _RATES], rate, modules="mpmath"))


# ---------------------------------------------------------------------------------------
# Kane's-method models.

_MASS = sp.symbols("m_s Ix_s It_s x_s y_s z_s m_i Ix_i It_i x_i y_i z_i g")
_SPRING = sp.symbols("kappa_t eta_t kappa eta")
#: Aeroshell force and moment about C (B axes), IAD force and moment about C (I axes),
#: thrust at C (N axes).
_LOADS = sp.symbols("Fs0:3 Ms0:3 Fi0:3 Mi0:3 T0:3")
_SPEEDS = sp.symbols("u v w p_ q_ r_")
_DCM = sp.symbols("d0:3(0:3)")


@functools.cache
def kane_model(hinge: str):
    """Mass matrix and forcing of the pair in the speeds (v_C^B, omega^B, free dphi/dt)."""
    free = HINGES[hinge]
    t = me.dynamicsymbols._t
    quaternion = me.dynamicsymbols("q0:4")
    position = me.dynamicsymbols("x_N y_N z_N")
    velocity = me.dynamicsymbols("u v w")
    rates = me.dynamicsymbols("p q r")
    phi = [me.dynamicsymbols(f"phi_{'xyz'[j]}") for j in free]
    phi_rate = [me.dynamicsymbols(f"phi_{'xyz'[j]}_dot") for j in free]
    dcm = sp.Matrix(3, 3, lambda a, b: me.dynamicsymbols(f"d{a}{b}"))
    jac = sp.Matrix(3, len(free), lambda a, b: me.dynamicsymbols(f"w{a}{b}"))
    m_s, ix_s, it_s, x_s, y_s, z_s, m_i, ix_i, it_i, x_i, y_i, z_i, g = _MASS
    fs, ms, fi, mi, thrust = (sp.Matrix(_LOADS[3 * k:3 * k + 3]) for k in range(5))

    N = me.ReferenceFrame("N")
    B = me.ReferenceFrame("B")
    B.orient_quaternion(N, quaternion)
    B.set_ang_vel(N, rates[0] * B.x + rates[1] * B.y + rates[2] * B.z)
    I = me.ReferenceFrame("I")  # noqa: E741 -- the IAD frame
    I.orient_explicit(B, dcm.T)  # I.dcm(B) = dcm (orient_explicit takes B.dcm(I))
    omega_rel = jac * sp.Matrix(phi_rate) if free else sp.zeros(3, 1)
    I.set_ang_vel(B, omega_rel[0] * I.x + omega_rel[1] * I.y + omega_rel[2] * I.z)

    def vec(frame, c):
        return c[0] * frame.x + c[1] * frame.y + c[2] * frame.z

    origin = me.Point("O")
    origin.set_vel(N, 0)
    C = origin.locatenew("C", vec(N, position))
    C.set_vel(N, vec(B, velocity))
    g_s = C.locatenew("G_s", x_s * B.x + y_s * B.y + z_s * B.z)
    g_s.v2pt_theory(C, N, B)
    g_i = C.locatenew("G_i", x_i * I.x + y_i * I.y + z_i * I.z)
    g_i.v2pt_theory(C, N, I)
    shell = me.RigidBody("shell", g_s, B, m_s, (me.inertia(B, ix_s, it_s, it_s), g_s))
    iad = me.RigidBody("iad", g_i, I, m_i, (me.inertia(I, ix_i, it_i, it_i), g_i))
    loads = [(g_s, m_s * g * N.z), (g_i, m_i * g * N.z),
             (C, vec(B, fs) + vec(I, fi) + vec(N, thrust)),
             (B, vec(B, ms)), (I, vec(I, mi))]

    product = sp.Quaternion(*quaternion) * sp.Quaternion(0, *rates)
    velocity_n = C.vel(N).express(N)
    kd_eqs = [quaternion[0].diff(t) - product.a / 2, quaternion[1].diff(t) - product.b / 2,
              quaternion[2].diff(t) - product.c / 2, quaternion[3].diff(t) - product.d / 2]
    kd_eqs += [x.diff(t) - velocity_n.dot(e) for x, e in zip(position, (N.x, N.y, N.z),
                                                              strict=True)]
    kd_eqs += [f.diff(t) - s for f, s in zip(phi, phi_rate, strict=True)]
    kane = me.KanesMethod(N, q_ind=[*quaternion, *position, *phi],
                          u_ind=[*velocity, *rates, *phi_rate], kd_eqs=kd_eqs)
    kane.kanes_equations([shell, iad], loads)

    # Plain symbols for everything; first the derivatives of D and W.
    jac_rate = sp.Matrix(3, len(free), lambda a, b: sp.Symbol(f"wdot{a}{b}"))
    dcm_plain = sp.Matrix(3, 3, _DCM)
    jac_plain = sp.Matrix(3, len(free), lambda a, b: sp.Symbol(f"w{a}{b}"))
    rate_plain = sp.symbols([f"phi_{'xyz'[j]}_dot" for j in free])
    phi_plain = [_PHI[j] for j in free]
    omega_plain = jac_plain * sp.Matrix(rate_plain) if free else sp.zeros(3, 1)
    dcm_rate = -skew(omega_plain) * dcm_plain  # d(I.dcm(B))/dt
    derivatives = {**{dcm[a, b].diff(t): dcm_rate[a, b] for a in range(3) for b in range(3)},
                   **{jac[a, b].diff(t): jac_rate[a, b] for a in range(3)
                      for b in range(len(free))}}
    plain = {**dict(zip(quaternion, _QUATERNION, strict=True)),
             **dict(zip([*velocity, *rates], _SPEEDS, strict=True)),
             **dict(zip(phi, phi_plain, strict=True)),
             **dict(zip(phi_rate, rate_plain, strict=True)),
             **{dcm[a, b]: dcm_plain[a, b] for a in range(3) for b in range(3)},
             **{jac[a, b]: jac_plain[a, b] for a in range(3) for b in range(len(free))}}
    mass = me.msubs(me.msubs(kane.mass_matrix, derivatives), plain)
    forcing = me.msubs(me.msubs(kane.forcing, derivatives), plain)

    # The hinge spring-damper: generalised forces on the phi rows.
    kappa_t, eta_t, kappa, eta = _SPRING
    for row, (j, angle, rate) in enumerate(zip(free, phi_plain, rate_plain, strict=True)):
        k, e = (kappa_t, eta_t) if j == 0 else (kappa, eta)
        forcing[6 + row] += -k * angle - e * rate

    args = (_QUATERNION, _SPEEDS, phi_plain, rate_plain, _DCM, list(jac_plain),
            list(jac_rate), _MASS, _SPRING, _LOADS)
    allowed = set().union(*(set(a) for a in args))
    assert not (mass.free_symbols | forcing.free_symbols) - allowed
    assert not me.find_dynamicsymbols(mass) | me.find_dynamicsymbols(forcing)
    return (sp.lambdify(args, mass, modules="mpmath", cse=True),
            sp.lambdify(args, forcing, modules="mpmath", cse=True))


# ---------------------------------------------------------------------------------------
# Independent loads.


def body_load(body: Body, density: float, sound: float, velocity, rates):
    """Force and moment about C of one body in its own axes, from the velocity of C and
    the body's rates in those axes (the model's coefficients at P's total alpha)."""
    model = body.aero
    x_p = float(getattr(model, "moment_reference_x_m", 0.0))
    p, q, r = rates
    v_p = np.array([velocity[0], velocity[1] + r * x_p, velocity[2] - q * x_p])
    crossflow = math.hypot(v_p[1], v_p[2])
    alpha_t = math.atan2(crossflow, v_p[0])
    speed = float(np.linalg.norm(v_p))
    e_y, e_z = v_p[1] / crossflow, v_p[2] / crossflow
    mach = speed / sound
    c_a, c_n, c_m = (float(c) for c in model.coefficients(alpha_t, mach, np))
    c_mq = float(model.pitch_damping(alpha_t, mach, np))
    c_nq = float(model.normal_force_damping(alpha_t, mach, np)) \
        if hasattr(model, "normal_force_damping") else 0.0
    c_lp = float(getattr(model, "clp_per_rad", 0.0))
    qs = 0.5 * density * speed**2 * body.reference_area_m2
    d = body.reference_length_m
    p_hat, q_hat, r_hat = (x * d / (2.0 * speed) for x in (p, q, r))
    force = qs * np.array([-c_a, -c_n * e_y + c_nq * r_hat, -c_n * e_z - c_nq * q_hat])
    moment_p = qs * d * np.array([c_lp * p_hat, c_m * e_z + c_mq * q_hat,
                                  -c_m * e_y + c_mq * r_hat])
    return force, moment_p + np.cross([x_p, 0.0, 0.0], force)


def mp_vector(values):
    return [mpmath.mpf(float(v)) for v in values]


def to_float(matrix) -> np.ndarray:
    return np.array(matrix.tolist(), dtype=float)


@dataclass
class Reference:
    """The reference state derivative and the loads that went into it."""

    derivative: np.ndarray
    shell_load: tuple  # (force, moment about C), B axes
    iad_load: tuple  # (force, moment about C), I axes
    thrust: np.ndarray  # N axes
    dcm: np.ndarray  # I.dcm(B)
    attitude: np.ndarray  # N.dcm(B) at q / |q|


def reference_derivative(vehicle: Vehicle, atmosphere, gravity: float, thrust_on: bool,
                         y) -> Reference:
    hinge = "rigid" if vehicle.rigid else ("free" if vehicle.interface.twist_free else "locked")
    free = HINGES[hinge]
    shell, iad, joint = vehicle.aeroshell, vehicle.iad, vehicle.interface
    rodrigues, jacobian, jacobian_derivatives, _ = rotation_vector_kinematics()
    attitude_fn, quaternion_rate_fn = quaternion_kinematics()
    mass_fn, forcing_fn = kane_model(hinge)
    with mpmath.workdps(REFERENCE_DPS):
        velocity, rates = mp_vector(y[0:3]), mp_vector(y[3:6])
        phi, phi_rate = mp_vector(y[13:16]), mp_vector(y[6:9])
        quaternion = mp_vector(y[9:13])
        norm = mpmath.sqrt(sum(x * x for x in quaternion))
        unit = [x / norm for x in quaternion]
        dcm = rodrigues(phi)
        w_full = jacobian(phi)
        w_rate_full = sum((d * r for d, r in zip(jacobian_derivatives(phi), phi_rate,
                                                  strict=True)), mpmath.zeros(3, 3))
        # The columns of the free hinge components (phi_x = dphi_x = 0 when locked).
        w = [[w_full[a, j] for j in free] for a in range(3)]
        w_rate = [[w_rate_full[a, j] for j in free] for a in range(3)]
        rate_free = [phi_rate[j] for j in free]
        omega_rel = mpmath.matrix([sum((w[a][k] * rate_free[k] for k in range(len(free))),
                                       mpmath.mpf(0)) for a in range(3)])
        attitude = attitude_fn(unit)

        # Loads, from each body's velocity of C and angular velocity in its own axes.
        altitude = float(y[18])
        density = float(atmosphere.density(altitude))
        sound = float(atmosphere.speed_of_sound(altitude))
        velocity_i = dcm * mpmath.matrix(velocity)
        rates_i = dcm * mpmath.matrix(rates) + omega_rel
        shell_load = body_load(shell, density, sound, y[0:3], y[3:6])
        iad_load = body_load(iad, density, sound, to_float(velocity_i).ravel(),
                             to_float(rates_i).ravel())
        attitude_f, dcm_f = to_float(attitude), to_float(dcm)
        velocity_n = attitude_f @ y[0:3]
        thrust = np.zeros(3)
        if thrust_on:
            for force_n in (attitude_f @ shell_load[0], attitude_f @ dcm_f.T @ iad_load[0]):
                thrust -= (force_n @ velocity_n) / (velocity_n @ velocity_n) * velocity_n

        args = (unit, velocity + rates, [phi[j] for j in free], rate_free,
                [dcm[a, b] for a in range(3) for b in range(3)],
                [w[a][b] for a in range(3) for b in range(len(free))],
                [w_rate[a][b] for a in range(3) for b in range(len(free))],
                mp_vector([shell.mass_kg, shell.roll_inertia_kg_m2, shell.inertia_kg_m2,
                           shell.x_cm_m, shell.y_cm_m, shell.z_cm_m,
                           iad.mass_kg, iad.roll_inertia_kg_m2, iad.inertia_kg_m2,
                           iad.x_cm_m, iad.y_cm_m, iad.z_cm_m, gravity]),
                mp_vector([joint.twist_kappa_nm_per_rad, joint.twist_eta_nms_per_rad,
                           joint.kappa_nm_per_rad, joint.eta_nms_per_rad]),
                mp_vector([*shell_load[0], *shell_load[1], *iad_load[0], *iad_load[1],
                           *thrust]))
        solution = mpmath.lu_solve(mass_fn(*args), forcing_fn(*args))
        accelerations = [mpmath.mpf(0)] * 9
        for index, j in enumerate((0, 1, 2, 3, 4, 5, *(6 + k for k in free))):
            accelerations[j] = solution[index]
        hinge_rates = phi_rate if free else [0.0] * 3
        quaternion_rate = quaternion_rate_fn(quaternion, rates)
        position_rate = attitude * mpmath.matrix(velocity)
        derivative = [*accelerations, *quaternion_rate, *hinge_rates, position_rate[0],
                      position_rate[1], -position_rate[2], rates[0]]
        return Reference(np.array([float(x) for x in derivative]), shell_load, iad_load,
                         thrust, dcm_f, attitude_f)


# ---------------------------------------------------------------------------------------
# Comparison.

#: Blocks of the state derivative compared with one scale each: within a block the units
#: agree, and a component can be small through cancellation.
BLOCKS = {"dv/dt": slice(0, 3), "domega/dt": slice(3, 6), "d2phi/dt2": slice(6, 9),
          "dq/dt": slice(9, 13), "dphi/dt": slice(13, 16), "dposition/dt": slice(16, 19),
          "droll_nr/dt": slice(19, 20)}
ACCELERATION_BLOCKS = ("dv/dt", "domega/dt", "d2phi/dt2")


def block_errors(actual, expected) -> dict:
    """max |error| / max |expected| of each block (0 where both are exactly zero)."""
    out = {}
    for name, part in BLOCKS.items():
        error = np.max(np.abs(np.asarray(actual[part], dtype=float) - expected[part]))
        scale = np.max(np.abs(expected[part]))
        out[name] = error / scale if scale > 0.0 else error
    return out


def check(vehicle, atmosphere, gravity, thrust_on, y):
    """Worst acceleration and kinematic block errors of iadsim against the reference."""
    eom = EquationsOfMotion3D(vehicle=vehicle, atmosphere=atmosphere, gravity_m_s2=gravity,
                              virtual_thrust=thrust_on)
    actual = np.asarray(eom(0.0, y), dtype=float)
    assert actual.shape == (len(STATE_NAMES_3D),)
    reference = reference_derivative(vehicle, atmosphere, gravity, thrust_on, y)
    errors = block_errors(actual, reference.derivative)
    acceleration = max(errors[k] for k in ACCELERATION_BLOCKS)
    kinematic = max(v for k, v in errors.items() if k not in ACCELERATION_BLOCKS)
    assert acceleration < RTOL and kinematic < KINEMATIC_RTOL, (y, errors)
    if vehicle.rigid:
        assert np.all(actual[6:9] == 0.0) and np.all(actual[13:16] == 0.0)
    elif not vehicle.interface.twist_free:
        assert actual[6] == 0.0 and actual[13] == 0.0
    return acceleration, kinematic


# ---------------------------------------------------------------------------------------
# Tests.

SCENARIOS = {
    # name: (hinge, aerodynamic model, virtual thrust, atmosphere)
    "twist-free-spring-gravity-only": ("free", "none", False, "simple"),
    "twist-free-aero": ("free", "rolling", False, "simple"),
    "twist-free-aero-virtual-thrust": ("free", "rolling", True, "simple"),
    "twist-locked-aero": ("locked", "rolling", False, "simple"),
    "twist-locked-linear-aero-virtual-thrust-mars": ("locked", "linear", True, "mars"),
    "rigid-aero": ("rigid", "rolling", False, "simple"),
    "rigid-linear-aero-virtual-thrust-mars": ("rigid", "linear", True, "mars"),
    "paper-vehicle-twist-free": ("free", "paper", False, "mars"),
    "paper-vehicle-twist-locked-virtual-thrust": ("locked", "paper", True, "mars"),
}


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_state_derivative_matches_kane_derivation(scenario):
    hinge, aero, thrust_on, atmosphere_name = SCENARIOS[scenario]
    rng = np.random.default_rng(20240611 + 7 * len(scenario))
    atmosphere = mars_exponential() if atmosphere_name == "mars" else SimpleAtmosphere()
    worst = [0.0, 0.0]
    for _ in range(N_STATES):
        vehicle = paper_like_vehicle(rng, hinge) if aero == "paper" else \
            random_vehicle(rng, aero, hinge)
        gravity = rng.uniform(1.0, 10.0)
        y = random_state(rng, hinge)
        if atmosphere_name == "mars":  # Mars entry speeds and altitudes
            y[18] = rng.uniform(5_000.0, 60_000.0)
        errors = check(vehicle, atmosphere, gravity, thrust_on, y)
        worst = [max(a, b) for a, b in zip(worst, errors, strict=True)]
    print(f"{scenario}: max relative error vs Kane: accelerations {worst[0]:.2e}, "
          f"kinematic rows {worst[1]:.2e}")


def test_loads_of_iadsim_match_independent_loads():
    """Localises a failure of the test above: iadsim's loads (aeroshell axes, moments
    about C) against the test's, carried to aeroshell axes with the reference D."""
    rng = np.random.default_rng(11)
    atmosphere = SimpleAtmosphere()
    for k in range(N_STATES):
        hinge = ("free", "locked", "rigid")[k % 3]
        vehicle = random_vehicle(rng, "rolling", hinge)
        y = random_state(rng, hinge)
        eom = EquationsOfMotion3D(vehicle=vehicle, atmosphere=atmosphere, gravity_m_s2=3.71,
                                  virtual_thrust=True)
        loads = eom.loads(y, kinematics(vehicle, y))
        reference = reference_derivative(vehicle, atmosphere, 3.71, True, y)
        to_shell = reference.dcm.T
        pairs = [(loads.aero_force, reference.shell_load[0]),
                 (loads.aero_moment, reference.shell_load[1]),
                 (loads.iad_aero_force, to_shell @ reference.iad_load[0]),
                 (loads.iad_aero_moment, to_shell @ reference.iad_load[1]),
                 (np.add(loads.thrust_force, loads.iad_thrust_force),
                  reference.attitude.T @ reference.thrust)]
        for actual, expected in pairs:
            np.testing.assert_allclose(np.asarray(actual, dtype=float), expected, rtol=0,
                                       atol=1e-12 * np.max(np.abs(expected)))


def test_reference_conventions():
    """The test's own frames realise the stated conventions (no iadsim involved):
    v_N = R(q) v_B with R the standard matrix of a unit quaternion; the Hamilton-product
    kinematics give sympy's own angular velocity of an ``orient_quaternion`` frame;
    D = exp([phi]x) is the DCM sympy builds for B turned by |phi| about phi from I, fixes
    phi, and D d(D^T)/dt is skew."""
    rng = np.random.default_rng(3)
    attitude_fn, quaternion_rate_fn = quaternion_kinematics()
    rodrigues, jacobian, _, skew_residual = rotation_vector_kinematics()
    q_t = me.dynamicsymbols("q0:4")
    n, b = me.ReferenceFrame("N"), me.ReferenceFrame("B")
    b.orient_quaternion(n, q_t)
    t = me.dynamicsymbols._t
    omega_sympy = sp.Matrix([b.ang_vel_in(n).dot(e) for e in (b.x, b.y, b.z)])
    q_dot = sp.symbols("qd0:4")
    omega_sympy = me.msubs(omega_sympy, {q.diff(t): d for q, d in zip(q_t, q_dot, strict=True)},
                           dict(zip(q_t, _QUATERNION, strict=True)))
    omega_fn = sp.lambdify([_QUATERNION, q_dot], omega_sympy)
    for _ in range(5):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q0, q1, q2, q3 = q
        standard = np.array([
            [1 - 2 * (q2**2 + q3**2), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
            [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1**2 + q3**2), 2 * (q2 * q3 - q0 * q1)],
            [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1**2 + q2**2)]])
        np.testing.assert_allclose(to_float(attitude_fn(list(q))), standard, atol=1e-14)
        omega = rng.uniform(-2.0, 2.0, 3)
        rate = to_float(quaternion_rate_fn(list(q), list(omega))).ravel()
        np.testing.assert_allclose(np.asarray(omega_fn(q, rate), dtype=float).ravel(), omega,
                                   atol=1e-14)

        phi = rng.uniform(-0.6, 0.6, 3)
        angle = float(np.linalg.norm(phi))
        frame_i, frame_b = me.ReferenceFrame("I"), me.ReferenceFrame("B")
        frame_b.orient_axis(frame_i, angle, sum((c / angle) * e for c, e in zip(
            phi, (frame_i.x, frame_i.y, frame_i.z), strict=True)))
        dcm = to_float(rodrigues(list(phi)))
        np.testing.assert_allclose(dcm, np.array(frame_i.dcm(frame_b), dtype=float),
                                   atol=1e-14)
        np.testing.assert_allclose(dcm @ phi, phi, atol=1e-15)
        residual = to_float(skew_residual(list(phi), list(rng.uniform(-2, 2, 3))))
        assert np.max(np.abs(residual)) < 1e-14
        assert to_float(jacobian(list(phi))).shape == (3, 3)


def test_derivation_discriminates():
    """Discrimination: the same state with a twist-free hinge differs from a twist-locked
    reference computed with the twist row left out, and the bent IAD's inertia matters."""
    rng = np.random.default_rng(5)
    vehicle = random_vehicle(rng, "rolling", "free")
    y = random_state(rng, "free")
    free = reference_derivative(vehicle, SimpleAtmosphere(), 3.71, False, y).derivative
    stiff_twist = replace(vehicle, interface=replace(vehicle.interface, twist_free=False))
    y_locked = y.copy()
    y_locked[6] = y_locked[13] = 0.0
    locked = reference_derivative(stiff_twist, SimpleAtmosphere(), 3.71, False,
                                  y_locked).derivative
    assert np.max(np.abs(free[3:6] - locked[3:6])) > 1e-3 * np.max(np.abs(locked[3:6]))

