"""The sweep spec: a run configuration plus axes over its paths; validation, TOML and CLI
forms, identity, and the cases it builds."""

import math
import subprocess
import sys
import textwrap
import tomllib

import numpy as np
import pytest

from iadsim import config, nondim, paths, presets
from iadsim.errors import InputError
from iadsim.sweep import cases as sweep_cases
from iadsim.sweep import spec as sweep_spec
from iadsim.sweep.run import dispatch_order
from iadsim.sweep.spec import Axis, SweepSpec
from iadsim.sweep.store import Chunk

KAPPA, ETA = "interface.kappa_hat", "interface.eta_hat"


def hats_spec(**changes):
    settings = dict(axes=(Axis.log(KAPPA, 1e-3, 1e3, 4), Axis.linear(ETA, 0.5, 2.0, 3)))
    settings.update(changes)
    fixed = settings.pop("fixed", {"vehicle.cmq": "stable"})
    return SweepSpec.of_preset(settings.pop("case", "free-flight"), fixed, **settings)


# ----------------------------------------------------------------------------- axes


def test_log_axis_hits_both_ends_exactly_and_is_geometric():
    axis = Axis.log(KAPPA, 1e-3, 1e3, 7)
    assert axis.values[0] == 1e-3 and axis.values[-1] == 1e3
    np.testing.assert_allclose(np.diff(np.log10(axis.values)), 1.0, rtol=1e-12)
    assert axis.scale == "log"


def test_linear_axis_is_evenly_spaced():
    assert Axis.linear("case.initial.alpha_deg", 1.0, 10.0, 4).values == (1.0, 4.0, 7.0, 10.0)


@pytest.mark.parametrize(("make", "field", "rule_word"), [
    (lambda: Axis.linear(ETA, 2.0, 1.0, 3), f"{ETA}.lo", "<="),
    (lambda: Axis.linear(ETA, 1.0, 2.0, 0), f"{ETA}.n", ">= 1"),
    (lambda: Axis.log(KAPPA, 0.0, 1.0, 3), f"{KAPPA}.lo", "log"),
    (lambda: Axis(ETA, ()), f"{ETA}.values", "empty"),
    (lambda: Axis(ETA, (1.0, float("nan"))), f"{ETA}.values", "finite"),
    (lambda: Axis(ETA, (1.0, "two")), f"{ETA}.values", "all numbers"),
])
def test_bad_axes_name_the_field_and_the_rule(make, field, rule_word):
    with pytest.raises(InputError) as error:
        make()
    assert error.value.field == field
    assert rule_word in error.value.rule


def test_unknown_path_is_refused_with_the_closest_valid_paths():
    with pytest.raises(InputError) as error:
        hats_spec(axes=(Axis("vehicle.aeroshell.mass_kgg", (1.0, 2.0)),),
                  fixed={KAPPA: 1.0, ETA: 1.0})
    assert error.value.value == "vehicle.aeroshell.mass_kgg"
    assert "vehicle.aeroshell.mass_kg" in str(error.value)
    with pytest.raises(InputError) as error:  # the old, short names are not paths
        hats_spec(axes=(Axis("kappa_hat", (1.0, 2.0)),), fixed={ETA: 1.0})
    assert "interface.kappa_hat" in str(error.value)


def test_categorical_axes_take_names_only():
    with pytest.raises(InputError) as error:
        hats_spec(axes=(Axis("vehicle.cmq", (1.0, 2.0)),), fixed={KAPPA: 1.0, ETA: 1.0})
    assert error.value.field == "vehicle.cmq.values"
    with pytest.raises(InputError) as error:
        hats_spec(axes=(Axis("environment.preset", ("mars", "venus")),),
                  fixed={KAPPA: 1.0, ETA: 1.0})
    assert error.value.field == "environment.preset.values"


