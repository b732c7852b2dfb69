"""The 3-D model's configuration: case.motion, the 3-D initial conditions, roll inertias,
lateral CM offsets, the twist spring-damper and the roll damping C_lp of every aero model;
their errors, sweep paths and the paper preset's (estimated) roll inertias."""

import dataclasses
import math

import numpy as np
import pytest
import tomli_w

from iadsim import config, paths, presets, simulate
from iadsim.aero import optional
from iadsim.aero.tabulated import TabulatedAero
from iadsim.case import THREE_D_INITIAL
from iadsim.config.aero import aero_from_table, aero_to_table
from iadsim.constants import DEG
from iadsim.errors import InputError

INTERFACE = {"kappa_hat": 3.0, "eta_hat": 2.0}

#: A 3-D run touching every new key: paper preset vehicle with a lateral CM offset and roll
#: damping, the twist freed, every 3-D initial condition set.
THREE_D = {
    "vehicle": {"preset": "paper", "cmq": "stable",
                "aeroshell": {"y_cm_m": 0.01, "roll_inertia_kg_m2": 3300.0,
                              "aero": {"model": "paper", "clp_per_rad": -0.02}},
                "iad": {"aero": {"model": "linear", "ca_max": 0.7675,
                                 "cn_alpha_per_rad": 0.7786, "cm_alpha_per_rad": -0.3881,
                                 "cmq_per_rad": -0.311, "clp_per_rad": -0.05}}},
    "interface": {**INTERFACE, "twist_kappa_nm_per_rad": 500.0, "twist_eta_nms_per_rad": 20.0},
    "case": {"preset": "constant-velocity", "motion": "3d",
             "initial": {"beta_deg": 3.0, "p_deg_s": 40.0, "r_deg_s": -2.0,
                         "delta_psi_deg": 0.5, "phi_deg": 10.0}},
}


def one_line_error(tables, *parts):
    with pytest.raises(InputError) as raised:
        config.from_dict(tables)
    message = str(raised.value)
    assert "\n" not in message
    for part in parts:
        assert part in message, message
    return raised.value


def test_a_3d_config_reads_every_key():
    run = config.from_dict(THREE_D)
    shell, iad, joint = run.vehicle.aeroshell, run.vehicle.iad, run.vehicle.interface
    assert run.case.motion == "3d"
    assert (shell.y_cm_m, shell.roll_inertia_kg_m2) == (0.01, 3300.0)
    assert iad.roll_inertia_kg_m2 == presets.PAPER_ROLL_INERTIA_KG_M2["iad"]
    assert optional.roll_damping(shell.aero) == -0.02
    assert optional.roll_damping(iad.aero) == -0.05
    # cmq = "stable" acts on C_mQ only, never on C_lp
    assert shell.aero.cmq_per_rad == presets.PAPER_STABLE_CMQ["aeroshell"]
    assert joint.twist_free and (joint.twist_kappa_nm_per_rad,
                                 joint.twist_eta_nms_per_rad) == (500.0, 20.0)
    initial = run.case.initial
    assert [getattr(initial, name) for name in THREE_D_INITIAL] == [3.0, 40.0, -2.0, 0.5, 10.0]
    # the bending spring is the one (kappa_hat, eta_hat) give, whatever the twist's
    planar = config.from_dict({**THREE_D, "interface": INTERFACE})
    assert (joint.kappa_nm_per_rad, joint.eta_nms_per_rad) == (
        planar.vehicle.interface.kappa_nm_per_rad, planar.vehicle.interface.eta_nms_per_rad)
    assert not planar.vehicle.interface.twist_free


def test_a_3d_config_round_trips_through_toml_and_explicit_tables():
    run = config.from_dict(THREE_D)
    again = config.from_dict(config.tomllib.loads(run.to_toml()))
    explicit = config.from_dict(paths.explicit_tables(THREE_D))
    printed = config.from_dict(config.tomllib.loads(tomli_w.dumps(
        paths.explicit_tables(THREE_D))))
    for other in (again, explicit, printed):
        assert (other.vehicle, other.case, other.environment.gravity_m_s2) == (
            run.vehicle, run.case, run.environment.gravity_m_s2)
        assert (other.kappa_hat, other.eta_hat) == (run.kappa_hat, run.eta_hat)


