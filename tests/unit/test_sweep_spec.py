"""The sweep spec: axes, validation, TOML and CLI forms, identity, case construction."""

import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from iadsim import nondim, presets
from iadsim.errors import InputError
from iadsim.sweep import cases as sweep_cases
from iadsim.sweep import spec as sweep_spec
from iadsim.sweep.spec import Axis, SweepSpec


def hats_spec(**changes):
    settings = dict(case="free-flight",
                    axes=(Axis.log("kappa_hat", 1e-3, 1e3, 4), Axis.linear("eta_hat", 0.5, 2.0, 3)),
                    base={"cmq": "stable"})
    settings.update(changes)
    return SweepSpec(**settings)


# ----------------------------------------------------------------------------- axes


def test_log_axis_hits_both_ends_exactly_and_is_geometric():
    axis = Axis.log("kappa_hat", 1e-3, 1e3, 7)
    assert axis.values[0] == 1e-3 and axis.values[-1] == 1e3
    ratios = np.diff(np.log10(axis.values))
    np.testing.assert_allclose(ratios, 1.0, rtol=1e-12)
    assert axis.scale == "log"


def test_linear_axis_is_evenly_spaced():
    axis = Axis.linear("initial.alpha_deg", 1.0, 10.0, 4)
    assert axis.values == (1.0, 4.0, 7.0, 10.0)


@pytest.mark.parametrize(("make", "field", "rule_word"), [
    (lambda: Axis.linear("eta_hat", 2.0, 1.0, 3), "eta_hat.lo", "<="),
    (lambda: Axis.linear("eta_hat", 1.0, 2.0, 0), "eta_hat.n", ">= 1"),
    (lambda: Axis.log("kappa_hat", 0.0, 1.0, 3), "kappa_hat.lo", "log"),
    (lambda: Axis.log("kappa_hat", -1.0, 1.0, 3), "kappa_hat.lo", "log"),
    (lambda: Axis("eta_hat", ()), "eta_hat.values", "empty"),
    (lambda: Axis("cmq", ("stable", "wobbly")), "cmq.values", "one of"),
    (lambda: Axis("eta_hat", (1.0, float("nan"))), "eta_hat.values", "finite"),
])
def test_bad_axes_name_the_field_and_the_rule(make, field, rule_word):
    with pytest.raises(InputError) as error:
        make()
    assert error.value.field == field
    assert rule_word in error.value.rule


def test_unknown_parameter_is_rejected_with_a_suggestion():
    with pytest.raises(InputError) as error:
        hats_spec(axes=(Axis("aeroshell.mass_kgg", (1.0, 2.0)),),
                  base={"cmq": "stable", "kappa_hat": 1.0, "eta_hat": 1.0})
    assert error.value.value == "aeroshell.mass_kgg"
    assert "aeroshell.mass_kg" in str(error.value)


def test_atmosphere_parameters_follow_the_case():
    paths_cv = sweep_spec.parameter_paths("constant-velocity")
    paths_ff = sweep_spec.parameter_paths("free-flight")
    assert "environment.density_kg_m3" in paths_cv
    assert "environment.density_kg_m3" not in paths_ff
    assert "environment.surface_density_kg_m3" in paths_ff


@pytest.mark.parametrize(("base", "field"), [
    ({"cmq": "stable", "kappa_hat": 1.0}, "interface"),  # eta missing
    ({"cmq": "stable", "kappa_hat": 1.0, "eta_hat": 1.0,
      "interface.eta_nms_per_rad": 3.0}, "interface"),  # hats and dimensional mixed
    ({"kappa_hat": 1.0, "eta_hat": 1.0}, "cmq"),  # no C_mQ setting
])
def test_incomplete_or_mixed_interface_and_missing_cmq(base, field):
    with pytest.raises(InputError) as error:
        SweepSpec(case="constant-velocity", base=base)
    assert error.value.field == field


def test_a_parameter_cannot_be_fixed_and_swept():
    with pytest.raises(InputError) as error:
        hats_spec(base={"cmq": "stable", "eta_hat": 1.0})
    assert error.value.field == "base.eta_hat"


# ----------------------------------------------------------------------------- grid


def test_grid_is_c_ordered_over_the_axes():
    spec = hats_spec()
    assert spec.dims == ("kappa_hat", "eta_hat") and spec.shape == (4, 3) and spec.size == 12
    values = spec.values_at(np.arange(spec.size))
    assert values["kappa_hat"][:3].tolist() == [1e-3] * 3
    assert values["eta_hat"][:3].tolist() == [0.5, 1.25, 2.0]


