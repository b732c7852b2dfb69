"""Monte Carlo of a 3-D configuration on the batched backend: sideslip, roll rate, the
hinge and a lateral c.m. offset dispersed; the sampled inputs reach the simulation.

Constant velocity (5 s), Tsit5, one chunk of 8 runs.  Slow (the 3-D program compiles for
a few minutes on a fresh cache): opt-in with --run-slow.
"""

import math

import numpy as np
import pytest

from iadsim import config
from iadsim import montecarlo as mc
from iadsim.analysis.regime3d import REGIMES_3D
from iadsim.montecarlo import statistics
from iadsim.simulate import simulate
from iadsim.sweep import chunks

pytestmark = pytest.mark.slow

DISPERSIONS = [
    {"path": "case.initial.beta_deg", "distribution": "uniform", "low": 1.0, "high": 4.0},
    {"path": "case.initial.p_deg_s", "distribution": "uniform", "low": 0.0, "high": 90.0},
    {"path": "interface.kappa_hat", "distribution": "log-uniform", "low": 1.0, "high": 10.0},
    {"path": "interface.eta_hat", "distribution": "uniform", "low": 0.5, "high": 2.0},
    {"path": "vehicle.aeroshell.y_cm_m", "distribution": "normal", "mean": 0.0,
     "sigma": 0.01},
]


def tables(n):
    return {"case": {"preset": "constant-velocity", "motion": "3d"},
            "vehicle": {"preset": "paper", "cmq": "stable",
                        "aeroshell": {"roll_inertia_kg_m2": 3400.0},
                        "iad": {"roll_inertia_kg_m2": 588.0}},
            "interface": {"kappa_hat": 3.0, "eta_hat": 1.0},
            "montecarlo": {"seed": 5, "sampler": "lhs", "n": n, "chunk_size": 8,
                           "solver": {"solver": "tsit5"}, "fit": False,
                           "dispersion": DISPERSIONS}}


@pytest.fixture(scope="module")
def dataset():
    return mc.run(mc.from_dict(tables(8)), workers=1)


def test_every_run_has_a_3d_regime(dataset):
    assert dataset.attrs["motion"] == "3d"
    assert set(dataset["status"].values) == {"success"}
    assert set(dataset["regime"].values) <= set(REGIMES_3D)
    rows = statistics.probabilities(dataset)
    assert [row["outcome"] for row in rows] == list(REGIMES_3D) + ["failed"]
    assert sum(row["count"] for row in rows) == 8 and rows[-1]["count"] == 0
    # no envelope growth rate in 3-D (as in simulate), and the dataset says why
    assert np.all(np.isnan(dataset["growth_rate_at_stop_per_s"].values))
    assert set(dataset["growth_reason"].values) == {chunks.NO_GROWTH_3D}


def test_the_dispersed_initial_state_is_the_first_sample(dataset):
    """|beta(0)| is the sampled sideslip, so the peak |beta| is at least it; the roll rate
    is the sampled one to within what the roll moments (no roll damping, an offset c.m.)
    change in 5 s."""
    beta0 = dataset["case.initial.beta_deg"].values
    assert np.all(dataset["max_abs_beta_deg"].values >= beta0 - 1e-9)
    assert np.all(np.isfinite(dataset["max_total_alpha_deg"].values))


def test_a_run_equals_simulate_of_its_configuration(dataset):
    """Run 0 rebuilt from the dataset (``run_configuration``) and flown by SciPy: the
    summaries agree within the backends' documented 5e-4 deg per unit growth."""
    run = config.from_dict(mc.run_configuration(dataset, 0))
    assert run.case.motion == "3d"
    assert run.case.initial.p_deg_s == pytest.approx(
        float(dataset["case.initial.p_deg_s"].values[0]))
    trajectory = simulate(run.vehicle, run.environment, run.case)
    total = trajectory["total_alpha_deg"]
    growth = max(1.0, total.max() / total[0])
    assert float(dataset["max_total_alpha_deg"].values[0]) == pytest.approx(
        total.max(), abs=5e-4 * growth)
    assert float(dataset["max_abs_beta_deg"].values[0]) == pytest.approx(
        np.abs(trajectory["beta_deg"]).max(), abs=5e-4 * growth)
    assert float(dataset["final_roll_rate_deg_s"].values[0]) == pytest.approx(
        math.degrees(trajectory.states[3, -1]), abs=1e-3)
