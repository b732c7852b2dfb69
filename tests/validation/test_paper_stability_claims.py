"""The paper's statements about stability (Sec. III.B-D, Figs 6-11), checked through the
analysis layer: the eq-28 B of constant-velocity runs, the linearised modes, and the
free-flight regimes."""

import pytest

from iadsim import presets, simulate
from iadsim.analysis.fit import fit_decay
from iadsim.analysis.modes import compare_fit, linear_modes
from iadsim.analysis.regime import classify_regime


def constant_velocity_b(kappa_hat, eta_hat, cmq="neutral"):
    scenario = presets.paper_scenario("constant-velocity", kappa_hat, eta_hat, cmq)
    trajectory = simulate(scenario.vehicle, scenario.environment, scenario.case)
    fit = fit_decay(trajectory.time_s, trajectory["alpha_deg"])
    modes = linear_modes(scenario.vehicle, scenario.environment, scenario.case)
    return fit, compare_fit(fit, modes)


def free_flight(kappa_hat, eta_hat, cmq="neutral", **kwargs):
    scenario = presets.paper_scenario("free-flight", kappa_hat, eta_hat, cmq, **kwargs)
    trajectory = simulate(scenario.vehicle, scenario.environment, scenario.case)
    return trajectory, classify_regime(trajectory.time_s, trajectory["alpha_deg"],
                                       trajectory.termination)


# --- constant velocity (Fig 6, C_mQ = 0) ------------------------------------------------


@pytest.mark.parametrize("kappa_hat, eta_hat", [(1000.0, 2.0), (1000.0, 0.5), (100.0, 2.0)])
def test_high_stiffness_neutral_cmq_is_dynamically_unstable(kappa_hat, eta_hat):
    # "the region spanning high non-dimensional interface stiffness values exhibits
    # dynamic instability ... (i.e., B > 0)"
    fit, comparison = constant_velocity_b(kappa_hat, eta_hat)
    assert fit.accepted and fit.b_long_per_s > 0.0
    assert comparison.agree and comparison.mode.decay_per_s > 0.0


@pytest.mark.parametrize("kappa_hat", [1.0, 3.0, 10.0])
def test_moderate_stiffness_with_eta_hat_2_is_stable(kappa_hat):
    # "In the other region ... dynamically stable (i.e., B < 0)"
    fit, comparison = constant_velocity_b(kappa_hat, 2.0)
    assert fit.accepted and fit.b_long_per_s < 0.0
    assert comparison.agree and comparison.mode.decay_per_s < 0.0


def test_b_becomes_more_negative_towards_the_interior():
    # "As designs move toward the interior of this region, B becomes increasingly negative"
    b = {k: constant_velocity_b(k, 2.0)[0].b_long_per_s for k in (30.0, 3.0)}
    assert b[3.0] < b[30.0]


def test_no_divergence_at_constant_velocity():
    # "this behavior is not witnessed in the constant velocity simulation due to the
    # addition of the drag-counteracting virtual thrusts"
    fit, comparison = constant_velocity_b(0.001, 2.0)
    assert fit.accepted and fit.b_long_per_s < 0.0 and comparison.agree


# --- free flight (Figs 7-11) ----------------------------------------------------------


def test_fig8_high_stiffness_free_flight_is_dynamically_unstable():
    trajectory, result = free_flight(1000.0, 2.0)
    assert result.regime == "dynamically-unstable" and result.termination == "mach"
    assert result.crossed_zero  # statically stable: oscillates about zero


def test_fig9_moderate_stiffness_free_flight_is_stable():
    _, result = free_flight(3.0, 2.0)
    assert result.regime == "stable"
    assert result.end_amplitude_deg < 0.1 * result.start_amplitude_deg


def test_gravity_does_not_move_the_regime():
    # "removing gravity did not affect the stability boundaries seen in Fig. 7a"
    assert free_flight(3.0, 2.0, gravity=False)[1].regime == "stable"


def test_fig10_undamped_interface_is_dynamically_unstable():
    _, result = free_flight(3.0, 0.05)
    assert result.regime == "dynamically-unstable"


def test_fig11_soft_interface_diverges():
    trajectory, result = free_flight(0.001, 2.0)
    assert result.regime == "divergent"
    assert result.termination == "alpha" and not result.crossed_zero


@pytest.mark.parametrize("kappa_hat, eta_hat", [(1000.0, 2.0), (100.0, 0.5)])
def test_fig7b_stable_cmq_makes_high_stiffness_stable(kappa_hat, eta_hat):
    # "Applying a stable pitch damping ... replacing it with a single region of static and
    # dynamic stability"
    assert free_flight(kappa_hat, eta_hat)[1].regime == "dynamically-unstable"
    assert free_flight(kappa_hat, eta_hat, "stable")[1].regime == "stable"


def test_fig7b_stable_cmq_does_not_remove_divergence():
    # "applying a stable pitch damping did not affect the boundary between the statically
    # and dynamically stable region and the divergent region"
    assert free_flight(0.001, 2.0, "stable")[1].regime == "divergent"


def test_fig7c_unstable_cmq_grows_through_the_limit_and_is_not_divergent():
    trajectory, result = free_flight(1000.0, 2.0, "unstable")
    assert result.termination == "alpha"  # stopped by |alpha| = 30 deg ...
    assert result.regime == "dynamically-unstable"  # ... by an oscillation that grew
    assert result.crossed_zero and result.zero_crossings > 10