def test_atmosphere_paths_follow_the_configuration():
    cv = hats_spec(case="constant-velocity").known_paths
    ff = hats_spec().known_paths
    assert "environment.density_kg_m3" in cv and "environment.density_kg_m3" not in ff
    assert "environment.scale_height_m" in ff


@pytest.mark.parametrize("fixed", [
    {"vehicle.cmq": "stable", KAPPA: 1.0},  # eta missing
    {KAPPA: 1.0, ETA: 1.0, "interface.eta_nms_per_rad": 3.0},  # hats and dimensional mixed
])
def test_incomplete_or_mixed_interface_is_refused(fixed):
    with pytest.raises(InputError) as error:
        SweepSpec.of_preset("constant-velocity", fixed)
    assert error.value.field == "interface"


# ----------------------------------------------------------------------------- grid


def test_grid_is_c_ordered_over_the_axes():
    spec = hats_spec()
    assert spec.dims == (KAPPA, ETA) and spec.shape == (4, 3) and spec.size == 12
    values = spec.values_at(np.arange(spec.size))
    assert values[KAPPA][:3].tolist() == [1e-3] * 3
    assert values[ETA][:3].tolist() == [0.5, 1.25, 2.0]


def test_points_form_one_list_dimension():
    spec = SweepSpec.of_preset("constant-velocity",
                               points=(Axis(KAPPA, (0.1, 1.0, 10.0)), Axis(ETA, (0.5, 1.0, 2.0))),
                               axes=(Axis("vehicle.cmq", ("stable", "unstable")),))
    assert spec.dims == ("point", "vehicle.cmq") and spec.shape == (3, 2)
    values = spec.values_at([0, 1, 2, 3])
    assert values[KAPPA].tolist() == [0.1, 0.1, 1.0, 1.0]
    assert values["vehicle.cmq"].tolist() == ["stable", "unstable", "stable", "unstable"]
    with pytest.raises(InputError):
        SweepSpec.of_preset("constant-velocity",
                            points=(Axis(KAPPA, (0.1, 1.0)), Axis(ETA, (0.5,))))


# ----------------------------------------------------------------------------- TOML


TOML = textwrap.dedent("""
    [case]
    preset = "free-flight"
    [case.initial]
    alpha_deg = 4.0
    [vehicle]
    preset = "paper"
    cmq = "stable"
    [vehicle.aeroshell]
    mass_kg = 2500.0

    [sweep]
    chunk_size = 16
    [[sweep.axis]]
    path = "interface.kappa_hat"
    lo = 1e-3
    hi = 1e3
    n = 4
    log = true
    [[sweep.axis]]
    path = "interface.eta_hat"
    values = [0.05, 0.5, 5.0]
    [[sweep.axis]]
    path = "vehicle.iad.x_cm_m"
    lo = -2.8
    hi = -2.6
    n = 2
    [sweep.solver]
    rtol = 1e-7
""")


