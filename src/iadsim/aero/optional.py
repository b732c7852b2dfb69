"""The optional parts of an aerodynamic model (:class:`iadsim.aero.AeroModel`), read once
for every caller: a model that does not have them has them at their defaults."""

import numpy as np


def moment_reference_x_m(model) -> float:
    """x of the point the coefficients are about, relative to C [m] (0: C itself)."""
    return getattr(model, "moment_reference_x_m", 0.0)


def normal_force_damping(model, alpha_rad, mach, xp=np):
    """C_NQ about the reference point [per rad of Q d / (2V)] (0 without one)."""
    if not hasattr(model, "normal_force_damping"):
        return 0.0 * alpha_rad
    return model.normal_force_damping(alpha_rad, mach, xp)


def roll_damping(model) -> float:
    """C_lp, dC_l / d(p d / (2V)) [per rad] (0 without one: the paper has no roll)."""
    return getattr(model, "clp_per_rad", 0.0)
