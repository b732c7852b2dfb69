"""``iadsim identify``: bad data files, paths and flags end with exit 2 naming the file and
the column (or the flag and the path); a fit's result is written as text, JSON, fitted
histories (NetCDF, CSV) and a figure.  ``iadsim.identify.fit`` is replaced by a fake that
returns a hand-built result, so these tests check the command, not the estimation."""

import json
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

import iadsim.identify
from iadsim.cli import main
from iadsim.identify import Estimate, FittedRecord, IdentificationResult

CONFIG = """\
[case]
preset = "constant-velocity"
duration_s = 1.0
[interface]
kappa_hat = 3.0
eta_hat = 2.0
"""
TIME_S = np.arange(20) * 0.05


def write_csv(path, header, rows, comment="# iadsim-metadata: {}"):
    lines = [comment, ",".join(header)] + [",".join(str(v) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def good_rows(time_s=TIME_S):
    return [(t, 5 * np.cos(8 * t), 0.3 * np.sin(8 * t), 0.1) for t in time_s]


GOOD_HEADER = ["time_s", "alpha_deg", "delta_theta_deg", "sigma_alpha_deg"]


@pytest.fixture
def config(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text(CONFIG)
    return str(path)


@pytest.fixture
def data(tmp_path):
    """Two good data files: one with a constant sigma_alpha_deg, one with mach beside."""
    first = write_csv(tmp_path / "shot1.csv", GOOD_HEADER, good_rows())
    time2 = np.arange(15) * 0.05
    second = write_csv(tmp_path / "shot2.csv", ["time_s", "alpha_deg", "mach"],
                       [(t, 4 * np.cos(8 * t), 4.5) for t in time2])
    return [first, second]


def fake_result(records, paths):
    """What a fit could return: the fitted histories 2 % below the measured ones."""
    fitted = [FittedRecord(name=r.name, time_s=r.time_s, measured=dict(r.columns),
                           fitted={c: 0.98 * v for c, v in r.columns.items()},
                           sigma={c: r.sigma.get(c, 0.05) for c in r.columns})
              for r in records]
    estimates = [Estimate(path=p, value=1.5 + i, start=1.0, std_error=0.01 * (i + 1),
                          interval=(1.48 + i, 1.52 + i)) for i, p in enumerate(paths)]
    estimates.append(Estimate(path="case.initial.alpha_deg", value=5.0, start=4.0,
                              std_error=float("nan"), interval=(float("nan"), float("nan")),
                              identifiable=False, reason="correlation 0.9991 with "
                              "interface.eta_hat", shot=1))
    size = len(estimates)
    return IdentificationResult(estimates=estimates, correlation=np.eye(size), records=fitted,
                                integrations=42, iterations=7, cost=3.25, starts=1,
                                message="converged (gradient tolerance)")


@pytest.fixture
def fake_fit(monkeypatch):
    """Replace the fit; the calls it got are in the returned list."""
    calls = []

    def fit(run_config, records, estimate_paths, *, seed=0, starts=1, per_shot=None):
        calls.append({"kappa_hat": run_config.kappa_hat, "records": records,
                      "paths": estimate_paths, "seed": seed, "starts": starts,
                      "per_shot": per_shot})
        return fake_result(records, estimate_paths)

    monkeypatch.setattr(iadsim.identify, "fit", fit, raising=False)
    return calls


def run(capsys, *argv):
    code = main(["identify", *map(str, argv)])
    out = capsys.readouterr()
    return code, out.out, out.err


# ----------------------------------------------------------------------------- bad input

BAD_FILES = {
    "no time_s": (["t", *GOOD_HEADER[1:]], good_rows, "time_s: must be a column"),
    "time not increasing": (GOOD_HEADER, lambda: good_rows(np.r_[TIME_S[:5], TIME_S[4:]]),
                            "time_s: must increase strictly"),
    "time not finite": (GOOD_HEADER, lambda: good_rows(np.r_[TIME_S[:5], np.nan]
                                                       .tolist() + TIME_S[6:].tolist()),
                        "time_s: must be finite"),
    "nan in a column": (GOOD_HEADER, lambda: [(t, "nan" if k == 3 else a, d, s) for k, (
        t, a, d, s) in enumerate(good_rows())], "alpha_deg: must be finite; got 'nan at "
                        "sample 3"),
    "inf in a column": (GOOD_HEADER, lambda: [(t, a, "inf" if k == 9 else d, s) for k, (
        t, a, d, s) in enumerate(good_rows())], "delta_theta_deg: must be finite"),
    "not a number": (GOOD_HEADER, lambda: [(t, "x" if k == 2 else a, d, s) for k, (
        t, a, d, s) in enumerate(good_rows())], "alpha_deg: must be a number (line 5)"),
    "unknown column": (GOOD_HEADER + ["alpha_dge"], lambda: [(*r, 1) for r in good_rows()],
                       "alpha_dge: must be a measured column"),
    "sigma without its column": (["time_s", "alpha_deg", "sigma_theta_deg"],
                                 lambda: [(t, 1, 1) for t in TIME_S],
                                 "sigma_theta_deg: must name a measured column of the file; "
                                 "got 'theta_deg'"),
    "sigma of no output": (["time_s", "alpha_deg", "sigma_mach"],
                           lambda: [(t, 1, 1) for t in TIME_S],
                           "sigma_mach: must name a measured column"),
    "sigma zero": (GOOD_HEADER, lambda: [(t, a, d, 0.0 if k == 4 else s) for k, (
        t, a, d, s) in enumerate(good_rows())], "sigma_alpha_deg: must be > 0; got '0.0 at "
                   "sample 4"),
    "sigma negative": (GOOD_HEADER, lambda: [(t, a, d, -s) for t, a, d, s in good_rows()],
                       "sigma_alpha_deg: must be > 0"),
    "too few samples": (GOOD_HEADER, lambda: good_rows()[:9],
                        "must hold at least 10 samples; got 9"),
    "no measured column": (["time_s", "mach", "altitude_m"], lambda: [(t, 4.5, 2e4)
                                                                      for t in TIME_S],
                           "must hold a measured column"),
    "duplicate column": (["time_s", "alpha_deg", "alpha_deg"],
                         lambda: [(t, 1, 1) for t in TIME_S],
                         "alpha_deg: must appear once in the header"),
}


@pytest.fixture
def no_fit(monkeypatch):
    def fit(*args, **kwargs):
        raise AssertionError("bad input must be refused before the fit")

    monkeypatch.setattr(iadsim.identify, "fit", fit, raising=False)


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_a_bad_data_file_is_refused_naming_the_file_and_column(capsys, tmp_path, config, data,
                                                               no_fit, case):
    header, rows, message = BAD_FILES[case]
    bad = write_csv(tmp_path / "bad.csv", header, rows())
    code, out, err = run(capsys, config, "--data", data[0], "--data", bad,
                         "--estimate", "interface.eta_hat")
    assert code == 2, err
    assert err.startswith(f"iadsim: error: {bad}"), err
    assert message in err
    assert err.count("\n") == 1 and out == ""


def test_bad_netcdf_data_is_refused_naming_the_file_and_variable(capsys, tmp_path, config,
                                                                 no_fit):
    path = tmp_path / "bad.nc"
    values = 5 * np.cos(8 * TIME_S)
    values[7] = np.nan
    xr.Dataset({"alpha_deg": ("time_s", values), "wind_m_s": ("time_s", values)},
               coords={"time_s": TIME_S}).to_netcdf(path)
    code, _, err = run(capsys, config, "--data", path, "--estimate", "interface.eta_hat")
    assert code == 2 and f"{path}: wind_m_s: must be a measured column" in err
    xr.Dataset({"alpha_deg": ("time_s", values)}, coords={"time_s": TIME_S}).to_netcdf(path)
    code, _, err = run(capsys, config, "--data", path, "--estimate", "interface.eta_hat")
    assert code == 2 and f"{path}: alpha_deg: must be finite; got 'nan at sample 7" in err


@pytest.mark.parametrize(("argv", "message"), [
    (["--estimate", "interface.eta_hatt"], "--estimate: must be a path of the run "
     "configuration; got 'interface.eta_hatt' (closest valid paths: interface.eta_hat"),
    (["--estimate", "vehicle.cmq"], "--estimate: must name a numeric path (a number of the "
     "configuration); got 'vehicle.cmq' (vehicle.cmq holds a name)"),
    (["--estimate", "vehicle.rigid"], "(vehicle.rigid holds a switch)"),
    (["--estimate", "interface.eta_hat", "--estimate", "interface.eta_hat"],
     "--estimate: must name each path once"),
    (["--estimate", "interface.eta_hat", "--per-shot", "case.initial.alpha_dg"],
     "--per-shot: must be a path of the run configuration; got 'case.initial.alpha_dg'"),
    (["--estimate", "interface.eta_hat", "--starts", "0"], "--starts: must be an integer "
     ">= 1; got 0"),
    (["--estimate", "interface.eta_hat", "--seed", "-1"], "--seed: must be an integer >= 0"),
    (["--estimate", "interface.eta_hat", "--fitted", "out.txt"], "--fitted: must end in .nc "
     "or .csv; got 'out.txt'"),
    (["--estimate", "interface.eta_hat", "--figure", "fig.jpg"], "--figure: must end in "
     ".png, .pdf, .svg"),
])
def test_bad_paths_and_flags_are_refused_naming_them(capsys, config, data, no_fit, argv,
                                                     message):
    code, _, err = run(capsys, config, "--data", data[0], *argv)
    assert code == 2 and message in err, err


def test_a_missing_or_repeated_data_file_is_refused(capsys, tmp_path, config, data, no_fit):
    missing = tmp_path / "absent.csv"
    code, _, err = run(capsys, config, "--data", missing, "--estimate", "interface.eta_hat")
    assert code == 2 and f"{missing}: must be an existing data file" in err
    code, _, err = run(capsys, config, "--data", data[0], "--data", data[0],
                       "--estimate", "interface.eta_hat")
    assert code == 2 and "--data: must name each file once" in err


def test_a_bad_config_is_refused_as_simulate_refuses_it(capsys, tmp_path, data, no_fit):
    path = tmp_path / "bad.toml"
    path.write_text(CONFIG.replace("eta_hat = 2.0", "eta_hat = -2.0"))
    code, _, err = run(capsys, path, "--data", data[0], "--estimate", "interface.eta_hat")
    assert code == 2 and "eta_hat" in err


# ----------------------------------------------------------------------------- a fit written


def test_json_carries_the_result_and_the_inputs(capsys, config, data, fake_fit):
    code, out, err = run(capsys, config, "--data", data[0], "--data", data[1],
                         "--estimate", "interface.eta_hat", "--estimate",
                         "vehicle.aeroshell.mass_kg", "--per-shot", "case.initial.alpha_deg",
                         "--starts", "3", "--seed", "11", "--format", "json")
    assert code == 0, err
    (call,) = fake_fit
    assert call["paths"] == ("interface.eta_hat", "vehicle.aeroshell.mass_kg")
    assert call["per_shot"] == ("case.initial.alpha_deg",)
    assert (call["seed"], call["starts"], call["kappa_hat"]) == (11, 3, 3.0)
    first, second = call["records"]
    assert list(first.columns) == ["alpha_deg", "delta_theta_deg"]
    assert first.sigma == {"alpha_deg": 0.1}
    assert list(second.columns) == ["alpha_deg"] and second.time_s.size == 15  # mach ignored
    document = json.loads(out)
    assert document["query"] == "identify" and document["integrations"] == 42
    assert document["parameters"] == ["interface.eta_hat", "vehicle.aeroshell.mass_kg",
                                      "shot 1: case.initial.alpha_deg"]
    eta, mass, shot = document["estimates"]
    assert eta["value"] == 1.5 and eta["interval_95"] == [1.48, 1.52]
    assert shot["std_error"] is None and shot["interval_95"] == [None, None]
    assert not shot["identifiable"] and "correlation 0.9991" in shot["reason"]
    assert document["residual_rms"][data[0]]["alpha_deg"] == pytest.approx(
        0.02 * np.sqrt(np.mean((5 * np.cos(8 * TIME_S)) ** 2)))
    assert document["inputs"] == {"config": config, "data": data,
                                  "estimate": ["interface.eta_hat",
                                               "vehicle.aeroshell.mass_kg"],
                                  "per_shot": ["case.initial.alpha_deg"], "starts": 3,
                                  "seed": 11}
    assert document["written"] == {}


def test_per_shot_defaults_to_the_fit_and_none_means_none(capsys, config, data, fake_fit):
    assert run(capsys, config, "--data", data[0], "--estimate", "interface.eta_hat")[0] == 0
    assert run(capsys, config, "--data", data[0], "--estimate", "interface.eta_hat",
               "--per-shot", "none")[0] == 0
    assert [call["per_shot"] for call in fake_fit] == [None, ()]


def test_text_names_estimates_intervals_residuals_and_integrations(capsys, config, data,
                                                                   fake_fit):
    code, out, _ = run(capsys, config, "--data", data[0], "--data", data[1],
                       "--estimate", "interface.eta_hat")
    assert code == 0
    lines = out.splitlines()
    assert lines[0] == "identify: converged (gradient tolerance)"
    header = next(line for line in lines if line.startswith("parameter"))
    assert all(word in header for word in ("value", "std error", "95 % interval",
                                           "identifiable"))
    eta = next(line for line in lines if line.startswith("interface.eta_hat"))
    assert "1.5" in eta and "0.01" in eta and "[1.48, 1.52]" in eta and eta.endswith("yes")
    shot = next(line for line in lines if line.startswith("shot 1:"))
    assert "n/a" in shot and shot.endswith("no: correlation 0.9991 with interface.eta_hat")
    assert f"  {data[1]}  (15 samples)" in lines
    assert any(line.strip().startswith("alpha_deg") and "deg" in line for line in lines)
    assert "integrations 42, iterations 7, starts 1, cost 3.25" in out


def test_fitted_netcdf_csv_and_figure_are_written(capsys, tmp_path, config, data, fake_fit):
    nc, table, png, text = (tmp_path / "out" / name for name in
                            ("fit.nc", "fit.csv", "fit.png", "report.txt"))
    code, out, _ = run(capsys, config, "--data", data[0], "--data", data[1],
                       "--estimate", "interface.eta_hat", "--fitted", nc, "--figure", png,
                       "-o", text)
    assert code == 0 and str(text) in out
    assert f"fitted -> {nc}" in text.read_text() and f"figure -> {png}" in text.read_text()
    assert png.read_bytes()[:4] == b"\x89PNG"
    dataset = xr.load_dataset(nc)
    assert dict(dataset.sizes) == {"record": 2, "sample": 20}
    assert list(dataset["record"].values) == data
    assert list(dataset["sample_count"].values) == [20, 15]
    assert dataset["measured_alpha_deg"].attrs["units"] == "deg"
    np.testing.assert_allclose(dataset["residual_alpha_deg"].values[0],
                               0.02 * 5 * np.cos(8 * TIME_S), atol=1e-12)
    assert np.isnan(dataset["time_s"].values[1, 15:]).all()  # padding
    assert np.isnan(dataset["measured_delta_theta_deg"].values[1]).all()  # not measured
    np.testing.assert_array_equal(dataset["sigma_alpha_deg"].values[0], 0.1)
    assert json.loads(dataset.attrs["identification"])["integrations"] == 42
    code, _, _ = run(capsys, config, "--data", data[0], "--data", data[1], "--estimate",
                     "interface.eta_hat", "--fitted", table, "--format", "json")
    assert code == 0
    lines = table.read_text().splitlines()
    assert lines[0].startswith("# iadsim-metadata: ")
    assert lines[1] == "record,time_s,column,measured,fitted,residual,sigma"
    assert len(lines) == 2 + 20 * 2 + 15  # shot1: two columns; shot2: one
    name, time, column, measured, fitted, residual, sigma = lines[2].split(",")
    assert (name, column, float(time), float(sigma)) == (data[0], "alpha_deg", 0.0, 0.1)
    assert float(residual) == pytest.approx(float(measured) - float(fitted))


def test_building_the_parser_imports_no_fit_integrator_or_plotting():
    """The fit (SciPy's integrators and optimisers) and matplotlib come with the handler."""
    code = ("import sys, iadsim.cli as c; c.build_parser(); print(sorted(m for m in "
            "('scipy.integrate', 'scipy.optimize', 'matplotlib', 'iadsim.identify') "
            "if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert run.stdout.strip() == "[]"
