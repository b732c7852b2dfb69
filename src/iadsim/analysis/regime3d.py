"""Regimes of a 3-D run, from the aeroshell's total angle of attack alpha_T(t) and its
complex angle xi = beta_nr + i alpha_nr in the non-rolling frame (docs/theory-3d.md).

Windows (the planar rule, :mod:`iadsim.analysis.regime`, with alpha_T's peaks for the
zero crossings of alpha): alpha_T oscillates between |K1| - |K2| and |K1| + |K2| when two
epicyclic modes are present (every half-cycle in the planar limit, where alpha_T = |alpha|).
With k >= 4 interior local maxima m_1 < ... < m_k of alpha_T, the start window runs from
the first sample to m_2 and the end window from m_(k-2) to the last sample; with fewer,
they are the first and last quarter of the record's duration.  The amplitudes are the
largest alpha_T in each.

Regimes
-------
- ``divergent``: the run stopped on an angle limit and xi never went round the origin:
  its unwrapped phase moved by less than pi over the record (the planar limit's "alpha
  never changed sign": a planar oscillation through zero turns xi by pi);
- ``coning``: a steady alpha_T with a rotating plane: the run stopped on no angle limit
  and, over the last quarter of the record, alpha_T stays within
  :data:`CONING_SPREAD` of its mean, the mean is above :data:`CONING_MIN_DEG`, and xi
  turns by at least two revolutions (:data:`CONING_TURNS`) -- a single circular mode
  that neither grows nor decays (a limit cycle in 3-D, or a trim angle rolling with the
  body);
- ``stable``: otherwise, the end amplitude is below the start amplitude;
- ``dynamically-unstable``: otherwise (including a motion that grew through the limit
  while turning).
"""

import math
from dataclasses import dataclass

import numpy as np

from iadsim.stop_rules import ANGLE_STOPS

REGIMES_3D = ("divergent", "stable", "coning", "dynamically-unstable")
#: Largest (max - min) / mean of alpha_T over the last quarter of a coning motion.
CONING_SPREAD = 0.02
#: Smallest mean alpha_T of a coning motion [deg] (below it the motion has died out).
CONING_MIN_DEG = 1e-3
#: Fewest turns of the plane of alpha_T over the last quarter of a coning motion.
CONING_TURNS = 2.0


@dataclass(frozen=True)
class Regime3D:
    """The regime of one 3-D run and the measures it was decided on (degrees, seconds)."""

    regime: str
    start_amplitude_deg: float
    end_amplitude_deg: float
    turns: float  # revolutions of xi over the record (signed: positive counter-clockwise)
    coning_angle_deg: float  # mean alpha_T over the last quarter (NaN unless coning)
    coning_rate_deg_s: float  # turning rate of xi over it (NaN unless coning)


def _peaks(values: np.ndarray) -> np.ndarray:
    """Indices of the interior local maxima (a flat top counts once, at its start)."""
    rising = np.diff(values) > 0
    falling = np.diff(values) < 0
    return np.flatnonzero(rising[:-1] & falling[1:]) + 1


def _windows(time_s: np.ndarray, total_alpha_deg: np.ndarray) -> tuple[slice, slice]:
    peaks = _peaks(total_alpha_deg)
    if peaks.size >= 4:
        return slice(0, peaks[1] + 1), slice(peaks[-3], None)
    quarter = 0.25 * (time_s[-1] - time_s[0])
    first = int(np.searchsorted(time_s, time_s[0] + quarter, side="right"))
    last = int(np.searchsorted(time_s, time_s[-1] - quarter, side="left"))
    return slice(0, max(first, 1)), slice(min(last, time_s.size - 1), None)


def _phase(beta_nr_deg: np.ndarray, alpha_nr_deg: np.ndarray) -> np.ndarray:
    return np.unwrap(np.arctan2(alpha_nr_deg, beta_nr_deg))


def classify_3d(time_s, alpha_nr_deg, beta_nr_deg, total_alpha_deg,
                termination: str) -> Regime3D:
    """The regime of a 3-D record (module docstring); NaN-free series of equal length."""
    time_s, total = np.asarray(time_s, float), np.asarray(total_alpha_deg, float)
    phase = _phase(np.asarray(beta_nr_deg, float), np.asarray(alpha_nr_deg, float))
    turns = float(phase[-1] - phase[0]) / (2.0 * math.pi)
    start, end = _windows(time_s, total)
    start_amp, end_amp = float(np.max(total[start])), float(np.max(total[end]))
    nan = float("nan")
    if termination in ANGLE_STOPS:
        regime = "divergent" if abs(turns) < 0.5 else "dynamically-unstable"
        return Regime3D(regime, start_amp, end_amp, turns, nan, nan)
    quarter = time_s >= time_s[-1] - 0.25 * (time_s[-1] - time_s[0])
    tail, tail_phase, tail_time = total[quarter], phase[quarter], time_s[quarter]
    mean = float(np.mean(tail))
    tail_turns = float(tail_phase[-1] - tail_phase[0]) / (2.0 * math.pi)
    if (mean > CONING_MIN_DEG and float(np.ptp(tail)) <= CONING_SPREAD * mean
            and abs(tail_turns) >= CONING_TURNS):
        rate = math.degrees(float(tail_phase[-1] - tail_phase[0])
                            / float(tail_time[-1] - tail_time[0]))
        return Regime3D("coning", start_amp, end_amp, turns, mean, rate)
    regime = "stable" if end_amp < start_amp else "dynamically-unstable"
    return Regime3D(regime, start_amp, end_amp, turns, nan, nan)


def classify_trajectory_3d(trajectory) -> Regime3D:
    """:func:`classify_3d` of a 3-D :class:`iadsim.Trajectory`."""
    d = trajectory.derived
    return classify_3d(trajectory.time_s, d["alpha_nr_deg"], d["beta_nr_deg"],
                       d["total_alpha_deg"], trajectory.termination)
