"""Config files: validation errors name the field, rule and value; overrides apply."""

import math

import pytest

from iadsim import config, nondim, paths, presets
from iadsim.errors import InputError


def load_text(tmp_path, text):
    path = tmp_path / "run.toml"
    path.write_text(text)
    return config.load(path)


BASE = "[interface]\nkappa_hat = 3.0\neta_hat = 2.0\n"


def test_minimal_config_is_the_paper_free_flight(tmp_path):
    run = load_text(tmp_path, BASE)
    scenario = presets.paper_scenario("free-flight", 3.0, 2.0)
    assert run.case == scenario.case
    assert run.vehicle.interface == scenario.vehicle.interface
    assert (run.kappa_hat, run.eta_hat) == pytest.approx((3.0, 2.0))


def test_overrides_apply_on_top_of_presets(tmp_path):
    run = load_text(tmp_path, BASE + """
[vehicle]
preset = "paper"
cmq = "stable"
[vehicle.aeroshell]
mass_kg = 3000.0
[case]
preset = "constant-velocity"
[case.initial]
alpha_deg = 3.0
""")
    assert run.vehicle.aeroshell.mass_kg == 3000.0
    assert run.vehicle.aeroshell.inertia_kg_m2 == 2863.0
    assert run.vehicle.aeroshell.aero.cmq_per_rad == -0.360
    assert run.vehicle.iad.aero.cmq_per_rad == -0.311
    assert run.case.initial.alpha_deg == 3.0 and run.case.virtual_thrust
    # the case's own environment preset follows the case
    assert run.environment.atmosphere.density(0.0) == pytest.approx(2.78e-3)


def test_dimensional_interface_matches_hats(tmp_path):
    hats = load_text(tmp_path, BASE)
    joint = hats.vehicle.interface
    dims = load_text(tmp_path, f"[interface]\nkappa_nm_per_rad = {joint.kappa_nm_per_rad!r}\n"
                               f"eta_nms_per_rad = {joint.eta_nms_per_rad!r}\n")
    assert dims.vehicle.interface == joint
    assert (dims.kappa_hat, dims.eta_hat) == pytest.approx((3.0, 2.0), rel=1e-12)


def test_preset_tables_round_trip_through_the_loader():
    tables = paths.preset_tables("constant-velocity", 10.0, 0.5, "unstable")
    run = config.from_dict(tables)
    scenario = presets.paper_scenario("constant-velocity", 10.0, 0.5, "unstable")
    assert run.case == scenario.case
    assert run.vehicle.aeroshell.mass_kg == scenario.vehicle.aeroshell.mass_kg
    assert run.vehicle.aeroshell.aero == scenario.vehicle.aeroshell.aero  # C_mQ = +0.360
    assert run.vehicle.iad.aero.cmq_per_rad == 0.311
    assert run.vehicle.interface.kappa_nm_per_rad == pytest.approx(
        scenario.vehicle.interface.kappa_nm_per_rad, rel=1e-12)


@pytest.mark.parametrize("text,field,rule", [
    ("[vehicle.aeroshell]\nmas_kg = 1.0\n", "vehicle.aeroshell.mas_kg", "known key"),
    ("[vehicle]\npreset='paper'\n[vehicle.aeroshell]\nmass_kg = -1.0\n",
     "vehicle.aeroshell.mass_kg", "> 0"),
    ("[vehicle]\npreset='paper'\n[vehicle.iad]\ninertia_kg_m2 = nan\n",
     "vehicle.iad.inertia_kg_m2", "finite"),
    ("[vehicle]\npreset='paper'\n[vehicle.iad]\nmass_kg = 'heavy'\n", "vehicle.iad.mass_kg",
     "number"),
    ("[case]\npreset = 'free-flight'\n[case.initial]\nmach = 2.0\n", "case.stop_mach",
     "below the initial Mach"),
    ("[case]\npreset = 'free-flight'\nmax_abs_alpha_deg = 4.0\n", "case.max_abs_alpha_deg",
     "exceed"),
    ("[environment]\npreset = 'venus'\n", "environment.preset", "one of"),
    ("[solver]\nmethod = 'Euler'\n", "solver.method", "one of"),
    ("[solver]\nrtol = 0.5\n", "solver.rtol", "lie in"),
    ("[vehicle]\ncmq = 'wobbly'\n", "vehicle.cmq", "one of"),
    ("[bogus]\nx = 1\n", "config.bogus", "known key"),
    # a Newtonian table normalised with another area than the body's: forces x 15.9/pi
    ("[vehicle]\npreset='paper'\n[vehicle.aeroshell.aero]\nmodel = 'newtonian'\n"
     "mach = 5.0\ngamma = 1.33\ngeometry = {shape = 'sphere-cone', half_angle_deg = 60.0, "
     "nose_radius_m = 0.5, base_radius_m = 1.0, shoulder_radius_m = 0.1, "
     "reference_station_m = 0.0}\n",
     "vehicle.aeroshell.aero.reference_area_m2", "equal the body's reference_area_m2 15.9"),
    # the paper's IAD geometry with its annulus area given, but another length than 10.18
    ("[vehicle]\npreset='paper'\n[vehicle.iad.aero]\nmodel = 'newtonian'\nmach = 5.0\n"
     "gamma = 1.33\ngeometry = {preset = 'paper-iad', reference_length_m = 10.0}\n",
     "vehicle.iad.aero.reference_length_m", "equal the body's reference_length_m 10.18"),
])
def test_bad_values_name_field_and_rule(tmp_path, text, field, rule):
    with pytest.raises(InputError) as error:
        load_text(tmp_path, BASE + text)
    assert error.value.field == field
    assert rule in str(error.value)


def test_interface_forms_cannot_be_mixed(tmp_path):
    with pytest.raises(InputError, match="not both"):
        load_text(tmp_path, "[interface]\nkappa_hat = 3.0\neta_hat = 2.0\nkappa_nm_per_rad = 1.0\n")
    with pytest.raises(InputError, match="interface"):
        load_text(tmp_path, "[interface]\nkappa_hat = 3.0\n")
    with pytest.raises(InputError, match="interface"):
        load_text(tmp_path, "[case]\npreset = 'free-flight'\n")
    with pytest.raises(InputError, match="kappa_hat"):
        load_text(tmp_path, "[interface]\nkappa_hat = -3.0\neta_hat = 2.0\n")


def test_not_toml_is_reported_with_the_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("this is = = not toml")
    with pytest.raises(InputError, match="valid TOML"):
        config.load(path)


def test_none_disables_a_stop_rule(tmp_path):
    run = load_text(tmp_path, BASE + "[case]\npreset = 'free-flight'\nstop_mach = 'none'\n")
    assert run.case.stop_mach is None
    assert math.isfinite(nondim.effective_inertia(run.vehicle))
