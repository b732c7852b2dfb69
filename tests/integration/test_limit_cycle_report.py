"""``iadsim report`` of a constant-velocity sweep with a C_mQ(alpha): the predicted
limit-cycle map over the sweep's own kappa_hat x eta_hat (no integration)."""

import numpy as np

from iadsim.analysis.modes import trim_state
from iadsim.cli import main
from iadsim.cli.report_cmd import static_maps
from iadsim.design.limit_cycle_map import predicted_for_sweep, predicted_map
from iadsim.sweep import dataset as sweep_dataset
from iadsim.sweep.spec import from_json

CONFIG = """
[vehicle]
preset = "paper"
cmq = "stable"
[vehicle.aeroshell.aero]
model = "linear"
ca_max = 1.5498
cn_alpha_per_rad = 0.2761
cm_alpha_per_rad = -0.2007
cmq_per_rad = 15.0
cmq_alpha2_per_rad3 = -492.0
[vehicle.iad.aero]
model = "paper"
[case]
preset = "constant-velocity"
"""


def linear_sweep(tmp_path, text):
    (tmp_path / "run.toml").write_text(text)
    out = tmp_path / "map.nc"
    assert main(["sweep", str(tmp_path / "run.toml"), "--kappa-hat", "1e-2:1e2:4",
                 "--eta-hat", "0.1:3:3", "--log", "--linear-only", "--no-progress",
                 "-o", str(out)]) == 0
    return out


def test_the_report_predicts_the_sweeps_limit_cycles(tmp_path):
    path = linear_sweep(tmp_path, CONFIG)
    data = sweep_dataset.read(path)
    ours = predicted_for_sweep(data)
    assert ours is not None
    from iadsim import config, paths

    spec = from_json(data.attrs["spec_json"])
    run = config.from_dict(paths.apply(spec.explicit, {"interface.kappa_hat": 1.0,
                                                       "interface.eta_hat": 1.0}))
    direct = predicted_map(run.vehicle, run.environment, run.case,
                           trim_state(run.environment, run.case),
                           data["interface.kappa_hat"].values, data["interface.eta_hat"].values)
    np.testing.assert_array_equal(ours.settled_amplitude_deg, direct.settled_amplitude_deg)
    assert (ours.settled_amplitude_deg == 0.0).any() and (ours.settled_amplitude_deg > 1.0).any()
    figures = static_maps(path, tmp_path)
    assert [f.name for f in figures] == ["limit-cycle.png"]  # linear only: no regimes
    assert figures[0].stat().st_size > 10_000


def test_a_constant_pitch_damping_has_no_prediction(tmp_path):
    constant = CONFIG.replace("cmq_alpha2_per_rad3 = -492.0\n", "")
    assert predicted_for_sweep(sweep_dataset.read(linear_sweep(tmp_path, constant))) is None


def test_the_simulated_sweep_settles_at_the_predicted_amplitude(tmp_path):
    """A 60 s constant-velocity sweep at four stiff cells, all settling on a limit cycle
    (measured on a 6 x 5 map: where both the prediction and the limit-cycle regime exist,
    22 cells, they agree within 0.26 %; 2 cells with slow approaches were not yet settled
    at 60 s)."""
    (tmp_path / "run.toml").write_text(CONFIG + "duration_s = 60.0\n")
    out = tmp_path / "map.nc"
    assert main(["sweep", str(tmp_path / "run.toml"), "--kappa-hat", "10:100:2",
                 "--eta-hat", "0.1:3:2", "--log", "--no-fit", "--no-progress",
                 "-o", str(out)]) == 0
    data = sweep_dataset.read(out)
    rows, columns = "interface.eta_hat", "interface.kappa_hat"
    assert set(data["regime"].values.ravel()) == {"limit-cycle"}
    simulated = data["limit_cycle_amplitude_deg"].transpose(rows, columns).values
    predicted = predicted_for_sweep(data).settled_amplitude_deg
    np.testing.assert_allclose(simulated, predicted, rtol=0.01)
    assert "limit-cycle.png" in [f.name for f in static_maps(out, tmp_path)]