def test_a_planar_file_keeps_its_meaning():
    """No 3-D key: motion planar, 3-D initial conditions 0, twist locked, no C_lp; a
    custom vehicle without roll inertias still loads (planar runs never read them)."""
    vehicle = paths.explicit_tables({"vehicle": {"preset": "paper"}})["vehicle"]
    for body in ("aeroshell", "iad"):
        for key in ("roll_inertia_kg_m2", "y_cm_m"):
            del vehicle[body][key]
        del vehicle[body]["aero"]["clp_per_rad"]
    case = {"name": "custom", "duration_s": 5.0, "stop_mach": "none",
            "max_abs_alpha_deg": "none", "gravity": False, "virtual_thrust": True,
            "initial": {"mach": 4.5, "alpha_deg": 5.0, "theta_deg": 0.0,
                        "delta_theta_deg": 0.0, "altitude_m": 20000.0, "q_deg_s": 0.0,
                        "q_iad_deg_s": 0.0}}
    run = config.from_dict({"vehicle": vehicle, "case": case, "interface": INTERFACE,
                            "environment": {"preset": "mars-constant-density"}})
    assert run.case.motion == "planar"
    assert all(getattr(run.case.initial, name) == 0.0 for name in THREE_D_INITIAL)
    assert math.isnan(run.vehicle.aeroshell.roll_inertia_kg_m2)
    assert run.vehicle.iad.y_cm_m == 0.0 and not run.vehicle.interface.twist_free
    assert optional.roll_damping(run.vehicle.iad.aero) == 0.0
    # and the same file in 3-D is refused for its missing roll inertia, at load time
    one_line_error({"vehicle": vehicle, "case": {**case, "motion": "3d"},
                    "interface": INTERFACE, "environment": {"preset": "mars-constant-density"}},
                   "vehicle.aeroshell.roll_inertia_kg_m2", 'case.motion = "3d"', "missing")


def _with(tables, path, value):
    return paths.apply(tables, {path: value})


@pytest.mark.parametrize("name", THREE_D_INITIAL)
def test_a_planar_case_refuses_each_3d_initial_condition(name):
    tables = {"case": {"preset": "constant-velocity", "initial": {name: 2.0}},
              "interface": INTERFACE}
    one_line_error(tables, f"case.initial.{name}", "be 0 in a planar case", "2.0")


@pytest.mark.parametrize("path, value, parts", [
    ("case.motion", "4d", ("case.motion", "one of planar, 3d", "'4d'")),
    ("vehicle.iad.roll_inertia_kg_m2", -1.0, ("vehicle.iad.roll_inertia_kg_m2", "> 0")),
    ("vehicle.iad.roll_inertia_kg_m2", "heavy", ("vehicle.iad.roll_inertia_kg_m2", "number")),
    ("vehicle.aeroshell.y_cm_m", math.inf, ("vehicle.aeroshell.y_cm_m", "finite")),
    ("interface.twist_kappa_nm_per_rad", -5.0,
     ("interface.twist_kappa_nm_per_rad", "be >= 0", "-5.0")),
    ("interface.twist_eta_nms_per_rad", "x", ("interface.twist_eta_nms_per_rad", "number")),
    ("vehicle.aeroshell.aero.clp_per_rad", math.nan,
     ("vehicle.aeroshell.aero.clp_per_rad", "finite")),
    ("vehicle.iad.aero.clp_per_rad", True, ("vehicle.iad.aero.clp_per_rad", "number")),
])
def test_each_bad_3d_value_has_a_one_line_error(path, value, parts):
    one_line_error(_with(paths.explicit_tables(THREE_D), path, value), *parts)


@pytest.mark.parametrize("path, value, field", [
    ("vehicle.iad.y_cm_m", 0.02, "vehicle.iad.y_cm_m"),
    ("interface.twist_eta_nms_per_rad", 1.0, "interface.twist_kappa_nm_per_rad"),
])
def test_a_planar_case_refuses_3d_vehicle_values(path, value, field):
    tables = _with(paths.explicit_tables({"case": {"preset": "constant-velocity"},
                                          "interface": INTERFACE}), path, value)
    one_line_error(tables, field, "planar case")


def test_3d_needs_each_body_roll_inertia():
    for body in ("aeroshell", "iad"):
        tables = paths.explicit_tables(THREE_D)
        del tables["vehicle"][body]["roll_inertia_kg_m2"]
        one_line_error(tables, f"vehicle.{body}.roll_inertia_kg_m2", "be given", "missing")


