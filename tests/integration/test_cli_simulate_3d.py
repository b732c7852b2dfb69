"""``iadsim simulate`` of a 3-D case: the CSV and NetCDF files hold the Trajectory's series
(time, DERIVED_3D, the 20 states) with units, a 3-D summary line, no growth rate; the file
reruns, a stored run keeps its motion model, identify refuses the file; planar output is
unchanged by the 3-D keys."""

import argparse
import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from iadsim import config, io, presets, simulate, stored_runs
from iadsim.cli import main
from iadsim.cli.common import add_run_arguments, run_config_from_args
from iadsim.dynamics3d import STATE_NAMES_3D
from iadsim.errors import InputError
from iadsim.identify.records import read_record
from iadsim.outputs3d import DERIVED_3D

CONFIG = """
[case]
preset = "constant-velocity"
motion = "3d"
duration_s = 1.0
[case.initial]
beta_deg = 3.0
p_deg_s = 40.0
[vehicle]
preset = "paper"
[vehicle.aeroshell]
y_cm_m = 0.01
[interface]
kappa_hat = 3.0
eta_hat = 2.0
"""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The 3-D case written by the CLI to CSV and NetCDF, and the same run in Python."""
    folder = tmp_path_factory.mktemp("sim3d")
    path = folder / "run3d.toml"
    path.write_text(CONFIG)
    run = config.load(path)
    trajectory = simulate(run.vehicle, run.environment, run.case, run.solver)
    return folder, path, trajectory


def test_the_csv_and_netcdf_hold_the_trajectory_series(runs, capsys):
    folder, path, trajectory = runs
    assert trajectory.three_d and trajectory.ok
    csv_path, nc_path = folder / "run.csv", folder / "run.nc"
    assert main(["simulate", str(path), "-o", str(csv_path)]) == 0
    summary = capsys.readouterr().out
    assert main(["simulate", str(path), "-o", str(nc_path)]) == 0
    capsys.readouterr()
    # every series once: time, the derived ones, the states (altitude etc. are both)
    expected = ["time_s", *DERIVED_3D, *(n for n in STATE_NAMES_3D if n not in DERIVED_3D)]
    header = next(line for line in csv_path.read_text().splitlines()
                  if not line.startswith("#")).split(",")
    assert list(header[:len(io.CSV_COLUMNS_3D)]) == list(io.CSV_COLUMNS_3D)
    assert sorted(header) == sorted(expected) and len(header) == len(set(header))
    for table in (io.read_trajectory(csv_path), io.read_trajectory(nc_path)):
        for name in header:  # exactly (the CSV writes repr(float))
            np.testing.assert_array_equal(table[name].values, trajectory[name], err_msg=name)
    data = xr.load_dataset(nc_path)
    for name, (units, _) in DERIVED_3D.items():
        assert data[name].attrs["units"] == units, name
    for name in STATE_NAMES_3D:
        assert data[name].attrs["units"] == io.STATE_UNITS_3D[name][0], name
    assert data["quat_0"].attrs["units"] == "1" and data["p_rad_s"].attrs["units"] == "rad/s"
    assert 'motion = "3d"' in data.attrs["config_toml"]
    # no growth rate in 3-D: no window dimension, no file beside the CSV
    assert "window_time_s" not in data.dims and not (folder / "run.growth.csv").exists()
    # the 3-D line names the final total angle of attack and sideslip
    end = trajectory["total_alpha_deg"][-1], trajectory["beta_deg"][-1]
    assert f"total alpha {end[0]:.3f} deg" in summary and f"beta {end[1]:+.3f} deg" in summary
    assert "envelope growth" not in summary
    # total alpha is the angle of (u, v, w) to the axis, from the written states
    u, v, w = (data[name].values for name in ("u_m_s", "v_m_s", "w_m_s"))
    np.testing.assert_allclose(data["total_alpha_deg"].values,
                               np.degrees(np.arctan2(np.hypot(v, w), u)), atol=1e-12)


def test_a_3d_file_reruns_and_is_refused_by_identify(runs):
    folder, path, trajectory = runs
    first = folder / "first.nc"
    assert main(["simulate", str(path), "-o", str(first)]) == 0
    again = folder / "again.csv"
    assert main(["simulate", "--from", str(first), "-o", str(again)]) == 0
    np.testing.assert_array_equal(io.read_trajectory(again)["beta_deg"].values,
                                  trajectory["beta_deg"])
    for recorded in (first, again):
        with pytest.raises(InputError, match="be a planar record"):
            read_record(recorded)


def test_a_stored_3d_run_reads_back_as_3d(runs, tmp_path):
    _, path, trajectory = runs
    run = config.load(path)
    with stored_runs.stored_runs(tmp_path):
        first = simulate(run.vehicle, run.environment, run.case, run.solver)
        again = simulate(run.vehicle, run.environment, run.case, run.solver)
    assert len(list(tmp_path.glob("run-*.npz"))) == 1
    assert again.three_d and again.state_names == STATE_NAMES_3D
    assert again.states.tobytes() == first.states.tobytes() == trajectory.states.tobytes()
    np.testing.assert_array_equal(again["total_alpha_deg"], trajectory["total_alpha_deg"])


def test_planar_output_bytes_do_not_depend_on_the_roll_inertias(tmp_path):
    """The planar CSV and NetCDF of the paper vehicle with its (estimated) roll inertias
    equal those of the vehicle without them byte for byte: the planar columns (the
    contract), the values and the metadata line."""
    scenario = presets.paper_scenario("constant-velocity", 3.0, 2.0, "stable")
    vehicle = scenario.vehicle
    bare = dataclasses.replace(
        vehicle, aeroshell=dataclasses.replace(vehicle.aeroshell, roll_inertia_kg_m2=math.nan),
        iad=dataclasses.replace(vehicle.iad, roll_inertia_kg_m2=math.nan))
    case = dataclasses.replace(scenario.case, duration_s=2.0)
    files = []
    for index, each in enumerate((vehicle, bare)):
        trajectory = simulate(each, scenario.environment, case)
        assert not trajectory.three_d
        files.append(io.write_trajectory(trajectory, tmp_path / f"{index}.csv", "x = 1"))
    assert files[0].read_bytes() == files[1].read_bytes()
    header = files[0].read_text().splitlines()[1].split(",")
    assert header[:len(io.CSV_COLUMNS)] == list(io.CSV_COLUMNS)
    assert "beta_deg" not in header and "v_m_s" not in header


def test_a_bad_3d_file_exits_2_with_one_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(CONFIG.replace('motion = "3d"', 'motion = "planar"'))
    result = subprocess.run([sys.executable, "-m", "iadsim", "simulate", str(path), "-o",
                             str(tmp_path / "x.csv")], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip() == (
        'iadsim: error: case.initial.beta_deg: must be 0 in a planar case (set case.motion = '
        '"3d" for sideslip, roll, yaw rate or roll angle); got 3.0')
    assert not (tmp_path / "x.csv").exists()


def test_interface_flags_replace_the_bending_spring_and_keep_the_twist(tmp_path):
    """``--kappa-hat``/``--eta-hat`` replace the file's interface, but not its twist."""
    path = tmp_path / "twist.toml"
    path.write_text(CONFIG + "twist_kappa_nm_per_rad = 400.0\n")
    parser = argparse.ArgumentParser()
    add_run_arguments(parser)
    run = run_config_from_args(parser.parse_args([str(path), "--kappa-hat", "7", "--eta-hat",
                                                  "1"]))
    joint = run.vehicle.interface
    assert (run.kappa_hat, run.eta_hat) == pytest.approx((7.0, 1.0), rel=1e-12)
    assert joint.twist_free and joint.twist_kappa_nm_per_rad == 400.0
