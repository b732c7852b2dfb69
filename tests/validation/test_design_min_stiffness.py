"""min-stiffness against simulation, and the sensitivities against finite differences.

For the paper vehicle (constant velocity, C_mQ = 0) the stable kappa_hat interval at
eta_hat = 0.05 is bounded below (B > 0 at low stiffness, the lower-left branch of Fig 6):
there the answer is a true minimum stiffness.  At eta_hat = 1 the margin holds already at
the box's lower edge and is lost again above kappa_hat ~ 14.7 (the high-stiffness
dynamically unstable region of Fig 6).  Each crossing is checked by simulating the paper's
constant-velocity case (5 s, alpha0 = 5 deg, SciPy LSODA) at 0.98x and 1.02x and fitting
eq 28 to alpha(t).
"""

import numpy as np
import pytest

from iadsim import presets
from iadsim.analysis.fit import fit_decay
from iadsim.design import Margin, boundary_sensitivities, min_stiffness, trim_reference
from iadsim.simulate import simulate


@pytest.fixture(scope="module")
def trim():
    s = presets.paper_scenario("constant-velocity", 1.0, 1.0, "neutral")
    return trim_reference(s.vehicle, s.environment, s.case)


def fitted_b(kappa_hat: float, eta_hat: float) -> float:
    s = presets.paper_scenario("constant-velocity", kappa_hat, eta_hat, "neutral")
    trajectory = simulate(s.vehicle, s.environment, s.case)
    fit = fit_decay(trajectory.time_s, np.degrees(np.arctan2(trajectory.states[1],
                                                             trajectory.states[0])))
    assert fit.accepted, fit.reason
    return fit.b_long_per_s


def test_minimum_stiffness_at_low_damping_is_a_simulated_boundary(trim):
    answer = min_stiffness(trim, 0.05)
    assert not answer.at_box_edge and 1e-3 < answer.kappa_hat < 1e-2
    assert answer.kappa_nm_per_rad == pytest.approx(
        answer.kappa_hat * trim.stiffness_scale_nm_per_rad)
    assert fitted_b(1.02 * answer.kappa_hat, 0.05) < 0.0  # dynamically stable
    assert fitted_b(0.98 * answer.kappa_hat, 0.05) > 0.0  # not


def test_margin_lost_again_above_at_eta_hat_1(trim):
    answer = min_stiffness(trim, 1.0)
    assert answer.at_box_edge and answer.kappa_hat == 1e-3
    upper = answer.lost_again_at_kappa_hat
    assert 10.0 < upper < 20.0 and "lost again above" in answer.message
    assert fitted_b(0.98 * upper, 1.0) < 0.0
    assert fitted_b(1.02 * upper, 1.0) > 0.0


@pytest.mark.parametrize("eta_hat", [0.05, 1.0])
def test_sensitivities_match_finite_differences(trim, eta_hat):
    s = presets.paper_scenario("constant-velocity", 1.0, 1.0, "neutral")
    answer = min_stiffness(trim, eta_hat)
    crossing = answer.crossings[0]
    table = boundary_sensitivities(s.vehicle, s.environment, s.case,
                                   np.asarray(trim.reference_state), crossing, Margin())
    assert len(table) == 11
    for row in table:
        assert row.finite_difference is not None, (row.parameter, row.finite_difference_note)
        assert abs(row.dkappa_hat_dp - row.finite_difference) <= 1e-4 * abs(
            row.finite_difference), row
    elasticities = [abs(r.elasticity) for r in table]
    assert elasticities == sorted(elasticities, reverse=True)
