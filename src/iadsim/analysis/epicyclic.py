"""Linear epicyclic theory of a spinning axisymmetric rigid body (the locked pair).

The complex angle of attack in the non-rolling frame, xi = beta + i alpha ~ (v + i w) / V
(the :mod:`iadsim.outputs3d` series ``beta_nr_deg + i alpha_nr_deg``; positive rotation
sense: from +y towards +z, i.e. right-handed about +x, the sense of a positive roll rate p),
obeys, per unit time,

    xi'' + (H - i P) xi' - (M + i P T) xi = 0,      P = I_x p / I_y,

whose two roots lambda = [-(H - iP) +- sqrt((H - iP)^2 + 4 (M + iPT))] / 2 are the
nutation (the larger |Im|) and the precession: xi = K1 e^{lambda_1 t} + K2 e^{lambda_2 t}.

Derivation (docs/analysis.md, "Spinning rigid body"): the locked pair is one body of mass m,
CM G at x_G = sum m_k x_k / m from C, transverse inertia I_y = sum (I_k + m_k (x_k - x_G)^2)
and axial inertia I_x = sum I_x,k about G.  In the non-rolling frame (angular velocity
(0, q, r)), with xi = (v_G + i w_G) / V and mu = q + i r,

    xi' = i mu + F / (m V),      I_y mu' - i I_x p mu = M_G,

and the linear load of each body k (reference point P_k at a_k = x_P,k - x_G from G, the
flow angle taken at P_k: xi_P = xi - i a_k mu / V) plus the virtual thrust (parallel to the
velocity of C, cancelling the axial force A = q_inf sum S_k C_A,k):

    F / (m V)  = a_xi xi + i a_mu mu,      M_G / I_y = i b_xi xi + b_mu mu,

    a_xi = -(sum N_k - A) / (m V)          (N_k = q_inf S_k C_N,alpha,k: the lift slope
                                             C_L,alpha = C_N,alpha - C_A, the thrust
                                             being along the velocity)
    a_mu = [sum (N_k a_k / V - Nq_k) + A x_G / V] / (m V)
    b_xi = -[sum (Ma_k + a_k N_k) + x_G A] / I_y
    b_mu = [sum (Mq_k - Ma_k a_k / V - N_k a_k^2 / V + a_k Nq_k) + x_G^2 A / V] / I_y

(Ma_k = q_inf S_k d_k C_m,alpha,k, Mq_k = q_inf S_k d_k^2 C_mQ,k / (2V),
Nq_k = q_inf S_k d_k C_NQ,k / (2V)).  Eliminating mu:

    H = -(a_xi + b_mu),   T = -a_xi,   M = -b_xi + dM,   dM = -(b_mu a_xi + a_mu b_xi).

The classical theory (McCoy, Modern Exterior Ballistics, ch. 9-10, in time units) keeps
M = -b_xi (the static moment about G per unit angle over I_y) and drops dM, the product of
two small rates (damping times lift, and the rate-induced normal force times the static
moment: a_mu is the ratio of that force to the kinematic term i mu).  With dM the equation is
exact for the linearised 3-D motion at constant speed without gravity (the virtual-thrust
experiment); the speed and roll are then decoupled from xi to first order.
"""

import math
from dataclasses import dataclass

import numpy as np

from iadsim.aero import derivatives, optional
from iadsim.checks import finite
from iadsim.errors import InputError


@dataclass(frozen=True)
class Epicyclic:
    """Coefficients of xi'' + (H - iP) xi' - (M + iPT) xi = 0 [1/s, 1/s^2, 1/s, 1/s]."""

    p_rad_s: float
    spin_p_per_s: float  # P = I_x p / I_y
    m_per_s2: float  # classical M (static moment)
    h_per_s: float
    t_per_s: float
    dm_per_s2: float  # the product terms the classical M leaves out

    def roots(self, complete: bool = False) -> tuple[complex, complex]:
        """(nutation, precession): the roots, the larger |Im| first; ``complete`` adds dM."""
        m = self.m_per_s2 + (self.dm_per_s2 if complete else 0.0)
        big_p = self.spin_p_per_s
        b = self.h_per_s - 1j * big_p
        c = -(m + 1j * big_p * self.t_per_s)
        root = np.sqrt(complex(b * b - 4.0 * c))
        pair = ((-b + root) / 2.0, (-b - root) / 2.0)
        return tuple(sorted(pair, key=lambda lam: -abs(lam.imag)))


