"""Aerodynamic models from TOML tables (iadsim.config.aero) and back."""

import math

import numpy as np
import pytest

from iadsim import presets
from iadsim.aero.linear import LinearAero
from iadsim.aero.tabulated import TabulatedAero, write_aero_table_csv
from iadsim.config.aero import (
    aero_from_table,
    aero_to_table,
    geometry_from_table,
    geometry_to_table,
)
from iadsim.errors import InputError
from iadsim.presets.paper_geometry import paper_aeroshell_geometry, paper_iad_geometry

NEWTONIAN = {"model": "newtonian", "geometry": "paper", "mach": [3.0, 5.0], "gamma": 1.33,
             "alpha_max_deg": 40.0, "alpha_step_deg": 2.0, "panels": 100}


def test_paper_model_is_the_preset():
    for body in ("aeroshell", "iad"):
        for cmq in ("stable", "neutral", "unstable"):
            assert aero_from_table({"model": "paper"}, body, ".", cmq) == \
                presets.paper_aero(body, cmq)


def test_linear_model_applies_the_cmq_setting_like_the_preset():
    table = {"model": "linear", "ca_max": 1.5, "cn_alpha_per_rad": 0.3,
             "cm_alpha_per_rad": -0.2, "cmq_per_rad": -0.4}
    values = {s: aero_from_table(table, "aeroshell", ".", s).cmq_per_rad
              for s in ("stable", "neutral", "unstable")}
    assert values == {"stable": -0.4, "neutral": 0.0, "unstable": 0.4}
    model = aero_from_table(table, "aeroshell", ".", "stable")
    assert isinstance(model, LinearAero) and aero_to_table(model) == table


def test_newtonian_model_from_a_preset_geometry():
    model = aero_from_table(NEWTONIAN, "iad", ".", "stable")
    assert isinstance(model, TabulatedAero)
    np.testing.assert_allclose(model.mach, [3.0, 5.0])
    assert model.alpha_deg[-1] == 40.0 and model.alpha_deg[1] == 2.0
    assert model.reference_area_m2 == 65.5
    assert float(model.pitch_damping(0.0, 4.6)) < -0.4
    neutral = aero_from_table(NEWTONIAN, "iad", ".", "neutral")
    assert float(neutral.pitch_damping(0.0, 4.6)) == 0.0
    unstable = aero_from_table(NEWTONIAN, "iad", ".", "unstable")
    assert float(unstable.pitch_damping(0.1, 4.0)) == pytest.approx(
        -float(model.pitch_damping(0.1, 4.0)))
    # the table written back names the body's preset explicitly and rebuilds the model
    written = aero_to_table(model)
    assert written["geometry"] == "paper-iad"
    again = aero_from_table(written, "aeroshell", ".", "stable")
    np.testing.assert_array_equal(again.ca, model.ca)


def test_newtonian_cp_max_and_inline_geometry():
    table = {"model": "newtonian", "mach": 4.0, "cp_max": 2.0, "panels": 50,
             "geometry": {"shape": "sphere-cone", "half_angle_deg": 45.0, "nose_radius_m": 0.0,
                          "base_radius_m": 1.0, "shoulder_radius_m": 0.0,
                          "reference_station_m": 0.0}}
    model = aero_from_table(table, "aeroshell", ".", "neutral")
    # sharp 45 deg cone: C_A(0) = C_p,max sin^2(45) = 1
    assert float(model.coefficients(0.0, 4.0)[0]) == pytest.approx(1.0, rel=1e-12)
    assert model.reference_area_m2 == pytest.approx(math.pi)


def test_geometry_preset_with_overrides_and_round_trip():
    moved = geometry_from_table({"preset": "paper-aeroshell", "reference_station_m": 0.9})
    assert moved.reference_station_m == 0.9
    assert moved.nose_radius_m == paper_aeroshell_geometry().nose_radius_m
    for geometry in (paper_aeroshell_geometry(), paper_iad_geometry()):
        assert geometry_from_table(geometry_to_table(geometry)) == geometry
    profile = paper_iad_geometry().profile(20)
    back = geometry_from_table(geometry_to_table(profile))
    np.testing.assert_array_equal(back.station_m, profile.station_m)


