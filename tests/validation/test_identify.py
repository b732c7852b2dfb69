"""Identification from synthetic records: recovery, coverage, a closed form and what the
data cannot tell (iadsim.identify.fit).

Records are iadsim simulations (SciPy LSODA) at known parameters with seeded Gaussian
noise on the measured columns; the fit integrates with diffrax, so model and data come
from different integrators, as measured data would.
"""

import math

import numpy as np
import pytest

from iadsim import config, paths
from iadsim.identify import fit, sensitivity, synthetic_record
from iadsim.simulate import simulate

KAPPA, ETA = "interface.kappa_hat", "interface.eta_hat"
CMQ = "vehicle.aeroshell.aero.cmq_per_rad"


def tables(case="constant-velocity", kappa_hat=5.0, eta_hat=1.0, rigid=False, **case_values):
    return {"case": {"preset": case, **case_values},
            "vehicle": {"preset": "paper", "cmq": "stable", "rigid": rigid},
            "interface": {"kappa_hat": kappa_hat, "eta_hat": eta_hat}}


def measured(truth, columns, noise, seed):
    run = config.from_dict(truth)
    trajectory = simulate(run.vehicle, run.environment, run.case, run.solver)
    return synthetic_record(trajectory, columns, dict.fromkeys(columns, noise), seed,
                            f"seed {seed}")


def start_from(truth, **values):
    """The truth's tables with some values moved (the fit's starting point)."""
    return config.from_dict(paths.apply(paths.explicit_tables(truth), values))


def test_sensitivities_are_those_of_whole_runs():
    """The forward sensitivities against central differences of whole integrations (for
    this check only: the fit never uses them).  Measured: 2e-6 .. 1e-5 relative, the
    differences' own error."""
    truth = tables(duration_s=3.0)
    explicit = paths.explicit_tables(truth)
    names = [KAPPA, ETA, CMQ, "case.initial.alpha_deg"]
    values = {name: paths.leaves(explicit)[name] for name in names}
    run = config.from_dict(truth)
    times = np.linspace(0.0, 3.0, 601)
    eom, y0, tree, tangents = sensitivity.directions(explicit, values, names)
    _, exact, _ = sensitivity.simulate_with_sensitivities(eom, y0, tree, tangents, times,
                                                          run.solver)
    for j, name in enumerate(names):
        step = 1e-5 * max(abs(values[name]), 1e-3)
        sides = []
        for sign in (1.0, -1.0):
            e, y, t, _ = sensitivity.directions(explicit, {**values,
                                                           name: values[name] + sign * step},
                                                [])
            sides.append(sensitivity.simulate_with_sensitivities(e, y, t, [], times,
                                                                 run.solver)[0])
        difference = (sides[0] - sides[1]) / (2.0 * step)
        scale = np.abs(exact[:, j, 0]).max()
        assert np.abs(difference[:, 0] - exact[:, j, 0]).max() <= 1e-4 * scale, name


def test_recovery_at_constant_velocity_from_fifty_percent_off():
    """The issue's case: one 5 s record (1,001 samples), kappa_hat 5, eta_hat 1."""
    truth = tables()
    record = measured(truth, ["alpha_deg", "delta_theta_deg"], 0.02, seed=1)
    result = fit(start_from(truth, **{KAPPA: 7.5, ETA: 0.5}), [record],
                 [KAPPA, ETA, CMQ])
    true = {KAPPA: 5.0, ETA: 1.0, CMQ: -0.36}
    for estimate in result.estimates[:3]:
        assert estimate.identifiable, estimate.reason
        low, high = estimate.interval
        assert low <= true[estimate.path] <= high, estimate
        assert estimate.std_error < 0.2 * abs(true[estimate.path])
    rms = result.residual_rms[record.name]
    assert rms["alpha_deg"] == pytest.approx(0.02, rel=0.1)  # the noise, not a misfit


def test_recovery_in_free_flight():
    truth = tables("free-flight", 3.0, 2.0, duration_s=5.0)
    record = measured(truth, ["alpha_deg"], 0.02, seed=2)
    result = fit(start_from(truth, **{KAPPA: 4.5, CMQ: -0.18}), [record], [KAPPA, CMQ])
    for estimate, true in zip(result.estimates, (3.0, -0.36), strict=False):
        assert estimate.identifiable, estimate.reason
        assert estimate.interval[0] <= true <= estimate.interval[1], estimate


SEEDS = 20


def coverage(seeds: int):
    """Per parameter: the seeds whose 95 % interval holds the truth, and |error| / sigma."""
    truth = tables(duration_s=2.5)
    hits, z = {KAPPA: 0, ETA: 0}, {KAPPA: [], ETA: []}
    for seed in range(seeds):
        record = measured(truth, ["alpha_deg", "delta_theta_deg"], 0.05, seed)
        result = fit(start_from(truth, **{KAPPA: 6.0, ETA: 0.8}), [record], [KAPPA, ETA],
                     per_shot=())
        for estimate in result.estimates:
            true = 5.0 if estimate.path == KAPPA else 1.0
            hits[estimate.path] += estimate.interval[0] <= true <= estimate.interval[1]
            z[estimate.path].append(abs(estimate.value - true) / estimate.std_error)
    return hits, z


