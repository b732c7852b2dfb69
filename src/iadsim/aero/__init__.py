"""Aerodynamic models.  Each one gives, for its body, in that body's axes at point C:

``coefficients(alpha_rad, mach, xp) -> (c_a, c_n, c_m)`` (static axial, normal and pitching
moment coefficients about C) and ``pitch_damping(alpha_rad, mach, xp) -> c_mq`` (per rad of
Q d / 2V).  Forces: axial C_A q S along -x, normal C_N q S along -z; moment
M = [C_m + C_mQ Q d / (2V)] q S d (paper eq 24).

Models: :class:`LinearAero` (the paper's Table 2 preset) and :class:`TabulatedAero`
(tables in alpha and Mach, from :mod:`iadsim.aero.newtonian` or a user's CSV file);
docs/aerodynamics.md gives the theory and the configuration keys.
"""

from typing import Protocol

from iadsim.aero.linear import CMQ_SETTINGS, LinearAero
from iadsim.aero.tabulated import TabulatedAero


class AeroModel(Protocol):
    def coefficients(self, alpha_rad, mach, xp): ...

    def pitch_damping(self, alpha_rad, mach, xp): ...


__all__ = ["AeroModel", "LinearAero", "TabulatedAero", "CMQ_SETTINGS"]