def test_points_form_one_list_dimension():
    spec = SweepSpec(case="constant-velocity",
                     points=(Axis("kappa_hat", (0.1, 1.0, 10.0)), Axis("eta_hat", (0.5, 1.0, 2.0))),
                     axes=(Axis("cmq", ("stable", "unstable")),))
    assert spec.dims == ("point", "cmq") and spec.shape == (3, 2)
    values = spec.values_at([0, 1, 2, 3])
    assert values["kappa_hat"].tolist() == [0.1, 0.1, 1.0, 1.0]
    assert values["cmq"].tolist() == ["stable", "unstable", "stable", "unstable"]
    with pytest.raises(InputError):
        SweepSpec(case="constant-velocity", base={"cmq": "stable"},
                  points=(Axis("kappa_hat", (0.1, 1.0)), Axis("eta_hat", (0.5,))))


# ----------------------------------------------------------------------------- TOML


TOML = textwrap.dedent("""
    case = "free-flight"

    [base]
    cmq = "stable"
    "initial.alpha_deg" = 4.0
    [base.aeroshell]
    mass_kg = 2500.0

    [[axis]]
    name = "kappa_hat"
    lo = 1e-3
    hi = 1e3
    n = 4
    log = true

    [axes.eta_hat]
    values = [0.05, 0.5, 5.0]

    [axes."iad.x_cm_m"]
    lo = -2.8
    hi = -2.6
    n = 2

    [solver]
    rtol = 1e-7
    chunk_size = 16
""")


