"""Free flight on the Newtonian tables of the preset geometries vs the paper preset.

The paper's named free-flight cases (Figs 8-11, C_mQ = 0) must show the same behaviour on
the modified Newtonian model (interpolated in alpha and Mach, nonlinear C_A, C_N, C_m) as
on the Table 2 linear preset.  Each scenario keeps the paper preset's dimensional kappa and
eta for its (kappa_hat, eta_hat).
"""

import numpy as np
import pytest

from iadsim import config, presets, simulate
from iadsim.aero.tabulated import TabulatedAero
from iadsim.presets.paper_geometry import paper_newtonian_aero

pytestmark = pytest.mark.usefixtures("suite_stored_runs")  # the paper runs recur elsewhere

CASES = [(3.0, 2.0), (1000.0, 2.0), (3.0, 0.05), (0.001, 2.0)]


@pytest.fixture(scope="module")
def runs():
    shell, iad = paper_newtonian_aero("aeroshell"), paper_newtonian_aero("iad")
    out = {}
    for key in CASES:
        scenario = presets.paper_scenario("free-flight", *key)
        newtonian = scenario.vehicle.with_aero(shell, iad)
        out[key] = {
            "paper": simulate(scenario.vehicle, scenario.environment, scenario.case),
            "newtonian": simulate(newtonian, scenario.environment, scenario.case),
        }
    return out


def _peak(trajectory, start_s, end_s):
    t = trajectory.time_s
    window = (t >= start_s) & (t <= end_s)
    return np.abs(trajectory["alpha_deg"][window]).max()


def _final_amplitude(trajectory):
    return _peak(trajectory, trajectory.final_time_s - 2.0, trajectory.final_time_s)


@pytest.mark.parametrize("model", ["paper", "newtonian"])
def test_moderate_stiffness_with_damping_is_stable(runs, model):
    traj = runs[(3.0, 2.0)][model]  # Fig 9
    assert traj.status == "success" and traj.termination == "mach"
    assert _final_amplitude(traj) < 0.2 * _peak(traj, 0.0, 2.0)


@pytest.mark.parametrize("model", ["paper", "newtonian"])
def test_stiff_interface_is_statically_stable_dynamically_unstable(runs, model):
    traj = runs[(1000.0, 2.0)][model]  # Fig 8
    assert traj.termination == "mach"
    alpha = traj["alpha_deg"]
    assert alpha.min() < -5.0 and alpha.max() > 5.0  # oscillates about zero
    assert _final_amplitude(traj) > 1.5 * _peak(traj, 0.0, 2.0)
    assert np.abs(traj["delta_theta_deg"]).max() < 0.01


@pytest.mark.parametrize("model", ["paper", "newtonian"])
def test_low_interface_damping_destabilises(runs, model):
    traj = runs[(3.0, 0.05)][model]  # Fig 10
    assert traj.termination == "mach"
    assert _final_amplitude(traj) > 1.5 * _peak(traj, 0.0, 2.0)


@pytest.mark.parametrize("model", ["paper", "newtonian"])
def test_soft_interface_diverges_without_changing_sign(runs, model):
    traj = runs[(0.001, 2.0)][model]  # Fig 11
    assert traj.termination == "alpha" and traj.final_time_s < 3.0
    assert traj["alpha_deg"].min() > 0.0


@pytest.mark.parametrize("key", CASES)
def test_newtonian_and_paper_agree_closely(runs, key):
    paper, newtonian = runs[key]["paper"], runs[key]["newtonian"]
    # Same slopes at small alpha (Table 2 within 0.4 %), C_p,max varying with Mach
    # (-5 % at Mach 2.5) and nonlinear coefficients: amplitudes and times within 10 %.
    assert newtonian.final_time_s == pytest.approx(paper.final_time_s, rel=0.1)
    assert _final_amplitude(newtonian) == pytest.approx(_final_amplitude(paper), rel=0.1)


def test_newtonian_model_is_selected_in_the_toml_config(tmp_path):
    aero = {"model": "newtonian", "geometry": "paper", "mach": [2.5, 3.5, 5.0],
            "gamma": 1.33, "alpha_max_deg": 60.0}
    tables = {"vehicle": {"preset": "paper", "cmq": "stable",
                          "aeroshell": {"aero": aero}, "iad": {"aero": aero}},
              "interface": {"kappa_hat": 3.0, "eta_hat": 2.0}}
    run = config.from_dict(tables, tmp_path)
    for name in ("aeroshell", "iad"):
        body = getattr(run.vehicle, name)
        assert isinstance(body.aero, TabulatedAero)
        assert body.aero.reference_area_m2 == body.reference_area_m2
        assert body.aero.reference_length_m == body.reference_length_m
        assert float(body.aero.pitch_damping(0.0, 5.0)) < 0.0  # cmq = "stable"
    # the interface from kappa_hat uses the Newtonian C_m,alpha: within 1 % of the paper's
    paper = presets.paper_scenario("free-flight", 3.0, 2.0).vehicle.interface
    assert run.vehicle.interface.kappa_nm_per_rad == pytest.approx(paper.kappa_nm_per_rad,
                                                                   rel=0.01)
