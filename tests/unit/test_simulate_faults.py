"""Numerical failures are reported in the trajectory with their reason, never as NaN."""

from dataclasses import dataclass

import numpy as np
import pytest

from iadsim import SolverOptions, presets, simulate
from iadsim.aero.linear import LinearAero
from iadsim.errors import InputError


@dataclass(frozen=True)
class PoisonedAero:
    """Paper aeroshell aerodynamics that return NaN above an angle of attack."""

    alpha_limit_rad: float
    base: LinearAero = presets.paper_aero("aeroshell")

    def coefficients(self, alpha_rad, mach, xp=np):
        c_a, c_n, c_m = self.base.coefficients(alpha_rad, mach, xp)
        bad = xp.where(xp.abs(alpha_rad) > self.alpha_limit_rad, xp.nan, 0.0)
        return c_a + bad, c_n, c_m

    def pitch_damping(self, alpha_rad, mach, xp=np):
        return self.base.pitch_damping(alpha_rad, mach, xp)


def scenario_with(aero):
    scenario = presets.paper_scenario("free-flight", 0.001, 2.0)
    return scenario.vehicle.with_aero(aero, scenario.vehicle.iad.aero), scenario


def test_nan_in_the_derivative_fails_with_reason():
    vehicle, scenario = scenario_with(PoisonedAero(alpha_limit_rad=np.radians(12.0)))
    traj = simulate(vehicle, scenario.environment, scenario.case)
    assert traj.status == "failed" and traj.termination == "solver-failure"
    assert "non-finite" in traj.message
    assert not traj.ok


def test_max_steps_fails_with_reason():
    scenario = presets.paper_scenario("free-flight", 3.0, 2.0)
    traj = simulate(scenario.vehicle, scenario.environment, scenario.case,
                    SolverOptions(max_steps=50))
    assert traj.status == "failed" and "max_steps" in traj.message


def test_step_size_collapse_is_reported(monkeypatch):
    """The reporting path for a solver that gives up (status -1): partial data kept, the
    solver's reason recorded, status failed."""
    import scipy.integrate  # (simulate imports solve_ivp from it when it integrates)

    real = scipy.integrate.solve_ivp

    def collapsing(*args, **kwargs):
        result = real(*args, **kwargs)
        keep = result.t < 1.0
        result.t, result.y = result.t[keep], result.y[:, keep]
        result.status = -1
        result.message = "Required step size is less than spacing between numbers."
        return result

    monkeypatch.setattr(scipy.integrate, "solve_ivp", collapsing)
    scenario = presets.paper_scenario("constant-velocity", 3.0, 2.0)
    traj = simulate(scenario.vehicle, scenario.environment, scenario.case)
    assert traj.status == "failed" and traj.termination == "solver-failure"
    assert "step size" in traj.message
    assert traj.final_time_s < 1.0 and np.all(np.isfinite(traj["alpha_deg"]))


@pytest.mark.parametrize("field,kwargs", [("method", {"method": "Euler"}),
                                          ("rtol", {"rtol": 0.0}),
                                          ("max_steps", {"max_steps": 2.5})])
def test_bad_solver_options(field, kwargs):
    with pytest.raises(InputError, match=field):
        SolverOptions(**kwargs)
