"""The oscillation of a sampled angle-of-attack record: the checked arrays, its zero crossings
and its extrema -- what the regime's amplitude measure (:mod:`iadsim.analysis.regime`) and
the envelope's growth rate (:mod:`iadsim.analysis.growth`) are read from."""

import numpy as np

from iadsim.errors import InputError


def checked_record(time_s, alpha_deg, minimum: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """(time [s], alpha [deg]) as float arrays; ``InputError`` unless both are 1-D of one
    length, at least ``minimum`` samples, finite, and time strictly increasing."""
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
    time, alpha = checked_record(time_s, alpha_deg)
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
