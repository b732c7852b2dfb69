"""The result of one simulation: a value holding time series, derived quantities and status."""

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from iadsim.constants import DEG
from iadsim.dynamics import STATE_NAMES, EquationsOfMotion, flow_at_c

#: Derived series: name -> (units, long name).  Moments are about the aeroshell CM (Fig 12).
DERIVED = {
    "alpha_deg": ("deg", "aeroshell angle of attack"),
    "alpha_iad_deg": ("deg", "IAD angle of attack"),
    "delta_theta_deg": ("deg", "pitch difference theta - theta'"),
    "q_rate_deg_s": ("deg/s", "aeroshell pitch rate"),
    "q_rate_iad_deg_s": ("deg/s", "IAD pitch rate"),
    "theta_deg": ("deg", "aeroshell pitch angle"),
    "theta_iad_deg": ("deg", "IAD pitch angle"),
    "mach": ("1", "Mach number"),
    "speed_m_s": ("m/s", "airspeed of C"),
    "altitude_m": ("m", "altitude"),
    "downrange_m": ("m", "downrange distance"),
    "dynamic_pressure_pa": ("Pa", "free-stream dynamic pressure"),
    "density_kg_m3": ("kg/m^3", "atmospheric density"),
    "flight_path_angle_deg": ("deg", "flight-path angle (theta - alpha)"),
    "interface_moment_nm": ("N m", "interface moment M_R on the aeroshell"),
    "moment_aero_cm_nm": ("N m", "aeroshell aerodynamic moment about its CM"),
    "moment_interface_cm_nm": ("N m", "interface moment about the aeroshell CM"),
    "moment_iad_force_cm_nm": ("N m", "moment of the IAD force transmitted through C"),
    "moment_thrust_cm_nm": ("N m", "moment of the virtual thrust about the aeroshell CM"),
    "moment_total_cm_nm": ("N m", "total moment about the aeroshell CM"),
}


class History(NamedTuple):
    """The angle histories of one run -- what the analysis reads (the eq-28 fit, the regime)
    and what a batched solve keeps per case: a view shared by :class:`Trajectory` and
    :class:`iadsim.backends.jax_backend.BatchResult`."""

    time_s: np.ndarray
    alpha_deg: np.ndarray
    delta_theta_deg: np.ndarray


def past_last_sample(time_s, stop_time_s: float) -> bool:
    """Whether a stopping point at ``stop_time_s`` comes after the last output sample (and is
    appended to the series) rather than on it: the one rule of both integrators."""
    return not len(time_s) or stop_time_s > time_s[-1] * (1 + 1e-12) + 1e-12


def _moment_about_cm(r_x, r_z, force):
    """Moment about the CM of a force applied at C, where the CM sits at r from C."""
    return -(r_z * force[0] - r_x * force[1])


def derived_names(state_names: tuple) -> tuple[str, ...]:
    """The derived series of a motion model (named by its states): :data:`DERIVED`, or
    :data:`iadsim.outputs3d.DERIVED_3D` in 3-D."""
    if state_names == STATE_NAMES:
        return tuple(DERIVED)
    from iadsim.outputs3d import DERIVED_3D

    return tuple(DERIVED_3D)


def derived_units(state_names: tuple) -> dict:
    """name -> (units, long name) of :func:`derived_names`."""
    if state_names == STATE_NAMES:
        return DERIVED
    from iadsim.outputs3d import DERIVED_3D

    return DERIVED_3D


