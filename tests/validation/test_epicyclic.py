"""Issue check 5, "Spinning rigid body": the locked pair spinning at constant velocity
(virtual thrust, gravity off, 3-D) against the linear epicyclic theory
xi'' + (H - iP) xi' - (M + iPT) xi = 0 (:mod:`iadsim.analysis.epicyclic`).

xi = beta_nr + i alpha_nr (non-rolling frame); a positive rate turns from +y to +z, the
sense of a positive p.  The theory's M, H, T come from the models' own derivatives about
the pair's CM (an independent derivation: it never calls the 3-D vector field).
"""

from dataclasses import replace

import numpy as np
import pytest

from iadsim import presets, simulate
from iadsim.analysis.epicyclic import case_epicyclic, fit_circular_modes, pair_mass_properties
from iadsim.analysis.modes3d import linear_modes_3d
from iadsim.constants import DEG

#: Spins of the check [deg/s]: -150 .. +150, zero included.
SPINS_DEG_S = (-150.0, -100.0, -50.0, 0.0, 50.0, 100.0, 150.0)
#: The issue's tolerance on the rates and the damping rates.
TOLERANCE = 0.005
#: Roll inertias (estimates, until the presets carry them) [kg m^2].
ROLL_INERTIA = {"aeroshell": 3400.0, "iad": 588.0}


def spinning(p_deg_s: float, alpha_deg: float = 1.0):
    s = presets.paper_scenario("constant-velocity", 1.0, 1.0, "stable", rigid=True)
    v = s.vehicle
    vehicle = replace(v, aeroshell=replace(v.aeroshell,
                                           roll_inertia_kg_m2=ROLL_INERTIA["aeroshell"]),
                      iad=replace(v.iad, roll_inertia_kg_m2=ROLL_INERTIA["iad"]))
    case = replace(s.case, motion="3d", duration_s=2.5,
                   initial=replace(s.case.initial, p_deg_s=p_deg_s, alpha_deg=alpha_deg))
    return vehicle, s.environment, case


def circular(modes):
    """The linearisation's two circular modes, the larger |Im| first."""
    found = [m.eigenvalue for m in modes if m.kind == "aeroshell-pitch"]
    assert len(found) == 2
    return sorted(found, key=lambda lam: -abs(lam.imag))


def relative_errors(measured, expected):
    """max over the pair of |d Im| / |Im| and |d Re| / |Re|, each measured root matched to
    the nearest expected one."""
    worst_rate = worst_decay = 0.0
    for lam in expected:
        near = min(measured, key=lambda m: abs(m - lam))
        worst_rate = max(worst_rate, abs(near.imag - lam.imag) / abs(lam.imag))
        worst_decay = max(worst_decay, abs(near.real - lam.real) / abs(lam.real))
    return worst_rate, worst_decay


@pytest.mark.parametrize("p_deg_s", SPINS_DEG_S)
def test_linearisation_matches_theory(p_deg_s):
    vehicle, environment, case = spinning(p_deg_s)
    theory = case_epicyclic(vehicle, environment, case)
    linear = circular(linear_modes_3d(vehicle, environment, case))
    # The complete second-order equation (with the product terms dM) is exact for the
    # linearised motion: agreement to the finite differences' ~1e-9.
    assert max(relative_errors(linear, theory.roots(complete=True))) < 1e-7
    # The classical theory (dM dropped) is within the 0.5 %: measured 2.3e-5 in
    # the rates and 6e-6 in the damping rates (dM / M = -4e-5).
    rate, decay = relative_errors(linear, theory.roots())
    assert rate < TOLERANCE and decay < TOLERANCE
    # ... and dM is what separates them: not round-off.
    assert 1e-6 < rate < 1e-4


def test_spin_splits_the_pitch_mode_as_the_theory_says():
    """P = I_x p / I_y: with M < 0 (statically stable) the nutation turns with the spin and
    the precession against it; the rates differ by P to first order: w1 + w2 = P exactly
    in the theory (the sum of the roots is -(H - iP))."""
    vehicle, environment, case = spinning(150.0)
    _, _, i_x, i_y = pair_mass_properties(vehicle)
    nutation, precession = circular(linear_modes_3d(vehicle, environment, case))
    spin = i_x * 150.0 * DEG / i_y
    assert nutation.imag > 0.0 > precession.imag
    assert nutation.imag + precession.imag == pytest.approx(spin, rel=1e-7)
    theory = case_epicyclic(vehicle, environment, case)
    assert nutation.real + precession.real == pytest.approx(-theory.h_per_s, rel=1e-7)


@pytest.mark.parametrize("p_deg_s", SPINS_DEG_S)
def test_simulation_matches_theory(p_deg_s):
    """Two circular modes fitted to the simulated xi(t) (1 deg start, 2.5 s) have the
    theory's rates and damping rates within 0.5 % (measured up to 3.5e-5 and 1.2e-5)."""
    vehicle, environment, case = spinning(p_deg_s)
    trajectory = simulate(vehicle, environment, case)
    assert trajectory.ok
    xi = (trajectory.derived["beta_nr_deg"] + 1j * trajectory.derived["alpha_nr_deg"]) * DEG
    fit = fit_circular_modes(trajectory.time_s, xi)
    assert fit.rms_residual < 1e-3 * np.max(np.abs(xi))
    rate, decay = relative_errors(fit.eigenvalues, case_epicyclic(vehicle, environment,
                                                                 case).roots())
    assert rate < TOLERANCE and decay < TOLERANCE
    # the fit resolves the theory much better than the tolerance: 1 deg is linear
    assert rate < 2e-4 and decay < 2e-4
