"""What the batched backend needs to know of a motion model: the series it keeps on the
output grid, written once with an array namespace ``xp`` (inside the compiled program with
``jax.numpy``, on the host with ``numpy`` for the initial and the stopping point).

The motion model is told by its equations' ``state_names``: the planar
:class:`iadsim.dynamics.EquationsOfMotion` (8 states) or the 3-D
:class:`iadsim.dynamics3d.EquationsOfMotion3D` (20 states).  Its state size and its
absolute tolerances come from the same names (:meth:`BackendOptions.atol_vector
<iadsim.solver_options.BackendOptions.atol_vector>`).

Planar: alpha and Delta theta = theta - theta' (the grid's expressions and the host's are
those the backend has always used, so a planar batch is computed by the same program and
gives the same bits).  3-D: alpha, Delta theta (= phi_y), beta, Delta psi (= phi_z), the
total angle of attack alpha_T and the non-rolling frame's alpha_nr, beta_nr -- what the
3-D regime (:func:`iadsim.analysis.regime3d.classify_3d`) and a sweep's summaries read;
the formulas are those of :mod:`iadsim.outputs3d`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from iadsim.constants import DEG
from iadsim.dynamics import STATE_NAMES
from iadsim.dynamics3d import HINGE, ROLL_NR, STATE_NAMES_3D, VELOCITY, total_alpha

#: Series kept on the grid by a planar batch [deg].
PLANAR_SERIES = ("alpha_deg", "delta_theta_deg")
#: Series kept on the grid by a 3-D batch [deg] (:data:`iadsim.outputs3d.DERIVED_3D` names).
SERIES_3D = ("alpha_deg", "delta_theta_deg", "beta_deg", "delta_psi_deg", "total_alpha_deg",
             "alpha_nr_deg", "beta_nr_deg")


def _planar_grid(y, xp):
    return xp.arctan2(y[1], y[0]) / DEG, (y[4] - y[5]) / DEG


def _planar_rows(y):
    """The planar series at states ``y`` (n, 8) with the host's expressions of old."""
    return (np.degrees(np.arctan2(y[:, 1], y[:, 0])), np.degrees(y[:, 4] - y[:, 5]))


def _planar_point(y):
    """The planar series at one stopping state (Python floats, as before)."""
    return (math.degrees(math.atan2(y[1], y[0])), math.degrees(y[4] - y[5]))


def angles_3d(y, xp=np) -> tuple:
    """:data:`SERIES_3D` at state ``y`` (indexable by component: a (20,) vector or the
    transposed states (20, n)) [deg]."""
    u, v, w = (y[i] for i in range(VELOCITY.start, VELOCITY.stop))
    speed = xp.sqrt(u * u + v * v + w * w)
    roll = y[ROLL_NR]
    cos_r, sin_r = xp.cos(roll), xp.sin(roll)
    v_nr, w_nr = v * cos_r - w * sin_r, v * sin_r + w * cos_r  # outputs3d._non_rolling
    return (
        xp.arctan2(w, u) / DEG,
        y[HINGE.start + 1] / DEG,
        xp.arcsin(xp.clip(v / speed, -1.0, 1.0)) / DEG,
        y[HINGE.start + 2] / DEG,
        total_alpha((u, v, w), xp) / DEG,
        xp.arctan2(w_nr, u) / DEG,
        xp.arcsin(xp.clip(v_nr / speed, -1.0, 1.0)) / DEG,
    )


@dataclass(frozen=True)
class Motion:
    """A motion model as the backend sees it.

    Attributes
    ----------
    name
        "planar" or "3d" (:data:`iadsim.case.MOTIONS`).
    state_names
        Its states, in order.
    series
        Names of the series kept on the grid, in the program's output order; the first is
        alpha (a NaN there marks a case that stopped).
    """

    name: str
    state_names: tuple
    series: tuple

    @property
    def size(self) -> int:
        return len(self.state_names)

    @property
    def altitude_index(self) -> int:
        return self.state_names.index("altitude_m")

    def on_grid(self, y, xp):
        """The series at one state inside the compiled program (a tuple of scalars)."""
        if self.name == "planar":
            return _planar_grid(y, xp)
        return angles_3d(y, xp)

    def at_rows(self, states) -> dict:
        """The series at states (n, size) on the host: {name: (n,)}."""
        states = np.asarray(states, dtype=float)
        if self.name == "planar":
            return dict(zip(self.series, _planar_rows(states), strict=True))
        with np.errstate(invalid="ignore", divide="ignore"):  # a failed case's NaN state
            return dict(zip(self.series, angles_3d(states.T), strict=True))

    def at_point(self, y) -> dict:
        """The series at one state on the host: {name: float}."""
        if self.name == "planar":
            return dict(zip(self.series, _planar_point(y), strict=True))
        with np.errstate(invalid="ignore", divide="ignore"):
            values = angles_3d(np.asarray(y, dtype=float))
        return {name: float(value) for name, value in zip(self.series, values, strict=True)}


PLANAR = Motion("planar", STATE_NAMES, PLANAR_SERIES)
THREE_D = Motion("3d", STATE_NAMES_3D, SERIES_3D)
_BY_STATES = {PLANAR.state_names: PLANAR, THREE_D.state_names: THREE_D}


def motion_of(eom) -> Motion:
    """The :class:`Motion` of an equations-of-motion object (by its ``state_names``; a
    batched pytree keeps its class, hence its names)."""
    return _BY_STATES[tuple(type(eom).state_names)]


__all__ = ["PLANAR", "PLANAR_SERIES", "SERIES_3D", "THREE_D", "Motion", "angles_3d",
           "motion_of"]
