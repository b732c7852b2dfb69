"""The reference integrator: one case with SciPy's ``solve_ivp`` (a stiff-capable method).

``simulate(vehicle, environment, case, solver)`` returns a :class:`Trajectory`.  Numerical
failure is reported in the trajectory (status / reason), never as a silent NaN.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from iadsim import atmosphere, checks, stored_runs
from iadsim.case import Case, initial_state_vector
from iadsim.constants import DEG
from iadsim.dynamics import EquationsOfMotion, flow_at_c
from iadsim.environment import Environment
from iadsim.errors import InputError
from iadsim.trajectory import Trajectory, derived_quantities
from iadsim.vehicle import Vehicle

METHODS = ("LSODA", "Radau", "BDF", "RK45", "DOP853")


@dataclass(frozen=True)
class SolverOptions:
    """Integrator settings.

    Parameters
    ----------
    method
        A ``solve_ivp`` method; LSODA (default) switches to BDF when the interface is stiff.
    rtol, atol
        Relative and absolute tolerances (atol applies to SI state components).
    samples_per_s
        Output sampling rate; the aeroshell pitch period is about 0.5 s.
    max_steps
        Give up (status 'failed') after this many right-hand-side evaluations.
    """

    method: str = "LSODA"
    rtol: float = 1e-8
    atol: float = 1e-10
    samples_per_s: float = 200.0
    max_steps: int = 5_000_000

    def __post_init__(self) -> None:
        checks.one_of("method", self.method, METHODS)
        checks.in_range("rtol", self.rtol, 1e-14, 1e-2)
        checks.in_range("atol", self.atol, 1e-16, 1.0)
        checks.in_range("samples_per_s", self.samples_per_s, 1.0, 1e6)
        if isinstance(self.max_steps, bool) or not isinstance(self.max_steps, int) or \
                self.max_steps < 10:
            raise InputError("max_steps", "be an integer >= 10", self.max_steps)


class _SolverAbort(Exception):
    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def equations_for(vehicle: Vehicle, environment: Environment, case: Case) -> EquationsOfMotion:
    """The vector field of a case (gravity switched by the case)."""
    return EquationsOfMotion(
        vehicle=vehicle,
        atmosphere=environment.atmosphere,
        gravity_m_s2=environment.gravity_m_s2 if case.gravity else 0.0,
        virtual_thrust=case.virtual_thrust,
    )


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
    samples = max(int(math.ceil(case.duration_s * solver.samples_per_s)), 1)
    t_eval = np.linspace(0.0, case.duration_s, samples + 1)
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
