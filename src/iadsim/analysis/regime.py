"""Free-flight stability regimes of the aeroshell angle of attack (paper Sec. III.C,
docs/theory.md D7), from a precisely defined oscillation-amplitude measure.

Amplitude measure (also in docs/analysis.md)
--------------------------------------------
Zero crossings of alpha split the record into half-cycles (a crossing is a sign change
between consecutive samples; exact zeros take the sign of the sample before).  With k >= 4
crossings c_1 < ... < c_k:

- start amplitude = max |alpha| over the first cycle: from the first sample up to c_2;
- end amplitude = max |alpha| from c_(k-2) to the last sample: the last two complete
  half-cycles plus the trailing partial one (so an oscillation stopped while growing
  through the angle limit is measured at the stop).

With fewer than 4 crossings there are not two separate cycles; the windows are then the
first and last quarter of the record's duration.  The windows never overlap.

Regimes
-------
- ``divergent``: the run stopped on the angle limit (termination ``alpha`` or
  ``alpha_iad``) and alpha never changed sign (driven past the limit by the offset IAD drag
  without oscillating about zero);
- ``stable`` (statically and dynamically stable): end amplitude < start amplitude;
- ``dynamically-unstable`` (statically stable, dynamically unstable): otherwise,
  including an oscillation that grew through the angle limit (the stop reason is kept in
  ``termination``).
"""

import math
from dataclasses import dataclass

import numpy as np

from iadsim import checks
from iadsim.errors import InputError
from iadsim.stop_rules import ANGLE_STOPS, COMPLETED

REGIMES = ("divergent", "stable", "dynamically-unstable")

#: Zero crossings needed for cycle windows (two separate cycles); fewer: quarter windows.
MIN_CROSSINGS = 4
FALLBACK_WINDOW_FRACTION = 0.25


@dataclass(frozen=True)
class RegimeResult:
    """Regime of one run and the amplitudes it was decided on.

    Attributes
    ----------
    regime
        One of :data:`REGIMES`.
    start_amplitude_deg, end_amplitude_deg
        The amplitude measure of the module docstring [deg].
    crossed_zero
        Whether alpha changed sign anywhere in the record.
    termination
        The run's stop reason, kept alongside the regime.
    explanation
        One sentence: the rule that decided.
    zero_crossings
        Number of sign changes of alpha.
    start_window_s, end_window_s
        (first, last) time of the samples each amplitude was taken over.
    """

    regime: str
    start_amplitude_deg: float
    end_amplitude_deg: float
    crossed_zero: bool
    termination: str
    explanation: str
    zero_crossings: int
    start_window_s: tuple
    end_window_s: tuple

    @property
    def amplitude_ratio(self) -> float:
        return self.end_amplitude_deg / self.start_amplitude_deg \
            if self.start_amplitude_deg > 0 else math.inf

    def as_dict(self) -> dict:
        return {"regime": self.regime, "start_amplitude_deg": self.start_amplitude_deg,
                "end_amplitude_deg": self.end_amplitude_deg,
                "amplitude_ratio": self.amplitude_ratio, "crossed_zero": self.crossed_zero,
                "termination": self.termination, "zero_crossings": self.zero_crossings,
                "start_window_s": list(self.start_window_s),
                "end_window_s": list(self.end_window_s), "explanation": self.explanation}


def _arrays(time_s, alpha_deg, minimum: int = 3) -> tuple[np.ndarray, np.ndarray]:
    time = np.asarray(time_s, dtype=float)
    alpha = np.asarray(alpha_deg, dtype=float)
    if time.ndim != 1 or alpha.shape != time.shape:
        raise InputError("alpha_deg", "be 1-D and as long as time_s",
                         f"shapes {alpha.shape} and {time.shape}")
    if time.size < minimum:
        raise InputError("time_s", f"hold at least {minimum} samples", time.size)
    if not (np.all(np.isfinite(time)) and np.all(np.isfinite(alpha))):
        raise InputError("alpha_deg", "be finite everywhere (with time_s)", "non-finite values")
    if np.any(np.diff(time) <= 0.0):
        raise InputError("time_s", "be strictly increasing", "non-increasing samples")
    return time, alpha


