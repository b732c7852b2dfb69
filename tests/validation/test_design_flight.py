"""Design along a free flight: frozen points, the worst one named, and the static
(divergence) boundary of Fig 7a's divergent region."""

from dataclasses import replace

import numpy as np
import pytest

from iadsim import presets
from iadsim.design import (
    Margin,
    flight_references,
    least_stable,
    min_stiffness,
    trace_boundaries,
)


@pytest.fixture(scope="module")
def frozen():
    s = presets.paper_scenario("free-flight", 1.0, 1.0, "neutral")
    case = replace(s.case, stop_mach=4.0)  # the first ~6 s of the paper's flight
    return flight_references(s.vehicle, s.environment, case, every_s=1.5)


def test_flight_minimum_is_the_largest_frozen_minimum(frozen):
    assert len(frozen) >= 4 and frozen[0].label.startswith("t = 0 s")
    together = min_stiffness(frozen, 1.0)
    alone = [min_stiffness(reference, 1.0) for reference in frozen]
    lows = [a.kappa_hat for a in alone]
    assert together.kappa_hat == pytest.approx(max(lows), rel=1e-9)
    binding = frozen[int(np.argmax(lows))].label
    assert together.worst_reference == binding and binding in together.message
    # The top of the met interval is the smallest upper limit of any point.
    uppers = [a.lost_again_at_kappa_hat for a in alone if a.lost_again_at_kappa_hat]
    assert together.lost_again_at_kappa_hat == pytest.approx(min(uppers), rel=1e-9)


def test_static_boundary_is_a_zero_root_independent_of_damping(frozen):
    """The divergence line (a real root through zero) does not depend on eta_hat: a
    static root has no rate, and the damper only acts on rates."""
    boundary = trace_boundaries(frozen[0], Margin(), kinds=("static",))
    points = boundary.of_kind("static")
    assert len(boundary.branches) == 1 and len(points) > 20
    kappa = np.array([p.kappa_hat for p in points])
    assert np.ptp(np.log10(kappa)) < 1e-9
    assert max(abs(p.decay_per_s) for p in points) <= 1e-9
    etas = [p.eta_hat for p in points]
    assert min(etas) == pytest.approx(0.05) and max(etas) == pytest.approx(5.0)
    # Below the line the frozen pitch motion diverges: one more positive real root.
    from iadsim.design.spectrum import spectrum

    below = spectrum(frozen[0], kappa[0] * 0.9, 1.0).positive_real_roots()
    above = spectrum(frozen[0], kappa[0] * 1.1, 1.0).positive_real_roots()
    assert below == above + 1


def test_least_stable_point_has_the_largest_decay(frozen):
    worst = least_stable(frozen, Margin(), 1.0, 1.0)
    from iadsim.design.spectrum import spectrum

    def decay(reference):
        point = spectrum(reference, 1.0, 1.0)
        return point.values[point.least_damped(Margin())].real
    assert decay(worst) == max(decay(r) for r in frozen)


def test_static_boundary_sensitivities(frozen):
    """A static root has no rate: the divergence line cannot depend on the inertias or on
    C_mQ; the rest agree with re-solved finite differences."""
    from iadsim.design import boundary_sensitivities

    s = presets.paper_scenario("free-flight", 1.0, 1.0, "neutral")
    crossing = min_stiffness(frozen[0], 1.0).crossings[0]
    assert crossing.cause == "static" and crossing.becomes == "met"
    table = boundary_sensitivities(s.vehicle, s.environment, s.case,
                                   np.asarray(frozen[0].reference_state), crossing, Margin())
    by_name = {row.parameter: row for row in table}
    for name in ("aeroshell.inertia_kg_m2", "iad.inertia_kg_m2", "aeroshell.cmq_per_rad",
                 "iad.cmq_per_rad"):
        assert abs(by_name[name].elasticity) < 1e-6, by_name[name]
    for row in table:
        assert row.finite_difference is not None, (row.parameter, row.finite_difference_note)
        if abs(row.elasticity) > 1e-3:
            assert abs(row.dkappa_hat_dp - row.finite_difference) <= 1e-4 * abs(
                row.finite_difference), row
    assert table[0].parameter == "aeroshell.x_cm_m"
