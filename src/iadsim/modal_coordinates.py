"""The coordinates of the linearised motion (:mod:`iadsim.analysis.modes`), written once
with an array namespace ``xp`` for the finite-difference Jacobian (NumPy) and the
forward-mode AD one of the batched backend (:func:`iadsim.backends.jax_backend.modal_eigenvalues`).

Airspeed and angle of attack of C replace the body-axis u, w: at a trim any coordinates
give the same eigenvalues, but at a frozen point of a decelerating flight the body-axis w
would carry the drag deceleration into the pitch mode's decay (d(w/u)/dt differs from
(dw/dt)/u by the -du/dt term).  Downrange is never a coordinate (nothing depends on it).
"""

import numpy as np

#: The coordinates, in order: airspeed, angle of attack, the pitch rates, the hinge angle
#: Delta theta = theta - theta', the common pitch theta, altitude.
COORDINATES = ("speed_m_s", "alpha_rad", "q_rad_s", "q_iad_rad_s", "delta_theta_rad",
               "theta_rad", "altitude_m")
#: The coordinates of the hinge: absent when it is locked (Q' = Q, Delta theta = 0).
HINGE_COORDINATES = ("q_iad_rad_s", "delta_theta_rad")


def from_state(y, xp=np):
    """The coordinates of a full state ``y`` (8 components)."""
    u, w = y[0], y[1]
    return xp.stack([xp.sqrt(u * u + w * w), xp.arctan2(w, u), y[2], y[3], y[4] - y[5], y[4],
                     y[6]])


def to_state(z, y_ref, rigid: bool, xp=np):
    """The full state of coordinates ``z`` (7, or (7, k): k points at once), downrange kept
    at the reference ``y_ref``; a locked hinge (``rigid``) ignores the hinge coordinates."""
    speed, alpha, q_rate, q_iad, delta_theta, theta, altitude = (z[i] for i in range(7))
    if rigid:
        q_iad, delta_theta = q_rate, 0.0 * q_rate
    return xp.stack([speed * xp.cos(alpha), speed * xp.sin(alpha), q_rate, q_iad, theta,
                     theta - delta_theta, altitude, y_ref[7] + 0.0 * speed])


def rates(y, dydt, xp=np):
    """Time derivatives of the coordinates from the state and its derivative."""
    u, w = y[0], y[1]
    speed_sq = u * u + w * w
    return xp.stack([(u * dydt[0] + w * dydt[1]) / xp.sqrt(speed_sq),
                     (u * dydt[1] - w * dydt[0]) / speed_sq, dydt[2], dydt[3],
                     dydt[4] - dydt[5], dydt[4], dydt[6]])
