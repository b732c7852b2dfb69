"""Describing functions of an amplitude-dependent pitch damping, and a model whose C_mQ is
replaced by a constant (for the linearisation at a given amplitude).

For alpha = A cos psi over one cycle, the first harmonic of the damping moment
C_mQ(alpha) (Q d / 2V) with Q ~ -A omega sin psi gives the equivalent constant

    C_mQ,eff(A) = (2 / pi) int_0^pi C_mQ(A cos psi) sin^2 psi dpsi

(the energy C_mQ removes per cycle equals that of C_mQ,eff; Schoenenberger & Queen,
RTO-MP-AVT-152, 2008, the "mean-value" damping).  For C_mQ = c0 + c2 alpha^2 + c4 alpha^4,
C_mQ,eff = c0 + c2 A^2 / 4 + c4 A^4 / 8.
"""

from dataclasses import dataclass

import numpy as np

from iadsim.aero import optional

#: Points of the trapezoidal rule over the full period: the integrand C_mQ(A cos psi)
#: sin^2 psi is smooth and 2 pi-periodic, so the rule is exact for trigonometric
#: polynomials of degree < 64 (a polynomial C_mQ of degree <= 60 in alpha) and converges
#: geometrically for a smooth table (docs/analysis.md, "Limit cycles").
PERIOD_POINTS = 64


def effective_damping(model, amplitude_rad, mach, points: int = PERIOD_POINTS):
    """C_mQ,eff(A) of ``model`` at Mach ``mach`` (module docstring); ``amplitude_rad`` may
    be an array (the result has its shape)."""
    amplitude = np.asarray(amplitude_rad, dtype=float)
    psi = 2.0 * np.pi * np.arange(points) / points
    alpha = amplitude[..., None] * np.cos(psi)
    values = np.asarray(model.pitch_damping(alpha, mach, np), dtype=float)
    # (2/pi) int_0^pi = (1/pi) int_0^2pi, and the rule's weight is 2 pi / points.
    return (2.0 / points) * np.sum(values * np.sin(psi) ** 2, axis=-1)


@dataclass(frozen=True)
class ConstantDamping:
    """``model`` with its C_mQ(alpha) replaced by the constant ``cmq_per_rad``."""

    model: object
    cmq_per_rad: float

    @property
    def moment_reference_x_m(self) -> float:
        return float(optional.moment_reference_x_m(self.model))

    def coefficients(self, alpha_rad, mach, xp=np):
        return self.model.coefficients(alpha_rad, mach, xp)

    def pitch_damping(self, alpha_rad, mach, xp=np):
        return self.cmq_per_rad + 0.0 * alpha_rad

    def normal_force_damping(self, alpha_rad, mach, xp=np):
        return optional.normal_force_damping(self.model, alpha_rad, mach, xp)
