"""Coefficients about a moment reference point P: transfer identities and the hinge shift.

A body whose coefficients are given about a point P a distance x_P ahead of C (alpha
evaluated at P) is, to first order in alpha and Q d / 2V, the same body with coefficients
about C.  With l = x_P / d, alpha_P = alpha_C - 2 l (Q d / 2V), and M_C = M_P + x_P N:

    C_m,alpha(C) = C_m,alpha(P) + l C_N,alpha
    C_NQ(C)      = C_NQ(P) - 2 l C_N,alpha
    C_mQ(C)      = C_mQ(P) + l C_NQ(P) - 2 l C_m,alpha(P) - 2 l^2 C_N,alpha

(derived here from those two relations; the Kane test, tests/validation/
test_eom_symbolic.py, checks the full nonlinear loads at P).  Linearised modes are
first-order objects, so the two descriptions must give the same eigenvalues.

"Moving the hinge" by dx with both bodies fixed moves both centres of mass and both
reference points by -dx relative to C; the boundary's derivative from
:func:`iadsim.design.boundary_sensitivities` must equal the difference of boundaries
computed from configurations moved that way through the configuration paths.
"""

from dataclasses import replace

import numpy as np
import pytest

from iadsim import config, paths, presets
from iadsim.analysis.modes import linear_modes
from iadsim.analysis.rigid_body import locked_coefficients
from iadsim.design import Margin, boundary_sensitivities, min_stiffness, trim_reference

#: Reference points of the two bodies, ahead of C (+) or aft (-) [m].
X_P = {"aeroshell": 0.6, "iad": -1.3}
#: A normal force due to pitch rate about P, per body [1/rad].
CNQ_P = {"aeroshell": 0.4, "iad": -0.2}
#: Eigenvalues of central-difference Jacobians (relative step 1e-6) agree to ~1e-8 of the
#: spectral radius; 1e-6 is the stated margin.
EIGEN_RTOL = 1e-6


def about_p(vehicle):
    """The paper's coefficients, declared to be about P (with a C_NQ): a new vehicle."""
    bodies = {}
    for name in ("aeroshell", "iad"):
        body = getattr(vehicle, name)
        aero = replace(body.aero, moment_reference_x_m=X_P[name], cnq_per_rad=CNQ_P[name])
        bodies[name] = replace(body, aero=aero)
    return replace(vehicle, **bodies)


def transferred_to_c(vehicle):
    """The same vehicle with each body's coefficients moved to C by hand (module docstring)."""
    bodies = {}
    for name in ("aeroshell", "iad"):
        body = getattr(vehicle, name)
        a = body.aero
        ell = a.moment_reference_x_m / body.reference_length_m
        cm_alpha = a.cm_alpha_per_rad + ell * a.cn_alpha_per_rad
        cnq = a.cnq_per_rad - 2.0 * ell * a.cn_alpha_per_rad
        cmq = (a.cmq_per_rad + ell * a.cnq_per_rad - 2.0 * ell * a.cm_alpha_per_rad
               - 2.0 * ell * ell * a.cn_alpha_per_rad)
        aero = replace(a, cm_alpha_per_rad=cm_alpha, cnq_per_rad=cnq, cmq_per_rad=cmq,
                       moment_reference_x_m=0.0)
        bodies[name] = replace(body, aero=aero)
    return replace(vehicle, **bodies)


def eigenvalues(vehicle, scenario):
    modes = linear_modes(vehicle, scenario.environment, scenario.case)
    return np.sort_complex(np.array([complex(m.decay_per_s, m.omega_rad_s) for m in modes]))


@pytest.mark.parametrize("case", ["constant-velocity", "free-flight"])
@pytest.mark.parametrize("kappa_hat, eta_hat, cmq", [(0.5, 0.3, "stable"), (3.0, 1.0, "neutral"),
                                                     (30.0, 2.0, "unstable")])