def pair_mass_properties(vehicle) -> tuple[float, float, float, float]:
    """(m [kg], x_G [m from C], I_x, I_y [kg m^2 about G]) of the locked pair.

    Raises
    ------
    InputError
        When a body's CM is off the axis (the pair is then not axisymmetric) or a roll
        inertia is missing.
    """
    bodies = (vehicle.aeroshell, vehicle.iad)
    for name, body in zip(("aeroshell", "iad"), bodies, strict=True):
        if body.y_cm_m != 0.0 or body.z_cm_m != 0.0:
            raise InputError(f"vehicle.{name}", "have its CM on the axis (y_cm_m = z_cm_m = "
                             "0) for the epicyclic theory", (body.y_cm_m, body.z_cm_m))
        if not body.roll_inertia_kg_m2 > 0.0:
            raise InputError(f"vehicle.{name}.roll_inertia_kg_m2", "be given (> 0)",
                             body.roll_inertia_kg_m2)
    mass = sum(b.mass_kg for b in bodies)
    x_g = sum(b.mass_kg * b.x_cm_m for b in bodies) / mass
    i_y = sum(b.inertia_kg_m2 + b.mass_kg * (b.x_cm_m - x_g) ** 2 for b in bodies)
    i_x = sum(b.roll_inertia_kg_m2 for b in bodies)
    return mass, x_g, i_x, i_y


def epicyclic_coefficients(vehicle, speed_m_s: float, density_kg_m3: float, mach: float,
                           p_rad_s: float, virtual_thrust: bool = True) -> Epicyclic:
    """M, H, T, P of the locked pair at airspeed ``speed_m_s`` and spin ``p_rad_s``.

    The aerodynamic derivatives are the models' own at alpha = 0 (about each model's
    reference point, :mod:`iadsim.aero.derivatives`); see the module notes.
    """
    for name, value in (("speed_m_s", speed_m_s), ("density_kg_m3", density_kg_m3),
                        ("mach", mach), ("p_rad_s", p_rad_s)):
        finite(name, value)
    if not speed_m_s > 0.0:
        raise InputError("speed_m_s", "be > 0", speed_m_s)
    mass, x_g, i_x, i_y = pair_mass_properties(vehicle)
    q_inf = 0.5 * density_kg_m3 * speed_m_s**2
    v = speed_m_s
    axial = sum_n = a_mu = b_xi = b_mu = 0.0
    for body in (vehicle.aeroshell, vehicle.iad):
        model, area, length = body.aero, body.reference_area_m2, body.reference_length_m
        cn_alpha, cm_alpha = derivatives.static_slopes(model, mach)
        axial += q_inf * area * derivatives.axial_at_zero(model, mach)
        n_k = q_inf * area * cn_alpha
        ma_k = q_inf * area * length * cm_alpha
        mq_k = q_inf * area * length**2 * derivatives.damping_at_zero(model, mach) / (2 * v)
        nq_k = q_inf * area * length * derivatives.normal_damping_at_zero(model, mach) / (2 * v)
        a_k = optional.moment_reference_x_m(model) - x_g
        sum_n += n_k
        a_mu += n_k * a_k / v - nq_k
        b_xi -= ma_k + a_k * n_k
        b_mu += mq_k - ma_k * a_k / v - n_k * a_k**2 / v + a_k * nq_k
    thrust = axial if virtual_thrust else 0.0
    a_xi = -(sum_n - thrust) / (mass * v)
    a_mu = (a_mu + thrust * x_g / v) / (mass * v)
    b_xi = (b_xi - x_g * thrust) / i_y
    b_mu = (b_mu + x_g**2 * thrust / v) / i_y
    return Epicyclic(p_rad_s=float(p_rad_s), spin_p_per_s=i_x * p_rad_s / i_y,
                     m_per_s2=-b_xi, h_per_s=-(a_xi + b_mu), t_per_s=-a_xi,
                     dm_per_s2=-(b_mu * a_xi + a_mu * b_xi))


