"""The decimated alpha(t) and Delta theta(t) kept with every sweep case: stored through the
chunk store, NaN-padded, and equal to the SciPy path's samples at the same times."""

from dataclasses import replace

import numpy as np
import pytest

from iadsim import presets
from iadsim.simulate import simulate
from iadsim.sweep import history
from iadsim.sweep.run import run_sweep
from iadsim.sweep.spec import Axis, SweepSpec

#: Agreement of the batched and SciPy paths on the paper's map (test_jax_vs_scipy.py).
PATHS_AGREE_DEG = 2e-3


def test_decimation_keeps_the_envelope_of_a_fast_oscillation():
    time = np.linspace(0.0, 20.0, 4001)
    envelope = np.exp(-0.1 * time)
    alpha = 5 * envelope * np.sin(2 * np.pi * 3.0 * time)  # 60 periods
    delta_theta = 0.5 * envelope * np.cos(2 * np.pi * 3.0 * time)
    keep = history.decimate(time, alpha, delta_theta)
    assert keep.size <= history.SAMPLES and np.all(np.diff(keep) > 0)
    assert keep[0] == 0 and keep[-1] == time.size - 1
    assert alpha[keep].max() == alpha.max() and alpha[keep].min() == alpha.min()
    assert delta_theta[keep].max() == delta_theta.max()
    # every span keeps a peak near its envelope: the decay survives decimation
    edges = np.linspace(0, time.size, history.BUCKETS + 1).round().astype(int)
    for start, stop in zip(edges[:-1], edges[1:], strict=True):
        inside = keep[(keep >= start) & (keep < stop)]
        np.testing.assert_allclose(np.abs(alpha[inside]).max(), np.abs(alpha[start:stop]).max())


def test_short_series_keep_every_sample():
    keep = history.decimate(np.arange(4.0), np.arange(4.0), np.zeros(4))
    np.testing.assert_array_equal(keep, np.arange(4))
    assert history.decimate(np.empty(0), np.empty(0), np.empty(0)).size == 0


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    spec = SweepSpec.of_preset("constant-velocity",
                               {"vehicle.cmq": "neutral", "case.duration_s": 2.0},
                               axes=(Axis("interface.kappa_hat", (0.3, 30.0)),
                                     Axis("interface.eta_hat", (0.5, 2.0))))
    path = tmp_path_factory.mktemp("history") / "h.nc"
    run_sweep(spec, path, workers=1)
    from iadsim.sweep import dataset as sweep_dataset

    return sweep_dataset.read(path)  # through the store and the NetCDF file


def test_history_variables_are_per_case_with_units(swept):
    for name, (units, _) in history.VARIABLES.items():
        variable = swept[name]
        assert variable.dims == ("interface.kappa_hat", "interface.eta_hat", history.DIMENSION)
        assert variable.attrs["units"] == units and variable.attrs["long_name"]
        assert variable.sizes[history.DIMENSION] == history.SAMPLES
    # 2 s at 200/s = 401 samples: decimated to at most SAMPLES, the rest NaN; an
    # oscillating alpha keeps two distinct extremes in each span
    count = np.isfinite(swept["history_time_s"]).sum("sample")
    assert np.all((count >= 2 * history.BUCKETS) & (count <= history.SAMPLES))
    np.testing.assert_allclose(swept["history_time_s"].max("sample"), swept["final_time_s"],
                               rtol=1e-6)
    # the extremes are kept: max |alpha| of the history is the run's
    np.testing.assert_allclose(np.abs(swept["history_alpha_deg"]).max("sample"),
                               swept["max_abs_alpha_deg"], rtol=1e-6)


@pytest.mark.parametrize("kappa_hat, eta_hat", [(0.3, 0.5), (30.0, 2.0)])
def test_history_matches_the_scipy_path(swept, kappa_hat, eta_hat):
    cell = swept.sel({"interface.kappa_hat": kappa_hat, "interface.eta_hat": eta_hat})
    valid = np.isfinite(cell["history_time_s"].values)
    time = cell["history_time_s"].values[valid].astype(float)
    scenario = presets.paper_scenario("constant-velocity", kappa_hat, eta_hat, "neutral")
    case = replace(scenario.case, duration_s=2.0)
    trajectory = simulate(scenario.vehicle, scenario.environment, case)
    for name in ("alpha_deg", "delta_theta_deg"):
        reference = np.interp(time, trajectory.time_s, trajectory[name])
        stored = cell[f"history_{name}"].values[valid]
        np.testing.assert_allclose(stored, reference, rtol=0, atol=PATHS_AGREE_DEG)
    assert np.abs(cell["history_delta_theta_deg"].values[valid]).max() > 1e-3  # not zero
