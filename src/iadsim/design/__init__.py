"""Design answers from the linearised motion (``iadsim design``).

The Jacobian at a reference point is affine in the interface (:mod:`.affine`), so a
boundary in (kappa_hat, eta_hat) is traced by pseudo-arclength continuation
(:mod:`.continuation`), the requirement queries scan one axis and refine by Newton
(:mod:`.queries`), and the boundary's sensitivities come by implicit differentiation
(:mod:`.sensitivities`).  NumPy only: no JAX on this path.  See docs/design.md.

Example
-------
>>> from iadsim import presets, design
>>> s = presets.paper_scenario("constant-velocity", 1.0, 1.0, "neutral")
>>> trim = design.trim_reference(s.vehicle, s.environment, s.case)
>>> boundary = design.trace_boundaries(trim)                      # doctest: +SKIP
>>> design.min_stiffness(trim, eta_hat=0.05).kappa_hat              # doctest: +SKIP
"""

from iadsim.design.affine import AffineJacobian, affine_jacobian
from iadsim.design.continuation import (
    Boundary,
    BoundaryPoint,
    Box,
    Branch,
    ContinuationSettings,
    trace_boundaries,
)
from iadsim.design.queries import (
    Crossing,
    DampingAnswer,
    StiffnessAnswer,
    best_damping,
    min_stiffness,
)
from iadsim.design.references import flight_references, least_stable, trim_reference
from iadsim.design.sensitivities import PARAMETERS, Sensitivity, boundary_sensitivities
from iadsim.design.spectrum import Margin

__all__ = ["PARAMETERS", "AffineJacobian", "Boundary", "BoundaryPoint", "Box", "Branch",
           "ContinuationSettings", "Crossing", "DampingAnswer", "Margin", "Sensitivity",
           "StiffnessAnswer", "affine_jacobian", "best_damping", "boundary_sensitivities",
           "flight_references", "least_stable", "min_stiffness", "trace_boundaries",
           "trim_reference"]
