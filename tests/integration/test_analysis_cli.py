"""``iadsim fit / modes / regime / validate`` end to end: files in, numbers out."""

import json

import pytest

from iadsim import io, presets, simulate
from iadsim.analysis.fit import fit_decay
from iadsim.analysis.modes import linear_modes
from iadsim.cli import main

FIT_KEYS = {"b1_per_s", "omega1_rad_s", "b2_per_s", "omega2_rad_s", "b_long_per_s", "r2",
            "accepted", "reason"}


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def constant_velocity():
    scenario = presets.paper_scenario("constant-velocity", 3.0, 0.05)
    return simulate(scenario.vehicle, scenario.environment, scenario.case)


@pytest.fixture(scope="module")
def divergent():
    scenario = presets.paper_scenario("free-flight", 0.001, 2.0)
    return simulate(scenario.vehicle, scenario.environment, scenario.case)


@pytest.mark.parametrize("suffix", [".csv", ".nc"])
def test_fit_json_matches_the_library(capsys, tmp_path, constant_velocity, suffix):
    path = io.write_trajectory(constant_velocity, tmp_path / f"cv{suffix}")
    if suffix == ".csv":  # every series once: pandas would read a repeated one as 'name.1'
        header = next(line for line in path.read_text().splitlines()
                      if not line.startswith("#")).split(",")
        assert len(header) == len(set(header)) and "downrange_m" in header
    code, out, _ = run_cli(capsys, "fit", path, "--format", "json")
    assert code == 0
    data = json.loads(out)
    assert FIT_KEYS <= set(data)
    expected = fit_decay(constant_velocity.time_s, constant_velocity["alpha_deg"])
    assert data["accepted"] is True and data["reason"] == ""
    assert data["b_long_per_s"] == pytest.approx(expected.b_long_per_s, rel=1e-9)
    # the long mode is the unstable pitch oscillation, the second the damped hinge mode
    assert data["b_long_per_s"] > 0 and data["omega1_rad_s"] < data["omega2_rad_s"]
    assert data["b2_per_s"] < 0


def test_fit_reports_a_rejected_fit_with_null_fields(capsys, tmp_path):
    path = tmp_path / "flat.csv"
    path.write_text("time_s,alpha_deg\n" + "".join(f"{i * 0.005},1.0\n" for i in range(100)))
    code, out, _ = run_cli(capsys, "fit", path, "--format", "json")
    data = json.loads(out)
    assert code == 0 and data["accepted"] is False and "flat" in data["reason"]
    assert data["b_long_per_s"] is None


def test_fit_text_output_names_the_decision(capsys, tmp_path, constant_velocity):
    path = io.write_trajectory(constant_velocity, tmp_path / "cv.csv")
    code, out, _ = run_cli(capsys, "fit", path)
    assert code == 0 and "accepted" in out and "lower-frequency" in out


def test_modes_json_lists_the_trim_modes(capsys):
    code, out, _ = run_cli(capsys, "modes", "--case", "constant-velocity", "--kappa-hat",
                           1000, "--eta-hat", 2, "--cmq", "neutral", "--format", "json")
    assert code == 0
    modes = json.loads(out)
    assert isinstance(modes, list) and all(
        {"decay_per_s", "omega_rad_s", "kind"} <= set(m) for m in modes)
    pitch = [m for m in modes if m["kind"] == "aeroshell-pitch"]
    assert len(pitch) == 1 and pitch[0]["decay_per_s"] > 0  # paper: B > 0 at high kappa
    scenario = presets.paper_scenario("constant-velocity", 1000.0, 2.0)
    library = linear_modes(scenario.vehicle, scenario.environment, scenario.case)
    assert [m["decay_per_s"] for m in modes] == pytest.approx(
        [m.decay_per_s for m in library], rel=1e-12, abs=1e-12)


def test_modes_stable_cmq_damps_the_pitch_mode(capsys):
    decays = {}
    for cmq in ("neutral", "stable"):
        _, out, _ = run_cli(capsys, "modes", "--case", "constant-velocity", "--kappa-hat",
                            1000, "--eta-hat", 2, "--cmq", cmq, "--format", "json")
        decays[cmq] = [m for m in json.loads(out) if m["kind"] == "aeroshell-pitch"][0][
            "decay_per_s"]
    assert decays["stable"] < 0 < decays["neutral"]


def test_modes_along_a_free_flight(capsys):
    code, out, _ = run_cli(capsys, "modes", "--case", "free-flight", "--kappa-hat", 1000,
                           "--eta-hat", 2, "--along", 5, "--format", "json")
    assert code == 0
    points = json.loads(out)
    assert [p["time_s"] for p in points][:3] == pytest.approx([0.0, 5.0, 10.0], abs=0.01)
    omegas = [[m for m in p["modes"] if m["kind"] == "aeroshell-pitch"][0]["omega_rad_s"]
              for p in points]
    assert omegas == sorted(omegas, reverse=True)  # the frequency falls with q


def test_regime_of_a_divergent_run(capsys, tmp_path, divergent):
    path = io.write_trajectory(divergent, tmp_path / "ff.nc")
    code, out, _ = run_cli(capsys, "regime", path, "--format", "json")
    data = json.loads(out)
    assert code == 0 and data["regime"] == "divergent" and data["termination"] == "alpha"
    assert data["crossed_zero"] is False
    assert data["end_amplitude_deg"] == pytest.approx(30.0, abs=1e-6)
    code, out, _ = run_cli(capsys, "regime", path)
    assert "divergent" in out and "start amplitude" in out


def test_regime_needs_a_termination(capsys, tmp_path):
    path = tmp_path / "bare.csv"
    path.write_text("time_s,alpha_deg\n" + "".join(f"{i * 0.01},{(-1) ** (i // 30)}\n"
                                                   for i in range(300)))
    code, _, err = run_cli(capsys, "regime", path)
    assert code == 2 and "termination" in err and "Traceback" not in err
    code, out, _ = run_cli(capsys, "regime", path, "--termination", "mach", "--format", "json")
    assert code == 0 and json.loads(out)["termination"] == "mach"


def test_validate_json_passes(capsys):
    code, out, _ = run_cli(capsys, "validate", "--format", "json")
    rows = json.loads(out)
    assert code == 0 and len(rows) == 8 and all(row["pass"] for row in rows)
    assert all(abs(row["relative_difference"]) < row["tolerance"] for row in rows)


@pytest.mark.parametrize("argv, words", [
    (["fit", "missing.csv"], "missing.csv"),
    (["fit", "traj.txt"], "end in"),
    (["validate", "--alpha-deg", "9"], "alpha_deg"),
    (["modes", "--case", "constant-velocity", "--kappa-hat", "-1", "--eta-hat", "2"],
     "kappa_hat"),
])
def test_bad_input_exits_2_with_one_line(capsys, tmp_path, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(capsys, *argv)
    assert code == 2
    assert words in err and "Traceback" not in err


def test_fit_csv_without_alpha_column(capsys, tmp_path):
    path = tmp_path / "no_alpha.csv"
    path.write_text("time_s,mach\n0,5\n0.1,5\n")
    code, _, err = run_cli(capsys, "fit", path)
    assert code == 2 and "alpha_deg" in err