def test_profile_file_is_resolved_against_base_dir(tmp_path):
    (tmp_path / "shapes").mkdir()
    angle = np.linspace(0.0, 0.5 * math.pi, 41)
    rows = "\n".join(f"{1 - math.cos(a)!r},{math.sin(a)!r}" for a in angle)
    (tmp_path / "shapes" / "dome.csv").write_text("station_m,radius_m\n" + rows + "\n")
    table = {"model": "newtonian", "mach": [5.0], "gamma": 1.4,
             "geometry": {"shape": "profile", "file": "shapes/dome.csv",
                          "reference_area_m2": math.pi, "reference_length_m": 2.0,
                          "reference_station_m": 1.0}}
    model = aero_from_table(table, "iad", tmp_path, "neutral")
    assert float(model.coefficients(0.0, 5.0)[0]) == pytest.approx(
        0.5 * 1.8087699607, rel=1e-3)  # hemisphere: C_p,max / 2
    with pytest.raises(OSError):
        aero_from_table(table, "iad", tmp_path / "shapes", "neutral")


def test_table_model_from_file_and_inline(tmp_path):
    model = aero_from_table(NEWTONIAN, "aeroshell", ".", "stable")
    write_aero_table_csv(tmp_path / "shell.csv", model)
    from_file = aero_from_table({"model": "table", "file": "shell.csv"}, "aeroshell", tmp_path,
                                "stable")
    np.testing.assert_allclose(from_file.cm, model.cm, rtol=1e-11, atol=1e-15)
    assert aero_to_table(from_file)["file"] == str((tmp_path / "shell.csv").resolve())
    inline = aero_to_table(TabulatedAero(alpha_deg=model.alpha_deg, mach=model.mach,
                                         ca=model.ca, cn=model.cn, cm=model.cm, cmq=model.cmq))
    rebuilt = aero_from_table(inline, "aeroshell", ".", "unstable")
    np.testing.assert_allclose(rebuilt.cmq, -model.cmq)


def test_every_model_takes_a_moment_reference_point(tmp_path):
    linear = {"model": "linear", "ca_max": 1.5, "cn_alpha_per_rad": 0.3,
              "cm_alpha_per_rad": -0.2, "cmq_per_rad": -0.4, "cnq_per_rad": 0.25,
              "moment_reference_x_m": -1.25}
    model = aero_from_table(linear, "iad", ".", "unstable")
    assert (model.moment_reference_x_m, model.cnq_per_rad, model.cmq_per_rad) == \
        (-1.25, 0.25, 0.4)  # the cmq setting leaves C_NQ alone
    assert aero_from_table(aero_to_table(model), "iad", ".", "stable") == model
    # Newtonian: the same surface about P = 0.8 m ahead of C.  The moment of the normal
    # force moves it: C_m(P) = C_m(C) - (x_P / d) C_N, C_A and C_N unchanged.
    about_c = aero_from_table(NEWTONIAN, "iad", ".", "stable")
    about_p = aero_from_table({**NEWTONIAN, "moment_reference_x_m": 0.8}, "iad", ".",
                              "stable")
    assert about_p.moment_reference_x_m == 0.8
    np.testing.assert_allclose(about_p.cn, about_c.cn, rtol=1e-12)
    np.testing.assert_allclose(about_p.cm, about_c.cm - 0.8 / about_c.reference_length_m
                               * about_c.cn, rtol=1e-10, atol=1e-14)
    assert aero_to_table(about_p)["moment_reference_x_m"] == 0.8
    # Tables, from a file and inline, keep the point they are about.
    write_aero_table_csv(tmp_path / "iad.csv", about_c)
    from_file = aero_from_table({"model": "table", "file": "iad.csv",
                                 "moment_reference_x_m": 0.8}, "iad", tmp_path, "stable")
    assert from_file.moment_reference_x_m == 0.8
    assert aero_to_table(from_file)["moment_reference_x_m"] == 0.8
    inline = aero_to_table(TabulatedAero(alpha_deg=about_c.alpha_deg, mach=about_c.mach,
                                         ca=about_c.ca, cn=about_c.cn, cm=about_c.cm,
                                         cmq=about_c.cmq, moment_reference_x_m=-0.5))
    assert aero_from_table(inline, "iad", ".", "stable").moment_reference_x_m == -0.5


