"""Rigid-body closed forms (paper Sec. III.A) for the locked-hinge vehicle; the comparison
with simulation is :mod:`iadsim.validation`.

Rigid axisymmetric body, moments about its centre of mass, small alpha, gravity neglected:

    alpha'' + f1 alpha' + f2 alpha = 0,
    f1 = (rho V S / 2m) C_L,alpha - (rho V S d^2 / 4I) (C_mq + C_m,alpha-dot),
    f2 = -(rho V^2 S d / 2I) C_m,alpha                                    (leading term)

(Tobak & Allen, NACA TN 4275, 1958; Allen, NACA TN 4048, 1957; Murphy, BRL 1216, 1963).
The pair's coefficients are summed over both bodies and moved from the attachment point C
to the pair's centre of mass, a distance l aft of C:

    C_m,alpha(CM) = C_m,alpha(C) + (l/d) C_F,alpha,
    C_mq(CM)      = C_mQ(C) + (l / d) C_NQ(C) - (2 l / d) C_m,alpha(CM),

where C_F,alpha = C_N,alpha in free flight (C_NQ(C) is zero unless a body's coefficients
are given about a point other than C, or its model has one).  With the constant-velocity
case's virtual thrust (acting at C, cancelling the drag along the velocity of C) only the
lift acts at C, so C_F,alpha = C_L,alpha = C_N,alpha - C_A there.  The rate term comes from
alpha at C being alpha(CM) - Q l / V.  The model has no alpha-dot derivative (C_m,alpha-dot = 0).
Derivations: docs/analysis.md.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy import special

from iadsim import checks
from iadsim.aero.derivatives import about_attachment
from iadsim.analysis.oscillation import oscillation_peaks
from iadsim.errors import InputError
from iadsim.vehicle import Vehicle


@dataclass(frozen=True)
class RigidBodyCoefficients:
    """The locked pair as one rigid body, coefficients about its centre of mass.

    Coefficients are referred to S = S + S' and d = d' (the paper's eq-25 references).

    Attributes
    ----------
    mass_kg, inertia_kg_m2
        Total mass and pitch inertia about the pair's CM.
    cm_offset_m
        l: distance of the CM aft of C (positive aft).
    reference_area_m2, reference_length_m
        S + S' and d'.
    c_n_alpha, c_l_alpha, c_d
        Normal-force and lift slopes, drag coefficient at zero alpha (= C_A(0)).
    c_m_alpha, c_mq
        Pitching-moment slope and pitch damping about the CM (per Q d / 2V).
    virtual_thrust
        Whether the transfer used the lift (thrust at C) or the normal force.
    """

    mass_kg: float
    inertia_kg_m2: float
    cm_offset_m: float
    reference_area_m2: float
    reference_length_m: float
    c_n_alpha: float
    c_l_alpha: float
    c_d: float
    c_m_alpha: float
    c_mq: float
    virtual_thrust: bool

    def f1(self, density_kg_m3, speed_m_s):
        """Damping coefficient f1 [1/s] of alpha'' + f1 alpha' + f2 alpha = 0."""
        s, d, m, i = (self.reference_area_m2, self.reference_length_m, self.mass_kg,
                      self.inertia_kg_m2)
        return density_kg_m3 * speed_m_s * s * (self.c_l_alpha / (2.0 * m)
                                                 - d * d * self.c_mq / (4.0 * i))

    def lift_turn_rate(self, density_kg_m3, speed_m_s):
        """f_L = rho V S C_L,alpha / 2m [1/s]: gamma' = f_L alpha, the lift part of f1."""
        return density_kg_m3 * speed_m_s * self.reference_area_m2 * self.c_l_alpha / (
            2.0 * self.mass_kg)

    def f2(self, density_kg_m3, speed_m_s):
        """Stiffness f2 [1/s^2] (leading term)."""
        s, d, i = self.reference_area_m2, self.reference_length_m, self.inertia_kg_m2
        return -density_kg_m3 * speed_m_s**2 * s * d * self.c_m_alpha / (2.0 * i)

    @property
    def xi(self) -> float:
        """xi = C_D - C_L,alpha + (m d^2 / 2I) C_mq of the constant-density law."""
        d = self.reference_length_m
        return self.c_d - self.c_l_alpha + self.mass_kg * d * d / (2.0 * self.inertia_kg_m2) \
            * self.c_mq


def locked_coefficients(vehicle: Vehicle, mach: float, *, virtual_thrust: bool = False
                        ) -> RigidBodyCoefficients:
    """Sum both bodies' small-alpha derivatives and transfer them from C to the pair's CM.

    Notes
    -----
    Each body's derivatives are first moved from its moment reference point to C
    (:func:`iadsim.aero.derivatives.about_attachment`).  Dimensional sums (per unit dynamic
    pressure): normal slope sum S_i C_N,alpha,i, axial sum S_i C_A,i(0), moment slope about
    C sum S_i d_i C_m,alpha,i, rate terms sum S_i d_i^2 C_mQ,i / 2 and
    sum S_i d_i C_NQ,i / 2 (per Q / V).  A force at C, a distance l ahead of the CM, adds
    l F to the moment about the CM; alpha at C is alpha(CM) - Q l / V.  The force's own
    rate terms (C_NQ, and -l C_N,alpha from alpha at C) are left out of the path equation,
    as in the closed forms.  Both bodies'
    CMs lie on the centreline in the paper's vehicle; an off-axis CM is rejected.
    """
    shell, iad = vehicle.aeroshell, vehicle.iad
    if shell.z_cm_m != 0.0 or iad.z_cm_m != 0.0:
        raise InputError("vehicle", "have both centres of mass on the centreline (z_cm = 0) "
                         "for the axisymmetric closed forms", (shell.z_cm_m, iad.z_cm_m))
    mass = shell.mass_kg + iad.mass_kg
    x_cm = (shell.mass_kg * shell.x_cm_m + iad.mass_kg * iad.x_cm_m) / mass
    inertia = sum(body.inertia_kg_m2 + body.mass_kg * (body.x_cm_m - x_cm) ** 2
                  for body in (shell, iad))
    normal = axial = moment = rate = rate_normal = 0.0
    for body in (shell, iad):
        at_c = about_attachment(body, mach)
        area, length = body.reference_area_m2, body.reference_length_m
        normal += area * at_c.cn_alpha
        axial += area * at_c.ca_zero
        moment += area * length * at_c.cm_alpha
        rate += area * length**2 * at_c.cmq / 2.0
        rate_normal += area * length * at_c.cnq / 2.0
    lift = normal - axial
    offset = -x_cm  # l > 0: CM aft of C
    moment_cm = moment + offset * (lift if virtual_thrust else normal)
    rate_cm = rate + offset * rate_normal - offset * moment_cm
    area_ref, length_ref = shell.reference_area_m2 + iad.reference_area_m2, \
        iad.reference_length_m
    return RigidBodyCoefficients(
        mass_kg=mass, inertia_kg_m2=inertia, cm_offset_m=offset,
        reference_area_m2=area_ref, reference_length_m=length_ref,
        c_n_alpha=normal / area_ref, c_l_alpha=lift / area_ref, c_d=axial / area_ref,
        c_m_alpha=moment_cm / (area_ref * length_ref),
        c_mq=2.0 * rate_cm / (area_ref * length_ref**2), virtual_thrust=virtual_thrust)


# ----------------------------------------------------------------------------- closed forms


def constant_velocity_decay(coefficients: RigidBodyCoefficients, density_kg_m3: float,
                            speed_m_s: float) -> tuple[float, float]:
    """(B, omega) at constant V and rho: B = -f1/2, omega = sqrt(f2 - f1^2/4).

    Exact for the linear constant-coefficient equation; positive B grows.
    """
    f1 = coefficients.f1(density_kg_m3, speed_m_s)
    f2 = coefficients.f2(density_kg_m3, speed_m_s)
    return -0.5 * f1, math.sqrt(max(f2 - 0.25 * f1 * f1, 0.0))


def constant_density_amplitude_ratio(coefficients: RigidBodyCoefficients, initial_speed_m_s,
                                     speed_m_s):
    """A / A0 = (V0 / V)^(xi / (2 C_D)) for drag-only deceleration at constant density.

    Notes
    -----
    With ds = V dt and m dV/dt = -q S C_D, V = V0 exp(-rho S C_D s / 2m), and every term of
    the linear alpha equation scales with V^2: it has constant coefficients in s, so the
    envelope e^{sigma s} is exact; sigma s expressed through V gives the law.
    """
    return (np.asarray(initial_speed_m_s) / np.asarray(speed_m_s)) ** (
        coefficients.xi / (2.0 * coefficients.c_d))


def slowly_varying_amplitude_ratio(coefficients: RigidBodyCoefficients, time_s, density_kg_m3,
                                   speed_m_s):
    """A(t) / A(t0) = (q0 / q)^(1/4) exp(-1/2 int f1 dt) along a given rho(t), V(t).

    First-order WKB solution of alpha'' + f1 alpha' + f2 alpha = 0 with f2 proportional to
    q (Tobak & Allen 1958); the integral is cumulative trapezoidal over the samples.
    """
    time = np.asarray(time_s, dtype=float)
    density = np.asarray(density_kg_m3, dtype=float)
    speed = np.asarray(speed_m_s, dtype=float)
    f1 = coefficients.f1(density, speed)
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (f1[1:] + f1[:-1]) * np.diff(time))))
    q = density * speed**2
    return (q[0] / q) ** 0.25 * np.exp(-0.5 * integral)