#: Every new path, a value, and what it must change in the loaded run.
NEW_PATHS = {
    "case.motion": ("3d", lambda r: r.case.motion),
    "case.initial.beta_deg": (2.5, lambda r: r.case.initial.beta_deg),
    "case.initial.p_deg_s": (33.0, lambda r: r.case.initial.p_deg_s),
    "case.initial.r_deg_s": (-4.0, lambda r: r.case.initial.r_deg_s),
    "case.initial.delta_psi_deg": (0.7, lambda r: r.case.initial.delta_psi_deg),
    "case.initial.phi_deg": (-30.0, lambda r: r.case.initial.phi_deg),
    "vehicle.aeroshell.roll_inertia_kg_m2": (3000.0,
                                             lambda r: r.vehicle.aeroshell.roll_inertia_kg_m2),
    "vehicle.iad.roll_inertia_kg_m2": (600.0, lambda r: r.vehicle.iad.roll_inertia_kg_m2),
    "vehicle.aeroshell.y_cm_m": (0.03, lambda r: r.vehicle.aeroshell.y_cm_m),
    "vehicle.iad.y_cm_m": (-0.02, lambda r: r.vehicle.iad.y_cm_m),
    "interface.twist_kappa_nm_per_rad": (
        700.0, lambda r: r.vehicle.interface.twist_kappa_nm_per_rad),
    "interface.twist_eta_nms_per_rad": (9.0, lambda r: r.vehicle.interface.twist_eta_nms_per_rad),
    "vehicle.aeroshell.aero.clp_per_rad": (
        -0.1, lambda r: optional.roll_damping(r.vehicle.aeroshell.aero)),
    "vehicle.iad.aero.clp_per_rad": (-0.2, lambda r: optional.roll_damping(r.vehicle.iad.aero)),
}


def test_every_new_path_is_a_sweep_path_that_sets_its_value():
    base = {"case": {"preset": "constant-velocity"}, "interface": INTERFACE}
    explicit = paths.explicit_tables(base)
    known = paths.catalogue(explicit)
    assert paths.CATEGORICAL["case.motion"] == ("planar", "3d")
    for path, (value, read) in NEW_PATHS.items():
        assert known[path] == ("name" if isinstance(value, str) else "number"), path
        # (in 3-D: a planar case refuses the 3-D values)
        before = config.from_dict(explicit if path == "case.motion" else
                                  paths.apply(explicit, {"case.motion": "3d"}))
        run = config.from_dict(paths.apply(explicit, {"case.motion": "3d", path: value}))
        assert read(run) == value and read(before) != value, path
    twisted = config.from_dict(paths.apply(explicit, {
        "case.motion": "3d", "interface.twist_eta_nms_per_rad": 1.0}))
    assert twisted.vehicle.interface.twist_free


def test_the_roll_damping_path_of_a_newtonian_and_a_tabulated_model(tmp_path):
    """C_lp on the models that record their table: set, written back by aero_to_table,
    kept through the cmq setting and through the JAX pytree hooks of the batched backend."""
    newtonian = {"model": "newtonian", "geometry": "paper", "mach": 5.0, "gamma": 1.33,
                 "alpha_step_deg": 5.0, "panels": 50, "clp_per_rad": -0.03}
    inline = {"model": "table", "alpha_deg": [0.0, 10.0], "mach": [2.0],
              "ca": [[1.5], [1.4]], "cn": [[0.0], [0.05]], "cm": [[0.0], [-0.03]],
              "cmq": [[-0.2], [-0.2]], "clp_per_rad": -0.04}
    for table, cmq in ((newtonian, "unstable"), (inline, "stable")):
        model = aero_from_table(table, "aeroshell", tmp_path, cmq)
        assert isinstance(model, TabulatedAero)
        assert optional.roll_damping(model) == table["clp_per_rad"]
        written = aero_to_table(model)
        assert written["clp_per_rad"] == table["clp_per_rad"]
        assert optional.roll_damping(aero_from_table(written, "aeroshell", tmp_path,
                                                     "stable")) == table["clp_per_rad"]
        children, static = model.tree_flatten()
        rebuilt = TabulatedAero.tree_unflatten(static, children)
        assert optional.roll_damping(rebuilt) == table["clp_per_rad"]
        assert np.array_equal(rebuilt.coefficients(0.1, 5.0)[2], model.coefficients(0.1, 5.0)[2])
    # without C_lp the table is the one without the key, and the key is not written
    plain = aero_from_table({k: v for k, v in inline.items() if k != "clp_per_rad"},
                            "iad", tmp_path, "stable")
    assert optional.roll_damping(plain) == 0.0 and "clp_per_rad" not in aero_to_table(plain)
    with pytest.raises(InputError, match="clp_per_rad: must be finite"):
        TabulatedAero(**{k: getattr(plain, k) for k in ("alpha_deg", "mach", "ca", "cn", "cm",
                                                        "cmq")}, clp_per_rad=math.inf)


