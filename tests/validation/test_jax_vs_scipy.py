"""The batched JAX backend against the SciPy reference path (same equations of motion).

Cases span the map: divergent (low kappa_hat), soft, and the stiff corner (kappa_hat 1000,
eta_hat 2 or 5: relative-mode eigenvalues of -3000 to -8000 1/s, integrated implicitly).
The reference is ``iadsim.simulate`` (LSODA, rtol 1e-8, atol 1e-10, the right-hand side on
Python floats) on the same 200 /s output grid.
"""

import math

import numpy as np
import pytest

from iadsim import presets, simulate
from iadsim.analysis.fit import fit_decay
from iadsim.analysis.modes import linear_modes
from iadsim.backends import TERMINATIONS, BackendOptions, jacobians
from iadsim.backends import jax_backend as jb
from iadsim.sweep.chunks import build_batch, linear_map
from iadsim.sweep.spec import Axis, SweepSpec

KAPPA, ETA = "interface.kappa_hat", "interface.eta_hat"

#: Largest |delta alpha| between the two paths per unit growth of the motion
#: (max |alpha| / |alpha(0)|): the backends' documented agreement
#: (iadsim.solver_options.BackendOptions, Notes); and the largest |delta B| of the fits.
ALPHA_TOLERANCE_DEG = 5e-4
B_TOLERANCE_PER_S = 1e-3

#: (kappa_hat, eta_hat, cmq) points; the last two are stiff.
POINTS = {
    "free-flight": [(1e-3, 2.0, "neutral"), (0.5, 0.5, "stable"), (3.0, 1.0, "unstable"),
                    (1e3, 2.0, "stable"), (1e3, 5.0, "neutral")],
    "constant-velocity": [(1e-2, 0.5, "stable"), (1.0, 1.0, "neutral"), (1e3, 2.0, "stable"),
                          (1e3, 5.0, "unstable")],
}


def _spec(case):
    points = POINTS[case]
    return SweepSpec.of_preset(case, points=(Axis(KAPPA, tuple(p[0] for p in points)),
                                        Axis(ETA, tuple(p[1] for p in points)),
                                        Axis("vehicle.cmq", tuple(p[2] for p in points))))


@pytest.fixture(scope="module", params=sorted(POINTS))
def both_paths(request):
    """(case, SciPy trajectories, JAX results) for one case's points.

    Each solver's rows are padded to the spec's chunk size, as a sweep chunk is
    (:func:`iadsim.sweep.chunks.compute_chunk`): the same programs as the paper maps'."""
    case = request.param
    spec = _spec(case)
    options = BackendOptions()
    batch, _, _ = build_batch(spec, np.arange(spec.size))
    radius = jb.spectral_radius(batch)
    solvers = [options.solver_for(r) for r in radius]
    jax = {}
    for name in sorted(set(solvers)):
        rows = np.flatnonzero(np.array(solvers) == name)
        padded = np.concatenate([rows, np.full(spec.chunk_size - rows.size, rows[-1])])
        result = jb.solve_batch(batch.take(padded), options, name)
        for j, row in enumerate(rows):
            jax[int(row)] = (result, j)
    scipy = []
    for k_hat, e_hat, cmq in POINTS[case]:
        s = presets.paper_scenario(case, k_hat, e_hat, cmq)
        scipy.append(simulate(s.vehicle, s.environment, s.case))
    return case, scipy, jax, solvers


def test_the_stiff_corner_goes_to_the_implicit_solver(both_paths):
    case, _, _, solvers = both_paths
    assert solvers[-1] == "rodas4" and solvers[-2] == "rodas4"
    assert solvers[0] == "tsit5"


def test_alpha_histories_agree(both_paths):
    _, scipy, jax, _ = both_paths
    for row, reference in enumerate(scipy):
        result, j = jax[row]
        time, alpha = result.series(j)
        assert TERMINATIONS[result.termination[j]] == reference.termination
        # Same grid, same samples (plus the same appended stopping point).
        assert time.size == reference.time_s.size
        np.testing.assert_allclose(time[:-1], reference.time_s[:-1], rtol=0, atol=1e-12)
        # Event root: Mach falls at ~0.13 /s, so a relative speed error of 1e-6 (rtol)
        # moves the Mach-2.5 stop by ~2e-5 s; the angle stops are sharper.
        assert abs(time[-1] - reference.time_s[-1]) < 1e-4
        worst = np.max(np.abs(alpha - reference["alpha_deg"]))
        reference_alpha = np.abs(reference["alpha_deg"])
        growth = max(1.0, reference_alpha.max() / reference_alpha[0])
        assert worst <= ALPHA_TOLERANCE_DEG * growth, (row, worst, growth)


def test_fitted_b_agrees(both_paths):
    _, scipy, jax, _ = both_paths
    compared = 0
    for row, reference in enumerate(scipy):
        result, j = jax[row]
        ours = fit_decay(*result.series(j))
        theirs = fit_decay(reference.time_s, reference["alpha_deg"])
        assert ours.accepted == theirs.accepted
        if theirs.accepted:
            compared += 1
            assert abs(ours.b_long_per_s - theirs.b_long_per_s) <= B_TOLERANCE_PER_S
            assert abs(ours.omega1_rad_s - theirs.omega1_rad_s) <= 1e-3
    assert compared >= 1