def test_a_vehicle_about_p_has_the_modes_of_its_transfer_to_c(case, kappa_hat, eta_hat, cmq):
    scenario = presets.paper_scenario(case, kappa_hat, eta_hat, cmq)
    given = about_p(scenario.vehicle)
    ours = eigenvalues(given, scenario)
    theirs = eigenvalues(transferred_to_c(given), scenario)
    radius = np.abs(theirs).max()
    assert ours.shape == theirs.shape
    assert np.abs(ours - theirs).max() <= EIGEN_RTOL * radius, (ours, theirs)
    # Discrimination: the same numbers about C (no transfer) are another vehicle.
    untransferred = eigenvalues(replace(given, **{
        name: replace(getattr(given, name), aero=replace(getattr(given, name).aero,
                                                         moment_reference_x_m=0.0))
        for name in ("aeroshell", "iad")}), scenario)
    moving = np.abs(theirs) > EIGEN_RTOL * radius  # not the ignorable zero root
    assert np.max(np.abs(untransferred - theirs)[moving] / np.abs(theirs[moving])) > 1e-2


def test_the_locked_closed_forms_see_the_transfer():
    scenario = presets.paper_scenario("constant-velocity", 1.0, 1.0, "stable")
    given = about_p(scenario.vehicle)
    for thrust in (False, True):
        ours = locked_coefficients(given, 4.6, virtual_thrust=thrust)
        theirs = locked_coefficients(transferred_to_c(given), 4.6, virtual_thrust=thrust)
        assert ours.c_m_alpha == pytest.approx(theirs.c_m_alpha, rel=1e-9)
        assert ours.c_mq == pytest.approx(theirs.c_mq, rel=1e-9)
        assert ours.c_mq != pytest.approx(
            locked_coefficients(scenario.vehicle, 4.6, virtual_thrust=thrust).c_mq, rel=1e-3)


# ----------------------------------------------------------------------------- hinge shift

SHIFT_M = 2e-3  # dx of the moved configurations (O(dx^2) error ~1e-6 relative here)


def moved_scenario(dx: float):
    """The paper's constant-velocity scenario with C moved forward by dx, written as a
    configuration: both x_cm_m and both aero.moment_reference_x_m reduced by dx."""
    explicit = paths.explicit_tables({"case": {"preset": "constant-velocity"},
                                      "interface": {"kappa_hat": 1.0, "eta_hat": 1.0}})
    values = {}
    for body in ("aeroshell", "iad"):
        table = explicit["vehicle"][body]
        values[f"vehicle.{body}.x_cm_m"] = table["x_cm_m"] - dx
        values[f"vehicle.{body}.aero.moment_reference_x_m"] = \
            table["aero"]["moment_reference_x_m"] - dx
    run = config.from_dict(paths.apply(explicit, values))
    return run


@pytest.mark.parametrize("eta_hat", [0.05, 1.0])
def test_hinge_shift_derivative_is_the_difference_of_moved_configurations(eta_hat):
    base = moved_scenario(0.0)
    trim = trim_reference(base.vehicle, base.environment, base.case)
    crossing = min_stiffness(trim, eta_hat).crossings[0]
    (row,) = boundary_sensitivities(base.vehicle, base.environment, base.case,
                                    np.asarray(trim.reference_state), crossing, Margin(),
                                    parameters=["hinge.x_m"], check=False)
    boundaries = []
    for dx in (SHIFT_M, -SHIFT_M):
        moved = moved_scenario(dx)
        assert moved.vehicle.aeroshell.aero.moment_reference_x_m == -dx
        reference = trim_reference(moved.vehicle, moved.environment, moved.case)
        answer = min_stiffness(reference, eta_hat)
        nearest = min(answer.crossings,
                      key=lambda c: abs(np.log(c.kappa_hat / crossing.kappa_hat)))
        boundaries.append(nearest.kappa_hat)
    difference = (boundaries[0] - boundaries[1]) / (2.0 * SHIFT_M)
    assert row.dkappa_hat_dp == pytest.approx(difference, rel=1e-4)
    assert abs(row.elasticity) > 0.01  # a derivative that can be told from zero