def test_paper_roll_inertias_are_the_documented_estimates():
    """IAD: a flat axisymmetric body, I_x = I_y + I_z = 2 I_t (perpendicular axes);
    aeroshell: 1.1 to 1.2 times its transverse inertia, as blunt capsules."""
    vehicle = presets.paper_vehicle()
    assert vehicle.iad.roll_inertia_kg_m2 == 2.0 * vehicle.iad.inertia_kg_m2
    ratio = vehicle.aeroshell.roll_inertia_kg_m2 / vehicle.aeroshell.inertia_kg_m2
    assert 1.1 <= ratio <= 1.2


def test_planar_runs_never_read_the_roll_inertias():
    """The paper vehicle with its roll inertias and without (NaN: not given) flies the
    same planar run, bit for bit."""
    scenario = presets.paper_scenario("constant-velocity", 3.0, 2.0, "neutral")
    vehicle = scenario.vehicle
    bare = dataclasses.replace(
        vehicle, aeroshell=dataclasses.replace(vehicle.aeroshell, roll_inertia_kg_m2=math.nan),
        iad=dataclasses.replace(vehicle.iad, roll_inertia_kg_m2=math.nan))
    case = dataclasses.replace(scenario.case, duration_s=1.0)
    with_inertia = simulate(vehicle, scenario.environment, case)
    without = simulate(bare, scenario.environment, case)
    assert with_inertia.states.tobytes() == without.states.tobytes()
    assert with_inertia.nfev == without.nfev


def test_roll_damping_from_the_config_decays_the_spin_as_the_closed_form():
    """At zero angle of attack in constant flow (constant velocity, constant density) the
    locked pair spins down as p(t) = p0 exp(-t / tau) with
    1 / tau = -q_inf (S d^2 C_lp summed over the bodies) / (2 V (I_x + I_x'))."""
    clp = {"aeroshell": -0.05, "iad": -0.08}
    tables = {"case": {"preset": "constant-velocity", "motion": "3d", "duration_s": 2.0,
                       "initial": {"alpha_deg": 0.0, "p_deg_s": 60.0}},
              "vehicle": {"preset": "paper",
                          **{body: {"aero": {"model": "paper", "clp_per_rad": value}}
                             for body, value in clp.items()}},
              "interface": INTERFACE, "solver": {"rtol": 1e-10, "atol": 1e-12}}
    run = config.from_dict(tables)
    trajectory = simulate(run.vehicle, run.environment, run.case, run.solver)
    assert trajectory.ok
    atmosphere = run.environment.atmosphere
    speed = run.case.initial.mach * float(atmosphere.speed_of_sound(20000.0))
    q_inf = 0.5 * float(atmosphere.density(20000.0)) * speed**2
    bodies = [getattr(run.vehicle, body) for body in clp]
    rate = -q_inf * sum(b.reference_area_m2 * b.reference_length_m**2 * clp[name]
                        for name, b in zip(clp, bodies, strict=True)) / (
        2.0 * speed * sum(b.roll_inertia_kg_m2 for b in bodies))
    expected = 60.0 * np.exp(-rate * trajectory.time_s)
    assert rate * 2.0 > 0.05  # the spin falls by more than 5 %: the test can tell
    np.testing.assert_allclose(trajectory["p_rate_deg_s"], expected, rtol=1e-7)
    np.testing.assert_allclose(trajectory["total_alpha_deg"], 0.0, atol=1e-9)
    assert np.allclose(trajectory["p_rad_s"], expected * DEG, rtol=1e-7)