def case_epicyclic(vehicle, environment, case) -> Epicyclic:
    """:func:`epicyclic_coefficients` at the case's initial flight condition and roll rate
    (the constant-velocity trim of :func:`iadsim.analysis.modes3d.trim_state_3d`)."""
    h0 = case.initial.altitude_m
    atmosphere = environment.atmosphere
    speed = case.initial.mach * float(atmosphere.speed_of_sound(h0))
    return epicyclic_coefficients(vehicle, speed, float(atmosphere.density(h0)),
                                  case.initial.mach, math.radians(case.initial.p_deg_s),
                                  bool(case.virtual_thrust))


# ----------------------------------------------------------------------------- fit


@dataclass(frozen=True)
class CircularFit:
    """xi(t) ~ K1 e^{lambda_1 t} + K2 e^{lambda_2 t}, the larger |Im lambda| first."""

    eigenvalues: tuple
    amplitudes: tuple
    rms_residual: float


def _pencil(signal: np.ndarray, step_s: float, order: int) -> np.ndarray:
    """Continuous-time poles of a complex signal: matrix pencil (Hua & Sarkar, IEEE Trans.
    ASSP 38(5), 1990) truncated to ``order``."""
    columns = max(order + 1, min(signal.size // 3, 80))
    hankel = np.lib.stride_tricks.sliding_window_view(signal, columns + 1)
    _, _, vh = np.linalg.svd(hankel, full_matrices=False)
    v = vh[:order].conj().T
    z = np.linalg.eigvals(np.linalg.lstsq(v[:-1], v[1:], rcond=None)[0])
    return np.log(z.astype(complex)) / step_s


def fit_circular_modes(time_s, xi) -> CircularFit:
    """Fit two circular modes to a complex angle record (uniformly sampled).

    Matrix pencil for the start, then variable projection (the amplitudes by linear least
    squares for given exponents) refined by :func:`scipy.optimize.least_squares` on the
    four real exponent parts.
    """
    from scipy.optimize import least_squares

    time = np.asarray(time_s, dtype=float)
    signal = np.asarray(xi, dtype=complex)
    if time.ndim != 1 or time.size != signal.size or time.size < 12:
        raise InputError("time_s, xi", "be equal-length records of at least 12 samples",
                         (time.size, signal.size))
    steps = np.diff(time)
    if np.ptp(steps) > 1e-6 * np.median(steps):
        raise InputError("time_s", "be uniformly spaced", float(np.ptp(steps)))
    t = time - time[0]
    start = _pencil(signal, float(np.median(steps)), 2)

    def basis(x):
        poles = x[0::2] + 1j * x[1::2]
        return np.exp(np.outer(t, poles))

    def residual(x):
        matrix = basis(x)
        amplitudes = np.linalg.lstsq(matrix, signal, rcond=None)[0]
        error = matrix @ amplitudes - signal
        return np.concatenate([error.real, error.imag])

    x0 = np.array([start[0].real, start[0].imag, start[1].real, start[1].imag])
    solution = least_squares(residual, x0, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    poles = solution.x[0::2] + 1j * solution.x[1::2]
    amplitudes = np.linalg.lstsq(basis(solution.x), signal, rcond=None)[0] * np.exp(
        -poles * time[0])
    order = np.argsort(-np.abs(poles.imag))
    rms = float(np.sqrt(np.mean(solution.fun**2) * 2.0))
    return CircularFit(tuple(complex(poles[i]) for i in order),
                       tuple(complex(amplitudes[i]) for i in order), rms)
