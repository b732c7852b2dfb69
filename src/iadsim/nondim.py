"""Non-dimensional interface stiffness and damping, paper eqs (25)-(27) (docs/theory.md D5)."""

import math

import numpy as np

from iadsim import checks
from iadsim.aero.derivatives import about_attachment
from iadsim.dynamics import mass_matrix
from iadsim.errors import InputError
from iadsim.vehicle import Interface, Vehicle


def combined_moment_slope_area_length(vehicle: Vehicle, mach: float) -> float:
    """C_m,alpha,comb (S + S') d' = C_m,alpha S d + C_m,alpha' S' d'  [m^3 / rad], each
    slope about C (moved from the body's moment reference point)."""
    total = 0.0
    for body in (vehicle.aeroshell, vehicle.iad):
        cm_alpha = about_attachment(body, mach).cm_alpha
        total += cm_alpha * body.reference_area_m2 * body.reference_length_m
    return total


def aerodynamic_stiffness(vehicle: Vehicle, dynamic_pressure_pa: float, mach: float) -> float:
    """Denominator of eq (25): -C_m,alpha,comb q_inf,0 (S + S') d'  [N m / rad]."""
    if not dynamic_pressure_pa > 0.0:
        raise InputError("interface", "be given as kappa_nm_per_rad and eta_nms_per_rad: "
                         "kappa_hat and eta_hat need a positive initial dynamic pressure "
                         "(eq 25)", dynamic_pressure_pa)
    stiffness = -combined_moment_slope_area_length(vehicle, mach) * dynamic_pressure_pa
    if stiffness <= 0.0:
        raise InputError("vehicle.aero", "be statically stable about C (combined C_m,alpha < 0) "
                         "for kappa_hat to be defined", stiffness)
    return stiffness


def effective_inertia(vehicle: Vehicle) -> float:
    """I_eff = (1 - I / (I + I')) I = I I' / (I + I'), eq (27) taken literally [kg m^2]."""
    i_shell, i_iad = vehicle.aeroshell.inertia_kg_m2, vehicle.iad.inertia_kg_m2
    return i_shell * i_iad / (i_shell + i_iad)


def relative_mode_inertia(vehicle: Vehicle) -> float:
    """True inertia of the free pair's vacuum relative mode, 1 / (e^T M^-1 e), e = (0,0,1,-1).

    Notes
    -----
    In vacuum the spring acts on Delta theta only: K = kappa e e^T, so the one non-zero
    eigenvalue of M^-1 K is omega^2 = kappa e^T M^-1 e.  M includes the parallel-axis and
    coupling terms that the paper's I_eff leaves out.
    """
    e = np.array([0.0, 0.0, 1.0, -1.0])
    return float(1.0 / (e @ np.linalg.solve(mass_matrix(vehicle, 0.0), e)))


def kappa_eta_from_hats(vehicle: Vehicle, kappa_hat, eta_hat, dynamic_pressure_pa: float,
                        mach: float):
    """(kappa [N m/rad], eta [N m s/rad]) of kappa_hat (eq 25) and eta_hat (eqs 26-27):
    kappa = kappa_hat (-C_m,alpha,comb q0 (S + S') d'), eta = eta_hat 2 sqrt(kappa I_eff).
    Scalars or arrays (element-wise); the caller validates them."""
    kappa = kappa_hat * aerodynamic_stiffness(vehicle, dynamic_pressure_pa, mach)
    return kappa, eta_hat * 2.0 * np.sqrt(kappa * effective_inertia(vehicle))


def hats_from_kappa_eta(vehicle: Vehicle, kappa_nm_per_rad, eta_nms_per_rad,
                        dynamic_pressure_pa: float, mach: float):
    """(kappa_hat, eta_hat) of dimensional values, the inverse of
    :func:`kappa_eta_from_hats`; eta_hat is inf where kappa = 0 < eta.  Scalars or arrays."""
    kappa = np.asarray(kappa_nm_per_rad, dtype=float)
    eta = np.asarray(eta_nms_per_rad, dtype=float)
    kappa_hat = kappa / aerodynamic_stiffness(vehicle, dynamic_pressure_pa, mach)
    critical = 2.0 * np.sqrt(kappa * effective_inertia(vehicle))
    with np.errstate(divide="ignore", invalid="ignore"):
        eta_hat = np.where(critical > 0, eta / np.where(critical > 0, critical, 1.0),
                           np.where(eta == 0, 0.0, math.inf))
    return kappa_hat, eta_hat


def interface_from_hats(vehicle: Vehicle, kappa_hat: float, eta_hat: float,
                        dynamic_pressure_pa: float, mach: float) -> Interface:
    """Dimensional kappa, eta from kappa_hat (eq 25) and eta_hat (eqs 26-27)."""
    checks.non_negative("kappa_hat", kappa_hat)
    checks.non_negative("eta_hat", eta_hat)
    kappa, eta = kappa_eta_from_hats(vehicle, kappa_hat, eta_hat, dynamic_pressure_pa, mach)
    return Interface(kappa_nm_per_rad=float(kappa), eta_nms_per_rad=float(eta))


def hats_from_interface(vehicle: Vehicle, interface: Interface, dynamic_pressure_pa: float,
                        mach: float) -> tuple[float, float]:
    """(kappa_hat, eta_hat) of a dimensional interface; eta_hat is inf when kappa = 0 < eta."""
    kappa_hat, eta_hat = hats_from_kappa_eta(vehicle, interface.kappa_nm_per_rad,
                                             interface.eta_nms_per_rad, dynamic_pressure_pa,
                                             mach)
    return float(kappa_hat), float(eta_hat)


def relative_mode_damping_ratio(vehicle: Vehicle) -> float:
    """Damping ratio of the vacuum relative mode with its true inertia."""
    joint = vehicle.interface
    if joint.kappa_nm_per_rad == 0.0:
        return math.inf if joint.eta_nms_per_rad > 0 else 0.0
    return joint.eta_nms_per_rad / (2.0 * math.sqrt(joint.kappa_nm_per_rad
                                                    * relative_mode_inertia(vehicle)))
