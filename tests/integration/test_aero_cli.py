"""``iadsim aero``: the Table 2 comparison and coefficient tables from geometry files."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from iadsim.aero.newtonian import coefficient_table, pitot_cp_max
from iadsim.aero.tabulated import read_aero_table_csv
from iadsim.cli import main
from iadsim.presets.paper_geometry import paper_aeroshell_geometry, table2_comparison

SPHERE_CONE_TOML = """
shape = "sphere-cone"
half_angle_deg = 70.0
nose_radius_m = 1.125
base_radius_m = 2.25
shoulder_radius_m = 0.16875
reference_station_m = 0.615
reference_area_m2 = 15.9
reference_length_m = 4.5
"""


def test_preset_json_gives_computed_paper_and_difference(capsys):
    assert main(["aero", "--preset", "paper", "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    expected = table2_comparison()
    for body in ("aeroshell", "iad"):
        for name in ("ca_max", "cn_alpha_per_rad", "cm_alpha_per_rad", "cmq_per_rad"):
            row = data[body][name]
            assert set(row) == {"computed", "paper", "relative_difference", "fitted_by"}
            # seven entries were fitted; the IAD's C_mQ' is the one prediction
            assert bool(row["fitted_by"]) == ((body, name) != ("iad", "cmq_per_rad"))
            assert row["computed"] == pytest.approx(expected[body][name]["computed"], rel=1e-12)
            assert row["relative_difference"] == pytest.approx(
                row["computed"] / row["paper"] - 1.0, rel=1e-12)
    assert data["aeroshell"]["cmq_per_rad"]["paper"] == -0.360
    assert data["iad"]["ca_max"]["paper"] == 0.7675
    assert all(abs(data["aeroshell"][name]["relative_difference"]) < 0.01
               for name in ("ca_max", "cn_alpha_per_rad", "cm_alpha_per_rad", "cmq_per_rad"))
    assert data["flow"]["cp_max"] == pytest.approx(float(pitot_cp_max(4.6, 1.33)))


def test_preset_table_for_a_person(capsys):
    assert main(["aero", "--preset", "paper", "--format", "table"]) == 0
    text = capsys.readouterr().out
    lines = [line for line in text.splitlines() if line.startswith(("aeroshell ", "iad "))]
    assert len(lines) == 8
    assert [line.split()[-1] for line in lines] == ["fitted"] * 7 + ["PREDICTED"]
    assert "C_mQ" in lines[-1] and "-0.3110" in lines[-1] and "+35." in lines[-1]
    assert "violates" in text  # Table 2's IAD C_mQ' against the Newtonian bound
    # which parameter was fitted to which entry (presets/paper_geometry.py TABLE2_FITS)
    assert "Fitted, not reproduced" in text and "consistency check" in text
    assert "tau 1.107 -> iad" in text and "shoulder radius 0.16875 m" in text
    assert "|C_mQ'| >= 0.387" in text


def test_geometry_file_writes_the_coefficient_table(tmp_path, capsys):
    geometry = tmp_path / "shell.toml"
    geometry.write_text(SPHERE_CONE_TOML)
    output = tmp_path / "table.csv"
    assert main(["aero", str(geometry), "--mach", "5", "3", "--gamma", "1.33",
                 "--alpha-max-deg", "40", "--alpha-step-deg", "5", "-o", str(output)]) == 0
    assert "wrote 18 rows" in capsys.readouterr().err
    model = read_aero_table_csv(output)
    expected = coefficient_table(paper_aeroshell_geometry(), np.arange(0.0, 41.0, 5.0),
                                 [3.0, 5.0], gamma=1.33)
    np.testing.assert_allclose(model.mach, [3.0, 5.0])
    for name in ("ca", "cn", "cm", "cmq"):
        np.testing.assert_allclose(getattr(model, name), getattr(expected, name), rtol=1e-10,
                                   atol=1e-14)


def test_geometry_file_with_profile_to_stdout(tmp_path, capsys):
    (tmp_path / "disc.csv").write_text("station_m,radius_m\n0,0\n0,1\n")
    geometry = tmp_path / "disc.toml"
    geometry.write_text('[geometry]\nshape = "profile"\nfile = "disc.csv"\n'
                        f"reference_area_m2 = {math.pi!r}\nreference_length_m = 2.0\n"
                        "reference_station_m = 0.0\n")
    assert main(["aero", str(geometry), "--mach", "4", "--cp-max", "1.8",
                 "--alpha-max-deg", "10"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "alpha_deg,mach,ca,cn,cm,cmq"
    alpha, mach, ca, cn, cm, cmq = (float(v) for v in lines[1].split(","))
    assert (alpha, mach, cn, cm) == (0.0, 4.0, 0.0, 0.0)
    assert ca == pytest.approx(1.8)  # flat disc: C_A = C_p,max
    assert cmq == pytest.approx(-1.8 / 4)


@pytest.mark.parametrize(("args", "message"), [
    (["aero"], "either --preset paper or a GEOMETRY.toml"),
    (["aero", "{geometry}", "--gamma", "1.4"], "--mach"),
    (["aero", "{geometry}", "--mach", "4"], "--gamma"),
    (["aero", "{geometry}", "--mach", "4", "--gamma", "1.4", "--cp-max", "1.8"], "exactly one"),
    (["aero", "{bad}", "--mach", "4", "--gamma", "1.4"], "half_angle_deg"),
    (["aero", "{missing}", "--mach", "4", "--gamma", "1.4"], "missing.toml"),
    (["aero", "--preset", "paper", "--mach", "4", "5"], "one number"),
    (["aero", "{geometry}", "--mach", "4", "4", "--gamma", "1.4"], "strictly increasing"),
])
def test_errors_exit_2_with_a_message(tmp_path, capsys, args, message):
    (tmp_path / "g.toml").write_text(SPHERE_CONE_TOML)
    (tmp_path / "bad.toml").write_text(SPHERE_CONE_TOML.replace("70.0", "90.0"))
    paths = {"geometry": tmp_path / "g.toml", "bad": tmp_path / "bad.toml",
             "missing": tmp_path / "missing.toml"}
    assert main([arg.format(**paths) for arg in args]) == 2
    error = capsys.readouterr().err
    assert message in error and "Traceback" not in error


def test_console_script_reports_bad_geometry_without_traceback(tmp_path):
    geometry = tmp_path / "g.toml"
    geometry.write_text(SPHERE_CONE_TOML.replace("nose_radius_m = 1.125", "nose_radius_m = 3.0"))
    script = Path(sys.executable).with_name("iadsim")
    command = [str(script)] if script.exists() else [sys.executable, "-c",
                                                      "import sys; from iadsim.cli import main; "
                                                      "sys.exit(main())"]
    result = subprocess.run(command + ["aero", str(geometry), "--mach", "4", "--gamma", "1.4"],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 2
    assert "nose_radius_m" in result.stderr and "Traceback" not in result.stderr
