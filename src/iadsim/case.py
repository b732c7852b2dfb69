"""A case: initial state, stopping rules, and the switches of the paper's two experiments."""

import math
from dataclasses import dataclass

import numpy as np

from iadsim import checks
from iadsim.constants import DEG
from iadsim.errors import InputError

#: The initial conditions only the 3-D model has.
THREE_D_INITIAL = ("beta_deg", "p_deg_s", "r_deg_s", "delta_psi_deg", "phi_deg")
#: The motion models: the paper's planar 4-DOF one and the 3-D one (docs/theory-3d.md).
MOTIONS = ("planar", "3d")


@dataclass(frozen=True)
class InitialState:
    """Initial conditions (paper Tables 3 and 4); angles in degrees at this edge.

    ``alpha_deg`` is the aeroshell angle of attack; the IAD's is alpha - delta_theta.
    The flight-path angle is theta - alpha (docs/theory.md D1).

    The 3-D model (``Case.motion = "3d"``) also reads the sideslip ``beta_deg``, the body
    roll and yaw rates ``p_deg_s``, ``r_deg_s``, the relative yaw deflection
    ``delta_psi_deg`` (psi - psi', as delta_theta is theta - theta') and the roll angle
    ``phi_deg``; a planar case requires them to be 0.
    """

    mach: float
    alpha_deg: float
    theta_deg: float
    delta_theta_deg: float
    altitude_m: float
    q_deg_s: float = 0.0
    q_iad_deg_s: float = 0.0
    beta_deg: float = 0.0
    p_deg_s: float = 0.0
    r_deg_s: float = 0.0
    delta_psi_deg: float = 0.0
    phi_deg: float = 0.0

    def __post_init__(self) -> None:
        checks.positive("mach", self.mach)
        checks.in_range("alpha_deg", self.alpha_deg, -89.0, 89.0)
        checks.in_range("theta_deg", self.theta_deg, -180.0, 180.0)
        checks.in_range("delta_theta_deg", self.delta_theta_deg, -89.0, 89.0)
        checks.finite("altitude_m", self.altitude_m)
        checks.finite("q_deg_s", self.q_deg_s)
        checks.finite("q_iad_deg_s", self.q_iad_deg_s)
        checks.in_range("beta_deg", self.beta_deg, -89.0, 89.0)
        checks.finite("p_deg_s", self.p_deg_s)
        checks.finite("r_deg_s", self.r_deg_s)
        checks.in_range("delta_psi_deg", self.delta_psi_deg, -89.0, 89.0)
        checks.in_range("phi_deg", self.phi_deg, -180.0, 180.0)

    @property
    def three_d_fields(self) -> tuple[str, ...]:
        """The 3-D initial conditions that are not zero (a planar case has none)."""
        return tuple(name for name in THREE_D_INITIAL if getattr(self, name) != 0.0)

    def total_alpha_deg(self) -> float:
        """The initial total angle of attack of the aeroshell, from alpha and beta."""
        a, b = math.radians(self.alpha_deg), math.radians(self.beta_deg)
        return math.degrees(math.acos(max(-1.0, min(1.0, math.cos(a) * math.cos(b)))))


@dataclass(frozen=True)
class Case:
    """What to fly and when to stop.

    Parameters
    ----------
    name
        Label written to outputs.
    initial
        Initial state.
    duration_s
        Longest simulated time.
    stop_mach
        Stop when the flight Mach number falls to this value (None: no Mach stop).
    max_abs_alpha_deg
        Stop when |alpha| or |alpha'| reaches this value (None: no angle stop).
    gravity
        Whether gravity acts.
    virtual_thrust
        Apply at C on each body a thrust cancelling that body's aerodynamic drag
        (docs/theory.md D6, constant-velocity case).
    motion
        "planar" (the paper's 4-DOF model, the default) or "3d" (docs/theory-3d.md); in 3-D
        the angle stop reads the total angle of attack.
    """

    name: str
    initial: InitialState
    duration_s: float
    stop_mach: float | None
    max_abs_alpha_deg: float | None
    gravity: bool
    virtual_thrust: bool
    motion: str = "planar"

    def __post_init__(self) -> None:
        if not isinstance(self.initial, InitialState):
            raise InputError("initial", "be an InitialState", type(self.initial).__name__)
        checks.one_of("motion", self.motion, MOTIONS)
        if self.motion == "planar" and self.initial.three_d_fields:
            name = self.initial.three_d_fields[0]
            raise InputError(f"initial.{name}", 'be 0 in a planar case (set case.motion = '
                             '"3d" for sideslip, roll, yaw rate or roll angle)',
                             getattr(self.initial, name))
        checks.positive("duration_s", self.duration_s)
        if self.stop_mach is not None:
            checks.positive("stop_mach", self.stop_mach)
            if self.stop_mach >= self.initial.mach:
                raise InputError("stop_mach", f"be below the initial Mach {self.initial.mach}",
                                 self.stop_mach)
        if self.max_abs_alpha_deg is not None:
            checks.in_range("max_abs_alpha_deg", self.max_abs_alpha_deg, 0.0, 90.0)
            largest = max(abs(self.initial.alpha_deg),
                          abs(self.initial.alpha_deg - self.initial.delta_theta_deg))
            if self.motion == "3d":
                largest = max(largest, self.initial.total_alpha_deg())
            if largest >= self.max_abs_alpha_deg:
                raise InputError("max_abs_alpha_deg",
                                 f"exceed the initial |alpha|, |alpha'| = {largest}",
                                 self.max_abs_alpha_deg)
        for name in ("gravity", "virtual_thrust"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(name, "be true or false", getattr(self, name))


def initial_state_vector(initial: InitialState, speed_of_sound_m_s: float) -> np.ndarray:
    """State (u, w, Q, Q', theta, theta', h, X) at t = 0 [SI]."""
    speed = initial.mach * speed_of_sound_m_s
    alpha = initial.alpha_deg * DEG
    theta = initial.theta_deg * DEG
    return np.array([
        speed * math.cos(alpha),
        speed * math.sin(alpha),
        initial.q_deg_s * DEG,
        initial.q_iad_deg_s * DEG,
        theta,
        theta - initial.delta_theta_deg * DEG,
        initial.altitude_m,
        0.0,
    ])
