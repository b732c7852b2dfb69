"""Small-alpha derivatives of any aerodynamic model, by central differences."""

import numpy as np

#: Angle step for the central differences [rad]; the paper's models are linear near zero.
ALPHA_STEP_RAD = 1.0e-4


def static_slopes(model, mach: float) -> tuple[float, float]:
    """(C_N,alpha, C_m,alpha) at alpha = 0 [1/rad]."""
    _, cn_plus, cm_plus = model.coefficients(ALPHA_STEP_RAD, mach, np)
    _, cn_minus, cm_minus = model.coefficients(-ALPHA_STEP_RAD, mach, np)
    scale = 2.0 * ALPHA_STEP_RAD
    return float((cn_plus - cn_minus) / scale), float((cm_plus - cm_minus) / scale)


def axial_at_zero(model, mach: float) -> float:
    return float(model.coefficients(0.0, mach, np)[0])


def damping_at_zero(model, mach: float) -> float:
    return float(model.pitch_damping(0.0, mach, np))
