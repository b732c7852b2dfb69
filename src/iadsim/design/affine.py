"""The linearised motion as an affine function of the interface: J = J0 + c r(kappa, eta)^T.

The interface moment M_R = -kappa Delta theta - eta (Q - Q') (eq 19) enters the generalised
forces linearly, as +M_R on the aeroshell's moment row and -M_R on the IAD's, and the mass
matrix does not depend on kappa or eta.  At a reference state with Delta theta = 0 and
Q = Q' (a trim, or a frozen point of a flight: M_R = 0 there) the Jacobian of the reduced
coordinates (:func:`iadsim.analysis.modes.linearise`) is therefore exactly

    J(kappa, eta) = J0 + c r^T,    r = -kappa e_dtheta - eta (e_Q - e_Q'),

with c the reduced-coordinate rates of the accelerations M^-1 (0, 0, 1, -1) that a unit
interface moment produces.  One central-difference Jacobian per reference point, then each
(kappa_hat, eta_hat) costs one small eigenproblem.  See docs/design.md.
"""

import math
from dataclasses import dataclass

import numpy as np

from iadsim import nondim, presets
from iadsim.analysis.modes import linearise
from iadsim.case import Case
from iadsim.dynamics import mass_matrix
from iadsim.environment import Environment
from iadsim.errors import InputError
from iadsim.simulate import equations_for
from iadsim.vehicle import Interface, Vehicle

#: A row of J0 (and its entry of c) below this fraction of the largest entry is zero: that
#: coordinate never changes (the constant-velocity speed, held by the virtual thrust) and its
#: exactly-zero eigenvalue is not a mode of the hinge problem.
NEUTRAL_ROW_TOLERANCE = 1e-12
#: Interface of the reference linearisation (any positive values give the same J0, c).
REFERENCE_KAPPA_HAT = 1.0
REFERENCE_ETA_HAT = 0.5


@dataclass(frozen=True)
class AffineJacobian:
    """J(kappa_hat, eta_hat) = J0 + c r^T at one reference state (module docstring).

    Attributes
    ----------
    coordinates
        Reduced coordinates kept (neutral ones removed), names of
        :data:`iadsim.analysis.modes.COORDINATES`.
    j0
        Jacobian with no interface [SI, 1/s and mixed].
    column
        c: rates of the kept coordinates per unit interface moment [per N m].
    stiffness_scale_nm_per_rad
        K_aero = -C_m,alpha,comb q_inf,0 (S + S') d' (eq 25): kappa = kappa_hat K_aero.
    effective_inertia_kg_m2
        I_eff (eq 27): eta = eta_hat 2 sqrt(kappa I_eff).
    neutral
        Coordinates removed because they never change (their eigenvalue is exactly 0).
    label
        Where the reference is ("trim", or "t = 12.5 s, Mach 3.9").
    speed_m_s
        Airspeed of the reference (scales dV/V in the mode shapes).
    reference_state
        The full 8-component state linearised about.
    """

    coordinates: tuple
    j0: np.ndarray
    column: np.ndarray
    stiffness_scale_nm_per_rad: float
    effective_inertia_kg_m2: float
    neutral: tuple = ()
    label: str = "trim"
    speed_m_s: float = 1.0
    reference_state: tuple = ()

    def interface(self, kappa_hat, eta_hat):
        """(kappa [N m/rad], eta [N m s/rad]) of the hats (arrays broadcast)."""
        kappa = np.asarray(kappa_hat) * self.stiffness_scale_nm_per_rad
        eta = np.asarray(eta_hat) * 2.0 * np.sqrt(kappa * self.effective_inertia_kg_m2)
        return kappa, eta

    def row(self, kappa_nm_per_rad: float, eta_nms_per_rad: float) -> np.ndarray:
        """r of J = J0 + c r^T for a dimensional interface."""
        r = np.zeros(len(self.coordinates))
        index = {name: i for i, name in enumerate(self.coordinates)}
        r[index["delta_theta_rad"]] = -kappa_nm_per_rad
        r[index["q_rad_s"]] = -eta_nms_per_rad
        r[index["q_iad_rad_s"]] = eta_nms_per_rad
        return r

    def log_derivative_rows(self, kappa_hat: float, eta_hat: float) -> tuple:
        """(dr/d ln kappa_hat, dr/d ln eta_hat): kappa ~ kappa_hat, eta ~ eta_hat kappa_hat^1/2."""
        kappa, eta = self.interface(kappa_hat, eta_hat)
        d_kappa = self.row(float(kappa), 0.5 * float(eta))
        d_eta = self.row(0.0, float(eta))
        return d_kappa, d_eta

    def jacobian(self, kappa_hat: float, eta_hat: float) -> np.ndarray:
        kappa, eta = self.interface(kappa_hat, eta_hat)
        return self.j0 + np.outer(self.column, self.row(float(kappa), float(eta)))

    def eigenvalues(self, kappa_hat: float, eta_hat: float) -> np.ndarray:
        return np.linalg.eigvals(self.jacobian(kappa_hat, eta_hat))


