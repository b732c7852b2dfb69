"""Linear modes of the 3-D motion (:mod:`iadsim.analysis.modes3d`) and the refusal of 3-D
cases by ``iadsim design``."""

from dataclasses import replace

import numpy as np
import pytest

from iadsim import presets
from iadsim.aero.linear import LinearAero
from iadsim.analysis.modes import linear_modes, linearise, trim_state
from iadsim.analysis.modes3d import linear_modes_3d, linearise_3d, trim_state_3d
from iadsim.cli import main
from iadsim.constants import DEG
from iadsim.design import limit_cycle, limit_cycle_flight, references
from iadsim.dynamics import equations_for
from iadsim.errors import InputError

ROLL_INERTIA = {"aeroshell": 3400.0, "iad": 588.0}  # estimates [kg m^2]


def three_d(rigid: bool, p_deg_s: float = 0.0, case_name: str = "constant-velocity"):
    s = presets.paper_scenario(case_name, 1.0, 1.0, "stable", rigid=rigid)
    v = s.vehicle
    vehicle = replace(v, aeroshell=replace(v.aeroshell,
                                           roll_inertia_kg_m2=ROLL_INERTIA["aeroshell"]),
                      iad=replace(v.iad, roll_inertia_kg_m2=ROLL_INERTIA["iad"]))
    case = replace(s.case, motion="3d", initial=replace(s.case.initial, p_deg_s=p_deg_s))
    return s, vehicle, case


def real_eigenvalues(vehicle, environment, case):
    lin = linearise_3d(equations_for(vehicle, environment, case),
                       trim_state_3d(environment, case))
    assert lin.equilibrium
    return np.linalg.eigvals(lin.jacobian)


def assert_same_multiset(found, expected, tolerance):
    found, expected = list(found), list(expected)
    assert len(found) == len(expected)
    for value in expected:
        index = int(np.argmin([abs(f - value) for f in found]))
        assert abs(found.pop(index) - value) <= tolerance * max(abs(value), 1.0)


@pytest.mark.parametrize("rigid", [True, False])
def test_zero_spin_gives_the_planar_modes_twice(rigid):
    """p = 0: the real 3-D Jacobian's eigenvalues are the planar ones (pitch plane), the
    planar oscillatory ones again (yaw plane), and the neutral roll; the circular modes are
    each planar pair's two members."""
    s, vehicle, case = three_d(rigid)
    planar = np.linalg.eigvals(linearise(equations_for(s.vehicle, s.environment, s.case),
                                         trim_state(s.environment, s.case)).jacobian)
    transverse = [v for v in planar if abs(v) > 1e-6]
    assert len(transverse) == (2 if rigid else 4)
    expected = list(planar) + transverse + [0.0]  # + the yaw plane, + roll (no C_lp)
    assert_same_multiset(real_eigenvalues(vehicle, s.environment, case), expected, 1e-7)
    circular = [m for m in linear_modes_3d(vehicle, s.environment, case) if m.sense]
    planar_modes = [m for m in linear_modes(s.vehicle, s.environment, s.case) if m.oscillatory]
    assert_same_multiset([m.eigenvalue for m in circular],
                         [m.eigenvalue for m in planar_modes]
                         + [m.eigenvalue.conjugate() for m in planar_modes], 1e-7)
    assert {m.kind for m in circular} == {m.kind for m in planar_modes}
    assert all(m.branch == "" for m in circular)


def test_torque_free_spinning_body_nutates_at_ix_p_over_iy():
    """No aerodynamics: xi' = i mu, I_y mu' = i I_x p mu in the non-rolling frame, so the
    circular modes are 0 (a fixed tilt) and i I_x p / I_y (the free nutation), with I_y the
    pair's transverse inertia about its CM (parallel axes)."""
    p = 120.0
    s, vehicle, case = three_d(True, p)
    zero = LinearAero(0.0, 0.0, 0.0, 0.0)
    vehicle = vehicle.with_aero(zero, zero)
    bodies = (vehicle.aeroshell, vehicle.iad)
    mass = sum(b.mass_kg for b in bodies)
    x_g = sum(b.mass_kg * b.x_cm_m for b in bodies) / mass
    i_y = sum(b.inertia_kg_m2 + b.mass_kg * (b.x_cm_m - x_g) ** 2 for b in bodies)
    i_x = sum(ROLL_INERTIA.values())
    modes = linear_modes_3d(vehicle, s.environment, case)
    circular = sorted((m for m in modes if m.kind not in ("speed", "roll")),
                      key=lambda m: m.omega_rad_s)
    assert len(circular) == 2
    assert abs(circular[0].eigenvalue) < 1e-9
    assert circular[1].eigenvalue.real == pytest.approx(0.0, abs=1e-9)
    assert circular[1].eigenvalue.imag == pytest.approx(i_x * p * DEG / i_y, rel=1e-8)
    assert circular[1].sense == 1


