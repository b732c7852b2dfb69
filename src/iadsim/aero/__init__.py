"""Aerodynamic models.  Each one gives, for its body, in that body's axes at its moment
reference point P (``moment_reference_x_m``: x of P relative to the attachment point C,
x forward; 0, the default, is C):

``coefficients(alpha_rad, mach, xp) -> (c_a, c_n, c_m)`` (static axial, normal and pitching
moment coefficients about P) and ``pitch_damping(alpha_rad, mach, xp) -> c_mq`` (per rad of
Q d / 2V, rotation about P); optionally ``normal_force_damping(alpha_rad, mach, xp) ->
c_nq`` (0 when a model has none).  Forces: axial C_A q S along -x, normal
[C_N + C_NQ Q d / (2V)] q S along -z; moment about P, M_P = [C_m + C_mQ Q d / (2V)] q S d
(paper eq 24), with alpha, V, q and Mach those of P's velocity.  :mod:`iadsim.dynamics`
moves the moment to C (M_C = M_P + r_CP x F); docs/theory.md, "Loads".

Models: :class:`LinearAero` (the paper's Table 2 preset) and :class:`TabulatedAero`
(tables in alpha and Mach, from :mod:`iadsim.aero.newtonian` or a user's CSV file);
docs/aerodynamics.md gives the theory and the configuration keys.
"""

from typing import Protocol

from iadsim.aero.linear import CMQ_SETTINGS, LinearAero
from iadsim.aero.tabulated import TabulatedAero


class AeroModel(Protocol):
    moment_reference_x_m: float

    def coefficients(self, alpha_rad, mach, xp): ...

    def pitch_damping(self, alpha_rad, mach, xp): ...


__all__ = ["AeroModel", "LinearAero", "TabulatedAero", "CMQ_SETTINGS"]
