"""A decimated time history per sweep case: alpha(t) and Delta theta(t), small enough to keep
with the sweep and to embed in an interactive report.

The run's output grid (``samples_per_s``, 200/s by default: 1000 points for a 5 s
constant-velocity run, up to 40 000 for a 200 s free flight) is cut into
:data:`BUCKETS` equal spans of samples; each span keeps its first sample and the samples
where alpha and Delta theta reach their minimum and maximum, in time order (a min/max
decimation: the envelope of an oscillation survives however many periods a span holds).
The last sample (where the run stopped) is always kept.  A case has at most
:data:`SAMPLES` points; the rest of its row is NaN.  Values are stored as float32.
"""

from __future__ import annotations

import numpy as np

#: Spans of the output grid per case.
BUCKETS = 6
#: Points kept per span: its first sample, min and max of alpha, min and max of Delta theta.
PER_BUCKET = 5
#: Points per case (the last sample of the run is one more).
SAMPLES = BUCKETS * PER_BUCKET + 1
#: The dataset dimension of the samples.
DIMENSION = "sample"

#: name -> (units, long name) of the history variables.
VARIABLES = {
    "history_time_s": ("s", "time of each sample of the decimated history (NaN-padded after "
                            "the run's last sample)"),
    "history_alpha_deg": ("deg", "aeroshell angle of attack alpha at history_time_s (min/max "
                                 "decimation of the output grid)"),
    "history_delta_theta_deg": ("deg", "pitch difference theta - theta' (aeroshell minus IAD) "
                                       "at history_time_s"),
}


def decimate(time_s, alpha_deg, delta_theta_deg, buckets: int = BUCKETS) -> np.ndarray:
    """Indices of the samples kept (sorted): per span its first sample and the extremes of
    both series, plus the last sample."""
    time_s = np.asarray(time_s)
    size = time_s.size
    if size == 0:
        return np.empty(0, dtype=np.int64)
    edges = np.linspace(0, size, min(buckets, size) + 1).round().astype(np.int64)
    keep = [size - 1]
    for start, stop in zip(edges[:-1], edges[1:], strict=True):
        if stop <= start:
            continue
        keep.append(start)
        for values in (alpha_deg, delta_theta_deg):
            span = np.asarray(values[start:stop], dtype=float)
            if np.isfinite(span).any():
                keep += [start + int(np.nanargmin(span)), start + int(np.nanargmax(span))]
    return np.unique(np.asarray(keep, dtype=np.int64))


def empty(size: int) -> dict[str, np.ndarray]:
    """NaN arrays (size, :data:`SAMPLES`) of every history variable."""
    return {name: np.full((size, SAMPLES), np.nan, dtype=np.float32) for name in VARIABLES}


def fill(out: dict, row: int, time_s, alpha_deg, delta_theta_deg) -> None:
    """Decimate one case's series into row ``row`` of ``out`` (from :func:`empty`)."""
    keep = decimate(time_s, alpha_deg, delta_theta_deg)
    for name, values in (("history_time_s", time_s), ("history_alpha_deg", alpha_deg),
                         ("history_delta_theta_deg", delta_theta_deg)):
        out[name][row, :keep.size] = np.asarray(values, dtype=float)[keep]


def scatter(arrays: dict, part: dict, where) -> None:
    """Copy a stored chunk's histories into the sweep's arrays at rows ``where`` (chunks
    stored before histories were kept have none: their rows stay NaN)."""
    for name in arrays:
        if name in part:
            arrays[name][where] = part[name]


def dataset_variables(arrays: dict, shape: tuple) -> dict:
    """``extra`` for :func:`iadsim.sweep.dataset.assemble`: name -> (values of shape
    ``shape + (SAMPLES,)``, dimension, attributes)."""
    return {name: (np.asarray(arrays[name], dtype=np.float32).reshape(shape + (SAMPLES,)),
                   DIMENSION, {"units": units, "long_name": long_name})
            for name, (units, long_name) in VARIABLES.items()}
