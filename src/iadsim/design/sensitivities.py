"""Sensitivities of the boundary: d(kappa_hat on the boundary)/dp for vehicle parameters.

At a boundary point g(kappa_hat, eta_hat; p) = 0 (g the margin excess of the tracked
eigenvalue), implicit differentiation at fixed eta_hat gives

    d kappa_hat / dp = -(dg/dp) / (dg/dkappa_hat),

with dg/dkappa_hat from the left/right eigenvectors of the affine Jacobian and dg/dp from
the eigenvalue of J rebuilt at p +- dp (central differences).  The hats are those of the
perturbed vehicle (K_aero and I_eff move with p).  :func:`finite_difference` re-solves the
boundary at p +- dp for the check.  See docs/design.md.

"Hinge location" moves the attachment point C by dx forward along the aeroshell axis with
both bodies fixed: each body's centre of mass and its moment reference point (the point its
coefficients are about, ``moment_reference_x_m``) move by -dx relative to C, and the
coefficients stay as they are.  The loads at C then follow from the dynamics' transfer
(M_C = M_P + r_CP x F, alpha at P): to first order C_m,alpha about C changes by
-C_N,alpha dx / d, C_mQ by +2 C_m,alpha dx / d, and a C_NQ of +2 C_N,alpha dx / d appears
(:func:`iadsim.aero.newtonian.transfer_small_alpha`).  Any aerodynamic model.
"""

import math
from dataclasses import dataclass, replace

from iadsim.aero.linear import LinearAero
from iadsim.design.affine import affine_jacobian
from iadsim.design.queries import _newton_kappa
from iadsim.design.spectrum import STATIC, log_gradient, spectrum
from iadsim.errors import InputError

#: name -> (unit, needs linear aerodynamics)
PARAMETERS = {
    "aeroshell.x_cm_m": ("m", False),
    "iad.x_cm_m": ("m", False),
    "aeroshell.mass_kg": ("kg", False),
    "iad.mass_kg": ("kg", False),
    "aeroshell.inertia_kg_m2": ("kg m^2", False),
    "iad.inertia_kg_m2": ("kg m^2", False),
    "hinge.x_m": ("m", False),
    "aeroshell.cm_alpha_per_rad": ("1/rad", True),
    "iad.cm_alpha_per_rad": ("1/rad", True),
    "aeroshell.cmq_per_rad": ("1/rad", True),
    "iad.cmq_per_rad": ("1/rad", True),
}
#: Relative step of the central differences in p (of the parameter's scale).
RELATIVE_STEP = 1e-4


@dataclass(frozen=True)
class Sensitivity:
    """d kappa_hat / dp at one boundary point, with its units and a scale to rank by.

    ``elasticity`` = (scale / kappa_hat) d kappa_hat / dp: the relative move of the
    boundary per relative change of p, where scale is |p|, or for a parameter whose value
    is 0 a stated scale (``scale_note``).  ``finite_difference`` is the check by re-solved
    boundaries, None only with the reason in ``finite_difference_note`` (or when no check
    was asked for).
    """

    parameter: str
    value: float
    unit: str
    dkappa_hat_dp: float
    dkappa_nm_per_rad_dp: float
    elasticity: float
    scale: float
    scale_note: str
    finite_difference: float | None = None
    finite_difference_note: str = ""

    def as_dict(self) -> dict:
        out = dict(self.__dict__)
        out["units"] = {"dkappa_hat_dp": f"1/({self.unit})",
                        "dkappa_nm_per_rad_dp": f"N m/rad/({self.unit})", "elasticity": "1"}
        return out


def parameter_value(vehicle, name: str) -> float:
    if name == "hinge.x_m":
        return 0.0
    body_name, field = name.split(".")
    body = getattr(vehicle, body_name)
    if field in ("cm_alpha_per_rad", "cmq_per_rad"):
        return float(getattr(body.aero, field))
    return float(getattr(body, field))


def _scale(vehicle, name: str) -> tuple[float, str]:
    value = parameter_value(vehicle, name)
    if value != 0.0:
        return abs(value), "|p|"
    if name == "hinge.x_m":
        return abs(vehicle.aeroshell.x_cm_m) or 1.0, "|aeroshell x_cm| (hinge shift)"
    body = getattr(vehicle, name.split(".")[0])
    return abs(body.aero.cm_alpha_per_rad) or 1.0, "|C_m,alpha| of that body (p = 0)"