def _interface_column(vehicle: Vehicle, reference_state: np.ndarray, coordinates) -> np.ndarray:
    """c: rates of the reduced coordinates produced by a unit interface moment."""
    y = reference_state
    matrix = mass_matrix(vehicle, y[4] - y[5])
    du, dw, dq, dq_iad = np.linalg.solve(matrix, np.array([0.0, 0.0, 1.0, -1.0]))
    u, w = y[0], y[1]
    speed_sq = u * u + w * w
    rates = {"speed_m_s": (u * du + w * dw) / math.sqrt(speed_sq),
             "alpha_rad": (u * dw - w * du) / speed_sq, "q_rad_s": dq, "q_iad_rad_s": dq_iad}
    return np.array([rates.get(name, 0.0) for name in coordinates])


def _drop_neutral(coordinates, j0, column):
    """Remove coordinates whose row of J is identically zero (iteratively)."""
    keep = list(range(len(coordinates)))
    scale = max(float(np.abs(j0).max()), 1e-300)
    column_scale = max(float(np.abs(column).max()), 1e-300)
    while True:
        neutral = [i for i in keep
                   if np.abs(j0[i, keep]).max() <= NEUTRAL_ROW_TOLERANCE * scale
                   and abs(column[i]) <= NEUTRAL_ROW_TOLERANCE * column_scale]
        if not neutral:
            break
        keep = [i for i in keep if i not in neutral]
    dropped = tuple(coordinates[i] for i in range(len(coordinates)) if i not in keep)
    return (tuple(coordinates[i] for i in keep), j0[np.ix_(keep, keep)], column[keep],
            dropped)


def require_planar(case: Case) -> None:
    """Every design answer is of the planar motion: a 3-D case is refused (one line).

    Raises
    ------
    InputError
        Naming ``case.motion`` when it is not "planar".
    """
    if case.motion != "planar":
        raise InputError("case.motion", 'be "planar" for design (3-D stability boundaries '
                         "versus spin are not computed; sweep case.initial.p_deg_s "
                         "instead)", case.motion)


def affine_jacobian(vehicle: Vehicle, environment: Environment, case: Case,
                    reference_state, label: str = "trim") -> AffineJacobian:
    """J0, c at ``reference_state`` (Delta theta = 0, Q = Q'), hats of the case's q_inf,0.

    Raises
    ------
    InputError
        For a locked hinge (nothing to design), a reference with a loaded interface, or a
        vehicle that is not statically stable about C (kappa_hat undefined, eq 25).
    """
    require_planar(case)
    y_ref = np.asarray(reference_state, dtype=float)
    if vehicle.rigid:
        raise InputError("vehicle.rigid", "be false (a locked hinge has no interface to "
                         "design)", True)
    if y_ref[4] != y_ref[5] or y_ref[2] != y_ref[3]:
        raise InputError("reference_state", "have Delta theta = 0 and Q = Q' (an unloaded "
                         "interface)", y_ref.tolist())
    q0, mach0 = presets.initial_flight_condition(environment, case)
    scale = nondim.aerodynamic_stiffness(vehicle, q0, mach0)
    inertia = nondim.effective_inertia(vehicle)
    kappa = REFERENCE_KAPPA_HAT * scale
    eta = REFERENCE_ETA_HAT * 2.0 * math.sqrt(kappa * inertia)
    reference_vehicle = vehicle.with_interface(Interface(kappa, eta))
    lin = linearise(equations_for(reference_vehicle, environment, case), y_ref)
    if not {"delta_theta_rad", "q_rad_s", "q_iad_rad_s"} <= set(lin.coordinates):
        raise InputError("vehicle", "have a free hinge in the linearisation",
                         lin.coordinates)
    column = _interface_column(vehicle, y_ref, lin.coordinates)
    partial = AffineJacobian(lin.coordinates, lin.jacobian, column, scale, inertia)
    j0 = lin.jacobian - np.outer(column, partial.row(kappa, eta))
    coordinates, j0, column, neutral = _drop_neutral(lin.coordinates, j0, column)
    return AffineJacobian(coordinates, j0, column, scale, inertia, neutral, label,
                          float(math.hypot(y_ref[0], y_ref[1])), tuple(float(v) for v in y_ref))
