"""The aerodynamic load of an axisymmetric body in 3-D, from any aerodynamic model.

A model gives C_A, C_N, C_m as functions of the angle of attack (and Mach), and the damping
coefficients; for an axisymmetric body these are functions of the *total* angle of attack
alpha_T, with the normal force and the static moment in the plane of alpha_T (the plane of
the body axis and the velocity), the pitch damping acting on both transverse rates and the
roll damping on the roll rate.  In the planar limit (no side velocity, no yaw or roll
rate) this is the planar model's load (:func:`iadsim.dynamics.aero_load`) with
alpha_T = |alpha|: C_N and C_m are odd in alpha and C_A, C_mQ, C_NQ even.
"""

from typing import NamedTuple

import numpy as np

from iadsim.aero import optional

#: Cross-flow speed [m/s] added in quadrature: |v_perp| = sqrt(v^2 + w^2 + TINY^2) equals
#: sqrt(v^2 + w^2) to the bit above 1e-142 m/s, and at zero cross-flow it keeps the plane
#: direction C_N (v, w) / |v_perp| finite with the right derivative (C_N,alpha / u), so the
#: Jacobian at alpha_T = 0 (the modes of a trimmed vehicle) is exact.
TINY_CROSSFLOW_M_S = 1e-150


class BodyFlow(NamedTuple):
    """The flow at a body's moment reference point P, in the body's axes."""

    x_m: object  # P's x relative to C
    total_alpha_rad: object
    crossflow: tuple  # (v_P, w_P) / |v_perp|, the unit direction of the cross-flow
    speed_m_s: object
    dynamic_pressure_pa: object
    mach: object


def body_flow(model, velocity_c, rates, speed_c, density, mach_c, xp=np) -> BodyFlow:
    """Flow at P = (x_P, 0, 0): v_P = v_C + omega x r_CP = (u, v + r x_P, w - q x_P).

    ``velocity_c``: the velocity of C in the body's axes; ``rates``: the body's (p, q, r);
    ``speed_c``, ``density``, ``mach_c``: |v_C| and the free stream at C.
    """
    x_p = optional.moment_reference_x_m(model)
    u, v, w = velocity_c
    v_p, w_p = v + rates[2] * x_p, w - rates[1] * x_p
    cross_sq = v_p * v_p + w_p * w_p
    cross = xp.sqrt(cross_sq + TINY_CROSSFLOW_M_S * TINY_CROSSFLOW_M_S)
    speed = xp.sqrt(u * u + cross_sq)
    ratio = speed / speed_c
    return BodyFlow(x_m=x_p, total_alpha_rad=xp.arctan2(cross, u),
                    crossflow=(v_p / cross, w_p / cross), speed_m_s=speed,
                    dynamic_pressure_pa=0.5 * density * speed * speed, mach=mach_c * ratio)


def axisymmetric_load(body, flow: BodyFlow, rates, xp=np):
    """Force (3) and moment about C (3) of one body in its own axes.

    F = q S (-C_A, -C_N e_y + C_NQ r^, -C_N e_z - C_NQ q^) and
    M_P = q S d (C_lp p^, C_m e_z + C_mQ q^, -C_m e_y + C_mQ r^), with e the cross-flow
    direction, alpha_T the total angle of attack and x^ = x d / (2 V); the moment moves to
    C as M_C = M_P + r_CP x F.
    """
    model = body.aero
    alpha_t, mach = flow.total_alpha_rad, flow.mach
    c_a, c_n, c_m = model.coefficients(alpha_t, mach, xp)
    c_mq = model.pitch_damping(alpha_t, mach, xp)
    c_nq = optional.normal_force_damping(model, alpha_t, mach, xp)
    c_lp = optional.roll_damping(model)
    qs = flow.dynamic_pressure_pa * body.reference_area_m2
    half_d_over_v = body.reference_length_m / (2.0 * flow.speed_m_s)
    p_hat, q_hat, r_hat = (rate * half_d_over_v for rate in rates)
    e_y, e_z = flow.crossflow
    force = (-c_a * qs, (c_nq * r_hat - c_n * e_y) * qs, -(c_n * e_z + c_nq * q_hat) * qs)
    qsd = qs * body.reference_length_m
    moment = (c_lp * p_hat * qsd, (c_m * e_z + c_mq * q_hat) * qsd,
              (c_mq * r_hat - c_m * e_y) * qsd)
    x_p = flow.x_m
    return force, (moment[0], moment[1] - x_p * force[2], moment[2] + x_p * force[1])
