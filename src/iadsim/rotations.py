"""Rotations for the 3-D model: 3-vectors as tuples, quaternions, the rotation vector.

Every function takes its vectors as tuples of three components (floats, numpy arrays of a
batch of states, or JAX tracers) and returns tuples, so the same code serves the SciPy
reference path (:mod:`iadsim.scalar_math`), derived quantities over many samples and the
compiled backend.  ``None`` stands for a zero vector in :func:`dot` (a partial velocity
that does not exist), which keeps the mass matrix free of multiplications by zero.

Conventions (docs/theory-3d.md): a quaternion is (q0, q1, q2, q3), scalar first, and maps
body components to inertial ones, v_N = R(q) v_B; the relative attitude of the aeroshell B
with respect to the IAD I is the rotation vector phi, R_IB = exp([phi]x).
"""

import math

import numpy as np

ZERO = None  # a zero vector in :func:`dot`


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    """a . b; 0.0 when either is :data:`ZERO`."""
    if a is None or b is None:
        return 0.0
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def add(*vectors):
    return tuple(sum(v[i] for v in vectors) for i in range(3))


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(c, a):
    return (c * a[0], c * a[1], c * a[2])


def neg(a):
    return (-a[0], -a[1], -a[2])


# ----------------------------------------------------------------------------- quaternions


def quaternion_matrix(q):
    """Rows of R(q/|q|): body components to inertial ones (a quaternion of any norm)."""
    q0, q1, q2, q3 = q
    s = 2.0 / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return ((1.0 - s * (q2 * q2 + q3 * q3), s * (q1 * q2 - q0 * q3), s * (q1 * q3 + q0 * q2)),
            (s * (q1 * q2 + q0 * q3), 1.0 - s * (q1 * q1 + q3 * q3), s * (q2 * q3 - q0 * q1)),
            (s * (q1 * q3 - q0 * q2), s * (q2 * q3 + q0 * q1), 1.0 - s * (q1 * q1 + q2 * q2)))


def matvec(rows, v):
    return tuple(r[0] * v[0] + r[1] * v[1] + r[2] * v[2] for r in rows)


def transpose_matvec(rows, v):
    return tuple(rows[0][i] * v[0] + rows[1][i] * v[1] + rows[2][i] * v[2] for i in range(3))


def quaternion_rate(q, omega_body):
    """dq/dt = q (x) (0, omega) / 2 for body rates ``omega_body``."""
    q0, q1, q2, q3 = q
    p, r_q, r = omega_body
    return (-0.5 * (q1 * p + q2 * r_q + q3 * r),
            0.5 * (q0 * p + q2 * r - q3 * r_q),
            0.5 * (q0 * r_q + q3 * p - q1 * r),
            0.5 * (q0 * r + q1 * r_q - q2 * p))


def quaternion_from_euler(yaw_rad: float, pitch_rad: float, roll_rad: float) -> tuple:
    """The quaternion of R = R_z(yaw) R_y(pitch) R_x(roll) (the 3-2-1 sequence)."""
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def euler_angles(rows, xp=np):
    """(yaw, pitch, roll) of the 3-2-1 sequence of the rotation with rows ``rows``."""
    pitch = xp.arcsin(xp.clip(-rows[2][0], -1.0, 1.0))
    return xp.arctan2(rows[1][0], rows[0][0]), pitch, xp.arctan2(rows[2][1], rows[2][2])


# ----------------------------------------------------------------------------- rotation vector

#: Terms of the power series in s = |phi|^2 below; the 16th term of the slowest one at
#: |phi| = pi is 3e-25, so they are exact to rounding for every bend below pi.
_TERMS = 16


def _coefficients(offset: int, derivative: bool = False) -> tuple[float, ...]:
    """Taylor coefficients in s of sum_k (-s)^k / (2k + offset)!, or of its d/ds."""
    plain = [(-1.0) ** k / math.factorial(2 * k + offset) for k in range(_TERMS + 1)]
    return tuple(k * plain[k] for k in range(1, _TERMS + 1)) if derivative else tuple(
        plain[:_TERMS])


_SINC, _A, _B = _coefficients(1), _coefficients(2), _coefficients(3)
_DA, _DB = _coefficients(2, derivative=True), _coefficients(3, derivative=True)


def _series(s, coefficients):
    """sum_k coefficients[k] s^k by Horner's rule (a polynomial: smooth at s = 0)."""
    value = coefficients[-1] + 0.0 * s
    for c in reversed(coefficients[:-1]):
        value = value * s + c
    return value


def rotate_by_vector(phi, x):
    """exp([phi]x) x = x + sinc(t) phi x x + (1 - cos t)/t^2 phi x (phi x x), t = |phi|."""
    s = dot(phi, phi)
    first = cross(phi, x)
    return add(x, scale(_series(s, _SINC), first), scale(_series(s, _A), cross(phi, first)))


def rotate_back_by_vector(phi, x):
    """exp(-[phi]x) x, the inverse rotation of :func:`rotate_by_vector`."""
    return rotate_by_vector(neg(phi), x)


def right_jacobian(phi, x):
    """J_r(phi) x = x - A phi x x + B phi x (phi x x), A = (1 - cos t)/t^2,
    B = (t - sin t)/t^3: the body rate of exp([phi]x) is J_r(phi) dphi/dt."""
    s = dot(phi, phi)
    first = cross(phi, x)
    return add(x, scale(-_series(s, _A), first), scale(_series(s, _B), cross(phi, first)))


def right_jacobian_rate(phi, phi_rate):
    """(d J_r / dt) dphi/dt = -A' s' (phi x phi') + B' s' phi x (phi x phi')
    + B phi' x (phi x phi'), with s = |phi|^2 and s' = 2 phi . phi'."""
    s = dot(phi, phi)
    s_rate = 2.0 * dot(phi, phi_rate)
    first = cross(phi, phi_rate)
    return add(scale(-_series(s, _DA) * s_rate, first),
               scale(_series(s, _DB) * s_rate, cross(phi, first)),
               scale(_series(s, _B), cross(phi_rate, first)))
