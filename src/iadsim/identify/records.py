"""Measured histories: one record per data file (``iadsim identify --data``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Columns a record may hold (besides ``time_s`` and ``sigma_<column>``): functions of the
#: state that the identification simulates (:mod:`iadsim.identify.outputs`).
OUTPUT_COLUMNS = ("alpha_deg", "alpha_iad_deg", "delta_theta_deg", "q_rate_deg_s",
                  "q_rate_iad_deg_s", "theta_deg", "theta_iad_deg")


@dataclass(frozen=True)
class Record:
    """A measured history.

    Attributes
    ----------
    name
        Where it came from (the file's path, or a label).
    time_s
        Sample times, strictly increasing, finite [s].
    columns
        {column in :data:`OUTPUT_COLUMNS`: values at ``time_s``}.
    sigma
        {column: measurement noise (1-sigma), scalar or per sample}; a column without one
        has its noise estimated from the fit's residuals.
    """

    name: str
    time_s: np.ndarray
    columns: dict
    sigma: dict = field(default_factory=dict)
