"""The paper preset aerodynamics: linear C_N and C_m, C_A(alpha) = C_A,max cos^2(alpha)."""

from dataclasses import dataclass, replace

import numpy as np

from iadsim import checks

#: Pitch-damping settings of the paper (Sec. II.D): the Table 2 value, zero, or sign flipped.
CMQ_SETTINGS = ("stable", "neutral", "unstable")


@dataclass(frozen=True)
class LinearAero:
    """Linear aerodynamics about a moment reference point P on the body's axis
    (docs/theory.md D3; P = C, the attachment point, unless given).

    Parameters
    ----------
    ca_max
        Axial-force coefficient at zero angle of attack (Table 2 "Max C_A").
    cn_alpha_per_rad, cm_alpha_per_rad
        Normal-force and pitching-moment slopes about P [1/rad].
    cmq_per_rad
        Pitch-damping coefficient about P (rotation about P), dC_m / d(Q d / 2V) [1/rad], at
        alpha = 0.
    cmq_alpha2_per_rad3, cmq_alpha4_per_rad5
        Optional even-polynomial terms of the pitch damping (default 0):
        C_mQ(alpha) = c0 + c2 alpha^2 + c4 alpha^4, alpha in rad.  Real blunt bodies have a
        C_mQ that changes sign with alpha; the motion then settles on a limit cycle.
    cnq_per_rad
        Normal force due to pitch rate about P, dC_N / d(Q d / 2V) [1/rad] (default 0, the
        paper's model).  Moving the reference point by l d creates one of -2 l C_N,alpha
        (:func:`iadsim.aero.newtonian.transfer_small_alpha`); the cmq setting leaves it as
        it is.
    moment_reference_x_m
        x of P in the body frame relative to C [m] (x forward, as ``Body.x_cm_m``); 0 is C.
        alpha is P's angle of attack, from P's velocity (docs/theory.md, "Loads").
    clp_per_rad
        Roll damping dC_l / d(p d / (2V)) [1/rad] (default 0; < 0 damps).  Read only by the
        3-D model (:func:`iadsim.aero.optional.roll_damping`); the cmq setting leaves it as
        it is.

    Notes
    -----
    C_A = C_A,max cos^2(alpha) is a documented stand-in for "maximum at zero alpha";
    C_N = C_N,alpha alpha and C_m = C_m,alpha alpha (paper Sec. II.D, eq 24).
    """

    ca_max: float
    cn_alpha_per_rad: float
    cm_alpha_per_rad: float
    cmq_per_rad: float
    cmq_alpha2_per_rad3: float = 0.0
    cmq_alpha4_per_rad5: float = 0.0
    cnq_per_rad: float = 0.0
    moment_reference_x_m: float = 0.0
    clp_per_rad: float = 0.0

    def __post_init__(self) -> None:
        checks.non_negative("ca_max", self.ca_max)
        checks.finite("cn_alpha_per_rad", self.cn_alpha_per_rad)
        checks.finite("cm_alpha_per_rad", self.cm_alpha_per_rad)
        checks.finite("cmq_per_rad", self.cmq_per_rad)
        checks.finite("cmq_alpha2_per_rad3", self.cmq_alpha2_per_rad3)
        checks.finite("cmq_alpha4_per_rad5", self.cmq_alpha4_per_rad5)
        checks.finite("cnq_per_rad", self.cnq_per_rad)
        checks.finite("moment_reference_x_m", self.moment_reference_x_m)
        checks.finite("clp_per_rad", self.clp_per_rad)

    def coefficients(self, alpha_rad, mach, xp=np):
        c_a = self.ca_max * xp.cos(alpha_rad) ** 2
        c_n = self.cn_alpha_per_rad * alpha_rad
        c_m = self.cm_alpha_per_rad * alpha_rad
        return c_a, c_n, c_m

    def pitch_damping(self, alpha_rad, mach, xp=np):
        """C_mQ(alpha) = c0 + alpha^2 (c2 + alpha^2 c4) (exactly c0 when c2 = c4 = 0)."""
        alpha_sq = alpha_rad * alpha_rad
        return self.cmq_per_rad + alpha_sq * (self.cmq_alpha2_per_rad3
                                              + alpha_sq * self.cmq_alpha4_per_rad5)

    def normal_force_damping(self, alpha_rad, mach, xp=np):
        """C_NQ about P [per rad of Q d / (2 V)]."""
        return self.cnq_per_rad + 0.0 * alpha_rad

    def with_cmq_setting(self, setting: str, stable_cmq_per_rad: float | None = None
                         ) -> "LinearAero":
        """Copy with the whole C_mQ(alpha) kept ("stable"), zeroed ("neutral") or
        sign-flipped ("unstable"); ``stable_cmq_per_rad`` replaces c0 first (the paper
        preset's Table 2 value)."""
        checks.one_of("cmq", setting, CMQ_SETTINGS)
        sign = {"stable": 1.0, "neutral": 0.0, "unstable": -1.0}[setting]
        c0 = self.cmq_per_rad if stable_cmq_per_rad is None else stable_cmq_per_rad
        return replace(self, cmq_per_rad=sign * c0,
                       cmq_alpha2_per_rad3=sign * self.cmq_alpha2_per_rad3,
                       cmq_alpha4_per_rad5=sign * self.cmq_alpha4_per_rad5)