def zero_crossings(alpha_deg) -> np.ndarray:
    """Indices i where alpha changes sign between samples i and i + 1.

    An exact zero takes the sign of the sample before it (the first sample's sign is
    taken from the first non-zero sample).
    """
    sign = np.sign(np.asarray(alpha_deg, dtype=float))
    nonzero = np.flatnonzero(sign)
    if nonzero.size == 0:
        return np.empty(0, dtype=int)
    sign[: nonzero[0]] = sign[nonzero[0]]
    for index in np.flatnonzero(sign == 0):  # carry the previous sign over exact zeros
        sign[index] = sign[index - 1]
    return np.flatnonzero(sign[1:] != sign[:-1])


def oscillation_peaks(time_s, alpha_deg) -> tuple[np.ndarray, np.ndarray]:
    """Interior extrema of alpha, refined by a parabola through the three samples.

    Returns
    -------
    (times [s], signed peak values [deg]); the parabola makes a 200 /s record of a 0.5 s
    oscillation accurate to ~1e-6 of the amplitude.
    """
    time, alpha = _arrays(time_s, alpha_deg)
    slope = np.diff(alpha)
    index = np.flatnonzero(slope[:-1] * slope[1:] < 0.0) + 1
    t0, t1, t2 = time[index - 1], time[index], time[index + 1]
    a0, a1, a2 = alpha[index - 1], alpha[index], alpha[index + 1]
    # Parabola through three (possibly unequally spaced) points: vertex.
    d01, d12 = (a1 - a0) / (t1 - t0), (a2 - a1) / (t2 - t1)
    curvature = (d12 - d01) / (t2 - t0)
    ok = curvature != 0.0
    vertex = np.where(ok, 0.5 * (t0 + t1) - d01 / np.where(ok, 2 * curvature, 1.0), t1)
    vertex = np.clip(vertex, t0, t2)
    value = a1 + d01 * (vertex - t1) + curvature * (vertex - t0) * (vertex - t1)
    return vertex, np.where(ok, value, a1)


def amplitude_windows(time_s, alpha_deg):
    """(start slice, end slice, crossings) of the amplitude measure (module docstring)."""
    time, alpha = _arrays(time_s, alpha_deg)
    crossings = zero_crossings(alpha)
    if crossings.size >= MIN_CROSSINGS:
        start = slice(0, crossings[1] + 1)
        end = slice(crossings[-3] + 1, time.size)
    else:
        span = time[-1] - time[0]
        first = int(np.searchsorted(time, time[0] + FALLBACK_WINDOW_FRACTION * span, "right"))
        last = int(np.searchsorted(time, time[-1] - FALLBACK_WINDOW_FRACTION * span, "left"))
        start, end = slice(0, max(first, 1)), slice(min(last, time.size - 1), time.size)
    return start, end, crossings


def classify_regime(time_s, alpha_deg, termination: str) -> RegimeResult:
    """Free-flight regime of an aeroshell angle-of-attack history.

    Parameters
    ----------
    time_s, alpha_deg
        The record [s], [deg] (at least 3 samples, finite, time increasing).
    termination
        The run's stop reason: 'mach', 'alpha', 'alpha_iad' or 'duration'.  A failed run
        ('solver-failure') has no regime.

    Returns
    -------
    RegimeResult
        See the module docstring for the amplitude measure and the rules.
    """
    checks.one_of("termination", termination, COMPLETED)
    time, alpha = _arrays(time_s, alpha_deg)
    start, end, crossings = amplitude_windows(time, alpha)
    magnitude = np.abs(alpha)
    start_amplitude = float(magnitude[start].max())
    end_amplitude = float(magnitude[end].max())
    crossed = bool(crossings.size)
    windows = ((float(time[start][0]), float(time[start][-1])),
               (float(time[end][0]), float(time[end][-1])))
    if termination in ANGLE_STOPS and not crossed:
        regime = "divergent"
        why = (f"stopped on the angle limit ({termination}) without alpha changing sign: "
               "driven past the limit, not oscillating about zero")
    elif end_amplitude < start_amplitude:
        regime = "stable"
        why = (f"oscillation about zero decays: end amplitude {end_amplitude:.4g} deg < "
               f"start {start_amplitude:.4g} deg")
    else:
        regime = "dynamically-unstable"
        why = (f"oscillation about zero grows: end amplitude {end_amplitude:.4g} deg >= "
               f"start {start_amplitude:.4g} deg")
        if termination in ANGLE_STOPS:
            why += f"; it grew through the angle limit (stop: {termination})"
    return RegimeResult(regime=regime, start_amplitude_deg=start_amplitude,
                        end_amplitude_deg=end_amplitude, crossed_zero=crossed,
                        termination=termination, explanation=why,
                        zero_crossings=int(crossings.size), start_window_s=windows[0],
                        end_window_s=windows[1])
