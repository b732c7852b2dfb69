"""Integrator settings: :class:`SolverOptions` of the SciPy reference path
(:func:`iadsim.simulate`) and :class:`BackendOptions` of the batched JAX backend
(:mod:`iadsim.backends`), and the output grid both sample on.

Plain validated values (no solver is imported here), so the configuration layer can hold
them: a run configuration's ``[solver]`` table is a :class:`SolverOptions`, a sweep's
``[sweep.solver]`` a :class:`BackendOptions`.
"""

import math
from dataclasses import dataclass

import numpy as np

from iadsim import checks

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
        checks.integer_at_least("max_steps", self.max_steps, 10)


EXPLICIT = ("tsit5", "dopri5", "dopri8")
#: Stiff solvers: the Rosenbrock method of the backend, and diffrax's ESDIRK methods.
IMPLICIT = ("rodas4", "kvaerno3", "kvaerno4", "kvaerno5")
#: The implicit solvers that iterate Newton's method to ``rtol`` and ``atol`` (Rodas4 does not).
NEWTON = ("kvaerno3", "kvaerno4", "kvaerno5")
#: The absolute tolerances of :class:`BackendOptions`, by kind of state component.
ATOL_FIELDS = ("atol_angle_rad", "atol_rate_rad_s", "atol_speed_m_s", "atol_position_m")
SOLVERS = EXPLICIT + IMPLICIT + ("auto",)

