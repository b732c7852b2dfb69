"""The batched JAX backend against the SciPy reference path in 3-D (issue check 6).

Sweep points of a 3-D configuration (sideslip beta 3 deg, roll rate p 60 deg/s, the paper
vehicle with roll inertias) equal ``iadsim.simulate`` of the same configuration within the
planar model's documented tolerance: |delta| <= 5e-4 deg times the growth of the motion
(``BackendOptions`` Notes; tests/validation/test_jax_vs_scipy.py), applied here to every
angle the 3-D regime reads (alpha, beta, alpha_T, alpha_nr, beta_nr) and to the bends.
Both paper cases, each with a soft hinge (explicit Tsit5) and a stiff one (kappa_hat 1000:
the Rosenbrock path, with its Jacobian by differences in 3-D).

Slow (the 3-D programs take minutes to compile on a fresh cache, and a SciPy 3-D free
flight ~10 s): opt-in with --run-slow.
"""

import numpy as np
import pytest

from iadsim import simulate
from iadsim.backends import TERMINATIONS, BackendOptions
from iadsim.backends import jax_backend as jb
from iadsim.sweep import cases as sweep_cases
from iadsim.sweep.chunks import build_batch
from iadsim.sweep.spec import Axis, SweepSpec

pytestmark = pytest.mark.slow

#: The planar model's documented agreement per unit growth (BackendOptions, Notes).
ALPHA_TOLERANCE_DEG = 5e-4
#: The paper preset's roll inertias (estimates, docs/user-guide.md) [kg m^2].
ROLL_INERTIAS = {"vehicle.aeroshell.roll_inertia_kg_m2": 3400.0,
                 "vehicle.iad.roll_inertia_kg_m2": 588.0}
THREE_D = {"case.motion": "3d", "case.initial.beta_deg": 3.0, "case.initial.p_deg_s": 60.0,
           **ROLL_INERTIAS}
#: (kappa_hat, eta_hat) per case: a soft hinge, then the stiff corner.
POINTS = {"free-flight": [(3.0, 1.0), (1e3, 2.0)],
          "constant-velocity": [(1.0, 1.0), (1e3, 5.0)]}
COMPARED = ("alpha_deg", "beta_deg", "total_alpha_deg", "alpha_nr_deg", "beta_nr_deg",
            "delta_theta_deg", "delta_psi_deg")


def _spec(case):
    points = POINTS[case]
    return SweepSpec.of_preset(case, fixed={**THREE_D, "vehicle.cmq": "stable"}, points=(
        Axis("interface.kappa_hat", tuple(p[0] for p in points)),
        Axis("interface.eta_hat", tuple(p[1] for p in points))))


@pytest.fixture(scope="module", params=sorted(POINTS))
def both_paths(request, suite_stored_runs):
    """(SciPy trajectories, {row: (BatchResult, index)}, solvers) of one case's points;
    each solver's rows padded to 8, as a small sweep chunk."""
    spec = _spec(request.param)
    options = BackendOptions()
    batch, found, where = build_batch(spec, np.arange(spec.size))
    solvers = [options.solver_for(r, "3d") for r in jb.spectral_radius(batch)]
    jax = {}
    for name in sorted(set(solvers)):
        rows = np.flatnonzero(np.array(solvers) == name)
        padded = np.concatenate([rows, np.full(8 - rows.size, rows[-1])])
        result = jb.solve_batch(batch.take(padded), options, name)
        for j, row in enumerate(rows):
            jax[int(row)] = (result, j)
    scipy = []
    for row in range(spec.size):
        run = sweep_cases.run_config(spec, {
            path: values[0] for path, values in spec.values_at([row]).items()})
        scipy.append(simulate(run.vehicle, run.environment, run.case))
    return scipy, jax, solvers


def test_the_stiff_hinge_goes_to_the_rosenbrock_solver(both_paths):
    _, _, solvers = both_paths
    assert solvers == ["tsit5", "rodas4"]


def test_3d_histories_agree_with_simulate(both_paths):
    scipy, jax, _ = both_paths
    for row, reference in enumerate(scipy):
        assert reference.three_d
        result, j = jax[row]
        ours = result.saved_history(j)
        assert TERMINATIONS[result.termination[j]] == reference.termination
        assert ours["time_s"].size == reference.time_s.size
        np.testing.assert_allclose(ours["time_s"][:-1], reference.time_s[:-1], rtol=0,
                                   atol=1e-12)
        assert abs(ours["time_s"][-1] - reference.time_s[-1]) < 1e-4
        total = reference["total_alpha_deg"]
        growth = max(1.0, total.max() / total[0])
        for name in COMPARED:
            worst = np.max(np.abs(ours[name] - reference[name]))
            assert worst <= ALPHA_TOLERANCE_DEG * growth, (row, name, worst, growth)
        # the motion is 3-D: sideslip and roll are there to be compared
        assert np.max(np.abs(reference["beta_deg"])) > 1.0
        np.testing.assert_allclose(result.final_state[j][3], reference.states[3, -1],
                                   rtol=1e-5)


def test_planar_series_of_a_3d_batch_are_its_alpha_and_pitch_bend(both_paths):
    """The history a sweep decimates is (alpha, phi_y) in 3-D: those of saved_history."""
    _, jax, _ = both_paths
    result, j = jax[0]
    time, alpha, bend = result.history(j)
    saved = result.saved_history(j)
    np.testing.assert_array_equal(alpha, saved["alpha_deg"])
    np.testing.assert_array_equal(bend, saved["delta_theta_deg"])
    np.testing.assert_array_equal(time, saved["time_s"])