@pytest.mark.parametrize("rigid", [True, False])
def test_reversed_spin_mirrors_the_modes(rigid):
    """A mirror image (y -> -y) of a vehicle spinning at p spins at -p: every circular mode
    turns the other way at the same rate and damping, and nutation stays nutation."""
    s, vehicle, case = three_d(rigid, 150.0)
    forward = sorted(linear_modes_3d(vehicle, s.environment, case),
                     key=lambda m: (m.kind, m.branch))
    backward = sorted(linear_modes_3d(vehicle, s.environment,
                                      replace(case, initial=replace(case.initial,
                                                                    p_deg_s=-150.0))),
                      key=lambda m: (m.kind, m.branch))
    for a, b in zip(forward, backward, strict=True):
        assert (a.kind, a.branch, a.sense) == (b.kind, b.branch, -b.sense)
        assert abs(a.eigenvalue - b.eigenvalue.conjugate()) <= 1e-8 * abs(a.eigenvalue) + 1e-12


def test_spin_splits_each_pair_into_nutation_and_precession():
    s, vehicle, case = three_d(False, 100.0)
    modes = [m for m in linear_modes_3d(vehicle, s.environment, case) if m.sense]
    for kind in ("aeroshell-pitch", "relative"):
        pair = {m.branch: m for m in modes if m.kind == kind}
        assert set(pair) == {"nutation", "precession"}
        # gyroscopic: the nutation turns with the spin, faster than the precession against
        assert pair["nutation"].sense == 1 and pair["precession"].sense == -1
        assert pair["nutation"].omega_rad_s > pair["precession"].omega_rad_s


def test_lateral_cm_offset_is_not_axisymmetric():
    s, vehicle, case = three_d(True)
    vehicle = replace(vehicle, iad=replace(vehicle.iad, y_cm_m=0.05))
    modes = linear_modes_3d(vehicle, s.environment, case)
    assert {m.kind for m in modes} == {"coupled"}


# ----------------------------------------------------------------------------- design refusal

RULE = 'case.motion: must be "planar" for design'


@pytest.mark.parametrize("case_name", ["constant-velocity", "free-flight"])
def test_design_library_refuses_3d(case_name):
    s, vehicle, case = three_d(False, 50.0, case_name)
    calls = [lambda: references.trim_reference(vehicle, s.environment, case),
             lambda: references.flight_references(vehicle, s.environment, case),
             lambda: limit_cycle.damping_affine(vehicle, s.environment, case,
                                                trim_state(s.environment, s.case)),
             lambda: limit_cycle_flight.along_flight(vehicle, s.environment, case)]
    for call in calls:
        with pytest.raises(InputError, match=RULE) as error:
            call()
        assert error.value.field == "case.motion" and error.value.value == "3d"


CONFIG = """
[vehicle]
preset = "paper"
cmq = "stable"
[vehicle.aeroshell]
roll_inertia_kg_m2 = 3400.0
[vehicle.iad]
roll_inertia_kg_m2 = 588.0
[case]
preset = "{case}"
motion = "3d"
[case.initial]
p_deg_s = 100.0
[interface]
kappa_hat = 1.0
eta_hat = 1.0
"""

QUERIES = (["boundary"], ["min-stiffness", "--eta-hat", "1"],
           ["min-stiffness", "--eta-hat", "1", "--max-amplitude-deg", "5"],
           ["best-damping", "--kappa-hat", "1"], ["sensitivities"], ["limit-cycle"])


@pytest.mark.parametrize("case_name", ["constant-velocity", "free-flight"])
@pytest.mark.parametrize("query", QUERIES, ids=lambda q: " ".join(q))
def test_design_cli_refuses_3d(tmp_path, capsys, query, case_name):
    path = tmp_path / "spin.toml"
    path.write_text(CONFIG.format(case=case_name))
    assert main(["design", *query, str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("iadsim: error: " + RULE)
    assert "p_deg_s" in lines[0] and "'3d'" in lines[0]


def test_modes_cli_lists_nutation_and_precession(tmp_path, capsys):
    path = tmp_path / "spin.toml"
    path.write_text(CONFIG.format(case="constant-velocity"))
    assert main(["modes", str(path), "--format", "json"]) == 0
    import json

    modes = json.loads(capsys.readouterr().out)
    s, vehicle, case = three_d(False, 100.0)
    expected = linear_modes_3d(vehicle, s.environment, case)
    assert [(m["kind"], m["branch"], m["sense"]) for m in modes] == [
        (m.kind, m.branch, m.sense) for m in expected]
    assert [m["eigenvalue_imag"] for m in modes] == pytest.approx(
        [m.eigenvalue.imag for m in expected], rel=1e-12, abs=1e-12)
    assert main(["modes", str(path)]) == 0
    text = capsys.readouterr().out
    assert "spin p = 100 deg/s" in text and text.count("nutation") >= 2


def test_modes_cli_gives_body_axis_modes_their_frequency(tmp_path, capsys):
    """A CM off the axis: body-axis eigenvalues, no sense of turning; each line's rate is
    |Im lambda| and its frequency that over 2 pi (not a rate signed by a sense of 0)."""
    path = tmp_path / "offset.toml"
    path.write_text(CONFIG.format(case="constant-velocity").replace(
        "[vehicle.iad]\n", "[vehicle.iad]\ny_cm_m = 0.05\n"))
    assert main(["modes", str(path)]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if "coupled" in line]
    oscillating = 0
    for line in lines:
        omega = float(line.split("omega")[1].split("rad/s")[0])
        hertz = float(line.split("rad/s (")[1].split(" Hz")[0])
        assert omega == pytest.approx(2 * np.pi * hertz, rel=1e-3, abs=1e-9)
        oscillating += omega > 0.1
    assert lines and oscillating >= 2