def test_coverage_of_the_intervals_over_twenty_seeds():
    """For a correct 95 % interval the number of 20 seeds covered is Binomial(20, 0.95):
    >= 16 with probability 0.984; E|error| / sigma = 0.80 for a normal error."""
    hits, z = coverage(SEEDS)
    for path in hits:
        assert hits[path] >= 16, (path, hits[path])
        assert 0.5 <= np.mean(z[path]) <= 1.2, (path, np.mean(z[path]))


@pytest.mark.slow
def test_coverage_of_the_intervals_over_a_hundred_seeds():
    hits, _ = coverage(100)
    for path, count in hits.items():
        assert 90 <= count <= 99, (path, count)


def test_locked_pair_damping_equals_the_closed_form_inversion():
    """Locked pair at constant velocity: C_mQ of the aeroshell from the record, against the
    one that makes the closed-form decay constant (docs/theory.md D8) equal the record's
    fitted eq-28 B, within the identification's standard error."""
    from iadsim.analysis.fit import fit_decay
    from iadsim.analysis.rigid_body import constant_velocity_decay, locked_coefficients

    truth = tables(rigid=True)
    record = measured(truth, ["alpha_deg"], 0.01, seed=3)
    result = fit(start_from(truth, **{CMQ: -0.18}), [record], [CMQ])
    (cmq, *_) = result.estimates
    run = config.from_dict(truth)
    decay = fit_decay(record.time_s, record.columns["alpha_deg"])
    assert decay.accepted
    density = float(run.environment.atmosphere.density(run.case.initial.altitude_m))
    speed = run.case.initial.mach * float(run.environment.atmosphere.speed_of_sound(
        run.case.initial.altitude_m))

    def closed_form_b(value):
        from dataclasses import replace

        shell = replace(run.vehicle.aeroshell, aero=replace(run.vehicle.aeroshell.aero,
                                                            cmq_per_rad=value))
        coefficients = locked_coefficients(replace(run.vehicle, aeroshell=shell),
                                           run.case.initial.mach, virtual_thrust=True)
        return constant_velocity_decay(coefficients, density, speed)[0]

    slope = closed_form_b(1.0) - closed_form_b(0.0)  # B is affine in C_mQ
    inverted = (decay.b_long_per_s - closed_form_b(0.0)) / slope
    assert abs(inverted - cmq.value) <= 2.0 * cmq.std_error, (inverted, cmq)


def test_both_bodies_damping_from_a_locked_pair_is_not_identifiable():
    """With Delta theta = 0 the two C_mQ enter alpha only through their weighted sum."""
    truth = tables(rigid=True, duration_s=2.5)
    record = measured(truth, ["alpha_deg"], 0.02, seed=0)
    result = fit(config.from_dict(truth), [record],
                 [CMQ, "vehicle.iad.aero.cmq_per_rad"])
    for estimate in result.estimates[:2]:
        assert not estimate.identifiable
        assert math.isnan(estimate.std_error) and math.isnan(estimate.interval[0])
        assert "near-singular" in estimate.reason or "correlation" in estimate.reason
    assert all(e.identifiable for e in result.estimates[2:])  # the initial conditions


def test_a_nearly_rigid_hinge_has_no_identifiable_stiffness():
    """kappa_hat 1000: the hinge is effectively rigid, and at 0.2 deg of noise on alpha the
    data do not bound kappa_hat (measured: 1.6e3 +- 1.9e3 from a 2.5 s record) while the
    aeroshell's C_mQ is still identified."""
    truth = tables(kappa_hat=1000.0, eta_hat=2.0, duration_s=2.5)
    record = measured(truth, ["alpha_deg"], 0.2, seed=0)
    result = fit(start_from(truth, **{KAPPA: 500.0}), [record], [KAPPA, CMQ], per_shot=())
    stiffness, damping = result.estimates
    assert not stiffness.identifiable and math.isnan(stiffness.std_error)
    assert "bound" in stiffness.reason
    assert damping.identifiable
    assert damping.interval[0] <= -0.36 <= damping.interval[1]


def test_noise_free_data_are_fitted_at_the_integrations_accuracy():
    """A simulation as data: the residuals are the two integrators' differences (~5 rtol),
    so the noise is floored at 1000 rtol and says so; every parameter is identified and
    recovered to within its (then tiny) interval."""
    from iadsim.identify import record_from_trajectory

    truth = tables(duration_s=3.0)
    run = config.from_dict(truth)
    trajectory = simulate(run.vehicle, run.environment, run.case, run.solver)
    record = record_from_trajectory(trajectory, ["alpha_deg", "delta_theta_deg"], "exact")
    result = fit(start_from(truth, **{KAPPA: 6.0, ETA: 0.8}), [record], [KAPPA, ETA])
    assert "floored" in result.message
    for estimate, true in zip(result.estimates, (5.0, 1.0), strict=False):
        assert estimate.identifiable, estimate.reason
        assert estimate.interval[0] <= true <= estimate.interval[1]
        assert estimate.std_error < 1e-5 * true