def test_toml_forms_parse_and_round_trip(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(TOML)
    spec = sweep_spec.load(path)
    assert [axis.name for axis in spec.axes] == ["kappa_hat", "eta_hat", "iad.x_cm_m"]
    assert spec.base_dict == {"cmq": "stable", "initial.alpha_deg": 4.0,
                              "aeroshell.mass_kg": 2500.0}
    assert spec.solver.rtol == 1e-7 and spec.chunk_size == 16
    assert spec.dims == ("kappa_hat", "eta_hat", "iad__x_cm_m")
    again = sweep_spec.from_dict(__import__("tomllib").loads(spec.to_toml()))
    assert again == spec and again.content_hash() == spec.content_hash()
    assert sweep_spec.from_json(spec.to_json()) == spec


def test_hash_changes_with_any_value():
    spec = hats_spec()
    assert hats_spec().content_hash() == spec.content_hash()
    assert hats_spec(chunk_size=8).content_hash() != spec.content_hash()
    moved = hats_spec(axes=(Axis.log("kappa_hat", 1e-3, 1e2, 4), spec.axes[1]))
    assert moved.content_hash() != spec.content_hash()


@pytest.mark.parametrize(("text", "field"), [
    ('case = "free-flight"\n[base]\ncmq = "stable"\neta_hat = 1.0\n'
     '[[axis]]\nname = "kappa_hat"\nlo = 1\nhi = 2\nn = 0', "kappa_hat.n"),
    ('case = "free-flight"\n[base]\ncmq = "stable"\neta_hat = 1.0\n'
     '[axes.kappa_hat]\nlo = 1\nhi = 2\nn = 2\nstep = 3', "axes.kappa_hat.step"),
    ('case = "free-flight"\n[base]\ncmq = "stable"\neta_hat = 1.0\nkappa_hat = 1.0\n'
     '[solver]\nrtoll = 1e-6', "solver.rtoll"),
    ('case = "free-flight"\n[base]\ncmq = "stable"\neta_hat = 1.0\nkappa_hat = 1.0\n'
     '[solver]\nrtol = 1.0', "solver.rtol"),
    ('case = "moon"\n', "case"),
])
def test_toml_errors_name_the_field(text, field):
    with pytest.raises(InputError) as error:
        sweep_spec.from_dict(__import__("tomllib").loads(text))
    assert error.value.field == field


# ----------------------------------------------------------------------------- cases


@pytest.mark.parametrize("case", presets.CASES)
def test_interface_from_hats_is_bit_identical_to_nondim(case):
    spec = SweepSpec(case=case, base={"cmq": "neutral"},
                     axes=(Axis.log("kappa_hat", 1e-3, 1e3, 5), Axis.log("eta_hat", 0.05, 5, 3)))
    (group,) = sweep_cases.groups(spec)
    environment = presets.environment(presets.case_environment(case))
    q0, mach0 = presets.initial_flight_condition(environment, presets.case(case))
    for k_hat, e_hat, kappa, eta in zip(group.kappa_hat, group.eta_hat, group.kappa_nm_per_rad,
                                        group.eta_nms_per_rad, strict=True):
        joint = nondim.interface_from_hats(group.vehicle, float(k_hat), float(e_hat), q0, mach0)
        assert joint.kappa_nm_per_rad == kappa and joint.eta_nms_per_rad == eta


def test_overrides_reach_the_objects_and_group_the_cases():
    spec = SweepSpec(case="constant-velocity",
                     base={"cmq": "unstable", "eta_hat": 1.0, "environment.density_kg_m3": 3e-3},
                     axes=(Axis("aeroshell.inertia_kg_m2", (2000.0, 3000.0)),
                           Axis("kappa_hat", (0.1, 1.0, 10.0))))
    found = sweep_cases.groups(spec)
    assert [g.indices.tolist() for g in found] == [[0, 1, 2], [3, 4, 5]]
    assert [g.vehicle.aeroshell.inertia_kg_m2 for g in found] == [2000.0, 3000.0]
    assert found[0].environment.atmosphere.density_kg_m3 == 3e-3
    assert found[0].vehicle.aeroshell.aero.cmq_per_rad == -presets.PAPER_STABLE_CMQ["aeroshell"]
    # eta_hat is relative to each vehicle's I_eff (eq 27); kappa_hat's reference is aero only
    np.testing.assert_array_equal(found[0].kappa_nm_per_rad, found[1].kappa_nm_per_rad)
    assert np.all(found[0].eta_nms_per_rad < found[1].eta_nms_per_rad)


def test_dimensional_interface_gives_the_hats_back():
    spec = SweepSpec(case="free-flight", base={"cmq": "stable"},
                     axes=(Axis("interface.kappa_nm_per_rad", (1e4, 1e6)),
                           Axis("interface.eta_nms_per_rad", (0.0, 1e3))))
    (group,) = sweep_cases.groups(spec)
    for i in range(spec.size):
        vehicle = group.vehicle_at(i)
        q0, mach0 = presets.initial_flight_condition(group.environment, group.case)
        k_hat, e_hat = nondim.hats_from_interface(vehicle, vehicle.interface, q0, mach0)
        assert math.isclose(group.kappa_hat[i], k_hat, rel_tol=1e-14)
        assert math.isclose(group.eta_hat[i], e_hat, rel_tol=1e-14, abs_tol=0.0)


def test_invalid_override_names_the_path():
    spec = SweepSpec(case="constant-velocity", base={"cmq": "stable", "kappa_hat": 1.0,
                                                     "eta_hat": 1.0},
                     axes=(Axis("aeroshell.mass_kg", (100.0, -5.0)),))
    with pytest.raises(InputError) as error:
        sweep_cases.groups(spec)
    assert error.value.field == "aeroshell.mass_kg"


# ----------------------------------------------------------------------------- CLI form


def parse(argv):
    from iadsim.cli import build_parser
    from iadsim.cli.sweep_cmd import spec_from_args

    return spec_from_args(build_parser().parse_args(["sweep", *argv, "-o", "x.nc"]))


def test_cli_flags_make_the_issue_grid():
    spec = parse(["--case", "free-flight", "--kappa-hat", "1e-3:1e3:32", "--eta-hat",
                  "0.05:5:32", "--log", "--cmq", "all"])
    assert spec.dims == ("kappa_hat", "eta_hat", "cmq") and spec.shape == (32, 32, 3)
    assert spec.axes[0].scale == "log" and spec.axes[1].scale == "log"
    one_log = parse(["--case", "free-flight", "--kappa-hat", "1e-3:1e3:4", "--eta-hat",
                     "0.5:2:4", "--log", "kappa-hat", "--cmq", "stable"])
    assert one_log.axes[1].scale == "linear" and one_log.base_dict["cmq"] == "stable"


def test_cli_flags_override_the_spec_file(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(TOML)
    spec = parse([str(path), "--eta-hat", "1:2:2", "--set", "iad.x_cm_m=-2.7",
                  "--axis", "initial.alpha_deg=2:8:3", "--rtol", "1e-5"])
    names = [axis.name for axis in spec.axes]
    assert names == ["kappa_hat", "eta_hat", "initial.alpha_deg"]
    assert spec.axes[1].values == (1.0, 2.0)
    assert spec.base_dict["iad.x_cm_m"] == -2.7 and spec.solver.rtol == 1e-5
    assert spec.chunk_size == 16  # kept from the file


def test_cli_range_errors():
    with pytest.raises(InputError) as error:
        parse(["--case", "free-flight", "--kappa-hat", "1:2", "--eta-hat", "1:2:2"])
    assert error.value.field == "--kappa-hat"
    with pytest.raises(InputError):
        parse(["--kappa-hat", "1:2:2", "--eta-hat", "1:2:2"])  # no case


def test_spec_and_cases_do_not_import_jax():
    code = ("import sys, iadsim.sweep, iadsim.sweep.spec, iadsim.sweep.cases, "
            "iadsim.backends, iadsim.cli.sweep_cmd; print('jax' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"
