"""Aerodynamic models.  Each one gives, for its body, in that body's axes at point C:

``coefficients(alpha_rad, mach, xp) -> (c_a, c_n, c_m)`` (static axial, normal and pitching
moment coefficients about C) and ``pitch_damping(alpha_rad, mach, xp) -> c_mq`` (per rad of
Q d / 2V).  Forces: axial C_A q S along -x, normal C_N q S along -z; moment
M = [C_m + C_mQ Q d / (2V)] q S d (paper eq 24).
"""

from typing import Protocol

from iadsim.aero.linear import CMQ_SETTINGS, LinearAero


class AeroModel(Protocol):
    def coefficients(self, alpha_rad, mach, xp): ...

    def pitch_damping(self, alpha_rad, mach, xp): ...


__all__ = ["AeroModel", "LinearAero", "CMQ_SETTINGS"]
