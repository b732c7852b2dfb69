"""Small-alpha derivatives of any aerodynamic model, by central differences."""

from typing import NamedTuple

import numpy as np

from iadsim.aero import optional
from iadsim.aero.newtonian import transfer_small_alpha

#: Angle step for the central differences [rad]; the paper's models are linear near zero.
ALPHA_STEP_RAD = 1.0e-4


def static_slopes(model, mach: float) -> tuple[float, float]:
    """(C_N,alpha, C_m,alpha) at alpha = 0 [1/rad], about the model's own reference point."""
    _, cn_plus, cm_plus = model.coefficients(ALPHA_STEP_RAD, mach, np)
    _, cn_minus, cm_minus = model.coefficients(-ALPHA_STEP_RAD, mach, np)
    scale = 2.0 * ALPHA_STEP_RAD
    return float((cn_plus - cn_minus) / scale), float((cm_plus - cm_minus) / scale)


def axial_at_zero(model, mach: float) -> float:
    return float(model.coefficients(0.0, mach, np)[0])


def damping_at_zero(model, mach: float) -> float:
    return float(model.pitch_damping(0.0, mach, np))


def normal_damping_at_zero(model, mach: float) -> float:
    """C_NQ at alpha = 0 (0 for a model without one)."""
    return float(optional.normal_force_damping(model, 0.0, mach, np))


class AttachmentDerivatives(NamedTuple):
    """A body's derivatives at alpha = 0 about the attachment point C (per rad; the rate
    derivatives per rad of Q d / 2V for rotation about C)."""

    ca_zero: float
    cn_alpha: float
    cm_alpha: float
    cnq: float
    cmq: float


def about_attachment(body, mach: float) -> AttachmentDerivatives:
    """``body``'s small-alpha derivatives moved from its moment reference point P to C.

    C_m,alpha(C) = C_m,alpha(P) + (x_P / d) C_N,alpha and the rate terms of
    :func:`iadsim.aero.newtonian.transfer_small_alpha` (P a distance x_P ahead of C).  The
    same numbers as the model's own when P = C.
    """
    model = body.aero
    cn_alpha, cm_alpha = static_slopes(model, mach)
    x_p = float(optional.moment_reference_x_m(model))
    cnq, cmq = normal_damping_at_zero(model, mach), damping_at_zero(model, mach)
    if x_p != 0.0:
        cm_alpha, cnq, cmq = transfer_small_alpha(cm_alpha, cn_alpha, cnq, cmq, x_p,
                                                  body.reference_length_m)
    return AttachmentDerivatives(axial_at_zero(model, mach), cn_alpha, cm_alpha, cnq, cmq)
