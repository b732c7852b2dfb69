"""Reference points of a design question: the trim, or frozen points of a simulated flight.

A constant-velocity case (virtual thrust) is linearised at its trim.  Any other case is
simulated with the run's interface and frozen at chosen times (the flight condition --
speed, altitude, flight-path angle -- held, alpha = Q = Q' = Delta theta = 0), as
:func:`iadsim.analysis.modes.frozen_modes_along` does.  kappa_hat and eta_hat keep the
case's initial q_inf,0 as reference (eq 25) at every frozen point.
"""

import math

import numpy as np

from iadsim import checks
from iadsim.analysis.modes import every_indices, trim_state
from iadsim.design.affine import AffineJacobian, affine_jacobian, require_planar
from iadsim.design.spectrum import Margin, spectrum
from iadsim.errors import InputError
from iadsim.simulate import simulate

#: Default spacing of frozen points along a flight [s].
DEFAULT_EVERY_S = 1.0


def is_trimmed(case) -> bool:
    """Whether the case has an exact trim (the constant-velocity experiment)."""
    return bool(case.virtual_thrust)


def trim_reference(vehicle, environment, case) -> AffineJacobian:
    return affine_jacobian(vehicle, environment, case, trim_state(environment, case), "trim")


def flight_references(vehicle, environment, case, solver=None, times_s=None,
                      every_s: float | None = None) -> list[AffineJacobian]:
    """Frozen points of the simulated flight, at ``times_s`` or every ``every_s`` seconds.

    Raises
    ------
    InputError
        When the simulation fails or a requested time lies outside the flight.
    """
    require_planar(case)
    trajectory = simulate(vehicle, environment, case, solver)
    if not trajectory.ok or trajectory.time_s.size < 2:
        raise InputError("case", "fly (the simulation of the flight failed)",
                         trajectory.message)
    time = trajectory.time_s
    if times_s is not None:
        chosen = []
        for t in times_s:
            checks.in_range("times", t, float(time[0]), float(time[-1]))
            chosen.append(int(np.argmin(np.abs(time - t))))
    else:
        step = checks.positive("every", DEFAULT_EVERY_S if every_s is None else every_s)
        chosen = every_indices(time, step)
    references = []
    for index in dict.fromkeys(chosen):
        y = trajectory.states[:, index]
        speed = float(math.hypot(y[0], y[1]))
        path = float(y[4] - math.atan2(y[1], y[0]))
        reference = np.array([speed, 0.0, 0.0, 0.0, path, path, y[6], y[7]])
        mach = float(trajectory.derived["mach"][index])
        label = f"t = {time[index]:.4g} s (Mach {mach:.3g}, h = {y[6] / 1e3:.3g} km)"
        references.append(affine_jacobian(vehicle, environment, case, reference, label))
    return references


def least_stable(references, margin: Margin, kappa_hat: float,
                 eta_hat: float) -> AffineJacobian:
    """The reference whose least-damped oscillatory mode has the largest margin excess."""
    def excess(affine):
        point = spectrum(affine, kappa_hat, eta_hat)
        index = point.least_damped(margin)
        return -math.inf if index is None else margin.excess(complex(point.values[index]))
    return max(references, key=excess)
