"""Figures of a 3-D run (iadsim.plotting3d, figures.motion_3d, simulate --figure, the 3-D
part of iadsim report): the curves drawn are the trajectory's series, the IAD's rosette is
the aeroshell's displaced by the bend, the files are what was asked for."""

from dataclasses import replace
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest
import xarray as xr

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from iadsim import outputs3d, plotting, plotting3d, presets  # noqa: E402
from iadsim import rotations as rot  # noqa: E402
from iadsim.cli import main, simulate_cmd  # noqa: E402
from iadsim.constants import DEG  # noqa: E402
from iadsim.reproduce import figures, report3d  # noqa: E402
from iadsim.simulate import simulate  # noqa: E402
from iadsim.sweep.spec import SweepSpec  # noqa: E402

KAPPA_HAT, ETA_HAT = 3.0, 1.0


def _three_d_run(twist_kappa_nm_per_rad=100.0, duration_s=3.0):
    """The paper vehicle with estimated roll inertias and a soft free twist, constant
    velocity, alpha 5 deg, beta 3 deg, spin 60 deg/s."""
    scenario = presets.paper_scenario("constant-velocity", KAPPA_HAT, ETA_HAT, "stable")
    v = scenario.vehicle
    vehicle = replace(v, aeroshell=replace(v.aeroshell, roll_inertia_kg_m2=3400.0),
                      iad=replace(v.iad, roll_inertia_kg_m2=588.0),
                      interface=replace(v.interface, twist_free=True,
                                        twist_kappa_nm_per_rad=twist_kappa_nm_per_rad))
    case = replace(scenario.case, motion="3d", duration_s=duration_s, max_abs_alpha_deg=30.0,
                   initial=replace(scenario.case.initial, beta_deg=3.0, p_deg_s=60.0))
    return vehicle, scenario.environment, case


@pytest.fixture(scope="module")
def run3d():
    vehicle, environment, case = _three_d_run()
    trajectory = simulate(vehicle, environment, case)
    assert trajectory.ok and trajectory.three_d
    return trajectory


def _axes():
    fig, ax = plt.subplots()
    return fig, ax


def test_rosette_draws_the_non_rolling_angles_and_the_stop_circle(run3d):
    fig, ax = _axes()
    plotting3d.rosette(ax, run3d, stop_angle_deg=10.0, iad=True)
    x, y = plotting3d.curve(ax, "rosette")
    np.testing.assert_array_equal(x, run3d["beta_nr_deg"])
    np.testing.assert_array_equal(y, run3d["alpha_nr_deg"])
    start, end = plotting3d.curve(ax, "rosette-start"), plotting3d.curve(ax, "rosette-end")
    assert (start[0][0], start[1][0]) == (x[0], y[0])
    assert (end[0][0], end[1][0]) == (x[-1], y[-1])
    # the start is the case's initial (beta, alpha): the non-rolling frame starts aligned
    assert start[0][0] == pytest.approx(3.0, abs=1e-9)
    assert start[1][0] == pytest.approx(5.0, abs=1e-9)
    circle = plotting3d.curve(ax, "stop-circle")
    np.testing.assert_allclose(np.hypot(*circle), 10.0, rtol=1e-14)
    assert ax.get_aspect() == 1.0
    # the rosette's radius is the total angle of attack: tan^2 alpha_T = tan^2 alpha_nr
    # + (tan^2 beta_nr)/cos^2 ..., equal to the plotted hypot to third order in the angles
    radius = np.hypot(x, y)
    total = run3d["total_alpha_deg"]
    assert np.max(np.abs(radius - total)) < 2e-3 * np.max(total)
    # the roll: the non-rolling frame is not the body frame once it spins
    assert np.max(np.abs(x - run3d["beta_deg"])) > 1.0
    plt.close(fig)


