"""The reference integrator: one case with SciPy's ``solve_ivp`` (a stiff-capable method).

``simulate(vehicle, environment, case, solver)`` returns a :class:`Trajectory`.  Numerical
failure is reported in the trajectory (status / reason), never as a silent NaN.
"""

import math

import numpy as np
from scipy.integrate import solve_ivp

from iadsim import atmosphere
from iadsim.case import Case, initial_state_vector
from iadsim.constants import DEG
from iadsim.dynamics import EquationsOfMotion, equations_for, flow_at_c
from iadsim.environment import Environment
from iadsim.solver_options import METHODS, SolverOptions, output_times
from iadsim.trajectory import Trajectory, derived_quantities
from iadsim.vehicle import Vehicle

__all__ = ["METHODS", "SolverOptions", "equations_for", "simulate"]


class _SolverAbort(Exception):
    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def _events(eom: EquationsOfMotion, case: Case):
    events, names = [], []
    low, high = eom.atmosphere.altitude_range_m
    if math.isfinite(low) or math.isfinite(high):
        def altitude_range(t, y):
            return min(y[6] - low, high - y[6])
        altitude_range.terminal, altitude_range.direction = True, -1
        events.append(altitude_range)
        names.append("altitude-range")
    if case.stop_mach is not None:
        def mach_floor(t, y):
            return flow_at_c(y, eom.atmosphere).mach - case.stop_mach
        mach_floor.terminal, mach_floor.direction = True, -1
        events.append(mach_floor)
        names.append("mach")
    if case.max_abs_alpha_deg is not None:
        limit = case.max_abs_alpha_deg * DEG

        def alpha_limit(t, y):
            return abs(math.atan2(y[1], y[0])) - limit

        def alpha_iad_limit(t, y):
            return abs(flow_at_c(y, eom.atmosphere).alpha_iad_rad) - limit
        for event, name in ((alpha_limit, "alpha"), (alpha_iad_limit, "alpha_iad")):
            event.terminal, event.direction = True, 1
            events.append(event)
            names.append(name)
    return events, names


def simulate(vehicle: Vehicle, environment: Environment, case: Case,
             solver: SolverOptions | None = None) -> Trajectory:
    """Integrate one case from its initial state until a stop rule or ``case.duration_s``.

    Returns
    -------
    Trajectory
        Time series sampled at ``solver.samples_per_s`` plus the exact stopping point, the
        derived quantities, status, termination reason and solver statistics.
    """
    solver = solver or SolverOptions()
    atmosphere.check_altitude(environment.atmosphere, case.initial.altitude_m)
    eom = equations_for(vehicle, environment, case)
    speed_of_sound = float(environment.atmosphere.speed_of_sound(case.initial.altitude_m))
    y0 = initial_state_vector(case.initial, speed_of_sound)
    calls = [0]

    def rhs(t, y):
        calls[0] += 1
        if calls[0] > solver.max_steps:
            raise _SolverAbort(f"max_steps: more than {solver.max_steps} evaluations")
        if not np.all(np.isfinite(y)):
            raise _SolverAbort(f"non-finite state at t = {t:.6g} s")
        dydt = eom(t, y)
        if not np.all(np.isfinite(dydt)):
            raise _SolverAbort(f"non-finite state derivative at t = {t:.6g} s")
        return dydt

    events, names = _events(eom, case)
    t_eval = output_times(case.duration_s, solver.samples_per_s)
    try:
        # An overflowing state (e.g. eta_hat = 1e300) ends the run through the finiteness
        # checks of ``rhs`` with one reason, not with a screenful of RuntimeWarnings.
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            result = solve_ivp(rhs, (0.0, case.duration_s), y0, method=solver.method,
                               t_eval=t_eval, events=events or None, rtol=solver.rtol,
                               atol=solver.atol, dense_output=False)
    except _SolverAbort as abort:
        return Trajectory.failed(case.name, abort.reason, calls[0])
    time, states = result.t, result.y
    reason, message = "duration", result.message
    if result.status == 1:
        for name, t_event, y_event in zip(names, result.t_events, result.y_events, strict=True):
            if len(t_event):
                reason = name
                time = np.append(time, t_event[0])
                states = np.column_stack([states, y_event[0]])
                break
    elif result.status == -1:
        reason = "solver-failure"
    if reason == "altitude-range":
        low, high = environment.atmosphere.altitude_range_m
        message = (f"left the atmosphere's valid range [{low:g}, {high:g}] m at "
                   f"t = {time[-1]:.6g} s, altitude {states[6, -1]:.6g} m")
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
    )
