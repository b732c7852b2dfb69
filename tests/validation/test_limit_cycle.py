"""Limit cycles of an amplitude-dependent pitch damping: the describing-function prediction
(iadsim.design.limit_cycle) against closed forms, simulation and van der Pol.

Vehicle: the paper's, constant velocity, the aeroshell's C_mQ = c0 + c2 alpha^2 (alpha in
rad), the IAD's C_mQ zero (the "neutral" setting before the aeroshell's is set).
Simulations: SciPy LSODA (rtol 1e-8); the settled amplitude is the mean |alpha| peak of the
last 20 s of 160 s.  Measured (2026-12-24): c0 = 1.2, c2 = -444, locked: predicted 7.998 deg,
simulated 7.9949 deg from 1 and from 14 deg; kappa_hat 1000: 7.990 / 7.9870; kappa_hat 3,
eta_hat 2 with c0 = 15, c2 = -700: 8.774 / 8.7714.  First-order averaging stays within 1 %
while the growth per cycle at zero amplitude B(0) T is below ~3 (locked, c0 and c2 scaled
together: B(0) T = 0.72, 0.12 %; 2.4, 0.56 %; c0 = 360, no oscillatory mode at small
amplitude, 1.9 %; c0 = 1200, 3.3 %).
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from iadsim import presets
from iadsim.aero.describing import effective_damping
from iadsim.aero.linear import LinearAero
from iadsim.analysis.modes import trim_state
from iadsim.analysis.regime import oscillation_peaks
from iadsim.design.limit_cycle import DampingAffine, aero_of, damping_affine, limit_cycles
from iadsim.simulate import simulate

#: Settled amplitude agreement required (the issue's 1 %).
RELATIVE = 0.01


def scenario(c0: float, c2: float, kappa_hat: float = 1.0, eta_hat: float = 1.0,
             locked: bool = True):
    s = presets.paper_scenario("constant-velocity", kappa_hat, eta_hat, "neutral")
    vehicle = s.vehicle.locked() if locked else s.vehicle
    shell = replace(vehicle.aeroshell, aero=replace(vehicle.aeroshell.aero, cmq_per_rad=c0,
                                                    cmq_alpha2_per_rad3=c2))
    return replace(vehicle, aeroshell=shell), s.environment, s.case


def predicted(vehicle, environment, case):
    affine = damping_affine(vehicle, environment, case, trim_state(environment, case))
    return affine, limit_cycles(affine, aero_of(vehicle))


def peaks(vehicle, environment, case, alpha0_deg: float, duration_s: float):
    case = replace(case, duration_s=duration_s,
                   initial=replace(case.initial, alpha_deg=alpha0_deg))
    trajectory = simulate(vehicle, environment, case)
    alpha = np.degrees(np.arctan2(trajectory.states[1], trajectory.states[0]))
    times, values = oscillation_peaks(trajectory.time_s, alpha)
    return trajectory, times, np.abs(values)


def settled_amplitude(vehicle, environment, case, alpha0_deg: float) -> float:
    trajectory, times, values = peaks(vehicle, environment, case, alpha0_deg, 160.0)
    assert trajectory.termination == "duration"
    return float(np.mean(values[times > times[-1] - 20.0]))


def test_describing_function_of_a_polynomial_is_its_closed_form():
    model = LinearAero(1.0, 0.3, -0.2, cmq_per_rad=0.7, cmq_alpha2_per_rad3=-50.0,
                       cmq_alpha4_per_rad5=900.0)
    amplitude = np.radians([0.0, 3.0, 10.0, 40.0])
    expected = 0.7 - 50.0 * amplitude**2 / 4.0 + 900.0 * amplitude**4 / 8.0
    np.testing.assert_allclose(effective_damping(model, amplitude, 4.0), expected,
                               rtol=1e-13, atol=1e-15)


def test_locked_pair_closed_form_prediction_and_simulation_agree():
    c0, c2 = 1.2, -444.0
    vehicle, environment, case = scenario(c0, c2)
    affine, answer = predicted(vehicle, environment, case)
    (cycle,) = answer.cycles
    assert cycle.stable
    # Closed form of first-order averaging: B(c0) + dB/dC_mQ c2 A^2 / 4 = 0, B and its
    # C_mQ-derivative from the linearisation at alpha -> 0 (the IAD's C_mQ is 0).
    def b(c):
        values = np.linalg.eigvals(affine.jacobian(c, 0.0))
        return values.real[values.imag > 0].max()
    slope = (b(c0 + 1e-4) - b(c0 - 1e-4)) / 2e-4
    closed = math.sqrt(-4.0 * b(c0) / (slope * c2))
    assert cycle.amplitude_rad == pytest.approx(closed, rel=RELATIVE)
    below = settled_amplitude(vehicle, environment, case, 1.0)
    above = settled_amplitude(vehicle, environment, case, 14.0)
    assert below == pytest.approx(above, rel=RELATIVE)
    assert math.degrees(cycle.amplitude_rad) == pytest.approx(below, rel=RELATIVE)
    assert math.degrees(cycle.amplitude_rad) == pytest.approx(8.0, rel=RELATIVE)  # the issue's


def test_unstable_limit_cycle_is_a_threshold():
    """c0 < 0 (a damped trim) and c2 > 0: motion started below the threshold decays, above
    it grows (each 5 % from the prediction)."""
    vehicle, environment, case = scenario(-1.5, 300.0)
    _, answer = predicted(vehicle, environment, case)
    (cycle,) = answer.cycles
    assert not cycle.stable and answer.linear_decay_per_s < 0.0
    threshold = math.degrees(cycle.amplitude_rad)
    for factor, grows in ((0.95, False), (1.05, True)):
        _, _, values = peaks(vehicle, environment, case, factor * threshold, 60.0)
        assert (values[-1] > values[0]) == grows, (factor, values[0], values[-1])


@pytest.mark.parametrize("kappa_hat, eta_hat, c0, c2", [(1000.0, 2.0, 1.2, -444.0),
                                                        (3.0, 2.0, 15.0, -700.0)])
def test_flexible_pair_settles_at_the_prediction(kappa_hat, eta_hat, c0, c2):
    vehicle, environment, case = scenario(c0, c2, kappa_hat, eta_hat, locked=False)
    _, answer = predicted(vehicle, environment, case)
    (cycle,) = answer.cycles
    assert cycle.stable
    simulated = settled_amplitude(vehicle, environment, case, 1.0)
    assert math.degrees(cycle.amplitude_rad) == pytest.approx(simulated, rel=RELATIVE)


def test_a_damping_hinge_removes_the_limit_cycle_and_the_motion_decays():
    vehicle, environment, case = scenario(1.2, -444.0, 3.0, 2.0, locked=False)
    _, answer = predicted(vehicle, environment, case)
    assert answer.cycles == [] and answer.linear_decay_per_s < 0.0
    _, _, values = peaks(vehicle, environment, case, 5.0, 20.0)
    assert values[-1] < 1e-3 * values[0]


# ----------------------------------------------------------------------------- van der Pol

class VanDerPolDamping:
    """c(x) = -(1 - x^2 / a^2): x'' + eps c(x) x' + x = 0 is van der Pol's equation in x / a,
    whose limit cycle has amplitude 2 a as eps -> 0."""

    scale = 0.1

    def pitch_damping(self, alpha_rad, mach, xp=np):
        return -(1.0 - (alpha_rad / self.scale) ** 2)


def test_van_der_pol_amplitude_is_two():
    eps = 0.05
    # x' = v, v' = -x - eps c v: J(c) = J0 + c D with D = -eps on the v row.
    affine = DampingAffine(("alpha_rad", "q_rad_s"), np.array([[0.0, 1.0], [-1.0, 0.0]]),
                           np.array([[0.0, 0.0], [0.0, -eps]]), np.zeros((2, 2)), 1.0, 0.0,
                           (0.0, 0.0), "van der Pol")
    zero = LinearAero(0.0, 0.0, 0.0, 0.0)
    answer = limit_cycles(affine, (VanDerPolDamping(), zero), max_amplitude_deg=20.0)
    (cycle,) = answer.cycles
    assert cycle.stable
    assert cycle.amplitude_rad == pytest.approx(2.0 * VanDerPolDamping.scale, rel=1e-10)
    # ... and a simulation of the equation itself (O(eps^2) from 2 a: within 1e-3).
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        return [y[1], -y[0] + eps * (1.0 - (y[0] / VanDerPolDamping.scale) ** 2) * y[1]]

    solution = solve_ivp(rhs, (0.0, 600.0), [0.01, 0.0], rtol=1e-10, atol=1e-13,
                         dense_output=True, max_step=0.1)
    t = np.linspace(500.0, 600.0, 20001)
    assert np.abs(solution.sol(t)[0]).max() == pytest.approx(0.2, rel=1e-3)


# ----------------------------------------------------------------------------- free flight

def test_free_flight_energy_method_follows_the_simulated_envelope():
    """Paper free flight, kappa_hat 1000, eta_hat 2, aeroshell c0 = 1.2, c2 = -444: the energy
    method's amplitude (with the -d ln q / 4 dt growth of a decelerating flight) against
    the simulated |alpha| peaks at 2 s frozen points.  Measured: within 0.14 % from 2 s to
    18 s (5.64 -> 8.17 deg), while the quasi-steady roots stay at 7.80-7.81 deg: the
    falling dynamic pressure carries the envelope above them."""
    from iadsim.design.limit_cycle_flight import along_flight

    s = presets.paper_scenario("free-flight", 1000.0, 2.0, "neutral")
    shell = replace(s.vehicle.aeroshell, aero=replace(s.vehicle.aeroshell.aero,
                                                      cmq_per_rad=1.2,
                                                      cmq_alpha2_per_rad3=-444.0))
    points = along_flight(replace(s.vehicle, aeroshell=shell), s.environment, s.case,
                          every_s=2.0)
    compared = [p for p in points if math.isfinite(p.energy_amplitude_rad)
                and math.isfinite(p.simulated_envelope_rad)]
    assert len(compared) >= 8
    for point in compared:
        assert point.energy_amplitude_rad == pytest.approx(point.simulated_envelope_rad,
                                                           rel=RELATIVE), point.time_s
    late = compared[-1]
    (cycle,) = late.answer.cycles
    assert cycle.stable and cycle.amplitude_rad < late.simulated_envelope_rad


# ----------------------------------------------------------------------------- maps

def test_predicted_map_is_the_single_queries_cell_by_cell():
    """The map's stacked eigenproblems (interface-affine + damping-affine Jacobians) against
    a separate linearisation and query per cell (measured: within 5e-11 deg)."""
    from iadsim.design.limit_cycle_map import predicted_map

    kappa, eta = np.logspace(-3, 3, 5), np.logspace(np.log10(0.05), np.log10(5.0), 4)
    vehicle, environment, case = scenario(15.0, -700.0, locked=False)
    amplitudes = predicted_map(vehicle, environment, case, trim_state(environment, case),
                               kappa, eta)
    kinds = set()
    for i, e in enumerate(eta):
        for j, k in enumerate(kappa):
            _, answer = predicted(*scenario(15.0, -700.0, k, e, locked=False))
            stable = [math.degrees(c.amplitude_rad) for c in answer.cycles if c.stable]
            expected = 0.0 if answer.linear_decay_per_s < 0.0 else (
                stable[0] if stable else math.inf)
            kinds.add("decays" if expected == 0.0 else "cycle")
            assert amplitudes.settled_amplitude_deg[i, j] == pytest.approx(expected,
                                                                           abs=1e-8)
    assert kinds == {"decays", "cycle"}


def test_min_stiffness_for_amplitude_settles_at_the_limit():
    """At eta_hat 1 the least kappa_hat keeping the settled amplitude <= 10 deg: there the
    prediction is 10 deg, a little softer it is more; a simulation there settles at 10 deg
    within 1 %."""
    from iadsim.design.limit_cycle_map import (
        interface_damping_affine,
        min_stiffness_for_amplitude,
    )

    vehicle, environment, case = scenario(15.0, -700.0, locked=False)
    model = interface_damping_affine(vehicle, environment, case, trim_state(environment, case))
    answer = min_stiffness_for_amplitude([model], aero_of(vehicle), 1.0, 10.0)
    assert answer.settled_amplitude_deg == pytest.approx(10.0, abs=1e-6)
    assert answer.lost_again_at_kappa_hat > answer.kappa_hat
    softer = predicted(*scenario(15.0, -700.0, 0.9 * answer.kappa_hat, 1.0, locked=False))[1]
    assert math.degrees(softer.cycles[0].amplitude_rad) > 10.0
    flown = scenario(15.0, -700.0, answer.kappa_hat, 1.0, locked=False)
    assert settled_amplitude(*flown, 1.0) == pytest.approx(10.0, rel=RELATIVE)


def test_the_example_is_illustrative_and_settles_at_its_prediction():
    from pathlib import Path

    from iadsim import config

    path = Path(__file__).resolve().parents[2] / "examples" / "limit-cycle.toml"
    assert "ILLUSTRATIVE" in path.read_text()
    run = config.load(path)
    _, answer = predicted(run.vehicle, run.environment, run.case)
    (cycle,) = answer.cycles
    assert cycle.stable and math.degrees(cycle.amplitude_rad) == pytest.approx(10.547,
                                                                              abs=1e-3)
    trajectory = simulate(run.vehicle, run.environment, run.case, run.solver)
    alpha = np.degrees(np.arctan2(trajectory.states[1], trajectory.states[0]))
    late = np.abs(alpha[trajectory.time_s > trajectory.time_s[-1] - 20.0]).max()
    assert late == pytest.approx(math.degrees(cycle.amplitude_rad), rel=RELATIVE)


def test_a_tabulated_pitch_damping_predicts_the_polynomials_cycle():
    """The issue's form: the aeroshell's C_mQ as a table of c0 + c2 alpha^2 (with Table 2's
    static coefficients tabulated too) gives the polynomial model's amplitude."""
    from iadsim.aero.tabulated import TabulatedAero

    vehicle, environment, case = scenario(1.2, -444.0)
    shell = vehicle.aeroshell.aero
    alpha_deg = np.arange(0.0, 41.0, 1.0)
    alpha = np.radians(alpha_deg)[:, None]
    ca, cn, cm = shell.coefficients(alpha, 4.5)
    table = TabulatedAero(alpha_deg=alpha_deg, mach=np.array([4.5]), ca=ca, cn=cn, cm=cm,
                          cmq=shell.pitch_damping(alpha, 4.5))
    amplitude = np.radians([2.0, 8.0, 20.0])
    np.testing.assert_allclose(effective_damping(table, amplitude, 4.5),
                               effective_damping(shell, amplitude, 4.5), rtol=1e-4)
    tabulated = replace(vehicle, aeroshell=replace(vehicle.aeroshell, aero=table))
    (ours,) = predicted(tabulated, environment, case)[1].cycles
    (theirs,) = predicted(vehicle, environment, case)[1].cycles
    assert ours.amplitude_rad == pytest.approx(theirs.amplitude_rad, rel=1e-3)