def test_a_far_stop_angle_is_named_not_drawn(run3d):
    fig, ax = _axes()
    plotting3d.rosette(ax, run3d, stop_angle_deg=80.0)
    assert plotting3d.curve(ax, "stop-circle") is None
    assert [t.get_text() for t in ax.texts if t.get_gid() == "stop-note"] == [
        "stop angle 80 deg (off scale)"]
    assert plotting3d.curve(ax, "rosette-iad") is None  # iad=False
    plt.close(fig)


def test_total_alpha_and_bend_panels_are_the_series(run3d):
    fig, (top, bottom) = plt.subplots(2, 1)
    plotting3d.total_alpha_history(top, run3d, stop_angle_deg=10.0)
    plotting3d.bend_history(bottom, run3d)
    for ax, gid, name in ((top, "total-alpha", "total_alpha_deg"),
                          (top, "total-alpha-iad", "total_alpha_iad_deg"),
                          (bottom, "bend", "bend_deg"), (bottom, "twist", "twist_deg")):
        x, y = plotting3d.curve(ax, gid)
        np.testing.assert_array_equal(x, run3d.time_s)
        np.testing.assert_array_equal(y, run3d[name])
    assert np.max(np.abs(run3d["twist_deg"])) > 0.5  # the soft free twist moved
    assert plotting3d.curve(top, "stop-line")[1][0] == 10.0
    assert top.get_ylim()[0] == 0.0
    plt.close(fig)


