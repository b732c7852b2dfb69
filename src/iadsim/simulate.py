"""The reference integrator: one case with SciPy's ``solve_ivp`` (a stiff-capable method).

``simulate(vehicle, environment, case, solver)`` returns a :class:`Trajectory`.  Numerical
failure is reported in the trajectory (status / reason), never as a silent NaN.
"""

import math

import numpy as np

from iadsim import atmosphere, stored_runs
from iadsim.case import Case
from iadsim.dynamics import EquationsOfMotion, equations_for, initial_state
from iadsim.environment import Environment
from iadsim.solver_options import METHODS, SolverOptions, output_times
from iadsim.stop_rules import StopRules
from iadsim.trajectory import Trajectory, derived_quantities, past_last_sample
from iadsim.vehicle import Vehicle

__all__ = ["METHODS", "SolverOptions", "equations_for", "simulate"]


class _SolverAbort(Exception):
    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def _finite(vector: np.ndarray) -> bool:
    """Every entry finite (``np.isfinite(vector).all()``, a third of its time on a state)."""
    return all(map(math.isfinite, vector.tolist()))


def _guarded(eom: EquationsOfMotion, max_evaluations: int):
    """``eom`` as a ``solve_ivp`` right-hand side that aborts the run (:class:`_SolverAbort`)
    past ``max_evaluations`` calls or on a non-finite state or derivative; and its call
    counter (a one-element list)."""
    calls = [0]

    def rhs(t, y):
        calls[0] += 1
        if calls[0] > max_evaluations:
            raise _SolverAbort(f"max_steps: more than {max_evaluations} evaluations")
        if not _finite(y):
            raise _SolverAbort(f"non-finite state at t = {t:.6g} s")
        dydt = eom.one_state(t, y)
        if not _finite(dydt):
            raise _SolverAbort(f"non-finite state derivative at t = {t:.6g} s")
        return dydt

    return rhs, calls


def _ending(result, names, atmosphere, altitude_index: int = 6
            ) -> tuple[str, str, np.ndarray, np.ndarray]:
    """(termination, message, times, states) of a ``solve_ivp`` result: the output grid plus
    the stopping point of the event that fired (:mod:`iadsim.stop_rules`)."""
    time, states = result.t, result.y
    reason, message = "duration", result.message
    if result.status == 1:
        for name, t_event, y_event in zip(names, result.t_events, result.y_events, strict=True):
            if len(t_event):
                reason = name
                if past_last_sample(time, t_event[0]):
                    time = np.append(time, t_event[0])
                    states = np.column_stack([states, y_event[0]])
                break
    elif result.status == -1:
        reason = "solver-failure"
    if reason == "altitude-range":
        low, high = atmosphere.altitude_range_m
        message = (f"left the atmosphere's valid range [{low:g}, {high:g}] m at "
                   f"t = {time[-1]:.6g} s, altitude {states[altitude_index, -1]:.6g} m")
    return reason, message, time, states


def simulate(vehicle: Vehicle, environment: Environment, case: Case,
             solver: SolverOptions | None = None) -> Trajectory:
    """Integrate one case from its initial state until a stop rule or ``case.duration_s``.

    Returns
    -------
    Trajectory
        Time series sampled at ``solver.samples_per_s`` plus the exact stopping point, the
        derived quantities, status, termination reason and solver statistics.  Inside
        :func:`iadsim.stored_runs.stored_runs` a run already made with the same inputs is
        read back instead.
    """
    solver = solver or SolverOptions()
    atmosphere.check_altitude(environment.atmosphere, case.initial.altitude_m)
    folder = stored_runs.active_folder()
    path = stored_runs.entry(folder, vehicle, environment, case, solver) if folder else None
    trajectory = stored_runs.load(path) if path else None
    if trajectory is None:
        trajectory = _integrate(vehicle, environment, case, solver)
        if path:
            stored_runs.save(path, trajectory)
    return trajectory


def _integrate(vehicle: Vehicle, environment: Environment, case: Case,
               solver: SolverOptions) -> Trajectory:
    # Imported here: scipy.integrate costs ~0.3 s to import, which every command that never
    # integrates with SciPy (a rerun of finished sweeps, a report) would pay through
    # ``import iadsim``.
    from scipy.integrate import solve_ivp

    eom = equations_for(vehicle, environment, case)
    speed_of_sound = float(environment.atmosphere.speed_of_sound(case.initial.altitude_m))
    y0 = initial_state(eom, case, speed_of_sound)
    rhs, calls = _guarded(eom, solver.max_steps)
    rules = StopRules.of(case, environment.atmosphere)
    events = rules.scipy_events(eom, case)
    try:
        # An overflowing state (e.g. eta_hat = 1e300) ends the run through the finiteness
        # checks of ``rhs`` with one reason, not with a screenful of RuntimeWarnings.
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            result = solve_ivp(rhs, (0.0, case.duration_s), y0, method=solver.method,
                               t_eval=output_times(case.duration_s, solver.samples_per_s),
                               events=events or None, rtol=solver.rtol, atol=solver.atol,
                               dense_output=False)
    except _SolverAbort as abort:
        return Trajectory.failed(case.name, abort.reason, calls[0], eom.state_names)
    reason, message, time, states = _ending(result, rules.names, environment.atmosphere,
                                            eom.altitude_index)
    return Trajectory(
        case_name=case.name,
        time_s=time,
        states=states,
        derived=derived_quantities(eom, states),
        status="success" if result.status >= 0 and reason != "altitude-range" else "failed",
        termination=reason,
        message=message,
        nfev=int(result.nfev),
        njev=int(result.njev),
        nlu=int(result.nlu),
        state_names=eom.state_names,
    )
