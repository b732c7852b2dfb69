"""Measured records (:mod:`iadsim.identify.records`): iadsim's own outputs read back exactly,
plain CSV files, noise columns, and the seeded synthetic records of tests and examples."""

import dataclasses

import numpy as np
import pytest

from iadsim import io, presets
from iadsim.errors import InputError
from iadsim.identify.records import (
    IGNORED_COLUMNS,
    OUTPUT_COLUMNS,
    read_record,
    record_from_trajectory,
    synthetic_record,
)
from iadsim.simulate import simulate
from iadsim.solver_options import SolverOptions


@pytest.fixture(scope="module")
def trajectory():
    """One second of the paper's constant-velocity case at 50 samples/s (51 samples)."""
    scenario = presets.paper_scenario("constant-velocity", kappa_hat=3.0, eta_hat=2.0,
                                      cmq="neutral")
    return simulate(scenario.vehicle, scenario.environment,
                    dataclasses.replace(scenario.case, duration_s=1.0),
                    SolverOptions(samples_per_s=50.0))


def write_csv(path, header, rows, comment=""):
    lines = ([comment] if comment else []) + [",".join(header)]
    lines += [",".join(str(v) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("suffix", [".csv", ".nc"])
def test_an_iadsim_output_reads_back_every_measured_column_exactly(trajectory, tmp_path,
                                                                   suffix):
    path = io.write_trajectory(trajectory, tmp_path / f"run{suffix}", "")
    record = read_record(path)
    assert record.name == str(path)
    assert list(record.columns) == list(OUTPUT_COLUMNS)  # mach, altitude_m, ... ignored
    np.testing.assert_array_equal(record.time_s, trajectory.time_s)
    for column in OUTPUT_COLUMNS:
        np.testing.assert_array_equal(record.columns[column], trajectory[column])
    assert record.sigma == {}
    chosen = read_record(path, columns=["delta_theta_deg", "alpha_deg"])
    assert list(chosen.columns) == ["delta_theta_deg", "alpha_deg"]


def test_every_other_series_of_a_simulate_output_is_a_known_name(trajectory, tmp_path):
    """What ``iadsim simulate`` writes is all either measured, time or ignored: none of it
    would be refused as unknown."""
    path = io.write_trajectory(trajectory, tmp_path / "run.csv", "")
    header = path.read_text().splitlines()[1].split(",")
    assert set(header) <= {"time_s", *OUTPUT_COLUMNS, *IGNORED_COLUMNS}


def test_a_plain_csv_with_constant_and_per_sample_noise(tmp_path):
    time = np.arange(12) * 0.1
    noise = 0.1 + 0.01 * np.arange(12)
    rows = [(t, np.sin(t), 0.5, s, np.cos(t)) for t, s in zip(time, noise, strict=True)]
    path = write_csv(tmp_path / "plain.csv", ["time_s", "alpha_deg", "sigma_alpha_deg",
                                              "sigma_q_rate_deg_s", "q_rate_deg_s"], rows)
    record = read_record(path)
    assert list(record.columns) == ["alpha_deg", "q_rate_deg_s"]
    np.testing.assert_allclose(record.columns["alpha_deg"], np.sin(time))
    assert record.sigma["alpha_deg"] == 0.5  # constant column: a scalar
    np.testing.assert_allclose(record.sigma["q_rate_deg_s"], noise)  # per sample
    only_q = read_record(path, columns=["q_rate_deg_s"])
    assert list(only_q.sigma) == ["q_rate_deg_s"]  # the unused column's noise is dropped


def test_a_column_asked_for_that_the_file_lacks(tmp_path):
    path = write_csv(tmp_path / "a.csv", ["time_s", "alpha_deg"],
                     [(0.1 * k, 1.0) for k in range(10)])
    with pytest.raises(InputError, match=r"a\.csv: theta_deg: must be a measured column"):
        read_record(path, columns=["theta_deg"])


def test_a_netcdf_variable_off_the_time_dimension_is_refused(tmp_path):
    import xarray as xr

    dataset = xr.Dataset({"alpha_deg": (("time_s", "other"), np.zeros((10, 2)))},
                         coords={"time_s": np.arange(10.0)})
    dataset.to_netcdf(tmp_path / "two.nc")
    with pytest.raises(InputError, match="alpha_deg: must be one-dimensional"):
        read_record(tmp_path / "two.nc")


def test_record_from_trajectory_takes_the_columns_as_they_are(trajectory):
    record = record_from_trajectory(trajectory, ["alpha_deg", "q_rate_deg_s"], "clean")
    assert record.name == "clean" and record.sigma == {}
    np.testing.assert_array_equal(record.columns["q_rate_deg_s"], trajectory["q_rate_deg_s"])
    with pytest.raises(InputError, match="clean: columns: must be one of"):
        record_from_trajectory(trajectory, ["mach"], "clean")


def test_synthetic_noise_is_seeded_gaussian_at_the_level_given(trajectory):
    columns = ("alpha_deg", "delta_theta_deg")
    noisy = synthetic_record(trajectory, columns, {"alpha_deg": 0.2}, seed=7, name="s7")
    again = synthetic_record(trajectory, columns, {"alpha_deg": 0.2}, seed=7, name="s7")
    other = synthetic_record(trajectory, columns, {"alpha_deg": 0.2}, seed=8)
    np.testing.assert_array_equal(noisy.columns["alpha_deg"], again.columns["alpha_deg"])
    assert not np.array_equal(noisy.columns["alpha_deg"], other.columns["alpha_deg"])
    assert noisy.sigma == {"alpha_deg": 0.2}
    # the column without noise is exact; the other's noise is default_rng(seed).normal
    np.testing.assert_array_equal(noisy.columns["delta_theta_deg"],
                                  trajectory["delta_theta_deg"])
    drawn = np.random.default_rng(7).normal(0.0, 1.0, trajectory.time_s.size) * 0.2
    np.testing.assert_allclose(noisy.columns["alpha_deg"] - trajectory["alpha_deg"], drawn,
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize(("noise", "message"), [
    ({"alpha_deg": 0.0}, "noise.alpha_deg: must be finite and > 0"),
    ({"alpha_deg": float("nan")}, "noise.alpha_deg: must be finite and > 0"),
    ({"theta_deg": 0.1}, "noise.theta_deg: must name one of the columns"),
])
def test_synthetic_noise_must_be_positive_and_on_a_column(trajectory, noise, message):
    with pytest.raises(InputError, match=message):
        synthetic_record(trajectory, ["alpha_deg"], noise)
