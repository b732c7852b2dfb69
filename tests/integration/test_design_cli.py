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
