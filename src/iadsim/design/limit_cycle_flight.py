"""Limit-cycle amplitude along a free flight: quasi-steady at frozen points, and the energy
method with the decelerating-flight term, beside the simulated envelope.

Quasi-steady: at each frozen point (flight condition frozen, alpha = Q = 0, as
:func:`iadsim.analysis.modes.frozen_modes_along`), the roots of B(A) = 0
(:mod:`iadsim.design.limit_cycle`).

Energy method (after Schoenenberger & Queen, RTO-MP-AVT-152, 2008): averaged over a cycle
of alpha = A cos psi with alpha'' + f1_eff(A) alpha' + f2(t) alpha = 0 and f2 = omega^2
proportional to the dynamic pressure q, the energy E = (alpha'^2 + f2 alpha^2) / 2 obeys
dE/dt = -f1_eff <alpha'^2> + f2' <alpha^2> / 2, whence

    dA/dt = A [B(A, t) - (1/4) d ln q / dt],

B(A, t) = -f1_eff / 2 the frozen decay rate at amplitude A (here the least-damped
eigenvalue's real part with the describing-function C_mQ), and the second term the growth
of the amplitude as q falls (the (q0/q)^(1/4) factor of docs/theory.md D8).  Its
equilibrium is B(A) = (1/4) d ln q / dt, not B(A) = 0: in a decelerating flight the
amplitude settles above the quasi-steady one.  The amplitude history is integrated from
the simulated envelope's first peak, B interpolated linearly in time between frozen points.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy import integrate

from iadsim import checks
from iadsim.analysis.modes import every_indices
from iadsim.analysis.regime import oscillation_peaks
from iadsim.design.affine import require_planar
from iadsim.design.limit_cycle import (
    DEFAULT_MAX_AMPLITUDE_DEG,
    DEFAULT_SCAN_POINTS,
    aero_of,
    damping_affine,
    decay_at,
    limit_cycles,
)
from iadsim.errors import InputError
from iadsim.simulate import simulate

#: Frozen points every this many seconds unless told.
DEFAULT_EVERY_S = 1.0


@dataclass(frozen=True)
class FlightPoint:
    """One frozen point: its limit cycles, the energy-method amplitude and the simulated
    envelope there."""

    time_s: float
    mach: float
    answer: object  # LimitCycleAnswer
    log_q_rate_per_s: float  # d ln q / dt
    energy_amplitude_rad: float
    simulated_envelope_rad: float

    def as_dict(self) -> dict:
        cycles = [c.as_dict() for c in self.answer.cycles]
        return {"time_s": self.time_s, "mach": self.mach, "limit_cycles": cycles,
                "linear_decay_per_s": self.answer.linear_decay_per_s,
                "dlnq_dt_per_s": self.log_q_rate_per_s,
                "energy_amplitude_deg": math.degrees(self.energy_amplitude_rad),
                "simulated_envelope_deg": math.degrees(self.simulated_envelope_rad)}


def _frozen_state(y):
    speed = float(math.hypot(y[0], y[1]))
    path = float(y[4] - math.atan2(y[1], y[0]))
    return np.array([speed, 0.0, 0.0, 0.0, path, path, y[6], y[7]])


def simulated_envelope(trajectory):
    """(times, |alpha| peaks) of the simulated aeroshell angle of attack [s, rad]."""
    alpha = np.arctan2(trajectory.states[1], trajectory.states[0])
    peaks = oscillation_peaks(trajectory.time_s, np.degrees(alpha))
    times, values = (np.asarray(p, dtype=float) for p in peaks)
    return times, np.radians(np.abs(values))


def along_flight(vehicle, environment, case, solver=None, every_s: float = DEFAULT_EVERY_S,
                 max_amplitude_deg: float = DEFAULT_MAX_AMPLITUDE_DEG,
                 points: int = DEFAULT_SCAN_POINTS) -> list[FlightPoint]:
    """The limit-cycle amplitudes along the simulated flight (module docstring)."""
    require_planar(case)
    checks.positive("every", every_s)
    trajectory = simulate(vehicle, environment, case, solver)
    if not trajectory.ok or trajectory.time_s.size < 2:
        raise InputError("case", "fly (the simulation of the flight failed)",
                         trajectory.message)
    time = trajectory.time_s
    chosen = list(dict.fromkeys(every_indices(time, every_s)))
    if len(chosen) < 2:
        raise InputError("every", "leave at least two frozen points in the flight", every_s)
    aero = aero_of(vehicle)
    affines, answers = [], []
    for index in chosen:
        mach = float(trajectory.derived["mach"][index])
        affine = damping_affine(vehicle, environment, case, _frozen_state(
            trajectory.states[:, index]), f"t = {time[index]:.4g} s (Mach {mach:.3g})")
        affines.append(affine)
        answers.append(limit_cycles(affine, aero, max_amplitude_deg, points))
    frozen_t = time[chosen]
    log_q = np.log(trajectory.derived["dynamic_pressure_pa"])
    log_q_rate = np.interp(frozen_t, time, np.gradient(log_q, time))
    peak_t, peak_a = simulated_envelope(trajectory)
    if peak_t.size == 0:
        raise InputError("case", "oscillate (the simulated alpha has no peak)", "no peaks")

    def growth(t, amplitude):
        k = int(np.clip(np.searchsorted(frozen_t, t) - 1, 0, len(frozen_t) - 2))
        weight = float(np.clip((t - frozen_t[k]) / (frozen_t[k + 1] - frozen_t[k]), 0.0, 1.0))
        a = max(float(amplitude[0]), 1e-9)
        decay = ((1.0 - weight) * decay_at(affines[k], aero, a).decay_per_s
                 + weight * decay_at(affines[k + 1], aero, a).decay_per_s)
        rate = (1.0 - weight) * log_q_rate[k] + weight * log_q_rate[k + 1]
        return [a * (decay - 0.25 * rate)]

    start = float(peak_t[0])
    energy = np.full(frozen_t.shape, math.nan)
    later = frozen_t >= start
    if later.any():
        solution = integrate.solve_ivp(growth, (start, float(frozen_t[-1])), [peak_a[0]],
                                       t_eval=frozen_t[later], rtol=1e-8, atol=1e-12)
        if solution.success:
            energy[later] = solution.y[0]
    envelope = np.interp(frozen_t, peak_t, peak_a, left=math.nan, right=math.nan)
    return [FlightPoint(float(frozen_t[i]), answers[i].mach, answers[i], float(log_q_rate[i]),
                        float(energy[i]), float(envelope[i])) for i in range(len(chosen))]