def exponential_descent_alpha(coefficients: RigidBodyCoefficients, time_s, alpha0,
                              alpha_rate0, density0_kg_m3: float, speed_m_s: float,
                              density_growth_per_s: float) -> np.ndarray:
    """alpha(t) at constant V on a straight path through rho = rho0 e^{k t} (Bessel J0/Y0).

    Parameters
    ----------
    coefficients
        The rigid body about its CM.
    time_s
        Times from the start [s].
    alpha0, alpha_rate0
        alpha and alpha' at t = 0 (any angle unit, per second for the rate).
    density0_kg_m3, speed_m_s
        rho0 and the constant V.
    density_growth_per_s
        k = -V sin(gamma) / H > 0 for a descent at flight-path angle gamma through an
        atmosphere of scale height H.

    Notes
    -----
    With varying density the linear equation gains the rate of the path's turn: from
    alpha' = Q - f_L alpha (gamma' = f_L alpha, f_L = rho V S C_L,alpha / 2m),

        alpha'' + f1 alpha' + (f2 + f_L' + product term) alpha = 0,

    f1 = a rho, f2 = b rho, f_L = a_L rho, so f_L' = k a_L rho.  alpha = beta
    exp(-1/2 int f1 dt) gives beta'' + (f2 + f_L' - f1'/2 - f1^2/4 + product) beta = 0.
    Dropping the terms in rho^2 (relative size (f1/2)^2 / f2, 1e-5 here) leaves
    beta'' + Omega^2 e^{kt} beta = 0, Omega^2 = (b + k a_L - k a/2) rho0, which
    z = (2 Omega / k) e^{kt/2} turns into Bessel's equation of order 0:
    beta = C1 J0(z) + C2 Y0(z) (Allen, NACA TN 4048, 1957; Tobak & Allen, NACA TN 4275).
    C1, C2 follow from alpha0 and alpha_rate0.
    """
    k = checks.positive("density_growth_per_s", density_growth_per_s)
    a = coefficients.f1(1.0, speed_m_s)
    b = coefficients.f2(1.0, speed_m_s)
    a_lift = coefficients.lift_turn_rate(1.0, speed_m_s)
    omega_squared = (b + k * a_lift - 0.5 * k * a) * density0_kg_m3
    if not omega_squared > 0.0:
        raise InputError("coefficients", "give an oscillatory alpha equation "
                         "(f2 + f_L' > f1'/2) for the Bessel solution", omega_squared)
    z0 = 2.0 * math.sqrt(omega_squared) / k
    f1_0 = a * density0_kg_m3
    system = np.array([[special.j0(z0), special.y0(z0)],
                       [-0.5 * k * z0 * special.j1(z0), -0.5 * k * z0 * special.y1(z0)]])
    c1, c2 = np.linalg.solve(system, [alpha0, alpha_rate0 + 0.5 * f1_0 * alpha0])
    time = np.asarray(time_s, dtype=float)
    growth = np.exp(k * time)
    z = z0 * np.sqrt(growth)
    decay = np.exp(-0.5 * f1_0 / k * (growth - 1.0))
    return decay * (c1 * special.j0(z) + c2 * special.y0(z))


# ----------------------------------------------------------------------------- swings


def half_swings(time_s, alpha_deg) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Half peak-to-peak amplitudes of consecutive extrema: (t_k, t_k+1, A_k) with
    A_k = |p_k - p_k+1| / 2.

    A slowly varying trim offset (gravity turning the path puts one of ~0.004 deg on the
    locked pair) cancels in p_k - p_k+1, where it would bias single peaks.  The closed
    forms are compared with the mean of the envelope at t_k and t_k+1.
    """
    times, values = oscillation_peaks(time_s, alpha_deg)
    if times.size < 3:
        raise InputError("alpha_deg", "hold at least three extrema", times.size)
    return times[:-1], times[1:], 0.5 * np.abs(values[:-1] - values[1:])