@pytest.mark.parametrize(("table", "field"), [
    ({"model": "paper", "moment_reference_x_m": 1.0}, "aero.moment_reference_x_m"),
    ({"model": "linear", "ca_max": 1.0, "cn_alpha_per_rad": 0.3, "cm_alpha_per_rad": -0.2,
      "cmq_per_rad": 0.0, "moment_reference_x_m": "fore"}, "aero.moment_reference_x_m"),
    ({"model": "linear", "ca_max": 1.0, "cn_alpha_per_rad": 0.3, "cm_alpha_per_rad": -0.2,
      "cmq_per_rad": 0.0, "cnq_per_rad": math.inf}, "aero.cnq_per_rad"),
    ({**NEWTONIAN, "moment_reference_x_m": [1.0]}, "aero.moment_reference_x_m"),
    ({"model": "table", "file": "a.csv", "moment_reference_x_m": True},
     "aero.moment_reference_x_m"),
    ({"model": "paper", "ca_max": 1.0}, "aero.ca_max"),
    ({"model": "newtonian", **{k: v for k, v in NEWTONIAN.items() if k != "model"},
      "colour": "red"}, "aero.colour"),
    ({"model": "warp"}, "aero.model"),
    ({}, "aero.model"),
    ({"model": "linear", "ca_max": 1.0}, "aero.cn_alpha_per_rad"),
    ({"model": "linear", "ca_max": -1.0, "cn_alpha_per_rad": 0.3, "cm_alpha_per_rad": -0.2,
      "cmq_per_rad": 0.0}, "aero.ca_max"),
    ({"model": "linear", "ca_max": "1", "cn_alpha_per_rad": 0.3, "cm_alpha_per_rad": -0.2,
      "cmq_per_rad": 0.0}, "aero.ca_max"),
    ({**NEWTONIAN, "geometry": {"shape": "sphere-cone", "half_angle_deg": 95.0,
                                "nose_radius_m": 0.5, "base_radius_m": 1.0,
                                "shoulder_radius_m": 0.1, "reference_station_m": 0.3}},
     "aero.geometry.half_angle_deg"),
    ({**NEWTONIAN, "geometry": {"shape": "sphere-cone", "half_angle": 70.0}},
     "aero.geometry.half_angle"),
    ({**NEWTONIAN, "geometry": {"shape": "cylinder"}}, "aero.geometry.shape"),
    ({**NEWTONIAN, "geometry": "paper-capsule"}, "aero.geometry"),
    ({**NEWTONIAN, "cp_max": 1.8}, "aero.gamma"),
    ({**NEWTONIAN, "mach": [5.0, 3.0]}, "aero.mach"),
    ({**NEWTONIAN, "mach": []}, "aero.mach"),
    ({**NEWTONIAN, "panels": 2}, "aero.panels"),
    ({**NEWTONIAN, "panels": 10.0}, "aero.panels"),
    ({"model": "table"}, "aero.file"),
    ({"model": "table", "file": "a.csv", "ca": [[1.0]]}, "aero.file"),
    ({"model": "table", "alpha_deg": [0.0, 10.0], "mach": [3.0], "ca": [[1.0], [1.0]],
      "cn": [[0.0], [0.1]], "cm": [[0.0]]}, "aero.cm"),
])
def test_bad_tables_name_the_key(table, field):
    with pytest.raises(InputError) as caught:
        aero_from_table(table, "aeroshell", ".", "neutral")
    assert caught.value.field.startswith(field)


def test_to_table_rejects_unknown_models():
    with pytest.raises(InputError, match="aero"):
        aero_to_table(object())
