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
from typing import NamedTuple

import numpy as np

ZERO = None  # a zero vector in :func:`dot`


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    """a . b; 0.0 when either is :data:`ZERO`."""
    if a is None or b is None:
        return 0.0
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def add(a, b, *more):
    x, y, z = a[0] + b[0], a[1] + b[1], a[2] + b[2]
    for c in more:
        x, y, z = x + c[0], y + c[1], z + c[2]
    return (x, y, z)


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(c, a):
    return (c * a[0], c * a[1], c * a[2])


def neg(a):
    return (-a[0], -a[1], -a[2])


def transpose(rows):
    """The transpose of a 3 x 3 matrix given by its rows."""
    return tuple(tuple(rows[j][i] for j in range(3)) for i in range(3))


def matmul(a, b):
    """a b of two 3 x 3 matrices given by their rows."""
    return tuple(tuple(a[i][0] * b[0][n] + a[i][1] * b[1][n] + a[i][2] * b[2][n]
                       for n in range(3)) for i in range(3))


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


class RotationVector(NamedTuple):
    """A rotation vector phi with the series of :data:`_SINC`, A, B, A', B' at s = |phi|^2,
    evaluated once for every product below."""

    phi: tuple
    sinc: object  # sin t / t
    a: object  # (1 - cos t) / t^2
    b: object  # (t - sin t) / t^3
    da: object  # dA/ds
    db: object  # dB/ds


def rotation_vector(phi) -> RotationVector:
    s = dot(phi, phi)
    return RotationVector(phi, _series(s, _SINC), _series(s, _A), _series(s, _B),
                          _series(s, _DA), _series(s, _DB))


def rotate(rv: RotationVector, x):
    """exp([phi]x) x = x + sinc(t) phi x x + (1 - cos t)/t^2 phi x (phi x x), t = |phi|."""
    first = cross(rv.phi, x)
    return add(x, scale(rv.sinc, first), scale(rv.a, cross(rv.phi, first)))


def rotate_back(rv: RotationVector, x):
    """exp(-[phi]x) x, the inverse rotation of :func:`rotate`."""
    first = cross(rv.phi, x)
    return add(x, scale(-rv.sinc, first), scale(rv.a, cross(rv.phi, first)))


def rotation_rows(rv: RotationVector):
    """Rows of exp([phi]x) = I + sinc [phi]x + A (phi phi^T - |phi|^2 I)."""
    x, y, z = rv.phi
    s = x * x + y * y + z * z
    c, a = rv.sinc, rv.a
    return ((1.0 + a * (x * x - s), -c * z + a * x * y, c * y + a * x * z),
            (c * z + a * x * y, 1.0 + a * (y * y - s), -c * x + a * y * z),
            (-c * y + a * x * z, c * x + a * y * z, 1.0 + a * (z * z - s)))


def right_jacobian_of(rv: RotationVector, x):
    """J_r(phi) x = x - A phi x x + B phi x (phi x x), A = (1 - cos t)/t^2,
    B = (t - sin t)/t^3: the body rate of exp([phi]x) is J_r(phi) dphi/dt."""
    first = cross(rv.phi, x)
    return add(x, scale(-rv.a, first), scale(rv.b, cross(rv.phi, first)))


def right_jacobian_rows(rv: RotationVector):
    """Rows of J_r(phi) = I - A [phi]x + B [phi]x^2 = (1 - B |phi|^2) I - A [phi]x
    + B phi phi^T (the matrix of :func:`right_jacobian_of`)."""
    x, y, z = rv.phi
    a, b = rv.a, rv.b
    d = 1.0 - b * (x * x + y * y + z * z)
    return ((d + b * x * x, a * z + b * x * y, -a * y + b * x * z),
            (-a * z + b * x * y, d + b * y * y, a * x + b * y * z),
            (a * y + b * x * z, -a * x + b * y * z, d + b * z * z))


def right_jacobian_rate_of(rv: RotationVector, phi_rate):
    """(d J_r / dt) dphi/dt = -A' s' (phi x phi') + B' s' phi x (phi x phi')
    + B phi' x (phi x phi'), with s = |phi|^2 and s' = 2 phi . phi'."""
    phi = rv.phi
    s_rate = 2.0 * dot(phi, phi_rate)
    first = cross(phi, phi_rate)
    return add(scale(-rv.da * s_rate, first), scale(rv.db * s_rate, cross(phi, first)),
               scale(rv.b, cross(phi_rate, first)))


def rotate_by_vector(phi, x):
    """exp([phi]x) x for a rotation vector given as a tuple."""
    return rotate(rotation_vector(phi), x)


def rotate_back_by_vector(phi, x):
    """exp(-[phi]x) x for a rotation vector given as a tuple."""
    return rotate_back(rotation_vector(phi), x)


def right_jacobian(phi, x):
    """J_r(phi) x (:func:`right_jacobian_of`) for a rotation vector given as a tuple."""
    return right_jacobian_of(rotation_vector(phi), x)


def right_jacobian_rate(phi, phi_rate):
    """(d J_r / dt) dphi/dt (:func:`right_jacobian_rate_of`) for a tuple."""
    return right_jacobian_rate_of(rotation_vector(phi), phi_rate)
