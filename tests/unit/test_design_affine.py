"""The affine Jacobian J0 + c r^T against the full linearisation, eigenvalue derivatives,
margins and queries' exactness."""

import math

import numpy as np
import pytest

from iadsim import presets
from iadsim.analysis.modes import linearise, trim_state
from iadsim.design import Box, Margin, best_damping, min_stiffness, trim_reference
from iadsim.design.affine import affine_jacobian
from iadsim.design.spectrum import log_gradient, spectrum
from iadsim.errors import InputError
from iadsim.simulate import equations_for


@pytest.fixture(scope="module")
def trim():
    s = presets.paper_scenario("constant-velocity", 1.0, 1.0, "neutral")
    return trim_reference(s.vehicle, s.environment, s.case)


@pytest.mark.parametrize("kappa_hat, eta_hat", [(1e-3, 0.05), (0.7, 1.3), (30.0, 3.0),
                                                (1e3, 5.0)])
def test_affine_jacobian_equals_linearise(trim, kappa_hat, eta_hat):
    """J(kappa, eta) = J0 + c r^T holds exactly (to the central differences' round-off)."""
    s = presets.paper_scenario("constant-velocity", kappa_hat, eta_hat, "neutral")
    lin = linearise(equations_for(s.vehicle, s.environment, s.case),
                    trim_state(s.environment, s.case))
    keep = [lin.coordinates.index(name) for name in trim.coordinates]
    full = lin.jacobian[np.ix_(keep, keep)]
    assert trim.neutral == ("speed_m_s",)  # held by the virtual thrust: a zero row
    assert np.allclose(lin.jacobian[lin.coordinates.index("speed_m_s")], 0.0, atol=1e-9)
    error = np.abs(full - trim.jacobian(kappa_hat, eta_hat)).max() / np.abs(full).max()
    assert error < 1e-9


def test_affine_jacobian_at_a_frozen_flight_point():
    """A free-flight frozen point (not an equilibrium, 7 coordinates) is affine too."""
    s = presets.paper_scenario("free-flight", 2.0, 0.3, "stable")
    reference = np.array([900.0, 0.0, 0.0, 0.0, -0.2, -0.2, 15000.0, 0.0])
    affine = affine_jacobian(s.vehicle, s.environment, s.case, reference)
    lin = linearise(equations_for(s.vehicle, s.environment, s.case), reference)
    assert affine.coordinates == lin.coordinates and len(lin.coordinates) == 7
    error = np.abs(lin.jacobian - affine.jacobian(2.0, 0.3)).max() / np.abs(lin.jacobian).max()
    assert error < 1e-9


def test_eigenvalue_log_gradient_matches_central_differences(trim):
    point = spectrum(trim, 5.0, 0.4)
    index = point.nearest(complex(0.0, 10.9))  # the aeroshell pitch mode
    d_kappa, d_eta = log_gradient(trim, point, index)
    h = 1e-6
    for analytic, (dk, de) in ((d_kappa, (h, 0.0)), (d_eta, (0.0, h))):
        values = []
        for sign in (1, -1):
            other = spectrum(trim, 5.0 * 10 ** (sign * dk), 0.4 * 10 ** (sign * de))
            values.append(other.values[other.nearest(point.values[index])])
        numeric = (values[0] - values[1]) / (2 * h)
        assert abs(analytic - numeric) <= 1e-6 * abs(numeric)


def test_queries_land_on_the_margin(trim):
    answer = min_stiffness(trim, 0.05)
    assert answer.crossings and all(abs(c.decay_per_s) <= 1e-9 for c in answer.crossings)
    zeta = min_stiffness(trim, 1.0, Margin("damping-ratio", 0.02))
    crossing = zeta.crossings[0]
    value = complex(crossing.decay_per_s, crossing.omega_rad_s)
    assert abs(-value.real / abs(value) - 0.02) <= 1e-9
    # Best damping: a maximum of the least-damped decay rate over the interior.
    best = best_damping(trim, 1.0, Margin("damping-ratio", 0.0))
    assert not best.at_box_edge
    for factor in (0.97, 1.03):
        point = spectrum(trim, 1.0, best.eta_hat * factor)
        index = point.least_damped(Margin("damping-ratio", 0.0))
        other = point.values[index]
        assert -other.real / abs(other) < best.damping_ratio


def test_stable_everywhere_is_an_answer():
    s = presets.paper_scenario("constant-velocity", 1.0, 1.0, "stable")
    trim = trim_reference(s.vehicle, s.environment, s.case)
    answer = min_stiffness(trim, 2.0)
    assert answer.message.startswith("stable everywhere in kappa_hat 0.001...1000 at "
                                     "eta_hat = 2")
    assert answer.kappa_hat == 1e-3 and answer.lost_again_at_kappa_hat is None


@pytest.mark.parametrize("kwargs", [{"margin_b": 0.2}, {"margin_b": math.nan},
                                    {"margin_zeta": 1.0}, {"margin_zeta": -0.1},
                                    {"margin_b": -0.1, "margin_zeta": 0.1}])
def test_bad_margins(kwargs):
    with pytest.raises(InputError, match="margin"):
        Margin.from_options(**kwargs)


def test_bad_box_and_eta(trim):
    with pytest.raises(InputError, match="kappa_hat_range"):
        Box((10.0, 1.0))
    with pytest.raises(InputError, match="eta_hat"):
        min_stiffness(trim, 0.0)


def test_rigid_vehicle_has_nothing_to_design():
    s = presets.paper_scenario("constant-velocity", 1.0, 1.0, "neutral", rigid=True)
    with pytest.raises(InputError, match="vehicle.rigid"):
        trim_reference(s.vehicle, s.environment, s.case)


def test_continuation_follows_a_turning_point(trim):
    """B = -0.04: the region B < -0.04 of the lower-left corner closes below eta_hat ~
    0.0486, so with the box down to eta_hat = 0.01 the contour is one U-shaped branch that
    turns in eta_hat; the scans in kappa_hat on both sides of the turn agree."""
    from iadsim.design import trace_boundaries

    margin = Margin("decay", -0.04)
    boundary = trace_boundaries(trim, margin, Box((1e-3, 1e3), (0.01, 5.0)))
    assert len(boundary.branches) == 1
    (branch,) = boundary.branches
    assert branch.ends == ("box edge", "box edge")
    points = branch.points
    assert max(abs(p.decay_per_s + 0.04) for p in points) <= 1e-9
    lowest = min(points, key=lambda p: p.eta_hat)
    assert 0.01 < lowest.eta_hat < min(points[0].eta_hat, points[-1].eta_hat)
    above = min_stiffness(trim, lowest.eta_hat * 1.01, margin)
    below = min_stiffness(trim, lowest.eta_hat * 0.99, margin)
    assert len(above.crossings) >= 2 and len(below.crossings) == len(above.crossings) - 2