def test_toml_forms_parse_and_round_trip(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(TOML)
    spec = sweep_spec.load(path)
    assert [axis.path for axis in spec.axes] == [KAPPA, ETA, "vehicle.iad.x_cm_m"]
    assert spec.tables["vehicle"]["aeroshell"] == {"mass_kg": 2500.0}
    assert spec.solver.rtol == 1e-7 and spec.chunk_size == 16
    assert spec.dims == (KAPPA, ETA, "vehicle.iad.x_cm_m")
    again = sweep_spec.from_dict(tomllib.loads(spec.to_toml()))
    assert again == spec and again.content_hash() == spec.content_hash()
    assert sweep_spec.from_json(spec.to_json()) == spec


def test_a_spec_file_is_a_run_configuration_that_simulate_reads(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(TOML + "[interface]\nkappa_hat = 3.0\neta_hat = 2.0\n")
    run = config.load(path)  # the [sweep] table is the sweep's; the rest is the run
    assert run.vehicle.aeroshell.mass_kg == 2500.0 and run.case.initial.alpha_deg == 4.0


def test_hash_changes_with_any_value():
    spec = hats_spec()
    assert hats_spec().content_hash() == spec.content_hash()
    assert hats_spec(chunk_size=8).content_hash() != spec.content_hash()
    moved = hats_spec(axes=(Axis.log(KAPPA, 1e-3, 1e2, 4), spec.axes[1]))
    assert moved.content_hash() != spec.content_hash()


@pytest.mark.parametrize(("sweep", "field"), [
    ('[[sweep.axis]]\npath = "interface.kappa_hat"\nlo = 1\nhi = 2\nn = 0', f"{KAPPA}.n"),
    ('[[sweep.axis]]\npath = "interface.kappa_hat"\nlo = 1\nhi = 2\nn = 2\nstep = 3',
     "sweep.axis[0].step"),
    ('[sweep.solver]\nrtoll = 1e-6', "sweep.solver.rtoll"),
    ('[sweep.solver]\nrtol = 1.0', "sweep.solver.rtol"),
    ('[sweep]\nchunks = 3', "sweep.chunks"),
])
def test_toml_errors_name_the_field(sweep, field):
    text = '[interface]\nkappa_hat = 1.0\neta_hat = 1.0\n' + sweep
    with pytest.raises(InputError) as error:
        sweep_spec.from_dict(tomllib.loads(text))
    assert error.value.field == field


# ----------------------------------------------------------------------------- cases


@pytest.mark.parametrize("case", presets.CASES)
def test_interface_from_hats_is_bit_identical_to_nondim(case):
    spec = SweepSpec.of_preset(case, axes=(Axis.log(KAPPA, 1e-3, 1e3, 5),
                                           Axis.log(ETA, 0.05, 5, 3)))
    (group,) = sweep_cases.groups(spec)
    environment = presets.environment(presets.case_environment(case))
    q0, mach0 = presets.initial_flight_condition(environment, presets.case(case))
    for k_hat, e_hat, kappa, eta in zip(group.kappa_hat, group.eta_hat, group.kappa_nm_per_rad,
                                        group.eta_nms_per_rad, strict=True):
        joint = nondim.interface_from_hats(group.vehicle, float(k_hat), float(e_hat), q0, mach0)
        assert joint.kappa_nm_per_rad == kappa and joint.eta_nms_per_rad == eta


def test_overrides_reach_the_objects_and_group_the_cases():
    spec = SweepSpec.of_preset(
        "constant-velocity", {"vehicle.cmq": "unstable", ETA: 1.0,
                              "environment.density_kg_m3": 3e-3},
        axes=(Axis("vehicle.aeroshell.inertia_kg_m2", (2000.0, 3000.0)),
              Axis(KAPPA, (0.1, 1.0, 10.0))))
    found = sweep_cases.groups(spec)
    assert [g.indices.tolist() for g in found] == [[0, 1, 2], [3, 4, 5]]
    assert [g.vehicle.aeroshell.inertia_kg_m2 for g in found] == [2000.0, 3000.0]
    assert found[0].environment.atmosphere.density_kg_m3 == 3e-3
    assert found[0].vehicle.aeroshell.aero.cmq_per_rad == -presets.PAPER_STABLE_CMQ["aeroshell"]
    # eta_hat is relative to each vehicle's I_eff (eq 27); kappa_hat's reference is aero only
    np.testing.assert_array_equal(found[0].kappa_nm_per_rad, found[1].kappa_nm_per_rad)
    assert np.all(found[0].eta_nms_per_rad < found[1].eta_nms_per_rad)


def test_a_sweep_point_is_the_configuration_simulate_builds():
    spec = SweepSpec.of_preset("free-flight", {"vehicle.cmq": "stable", ETA: 2.0},
                               axes=(Axis("case.initial.alpha_deg", (2.0, 7.0)),
                                     Axis(KAPPA, (0.5, 5.0))))
    group = sweep_cases.groups(spec, [3])[0]
    run = config.from_dict({"case": {"preset": "free-flight", "initial": {"alpha_deg": 7.0}},
                            "vehicle": {"preset": "paper", "cmq": "stable"},
                            "interface": {"kappa_hat": 5.0, "eta_hat": 2.0}})
    assert group.vehicle_at(0) == run.vehicle
    assert group.case == run.case and group.environment == run.environment


def test_dimensional_interface_gives_the_hats_back():
    spec = SweepSpec.of_preset("free-flight",
                               axes=(Axis("interface.kappa_nm_per_rad", (1e4, 1e6)),
                                     Axis("interface.eta_nms_per_rad", (0.0, 1e3))))
    (group,) = sweep_cases.groups(spec)
    for i in range(spec.size):
        vehicle = group.vehicle_at(i)
        q0, mach0 = presets.initial_flight_condition(group.environment, group.case)
        k_hat, e_hat = nondim.hats_from_interface(vehicle, vehicle.interface, q0, mach0)
        assert math.isclose(group.kappa_hat[i], k_hat, rel_tol=1e-14)
        assert math.isclose(group.eta_hat[i], e_hat, rel_tol=1e-14, abs_tol=0.0)


def test_invalid_value_on_an_axis_names_the_path():
    spec = SweepSpec.of_preset("constant-velocity", {KAPPA: 1.0, ETA: 1.0},
                               axes=(Axis("vehicle.aeroshell.mass_kg", (100.0, -5.0)),))
    with pytest.raises(InputError) as error:
        sweep_cases.groups(spec)
    assert error.value.field == "vehicle.aeroshell.mass_kg"


# ------------------------------------------------------------ every path the docs list


DOCUMENTED_PATHS = {  # docs/sweeps.md, "Paths": path -> a second value to sweep to
    "interface.kappa_hat": 2.0, "interface.eta_hat": 3.0,
    "vehicle.aeroshell.mass_kg": 2500.0, "vehicle.aeroshell.inertia_kg_m2": 2500.0,
    "vehicle.aeroshell.x_cm_m": -0.5, "vehicle.aeroshell.z_cm_m": 0.01,
    "vehicle.iad.mass_kg": 35.0, "vehicle.iad.inertia_kg_m2": 320.0,
    "vehicle.iad.x_cm_m": -2.7, "vehicle.aeroshell.aero.cm_alpha_per_rad": -0.25,
    "vehicle.iad.aero.cn_alpha_per_rad": 0.8, "vehicle.aeroshell.aero.ca_max": 1.5,
    "vehicle.iad.aero.cmq_per_rad": -0.4, "vehicle.cmq": "unstable",
    "case.initial.alpha_deg": 3.0, "case.initial.mach": 4.8,
    "case.initial.altitude_m": 21000.0, "case.initial.q_deg_s": 1.0,
    "case.stop_mach": 2.6, "case.max_abs_alpha_deg": 25.0,
    "environment.scale_height_m": 10000.0, "environment.surface_density_kg_m3": 0.02,
    "environment.gravity_m_s2": 3.7, "environment.gamma": 1.3,
    "environment.preset": "earth",
}


@pytest.mark.parametrize("path", sorted(DOCUMENTED_PATHS))
def test_every_documented_path_can_be_swept_and_reaches_the_objects(path):
    first = paths.leaves(paths.explicit_tables({"case": {"preset": "free-flight"}})).get(
        path, "mars" if path == "environment.preset" else 1.0)
    values = (first, DOCUMENTED_PATHS[path])
    fixed = {} if path in (KAPPA, ETA) else {KAPPA: 1.0, ETA: 1.0}
    if path == KAPPA:
        fixed = {ETA: 1.0}
    elif path == ETA:
        fixed = {KAPPA: 1.0}
    if path == "environment.preset":
        fixed["case.initial.altitude_m"] = 30000.0  # inside both atmospheres
    spec = SweepSpec.of_preset("free-flight", fixed, axes=(Axis(path, values),))
    found = sweep_cases.groups(spec)
    sources = [paths.leaves(paths.explicit_tables(g.run.source)) for g in found]
    if path in (KAPPA, ETA):
        assert len(found) == 1
        assert getattr(found[0], path.split(".")[1]).tolist() == list(values)
    elif path == "environment.preset":
        assert [type(g.environment.atmosphere).__name__ for g in found] == \
            ["ExponentialAtmosphere", "TabulatedAtmosphere"]
    else:
        assert [s[path] for s in sources] == list(values)


def test_the_documented_path_table_is_the_one_tested():
    from pathlib import Path

    text = (Path(__file__).parents[2] / "docs" / "sweeps.md").read_text()
    for path in DOCUMENTED_PATHS:
        assert f"`{path}`" in text, path


# ----------------------------------------------------------------------------- CLI form


def parse(argv):
    from iadsim.cli import build_parser
    from iadsim.cli.sweep_cmd import spec_from_args

    return spec_from_args(build_parser().parse_args(["sweep", *argv, "-o", "x.nc"]))


def test_cli_shorthands_make_the_paper_grid():
    spec = parse(["--case", "free-flight", "--kappa-hat", "1e-3:1e3:32", "--eta-hat",
                  "0.05:5:32", "--log", "--cmq", "all"])
    assert spec.dims == (KAPPA, ETA, "vehicle.cmq") and spec.shape == (32, 32, 3)
    assert spec.axes[0].scale == "log" and spec.axes[1].scale == "log"
    one_log = parse(["--case", "free-flight", "--kappa-hat", "1e-3:1e3:4", "--eta-hat",
                     "0.5:2:4", "--log", "kappa-hat", "--cmq", "stable"])
    assert one_log.axes[1].scale == "linear"
    assert one_log.tables["vehicle"]["cmq"] == "stable"


def test_cli_flags_override_the_spec_file(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(TOML)
    spec = parse([str(path), "--eta-hat", "1:2:2", "--set", "vehicle.iad.x_cm_m=-2.7",
                  "--axis", "case.initial.alpha_deg=2:8:3", "--axis",
                  "vehicle.cmq=stable,neutral", "--rtol", "1e-5"])
    assert [axis.path for axis in spec.axes] == [KAPPA, ETA, "case.initial.alpha_deg",
                                                 "vehicle.cmq"]
    assert spec.axes[1].values == (1.0, 2.0) and spec.axes[3].values == ("stable", "neutral")
    assert spec.tables["vehicle"]["iad"]["x_cm_m"] == -2.7 and spec.solver.rtol == 1e-5
    assert spec.chunk_size == 16  # kept from the file


def test_a_run_configuration_sweeps_with_no_other_flag(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text('[case]\npreset = "constant-velocity"\n[interface]\nkappa_hat = 3.0\n'
                    'eta_hat = 2.0\n')
    spec = parse([str(path)])
    assert spec.size == 1 and spec.case_name == "constant-velocity"
    hats = parse([str(path), "--kappa-hat", "1:10:3"])  # axes replace the file's value
    assert hats.dims == (KAPPA,) and hats.tables["interface"] == {"kappa_hat": 3.0,
                                                                  "eta_hat": 2.0}
    dims = parse([str(path), "--axis", "interface.kappa_nm_per_rad=1e5,2e5", "--set",
                  "interface.eta_nms_per_rad=100"])
    assert dims.tables["interface"] == {"eta_nms_per_rad": 100.0}


def test_cli_errors_name_the_flag_and_the_path():
    with pytest.raises(InputError) as error:
        parse(["--kappa-hat", "1:2", "--eta-hat", "1:2:2"])
    assert error.value.field == "--kappa-hat"
    with pytest.raises(InputError) as error:
        parse(["--kappa-hat", "1:2:2", "--eta-hat", "1:2:2", "--set", "vehicle.iad.mas=3"])
    assert error.value.field == "--set" and "vehicle.iad.mass_kg" in str(error.value)


def test_spec_and_cases_do_not_import_jax():
    code = ("import sys, iadsim.sweep, iadsim.sweep.spec, iadsim.sweep.cases, "
            "iadsim.backends, iadsim.cli.sweep_cmd; print('jax' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_newtonian_coefficients_are_derived_once_per_distinct_geometry(monkeypatch):
    from pathlib import Path

    from iadsim.config import aero as aero_config

    calls = []
    derive = aero_config._derive_newtonian
    monkeypatch.setattr(aero_config, "_derive_newtonian",
                        lambda *args: calls.append(args[1]) or derive(*args))
    aero_config._newtonian_cached.cache_clear()
    example = config.read_toml(Path(__file__).parents[2] / "examples" / "mars-newtonian.toml")
    spec = SweepSpec(config=example, axes=(
        Axis("case.initial.alpha_deg", (2.0, 4.0, 6.0)),
        Axis("vehicle.aeroshell.aero.geometry.half_angle_deg", (65.0, 70.0))))
    found = sweep_cases.groups(spec)
    assert len(found) == 6
    # one IAD geometry, two aeroshell geometries: three derivations for six groups
    assert sorted(calls) == ["aeroshell", "aeroshell", "iad"]
    cones = {g.parameters["vehicle.aeroshell.aero.geometry.half_angle_deg"]:
             g.vehicle.aeroshell.aero for g in found}
    assert cones[65.0] is not cones[70.0]
    assert float(cones[65.0].coefficients(0.0, 4.5)[0]) != \
        float(cones[70.0].coefficients(0.0, 4.5)[0])


def test_few_chunks_run_in_this_process_unless_workers_are_asked_for(monkeypatch):
    from iadsim.sweep import distributed

    monkeypatch.setattr(distributed, "default_workers", lambda: 2)

    def chosen(workers, chunks):
        runner = distributed.make_runner(workers, chunks=chunks)
        try:
            return runner.name, runner.workers
        finally:
            runner.close()

    assert chosen(None, 1) == ("serial", 1) and chosen(3, 1) == ("serial", 1)
    assert chosen(None, 2) == ("threads", 2)  # up to one chunk per core: threads here
    assert chosen(None, 3) == ("processes", 2)  # beyond: one process per core
    assert chosen(2, 2) == ("processes", 2) and chosen(1, 5) == ("serial", 1)


def test_each_solvers_first_chunk_is_handed_out_first_and_no_chunk_is_lost():
    """On an empty program cache two workers compile the two solvers' programs at once
    (iadsim.sweep.run.dispatch_order); every chunk is still computed once, and the plan's
    order is kept within each group."""
    plan = [Chunk(0, "rodas4", (5, 6)), Chunk(1, "rodas4", (7,)), Chunk(2, "rodas4", (8,)),
            Chunk(3, "tsit5", (0, 1)), Chunk(4, "tsit5", (2,))]
    assert [c.index for c in dispatch_order(plan)] == [0, 3, 1, 2, 4]
    resumed = [c for c in plan if c.index not in (0, 3)]
    assert [c.index for c in dispatch_order(resumed)] == [1, 4, 2]
    assert dispatch_order(plan[3:]) == plan[3:]


def test_optional_aero_values_are_paths_of_every_model():
    """The moment reference point of every model, and the linear model's C_NQ and C_mQ(alpha)
    terms, are sweep and Monte Carlo paths even when a configuration leaves them out."""
    known = hats_spec().known_paths
    for body in ("aeroshell", "iad"):
        for key in ("moment_reference_x_m", "cnq_per_rad", "cmq_alpha2_per_rad3",
                    "cmq_alpha4_per_rad5"):
            assert known[f"vehicle.{body}.aero.{key}"] == "number"
