"""The ``iadsim simulate`` and ``iadsim presets`` commands, end to end."""

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from iadsim import io, presets, simulate
from iadsim.analysis.growth import envelope_growth
from iadsim.cli import main

CONTRACT_COLUMNS = ["time_s", "alpha_deg", "alpha_iad_deg", "delta_theta_deg", "q_rate_deg_s",
                    "q_rate_iad_deg_s", "mach", "altitude_m", "dynamic_pressure_pa"]


def cli(*args):
    return subprocess.run([sys.executable, "-m", "iadsim", *args], capture_output=True,
                          text=True, timeout=300)


def test_simulate_writes_the_csv_contract_and_a_summary(tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["simulate", "--case", "constant-velocity", "--kappa-hat", "3", "--eta-hat",
                 "2", "--cmq", "neutral", "-o", str(out)]) == 0
    summary = capsys.readouterr().out
    assert "stopped by duration" in summary and "Mach 4.500" in summary
    lines = [line for line in out.read_text().splitlines() if not line.startswith("#")]
    assert lines[0].split(",")[:9] == CONTRACT_COLUMNS
    table = io.read_trajectory(out)
    time = table["time_s"].values
    assert time[0] == 0.0 and time[-1] == pytest.approx(5.0)
    assert np.all(np.diff(time) <= 1.0 / 200 + 1e-12)  # at least 200 samples per second
    scenario = presets.paper_scenario("constant-velocity", 3.0, 2.0)
    reference = simulate(scenario.vehicle, scenario.environment, scenario.case)
    np.testing.assert_allclose(table["alpha_deg"].values, reference["alpha_deg"], rtol=0,
                               atol=1e-12)
    assert table.attrs["termination"] == "duration"
    assert "kappa_hat = 3.0" in table.attrs["config_toml"]
    # the envelope's growth rate, one row per two-cycle window, beside it
    growth_file = tmp_path / "run.growth.csv"
    assert f"-> {growth_file}" in summary and "7 of 7 two-cycle windows fitted" in summary
    frame = __import__("pandas").read_csv(growth_file, comment="#", keep_default_na=False)
    assert list(frame.columns) == ["window_time_s", *io.GROWTH_VARIABLES, io.GROWTH_REASON]
    expected = envelope_growth(reference.time_s, reference["alpha_deg"])
    np.testing.assert_allclose(frame["window_time_s"], expected.window_time_s, rtol=1e-12)
    np.testing.assert_allclose(frame["growth_rate_per_s"], expected.growth_rate_per_s,
                               rtol=1e-9)
    assert list(frame["growth_reason"]) == [""] * 7


def test_netcdf_output_has_units(tmp_path):
    out = tmp_path / "run.nc"
    assert main(["simulate", "--kappa-hat", "1000", "--eta-hat", "2", "--rigid",
                 "--samples-per-s", "50", "-o", str(out)]) == 0
    data = xr.open_dataset(out)
    assert data["alpha_deg"].attrs["units"] == "deg"
    assert data["dynamic_pressure_pa"].attrs["units"] == "Pa"
    assert data.attrs["termination"] == "mach"
    assert data["mach"].values[-1] == pytest.approx(2.5, abs=1e-8)
    assert np.abs(data["delta_theta_deg"].values).max() < 1e-9  # locked hinge
    # the growth rate on its own dimension: the locked pair's envelope, Mach 5 -> 2.5,
    # grows at the frozen B plus the WKB -q'/(4q) (0.05 -> 0.03 1/s)
    sigma = data["growth_rate_per_s"]
    assert sigma.dims == ("window_time_s",) and sigma.attrs["units"] == "1/s"
    assert data["envelope_amplitude_deg"].attrs["units"] == "deg"
    assert np.all((sigma > 0.02) & (sigma < 0.06)) and sigma.size > 20
    assert data.attrs["growth_record_reason"] == ""
    data.close()


def test_dimensional_flags_equal_hats(tmp_path):
    scenario = presets.paper_scenario("free-flight", 3.0, 2.0)
    joint = scenario.vehicle.interface
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    main(["simulate", "--kappa-hat", "3", "--eta-hat", "2", "--no-gravity", "-o", str(a)])
    main(["simulate", "--kappa", repr(joint.kappa_nm_per_rad), "--eta",
          repr(joint.eta_nms_per_rad), "--no-gravity", "-o", str(b)])
    np.testing.assert_allclose(io.read_trajectory(a)["alpha_deg"],
                               io.read_trajectory(b)["alpha_deg"], atol=1e-9)


@pytest.mark.parametrize("args,needle", [
    (["simulate", "--kappa-hat", "-3", "--eta-hat", "2", "-o", "x.csv"], "kappa_hat"),
    (["simulate", "--kappa-hat", "3", "--eta-hat", "2", "--kappa", "5", "-o", "x.csv"],
     "not both"),
    (["simulate", "--kappa-hat", "3", "--eta-hat", "2", "-o", "x.txt"], "output"),
    (["simulate", "missing.toml", "--kappa-hat", "3", "--eta-hat", "2", "-o", "x.csv"],
     "missing.toml"),
    (["simulate", "--kappa-hat", "3", "--eta-hat", "2", "--case", "orbit", "-o", "x.csv"],
     "invalid choice"),
    (["simulate", "-o", "x.csv"], "interface"),
])
def test_bad_arguments_exit_nonzero_without_traceback(tmp_path, monkeypatch, capsys, args,
                                                     needle):
    """In this process (``main`` as ``python -m iadsim`` calls it: an exception escaping it
    would fail the test); the real entry point is run by the bad-config test below."""
    monkeypatch.chdir(tmp_path)
    try:
        code = main(args)
    except SystemExit as stop:  # argparse's own errors
        code = stop.code
    assert code == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()


def test_bad_config_file_exits_with_field(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[interface]\nkappa_hat = 3.0\neta_hat = 2.0\n"
                    "[vehicle]\npreset = 'paper'\n[vehicle.aeroshell]\nmass_kg = -5.0\n")
    result = cli("simulate", str(path), "-o", str(tmp_path / "x.csv"))
    assert result.returncode == 2
    assert "vehicle.aeroshell.mass_kg: must be > 0; got -5.0" in result.stderr
    assert "Traceback" not in result.stderr


def test_presets_are_listed_and_printed_as_loadable_toml(tmp_path, capsys):
    assert main(["presets"]) == 0
    listing = capsys.readouterr().out
    for name in ("paper", "free-flight", "constant-velocity", "mars"):
        assert name in listing
    assert main(["presets", "--toml", "--case", "constant-velocity"]) == 0
    path = tmp_path / "cv.toml"
    path.write_text(capsys.readouterr().out)
    out = tmp_path / "cv.csv"
    assert main(["simulate", str(path), "-o", str(out)]) == 0
    assert io.read_trajectory(out)["time_s"].values[-1] == pytest.approx(5.0)


def test_a_case_reruns_from_its_output_file_alone(tmp_path):
    first = tmp_path / "first.nc"
    assert main(["simulate", "--case", "constant-velocity", "--kappa-hat", "30", "--eta-hat",
                 "0.5", "--cmq", "unstable", "--rtol", "1e-9", "-o", str(first)]) == 0
    again = tmp_path / "again.csv"
    assert main(["simulate", "--from", str(first), "-o", str(again)]) == 0
    a, b = io.read_trajectory(first), io.read_trajectory(again)
    np.testing.assert_array_equal(a["alpha_deg"].values, b["alpha_deg"].values)  # bit for bit
    assert b.attrs["config_toml"] == a.attrs["config_toml"]