def test_iad_non_rolling_angles_equal_the_aeroshells_about_a_shared_axis():
    """No bend: the IAD is the aeroshell rolled by the twist, so its angles in the
    aeroshell's non-rolling frame are the aeroshell's (outputs3d's own formulas)."""
    rng = np.random.default_rng(7)
    n = 50
    velocity = (np.full(n, 100.0), rng.uniform(-20, 20, n), rng.uniform(-20, 20, n))
    twist, roll = rng.uniform(-3, 3, n), rng.uniform(-6, 6, n)
    iad = rot.rotate_by_vector((twist, 0.0 * twist, 0.0 * twist), velocity)
    speed = np.sqrt(sum(c**2 for c in velocity))
    series = {"alpha_iad_deg": np.arctan2(iad[2], iad[0]) / DEG,
              "beta_iad_deg": np.arcsin(iad[1] / speed) / DEG,
              "roll_nr_rad": roll, "twist_rad": twist}
    beta_iad, alpha_iad = plotting3d.iad_non_rolling_deg(series)
    v_nr, w_nr = outputs3d._non_rolling(velocity, roll)
    np.testing.assert_allclose(alpha_iad, np.arctan2(w_nr, velocity[0]) / DEG, rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(beta_iad, np.arcsin(v_nr / speed) / DEG, rtol=0, atol=1e-12)


def test_iad_rosette_is_the_aeroshells_displaced_by_the_bend(run3d):
    """alpha' = alpha - Delta theta and beta' = beta + Delta psi (first order), the bend
    vector rolled into the non-rolling frame; with the twist's sign wrong the residual is
    ten times larger (0.04 deg for the 1 deg twist of this run)."""
    fig, ax = _axes()
    plotting3d.rosette(ax, run3d, iad=True)
    beta_iad, alpha_iad = plotting3d.curve(ax, "rosette-iad")
    plt.close(fig)
    roll = run3d["roll_nr_rad"]
    bend_v, bend_w = run3d["delta_psi_deg"], -run3d["delta_theta_deg"]
    expected_beta = run3d["beta_nr_deg"] + bend_v * np.cos(roll) - bend_w * np.sin(roll)
    expected_alpha = run3d["alpha_nr_deg"] + bend_v * np.sin(roll) + bend_w * np.cos(roll)
    assert np.max(run3d["bend_deg"]) > 1.0
    assert np.max(np.abs(beta_iad - expected_beta)) < 0.01
    assert np.max(np.abs(alpha_iad - expected_alpha)) < 0.01


def test_motion_3d_figure_file_is_deterministic(run3d, tmp_path):
    title = plotting3d.title_3d(run3d, KAPPA_HAT, ETA_HAT)
    assert title == "constant-velocity, $\\hat\\kappa$ 3, $\\hat\\eta$ 1, $p_0$ 60 deg/s"
    assert plotting3d.title_3d(run3d, regime="coning").endswith("60 deg/s, coning")
    first = figures.motion_3d(run3d, title, 10.0, tmp_path / "a.png")
    second = figures.motion_3d(run3d, title, 10.0, tmp_path / "b.png")
    assert first.read_bytes() == second.read_bytes()
    assert first.stat().st_size > 50_000  # three panels of curves, not an empty canvas
    assert figures.drawn_from(first) == figures.inputs_digest("motion_3d",
                                                              [run3d, title, 10.0])


def test_simulate_figure_option(tmp_path, capsys, run3d, monkeypatch):
    png = tmp_path / "planar.png"
    runs = []

    def recorded(*args):
        runs.append(simulate(*args))
        return runs[-1]

    monkeypatch.setattr(simulate_cmd, "simulate", recorded)
    assert main(["simulate", "--kappa-hat", "1000", "--eta-hat", "2", "--rigid",
                 "--samples-per-s", "50", "-o", str(tmp_path / "run.nc"), "--figure",
                 str(png)]) == 0
    assert f"figure: {png}" in capsys.readouterr().out
    # a planar run draws the planar alpha(t), Delta theta(t) figure, titled by its case
    planar = runs[0]
    assert not planar.three_d
    assert figures.drawn_from(png) == figures.inputs_digest(
        "time_history", [planar, planar.case_name])
    assert png.stat().st_size > 20_000
    # a 3-D run draws the rosette figure with the case's stop angle and the hats
    config = SimpleNamespace(kappa_hat=KAPPA_HAT, eta_hat=ETA_HAT,
                             case=SimpleNamespace(max_abs_alpha_deg=30.0))
    path = simulate_cmd._draw(run3d, config, tmp_path / "run3d.png")
    # the stable paper case with a spin, damped: the regime read from alpha_T and xi
    title = plotting3d.title_3d(run3d, KAPPA_HAT, ETA_HAT, "stable")
    assert figures.drawn_from(path) == figures.inputs_digest("motion_3d",
                                                             [run3d, title, 30.0])
    capsys.readouterr()
    assert main(["simulate", "-o", str(tmp_path / "x.nc"), "--figure",
                 str(tmp_path / "x.gif")]) != 0
    assert "--figure: must end in .png, .pdf, .svg" in capsys.readouterr().err
    assert len(runs) == 1 and not (tmp_path / "x.nc").exists()  # refused before running


def _regime_dataset(regimes, status):
    eta, kappa = "interface.eta_hat", "interface.kappa_hat"
    shape = np.shape(regimes)
    return xr.Dataset({"regime": ((eta, kappa), np.asarray(regimes)),
                       "status": ((eta, kappa), np.asarray(status))},
                      coords={eta: np.arange(shape[0]) + 1.0,
                              kappa: np.arange(shape[1]) + 1.0}), (eta, kappa)


def test_representative_cases_one_per_regime_nearest_the_centre():
    regimes = [["stable", "stable", "coning", "coning", "coning"],
               ["stable", "stable", "coning", "coning", "divergent"],
               ["stable", "dynamically-unstable", "stable", "coning", "divergent"]]
    status = [["success"] * 5, ["success"] * 5, ["success", "success", "failed", "success",
                                                 "success"]]
    dataset, dims = _regime_dataset(regimes, status)
    chosen = report3d.representative_cases(dataset, dims)
    # the centre (row 1, column 2) is coning; row 2 column 2 failed so is never chosen
    assert chosen == [("stable", 1 * 5 + 1), ("coning", 1 * 5 + 2),
                      ("dynamically-unstable", 2 * 5 + 1), ("divergent", 1 * 5 + 4)]
    assert report3d.representative_cases(dataset.drop_vars("regime"), dims) == [
        ("centre", 7)]
    assert len(report3d.representative_cases(dataset, dims, most=2)) == 2


def test_coning_has_its_own_colour_on_the_regime_map():
    fig, ax = _axes()
    plotting.regime_map(ax, [1.0, 10.0], [1.0], np.array([["coning", "stable"]], object))
    codes = np.asarray(ax.collections[0].get_array()).ravel()
    names = list(plotting.REGIME_STYLE)
    assert [names[int(c)] for c in codes] == ["coning", "stable"]
    plt.close(fig)


def _recorded_spec(case_table: dict, dims=()):
    """What report3d reads of a sweep's spec: its tables, dims and swept values.  (A stand-in:
    SweepSpec with the 3-D vehicle and case.motion needs the config3d branch's reader.)"""
    return SimpleNamespace(tables={"case": case_table}, dims=dims, values_at=lambda i: {})


def test_report_draws_re_simulated_cases_of_a_three_d_sweep(tmp_path, monkeypatch):
    specs = {"planar": _recorded_spec({"preset": "constant-velocity"}),
             "3d": _recorded_spec({"preset": "constant-velocity", "motion": "3d"}),
             "axis": _recorded_spec({"preset": "constant-velocity"}, ("case.motion",))}
    assert [report3d.has_three_d_cases(s) for s in specs.values()] == [False, True, True]
    monkeypatch.setattr(report3d, "sweep_spec",
                        lambda dataset: specs.get(dataset.attrs.get("spec")))
    assert report3d.case_figures(xr.Dataset(attrs={"spec": "planar"}), tmp_path) == []
    # each representative case's recorded configuration is simulated again and drawn
    vehicle, environment, case = _three_d_run(duration_s=0.5)
    recorded = SimpleNamespace(vehicle=vehicle, environment=environment, case=case,
                               solver=None, kappa_hat=KAPPA_HAT, eta_hat=ETA_HAT)
    monkeypatch.setattr(report3d.cases, "run_config", lambda spec, values: recorded)
    paths = report3d.case_figures(xr.Dataset(attrs={"spec": "3d"}), tmp_path)
    assert [p.name for p in paths] == ["case-0-centre.png"]
    trajectory = simulate(vehicle, environment, case)
    title = ("sweep case 0 (centre), simulated again\n"
             + plotting3d.title_3d(trajectory, KAPPA_HAT, ETA_HAT, "stable"))
    assert figures.drawn_from(paths[0]) == figures.inputs_digest(
        "motion_3d", [trajectory, title, 30.0])
    # a case whose recorded motion is planar is not drawn
    monkeypatch.setattr(report3d.cases, "run_config",
                        lambda spec, values: SimpleNamespace(case=presets.paper_scenario(
                            "constant-velocity", KAPPA_HAT, ETA_HAT).case))
    assert report3d.case_figures(xr.Dataset(attrs={"spec": "3d"}), tmp_path) == []
    assert report3d.case_figures(xr.Dataset(), tmp_path) == []  # no spec recorded


def test_a_planar_sweep_spec_has_no_three_d_cases(tmp_path):
    spec = SweepSpec.of_preset("constant-velocity", {"vehicle.cmq": "stable",
                                                     "interface.kappa_hat": KAPPA_HAT,
                                                     "interface.eta_hat": ETA_HAT})
    assert not report3d.has_three_d_cases(spec)
    dataset = xr.Dataset(attrs={"spec_json": spec.to_json()})
    assert report3d.sweep_spec(dataset).content_hash() == spec.content_hash()
    assert report3d.case_figures(dataset, tmp_path) == []


def test_representative_cases_of_a_motion_axis_are_three_d():
    regimes = [["stable", "limit-cycle"], ["stable", "coning"]]
    dataset, dims = _regime_dataset(regimes, [["success"] * 2] * 2)
    dataset = dataset.rename({dims[0]: "case.motion"})
    dataset = dataset.assign_coords({"case.motion": ["planar", "3d"]})
    chosen = report3d.representative_cases(dataset, ("case.motion", dims[1]))
    assert chosen == [("stable", 2), ("coning", 3)]  # the planar row's limit cycle: not 3-D