def perturbed(vehicle, name: str, delta: float):
    """The vehicle with parameter ``name`` moved by ``delta`` (its own unit)."""
    if name not in PARAMETERS:
        raise InputError("parameter", f"be one of {', '.join(PARAMETERS)}", name)
    if PARAMETERS[name][1] and not all(isinstance(b.aero, LinearAero)
                                       for b in (vehicle.aeroshell, vehicle.iad)):
        raise InputError(name, "apply to linear aerodynamics (model = 'linear')",
                         type(vehicle.aeroshell.aero).__name__)
    if name == "hinge.x_m":
        bodies = {}
        for body_name in ("aeroshell", "iad"):
            body = getattr(vehicle, body_name)
            aero = replace(body.aero, moment_reference_x_m=body.aero.moment_reference_x_m
                           - delta)
            bodies[body_name] = replace(body, x_cm_m=body.x_cm_m - delta, aero=aero)
        return replace(vehicle, **bodies)
    body_name, field = name.split(".")
    body = getattr(vehicle, body_name)
    if field in ("cm_alpha_per_rad", "cmq_per_rad"):
        new = replace(body, aero=replace(body.aero, **{field: getattr(body.aero, field)
                                                       + delta}))
    else:
        new = replace(body, **{field: getattr(body, field) + delta})
    return replace(vehicle, **{body_name: new})


def _excess(rule, affine, kappa_hat, eta_hat, eigenvalue, static):
    point = spectrum(affine, kappa_hat, eta_hat)
    index = point.nearest(eigenvalue, upper_half=not static)
    return rule.excess(complex(point.values[index]))


def _finite_difference(rule, affines, eta_hat, kappa_hat, eigenvalue, static, delta):
    """(d kappa_hat / dp from the boundaries re-solved at p + delta and p - delta, "") or
    (None, why a root was not found)."""
    roots = []
    for affine in affines:
        root, reason = _newton_kappa(affine, rule, eta_hat, math.log10(kappa_hat), eigenvalue,
                                     static, polish=True)
        if root is None:
            return None, f"boundary at {affine.label}: {reason}"
        roots.append(10.0 ** root[0])
    return (roots[0] - roots[1]) / (2.0 * delta), ""


def boundary_sensitivities(vehicle, environment, case, reference_state, crossing, margin,
                           parameters=None, check: bool = True) -> list[Sensitivity]:
    """Ranked d kappa_hat/dp at ``crossing`` (a :class:`~iadsim.design.queries.Crossing`).

    Parameters
    ----------
    vehicle, environment, case, reference_state
        The configuration and the reference the crossing was found at.
    crossing
        A boundary point at fixed eta_hat (from :func:`~iadsim.design.queries.min_stiffness`).
    margin
        The margin of a dynamic crossing (a static one uses the real root = 0).
    parameters
        Names from :data:`PARAMETERS` (default: all that apply to the vehicle's aero).
    check
        Also re-solve the boundary at p +- dp (``finite_difference``).

    Returns
    -------
    list of Sensitivity, largest |elasticity| first.
    """
    static = crossing.cause == "static"
    rule = STATIC if static else margin
    if not (math.isfinite(crossing.decay_per_s) and math.isfinite(crossing.omega_rad_s)):
        raise InputError("crossing", "track an eigenvalue (an oscillatory mode or a real "
                         "root at the boundary)", crossing.note or crossing.kappa_hat)
    linear = all(isinstance(b.aero, LinearAero) for b in (vehicle.aeroshell, vehicle.iad))
    names = list(parameters) if parameters else [n for n, (_, aero) in PARAMETERS.items()
                                                 if linear or not aero]
    base = affine_jacobian(vehicle, environment, case, reference_state, "base")
    k, e = crossing.kappa_hat, crossing.eta_hat
    eigenvalue = complex(crossing.decay_per_s, crossing.omega_rad_s)
    point = spectrum(base, k, e)
    index = point.nearest(eigenvalue, upper_half=not static)

    d_log_k, _ = log_gradient(base, point, index)
    dg_dk = rule.excess_derivative(complex(point.values[index]), d_log_k) / (k * math.log(10))
    if dg_dk == 0.0:
        raise InputError("crossing", "be a transversal crossing (dg/dkappa_hat != 0)", k)
    out = []
    for name in names:
        scale, note = _scale(vehicle, name)
        delta = RELATIVE_STEP * scale
        plus = affine_jacobian(perturbed(vehicle, name, delta), environment, case,
                               reference_state, "plus")
        minus = affine_jacobian(perturbed(vehicle, name, -delta), environment, case,
                                reference_state, "minus")
        dg_dp = (_excess(rule, plus, k, e, eigenvalue, static)
                 - _excess(rule, minus, k, e, eigenvalue, static)) / (2.0 * delta)
        dk_dp = -dg_dp / dg_dk
        scale_k = base.stiffness_scale_nm_per_rad
        d_scale = (plus.stiffness_scale_nm_per_rad - minus.stiffness_scale_nm_per_rad) / (
            2.0 * delta)
        fd, fd_note = _finite_difference(rule, (plus, minus), e, k, eigenvalue, static,
                                         delta) if check else (None, "not asked for")
        out.append(Sensitivity(name, parameter_value(vehicle, name), PARAMETERS[name][0],
                               dk_dp, scale_k * dk_dp + k * d_scale, scale * dk_dp / k,
                               scale, note, fd, fd_note))
    return sorted(out, key=lambda s: -abs(s.elasticity))