def derived_quantities(eom: EquationsOfMotion, states: np.ndarray) -> dict[str, np.ndarray]:
    """Every series of :data:`DERIVED`, evaluated at each column of ``states`` (8 x N); of
    :data:`iadsim.outputs3d.DERIVED_3D` for a 3-D model."""
    if eom.state_names != STATE_NAMES:
        from iadsim.outputs3d import derived_quantities_3d

        return derived_quantities_3d(eom, states)
    if states.shape[1] == 0:
        return {name: np.empty(0) for name in DERIVED}
    y = states
    flow = flow_at_c(y, eom.atmosphere)
    loads = eom.loads(y)
    hinge = eom.hinge_force(y, loads, eom.accelerations(y))
    shell = eom.vehicle.aeroshell
    r_x, r_z, q = shell.x_cm_m, shell.z_cm_m, y[2]
    aero = loads.aero_moment + _moment_about_cm(r_x, r_z, loads.aero_force)
    iad_force = _moment_about_cm(r_x, r_z, hinge)
    thrust = _moment_about_cm(r_x, r_z, loads.thrust_force)
    interface = loads.interface_moment + 0.0 * q
    return {
        "alpha_deg": flow.alpha_rad / DEG,
        "alpha_iad_deg": flow.alpha_iad_rad / DEG,
        "delta_theta_deg": (y[4] - y[5]) / DEG,
        "q_rate_deg_s": y[2] / DEG,
        "q_rate_iad_deg_s": y[3] / DEG,
        "theta_deg": y[4] / DEG,
        "theta_iad_deg": y[5] / DEG,
        "mach": flow.mach,
        "speed_m_s": flow.speed_m_s,
        "altitude_m": y[6].copy(),
        "downrange_m": y[7].copy(),
        "dynamic_pressure_pa": flow.dynamic_pressure_pa,
        "density_kg_m3": flow.density_kg_m3 + 0.0 * q,
        "flight_path_angle_deg": (y[4] - flow.alpha_rad) / DEG,
        "interface_moment_nm": interface,
        "moment_aero_cm_nm": aero,
        "moment_interface_cm_nm": interface,
        "moment_iad_force_cm_nm": iad_force,
        "moment_thrust_cm_nm": thrust,
        "moment_total_cm_nm": aero + interface + iad_force + thrust,
    }


@dataclass(frozen=True)
class Trajectory:
    """Time series of one case.

    Attributes
    ----------
    time_s, states
        Output times (N,) and states (8, N) in :data:`iadsim.dynamics.STATE_NAMES` order (20
        in :data:`iadsim.dynamics3d.STATE_NAMES_3D` order in 3-D, ``state_names``); the last
        column is the stopping point when a stop rule fired.
    derived
        Series of :data:`DERIVED` (degrees at this edge, SI otherwise).
    status
        'success' or 'failed'.
    termination
        One of :data:`iadsim.stop_rules.TERMINATIONS`.
    message
        The solver's message or the failure reason.
    nfev, njev, nlu
        Right-hand-side evaluations, Jacobian evaluations, LU decompositions.
    """

    case_name: str
    time_s: np.ndarray
    states: np.ndarray
    derived: dict = field(repr=False)
    status: str
    termination: str
    message: str
    nfev: int
    njev: int = 0
    nlu: int = 0
    state_names: tuple = STATE_NAMES

    @classmethod
    def failed(cls, case_name: str, reason: str, nfev: int,
               state_names: tuple = STATE_NAMES) -> "Trajectory":
        return cls(case_name=case_name, time_s=np.empty(0),
                   states=np.empty((len(state_names), 0)),
                   derived={name: np.empty(0) for name in derived_names(state_names)},
                   status="failed", termination="solver-failure", message=reason, nfev=nfev,
                   state_names=state_names)

    @property
    def three_d(self) -> bool:
        """Whether this is a run of the 3-D model."""
        return self.state_names != STATE_NAMES

    @property
    def ok(self) -> bool:
        return self.status == "success"

    def history(self) -> History:
        """The angle histories (grid samples plus the stopping point)."""
        return History(self.time_s, self.derived["alpha_deg"], self.derived["delta_theta_deg"])

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time_s":
            return self.time_s
        if name in self.state_names:
            return self.states[self.state_names.index(name)]
        return self.derived[name]

    @property
    def final_time_s(self) -> float:
        return float(self.time_s[-1]) if self.time_s.size else float("nan")

    @property
    def final_mach(self) -> float:
        return float(self.derived["mach"][-1]) if self.time_s.size else float("nan")

    def summary(self) -> str:
        """One line: status, termination reason, final time and Mach."""
        if not self.time_s.size:
            return f"{self.case_name}: {self.status} ({self.message})"
        line = (f"{self.case_name}: {self.status}, stopped by {self.termination} at "
                f"t = {self.final_time_s:.3f} s, Mach {self.final_mach:.3f}, "
                f"alpha {self.derived['alpha_deg'][-1]:+.3f} deg")
        return line if self.ok else f"{line} ({self.message})"
