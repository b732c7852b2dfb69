"""``iadsim design``: the JSON contract, CSV units, figures, and clear bad-input messages."""

import json
import subprocess
import sys

import pytest

from iadsim.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_boundary_json_contract(capsys):
    code, out, _ = run(capsys, "design", "boundary", "--case", "constant-velocity", "--cmq",
                       "neutral", "--format", "json")
    assert code == 0
    document = json.loads(out)
    points = document["points"]
    assert len(points) >= 200
    for point in points:
        assert {"kappa_hat", "eta_hat", "kind", "decay_per_s"} <= set(point)
        assert point["kind"] in ("dynamic", "static")
        assert abs(point["decay_per_s"]) <= 1e-9
    assert document["units"]["decay_per_s"] == "1/s"


def test_min_stiffness_json_contract(capsys):
    code, out, _ = run(capsys, "design", "min-stiffness", "--case", "constant-velocity",
                       "--cmq", "neutral", "--eta-hat", "1", "--format", "json")
    assert code == 0
    document = json.loads(out)
    assert document["kappa_hat"] == 1e-3 and document["kappa_nm_per_rad"] > 0
    assert 10 < document["lost_again_at_kappa_hat"] < 20


def test_stable_everywhere_csv_and_text(capsys):
    code, out, _ = run(capsys, "design", "min-stiffness", "--case", "constant-velocity",
                       "--cmq", "stable", "--eta-hat", "2")
    assert code == 0
    assert out.startswith("stable everywhere in kappa_hat 0.001...1000 at eta_hat = 2")
    code, out, _ = run(capsys, "design", "boundary", "--case", "constant-velocity",
                       "--format", "csv", "--max-step", "0.05")
    header = out.splitlines()[0]
    assert "kappa_nm_per_rad [N m/rad]" in header and "decay_per_s [1/s]" in header


def test_figure_and_best_damping(capsys, tmp_path):
    figure = tmp_path / "b.png"
    code, _, _ = run(capsys, "design", "boundary", "--case", "constant-velocity",
                     "--max-step", "0.05", "--figure", str(figure))
    assert code == 0 and figure.read_bytes()[:4] == b"\x89PNG"
    code, out, _ = run(capsys, "design", "best-damping", "--case", "constant-velocity",
                       "--kappa-hat", "1", "--margin-zeta", "0", "--format", "json")
    assert code == 0 and 1.0 < json.loads(out)["eta_hat"] < 5.0


@pytest.mark.parametrize("argv, message", [
    (["--margin-b", "0.3", "--eta-hat", "1"], "margin_b: must lie in [-100.0, 0.0]"),
    (["--margin-zeta", "1.5", "--eta-hat", "1"], "margin_zeta: must lie in [0, 1)"),
    (["--eta-hat", "-1"], "--eta-hat: must be > 0"),
    (["--eta-hat", "0"], "--eta-hat: must be > 0"),
    ([], "--eta-hat: must be given"),
    (["--eta-hat", "1", "--kappa-hat-range", "10", "1"], "kappa_hat_range: must have low"),
])
def test_bad_input_is_one_line(capsys, argv, message):
    code, out, err = run(capsys, "design", "min-stiffness", "--case", "constant-velocity",
                         *argv)
    assert code == 2 and message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_unknown_case_exit_2_without_traceback():
    result = subprocess.run([sys.executable, "-m", "iadsim", "design", "min-stiffness",
                             "--case", "bogus", "--eta-hat", "1"], capture_output=True,
                            text=True)
    assert result.returncode == 2
    assert "invalid choice: 'bogus'" in result.stderr and "Traceback" not in result.stderr