@pytest.mark.parametrize("both_paths", ["free-flight"], indirect=True)  # its angle stop
def test_divergent_case_stops_on_the_angle_limit_at_the_same_time(both_paths):
    case, scipy, jax, _ = both_paths
    assert case == "free-flight"
    result, j = jax[0]
    assert TERMINATIONS[result.termination[j]] == "alpha" == scipy[0].termination
    assert math.isclose(result.final_time_s[j], scipy[0].final_time_s, abs_tol=1e-6)
    assert math.degrees(math.atan2(result.final_state[j][1], result.final_state[j][0])) == \
        pytest.approx(30.0, abs=1e-8)


def test_failed_case_is_reported_and_leaves_its_batch_alone():
    """Constant velocity, kappa_hat 1e-3, eta_hat 0.05, unstable C_mQ tumbles; SciPy runs
    out of evaluations on it too.  The others in its batch are unaffected."""
    spec = SweepSpec.of_preset("constant-velocity", fixed={"case.duration_s": 5.0},
                     points=(Axis(KAPPA, (1e-3, 1e-2)), Axis(ETA, (0.05, 0.5)),
                             Axis("vehicle.cmq", ("unstable", "stable"))))
    options = BackendOptions(max_steps=20_000)
    batch, _, _ = build_batch(spec, [0, 1])
    together = jb.solve_batch(batch, options, "tsit5")
    assert together.status.tolist() == [1, 0]
    assert TERMINATIONS[together.termination[0]] == "solver-failure"
    assert together.message[0] and together.message[1] == ""
    alone = jb.solve_batch(batch.take([1, 1]), options, "tsit5")
    np.testing.assert_allclose(together.alpha_deg[1], alone.alpha_deg[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("case", sorted(POINTS))
def test_linearised_eigenvalues_match_linear_modes(case):
    spec = _spec(case)
    values = linear_map(spec)
    for row, (k_hat, e_hat, cmq) in enumerate(POINTS[case]):
        s = presets.paper_scenario(case, k_hat, e_hat, cmq)
        modes = linear_modes(s.vehicle, s.environment, s.case)
        decay = np.sort([m.decay_per_s for m in modes])
        ours = values["mode_decay_per_s"][row]
        ours = np.sort(ours[np.isfinite(ours)])
        np.testing.assert_allclose(ours, decay, rtol=1e-5, atol=1e-6)
        oscillating = [m for m in modes if m.oscillatory]
        assert values["linear_omega_rad_s"][row] == pytest.approx(oscillating[0].omega_rad_s,
                                                                  rel=1e-6)
        assert values["linear_decay_per_s"][row] == pytest.approx(oscillating[0].decay_per_s,
                                                                  rel=1e-5, abs=1e-6)


def _reference_point_spec():
    """Free flight with both bodies' coefficients about points away from C (sweep paths)."""
    shell, iad = ("vehicle.aeroshell.aero.moment_reference_x_m",
                  "vehicle.iad.aero.moment_reference_x_m")
    return SweepSpec.of_preset("free-flight", points=(
        Axis(KAPPA, (0.5, 3.0, 30.0)), Axis(ETA, (0.5, 1.0, 2.0)),
        Axis(shell, (-0.4, 0.7, 0.0)), Axis(iad, (1.5, -2.0, 0.3)),
        Axis("vehicle.cmq", ("stable", "unstable", "stable"))))


@pytest.mark.parametrize("make_spec", [lambda: _spec("free-flight"), _reference_point_spec],
                         ids=["paper", "reference-points"])
def test_the_vector_field_is_the_numpy_one(make_spec):
    """Same EquationsOfMotion, two namespaces: derivatives agree to round-off."""
    spec = make_spec()
    batch, found, where = build_batch(spec, np.arange(spec.size))
    from iadsim.simulate import equations_for

    rng = np.random.default_rng(1)
    states = batch.y0 + rng.normal(scale=[5, 20, 0.1, 0.2, 0.05, 0.05, 10, 10],
                                   size=batch.y0.shape)
    import jax

    ours = np.asarray(jax.vmap(lambda e, y: e(0.0, y, xp=jb.XP))(batch.eom, states))
    for row in range(spec.size):
        group, position = where[row]
        g = found[group]
        eom = equations_for(g.vehicle_at(position), g.environment, g.case)
        np.testing.assert_allclose(ours[row], eom(0.0, states[row]), rtol=1e-12, atol=1e-9)


def test_one_jacobian_program_serves_every_batch_of_up_to_64_cases():
    """The spectral radius and the modal eigenvalues of each case alone are those it has in
    its batch, bit for bit, and no batch size up to 64 compiles another program."""
    spec = _spec("free-flight")
    batch, _, _ = build_batch(spec, np.arange(spec.size))
    coordinates = ("speed_m_s", "alpha_rad", "q_rad_s", "q_iad_rad_s", "delta_theta_rad")
    radius = jb.spectral_radius(batch)
    modal = jb.modal_eigenvalues(batch.eom, batch.y0, coordinates)
    programs = jacobians._program.cache_info().currsize
    for row in range(batch.size):
        alone = batch.take([row])
        assert jb.spectral_radius(alone)[0] == radius[row]
        np.testing.assert_array_equal(jb.modal_eigenvalues(alone.eom, alone.y0, coordinates)[0],
                                      modal[row])
    assert jb.spectral_radius(batch.take(np.arange(64) % batch.size)).shape == (64,)
    assert jacobians._program.cache_info().currsize == programs