@dataclass(frozen=True)
class BackendOptions:
    """Settings of the batched solver.

    Parameters
    ----------
    solver
        'auto': ``soft_solver`` for cases whose Jacobian spectral radius at t = 0 is below
        ``stiff_radius_per_s``, ``stiff_solver`` above; or one solver for every case.
    soft_solver, stiff_solver
        The two solvers of 'auto'.
    rtol
        Relative tolerance.
    atol_angle_rad, atol_rate_rad_s, atol_speed_m_s, atol_position_m
        Absolute tolerances by kind of state component: pitch angles; pitch rates; u, w;
        altitude and downrange.
    samples_per_s
        Rate of the output grid ``linspace(0, duration, ceil(duration * rate) + 1)`` -- the
        grid of the SciPy path's ``t_eval``.
    max_steps
        A case gives up (status 'failed', termination 'solver-failure') after this many
        steps in one output segment.
    min_step_s
        A case gives up the same way when its step size falls below this [s]: a step-size
        collapse.  A NaN in the state makes every step's error estimate infinite, so the
        step shrinks fivefold per rejection; this ends such a case after 9 rejected steps
        (measured) instead of ~420, when the step underflows.  1e-10 s is 1e5 times
        below the steps of kappa_hat = 1e8 with Tsit5.
    stiff_radius_per_s
        Threshold of 'auto' [1/s].  Tsit5 is stable up to |lambda| dt ~ 3.3, so its steps
        grow with the radius (~7 per second of flight per 1/s of radius), while Rodas4
        needs ~1100 per 20 s flight at any radius for ~2.5x the cost per step: explicit
        wins below ~200 1/s (measurements in docs/sweeps.md).
    stiff_radius_3d_per_s
        The same threshold for 3-D cases [1/s].  A 3-D Rodas4 step takes its 20-state
        Jacobian by differences: on 64 dispersed 3-D free flights of radius 200-400 1/s,
        Rodas4 took 813 steps at 3.2 ms a step, Tsit5 1,929 at 0.5 ms (2.62 s against
        0.98 s warm, and 64 s against 2 s to compile), so Tsit5 wins up to ~1000 1/s.
    implicit_pcoeff, implicit_icoeff
        PID step-size coefficients for the implicit solvers (PI control: with the default
        I controller Kvaerno5 rejected ~30 % of its steps on stiff free flights).

    Notes
    -----
    The defaults keep the largest |alpha| difference from the SciPy reference (LSODA,
    rtol 1e-8, atol 1e-10) below 5e-4 deg times the growth of the motion, max |alpha| /
    |alpha(0)| (at least 1), over the paper's map (tests/validation): 5e-4 deg where the
    motion decays; a growing oscillation carries the relative error along with its
    amplitude (1.4e-3 deg at kappa_hat 3, eta_hat 1, unstable C_mQ, free flight, which grows
    to the 30 deg stop).
    """

    solver: str = "auto"
    soft_solver: str = "tsit5"
    stiff_solver: str = "rodas4"
    rtol: float = 1e-6
    atol_angle_rad: float = 1e-7
    atol_rate_rad_s: float = 1e-6
    atol_speed_m_s: float = 1e-4
    atol_position_m: float = 1e-2
    samples_per_s: float = 200.0
    max_steps: int = 200_000
    min_step_s: float = 1e-10
    stiff_radius_per_s: float = 200.0
    stiff_radius_3d_per_s: float = 1000.0
    implicit_pcoeff: float = 0.3
    implicit_icoeff: float = 0.4

    def __post_init__(self) -> None:
        checks.one_of("solver", self.solver, SOLVERS)
        checks.one_of("soft_solver", self.soft_solver, EXPLICIT + IMPLICIT)
        checks.one_of("stiff_solver", self.stiff_solver, EXPLICIT + IMPLICIT)
        checks.in_range("rtol", self.rtol, 1e-13, 1e-2)
        for name in (*ATOL_FIELDS, "stiff_radius_per_s", "stiff_radius_3d_per_s"):
            checks.positive(name, getattr(self, name))
        checks.in_range("samples_per_s", self.samples_per_s, 1e-3, 1e5)
        checks.integer_at_least("max_steps", self.max_steps, 10)
        checks.in_range("min_step_s", self.min_step_s, 1e-300, 1.0)
        checks.in_range("implicit_pcoeff", self.implicit_pcoeff, 0.0, 1.0)
        checks.in_range("implicit_icoeff", self.implicit_icoeff, 0.0, 1.0)

    def atol_vector(self, state_names: tuple | None = None) -> np.ndarray:
        """Absolute tolerance per state component of a motion model, named by its
        ``state_names`` (default: the planar :data:`iadsim.dynamics.STATE_NAMES`).

        Each component takes the tolerance of its unit (:func:`state_kind`): speeds
        [m/s], rates [rad/s] (the hinge rates too), angles [rad] (the hinge rotation
        vector and the non-rolling roll angle too), positions [m]; the attitude
        quaternion's components (dimensionless) take ``atol_angle_rad / 2``, the error
        dq of a unit quaternion being a rotation of 2 |dq| rad: the 3-D attitude is held
        to the planar pitch angle's tolerance.
        """
        if state_names is None:
            return np.array([self.atol_speed_m_s, self.atol_speed_m_s, self.atol_rate_rad_s,
                             self.atol_rate_rad_s, self.atol_angle_rad, self.atol_angle_rad,
                             self.atol_position_m, self.atol_position_m])
        by_kind = {"speed": self.atol_speed_m_s, "rate": self.atol_rate_rad_s,
                   "angle": self.atol_angle_rad, "position": self.atol_position_m,
                   "quaternion": 0.5 * self.atol_angle_rad}
        return np.array([by_kind[state_kind(name)] for name in state_names])

    def solver_for(self, radius_per_s: float, motion: str = "planar") -> str:
        """The solver 'auto' picks for a case of this spectral radius and motion model."""
        if self.solver != "auto":
            return self.solver
        threshold = self.stiff_radius_3d_per_s if motion == "3d" else self.stiff_radius_per_s
        return self.stiff_solver if radius_per_s > threshold else self.soft_solver


def state_kind(name: str) -> str:
    """The kind of a state component by its name's unit suffix (``u_m_s``: speed,
    ``q_rad_s``: rate, ``theta_rad``: angle, ``altitude_m``: position, ``quat_0``:
    quaternion), for :meth:`BackendOptions.atol_vector`."""
    if name.startswith("quat_"):
        return "quaternion"
    for suffix, kind in (("_m_s", "speed"), ("_rad_s", "rate"), ("_rad", "angle"),
                         ("_m", "position")):
        if name.endswith(suffix):
            return kind
    raise ValueError(f"state {name!r} has no unit suffix (_m_s, _rad_s, _rad, _m)")


def output_times(duration_s: float, samples_per_s: float) -> np.ndarray:
    """The output grid: identical to the SciPy path's ``t_eval`` for the same rate."""
    samples = max(int(math.ceil(duration_s * samples_per_s)), 1)
    return np.linspace(0.0, duration_s, samples + 1)