def test_design_path_does_not_import_jax():
    code = ("import sys; from iadsim.cli import main; "
            "main(['design', 'min-stiffness', '--case', 'constant-velocity', '--eta-hat', "
            "'1']); print('jax' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.stdout.strip().splitlines()[-1] == "False", result.stderr


def test_map_overlay(capsys, tmp_path):
    """--map draws a sweep dataset (dims eta_hat, kappa_hat) under the boundaries."""
    import numpy as np
    import xarray as xr

    kappa, eta = np.geomspace(1e-3, 1e3, 8), np.geomspace(0.05, 5.0, 6)
    values = np.tanh(np.log10(kappa))[None, :] * np.ones((eta.size, 1))
    path = tmp_path / "map.nc"
    dims = ("interface.eta_hat", "interface.kappa_hat")
    xr.Dataset({"linear_decay_per_s": (dims, values)},
               coords=dict(zip(dims, (eta, kappa), strict=True))).to_netcdf(path)
    figure = tmp_path / "overlay.png"
    code, _, _ = run(capsys, "design", "boundary", "--case", "constant-velocity",
                     "--max-step", "0.05", "--map", str(path), "--figure", str(figure))
    assert code == 0 and figure.read_bytes()[:4] == b"\x89PNG"
    code, _, err = run(capsys, "design", "boundary", "--case", "constant-velocity", "--map",
                       str(path))
    assert code == 2 and "--map: must come with --figure PNG" in err
    bad = tmp_path / "bad.nc"
    xr.Dataset({"x": (dims, values)},
               coords=dict(zip(dims, (eta, kappa), strict=True))).to_netcdf(bad)
    code, _, err = run(capsys, "design", "boundary", "--case", "constant-velocity", "--map",
                       str(bad), "--figure", str(figure))
    assert code == 2 and "map: must hold b_long_per_s or linear_decay_per_s" in err


def test_config_without_interface(capsys, tmp_path):
    """A boundary needs no interface: a CONFIG without [interface] works for design (and
    still fails for simulate, where it must be given)."""
    import tomli_w

    from iadsim import paths

    tables = paths.preset_tables("constant-velocity", 1.0, 1.0, "neutral")
    with_interface = tmp_path / "full.toml"
    with_interface.write_text(tomli_w.dumps(tables))
    del tables["interface"]
    without = tmp_path / "no-interface.toml"
    without.write_text(tomli_w.dumps(tables))
    answers = []
    for path in (with_interface, without):
        code, out, _ = run(capsys, "design", "min-stiffness", str(path), "--eta-hat", "0.05",
                           "--format", "json")
        assert code == 0
        answers.append(json.loads(out)["kappa_hat"])
    assert answers[0] == answers[1] and 1.9e-3 < answers[0] < 1.93e-3
    code, _, err = run(capsys, "simulate", str(without), "-o", str(tmp_path / "x.csv"))
    assert code == 2 and "interface: must be given" in err


def test_sensitivities_json_text_and_csv(capsys):
    """``design sensitivities`` at the quickest boundary (constant velocity, neutral C_mQ,
    eta_hat = 1: the upper crossing kappa_hat ~ 14.7 of test_min_stiffness_json_contract)."""
    from iadsim import presets
    from iadsim.design.sensitivities import PARAMETERS

    query = ["design", "sensitivities", "--case", "constant-velocity", "--cmq", "neutral",
             "--eta-hat", "1"]
    code, out, _ = run(capsys, *query, "--format", "json")
    assert code == 0
    document = json.loads(out)
    crossing, rows = document["crossing"], document["sensitivities"]
    code, stiffness, _ = run(capsys, "design", "min-stiffness", *query[2:], "--format", "json")
    stiffness = json.loads(stiffness)
    # the same boundary point as min-stiffness finds, and on the boundary (B = 0)
    assert crossing["kappa_hat"] == pytest.approx(stiffness["lost_again_at_kappa_hat"],
                                                  rel=1e-9)
    assert abs(crossing["decay_per_s"]) < 1e-9 and crossing["omega_rad_s"] > 0
    kappa_hat = crossing["kappa_hat"]
    assert sorted(row["parameter"] for row in rows) == sorted(PARAMETERS)
    for row in rows:
        # every row is checked by re-solved boundaries, or says why not
        assert row["finite_difference"] is not None or row["finite_difference_note"], row
        if row["finite_difference"] is not None:
            assert row["dkappa_hat_dp"] == pytest.approx(row["finite_difference"], rel=1e-3)
        assert row["elasticity"] == pytest.approx(
            row["scale"] * row["dkappa_hat_dp"] / kappa_hat, rel=1e-12)
    assert [abs(row["elasticity"]) for row in rows] == sorted(
        (abs(row["elasticity"]) for row in rows), reverse=True)
    by_name = {row["parameter"]: row for row in rows}
    # more aerodynamic pitch damping (C_mQ more negative) raises the kappa_hat above which
    # the interface mode is unstable, for either body
    assert by_name["aeroshell.cmq_per_rad"]["dkappa_hat_dp"] < 0
    assert by_name["iad.cmq_per_rad"]["dkappa_hat_dp"] < 0
    # kappa = kappa_hat * K, K = -C_m,alpha,comb q (S + S') d' (docs/theory.md D5): mass
    # properties do not enter K, so dkappa/dp = K dkappa_hat/dp; a C_m,alpha adds
    # kappa_hat dK/dC_m,alpha = -kappa_hat q S d of its body
    scale_nm = stiffness["kappa_nm_per_rad"] / stiffness["kappa_hat"]
    for name in ("aeroshell.mass_kg", "iad.inertia_kg_m2", "aeroshell.x_cm_m"):
        assert by_name[name]["dkappa_nm_per_rad_dp"] == pytest.approx(
            scale_nm * by_name[name]["dkappa_hat_dp"], rel=1e-6)
    vehicle = presets.paper_vehicle("neutral")
    bodies = (vehicle.aeroshell, vehicle.iad)
    q_pa = scale_nm / -sum(b.aero.cm_alpha_per_rad * b.reference_area_m2 * b.reference_length_m
                           for b in bodies)
    for body_name, body in zip(("aeroshell", "iad"), bodies, strict=True):
        row = by_name[f"{body_name}.cm_alpha_per_rad"]
        assert row["dkappa_nm_per_rad_dp"] == pytest.approx(
            scale_nm * row["dkappa_hat_dp"]
            - kappa_hat * q_pa * body.reference_area_m2 * body.reference_length_m, rel=1e-4)
    # the text and CSV forms carry the same ranking
    code, text, _ = run(capsys, *query)
    assert code == 0 and text.startswith(f"boundary at kappa_hat = {kappa_hat:.6g}")
    ranked = [line.split()[1] for line in text.splitlines()[2:-1]]
    assert ranked == [row["parameter"] for row in rows]
    code, csv_text, _ = run(capsys, *query, "--format", "csv")
    header, *lines = csv_text.strip().splitlines()
    assert code == 0 and "finite_difference_note" in header and len(lines) == len(rows)


LIMIT_CYCLE_TOML = """
[vehicle]
preset = "paper"
rigid = true
cmq = "stable"
[vehicle.aeroshell.aero]
model = "linear"
ca_max = 1.5498
cn_alpha_per_rad = 0.2761
cm_alpha_per_rad = -0.2007
cmq_per_rad = 1.2
cmq_alpha2_per_rad3 = -444.0
[vehicle.iad.aero]
model = "linear"
ca_max = 0.7675
cn_alpha_per_rad = 0.7786
cm_alpha_per_rad = -0.3881
cmq_per_rad = 0.0
[case]
preset = "constant-velocity"
[interface]
kappa_hat = 1.0
eta_hat = 1.0
"""


def test_limit_cycle_json_contract(capsys, tmp_path):
    path = tmp_path / "lc.toml"
    path.write_text(LIMIT_CYCLE_TOML)
    code, out, _ = run(capsys, "design", "limit-cycle", str(path), "--format", "json")
    assert code == 0
    document = json.loads(out)
    (cycle,) = document["limit_cycles"]
    assert set(cycle) >= {"amplitude_deg", "stable", "frequency_rad_s"}
    assert cycle["stable"] is True and abs(cycle["amplitude_deg"] - 8.0) < 0.08
    assert document["linear_decay_per_s"] > 0.0  # the trim itself is unstable
    code, out, _ = run(capsys, "design", "limit-cycle", str(path), "--format", "csv")
    assert code == 0 and out.splitlines()[0].startswith("amplitude_deg")


def test_limit_cycle_rejects_a_bad_scan(capsys, tmp_path):
    path = tmp_path / "lc.toml"
    path.write_text(LIMIT_CYCLE_TOML)
    assert main(["design", "limit-cycle", str(path), "--max-amplitude-deg", "120"]) == 2
    assert "--max-amplitude-deg" in capsys.readouterr().err


def test_limit_cycle_map_and_amplitude_requirement(capsys, tmp_path):
    import xarray as xr

    path = tmp_path / "lc.toml"
    path.write_text(LIMIT_CYCLE_TOML.replace("rigid = true\n", "").replace(
        "cmq_per_rad = 1.2", "cmq_per_rad = 15.0").replace("-444.0", "-700.0"))
    code, _, _ = run(capsys, "design", "limit-cycle", str(path), "--map",
                     str(tmp_path / "map.nc"), "--grid", "6")
    assert code == 0
    data = xr.open_dataset(tmp_path / "map.nc")
    assert data["settled_amplitude_deg"].shape == (6, 6)
    assert data["settled_amplitude_deg"].attrs["units"] == "deg"
    assert (data["settled_amplitude_deg"] == 0.0).any()  # the damped hinges
    assert (data["settled_amplitude_deg"] > 5.0).any()  # the limit cycles
    code, _, _ = run(capsys, "design", "limit-cycle", str(path), "--map",
                     str(tmp_path / "map.png"), "--grid", "4")
    assert code == 0 and (tmp_path / "map.png").stat().st_size > 10_000
    assert main(["design", "limit-cycle", str(path), "--map", str(tmp_path / "map.txt")]) == 2
    assert "--map" in capsys.readouterr().err
    code, out, _ = run(capsys, "design", "min-stiffness", str(path), "--eta-hat", "1",
                       "--max-amplitude-deg", "10", "--format", "json")
    assert code == 0
    document = json.loads(out)
    assert document["requirement"] == "max-amplitude"
    assert abs(document["settled_amplitude_deg"] - 10.0) < 1e-6
    assert document["kappa_nm_per_rad"] > 0.0


def test_limit_cycle_cli_defaults_are_the_library_ones():
    from iadsim.cli import design_limit_cycle as cli_side
    from iadsim.design import limit_cycle, limit_cycle_flight

    assert cli_side.DEFAULT_MAX_AMPLITUDE_DEG == limit_cycle.DEFAULT_MAX_AMPLITUDE_DEG
    assert cli_side.DEFAULT_SCAN_POINTS == limit_cycle.DEFAULT_SCAN_POINTS
    assert cli_side.DEFAULT_EVERY_S == limit_cycle_flight.DEFAULT_EVERY_S


def test_limit_cycle_along_a_free_flight(capsys, tmp_path):
    path = tmp_path / "lc.toml"
    path.write_text(LIMIT_CYCLE_TOML.replace("rigid = true\n", "").replace(
        'preset = "constant-velocity"', 'preset = "free-flight"').replace(
        "kappa_hat = 1.0", "kappa_hat = 1000.0").replace("eta_hat = 1.0", "eta_hat = 2.0"))
    code, out, _ = run(capsys, "design", "limit-cycle", str(path), "--every", "4",
                       "--format", "json")
    assert code == 0
    points = json.loads(out)["points"]
    assert len(points) >= 5 and points[1]["time_s"] == 4.0
    for point in points[1:-1]:
        assert point["limit_cycles"][0]["stable"]
        assert abs(point["energy_amplitude_deg"] / point["simulated_envelope_deg"] - 1) < 0.01
    code, out, _ = run(capsys, "design", "limit-cycle", str(path), "--every", "4")
    assert code == 0 and "energy A [deg]" in out.splitlines()[0]
