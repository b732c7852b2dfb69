"""What an identification returns: each estimate with its uncertainty and identifiability,
the correlations, the residuals and the fitted histories (:func:`iadsim.identify.fit`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Estimate:
    """One estimated value.

    Attributes
    ----------
    path
        The configuration path (``vehicle.aeroshell.aero.cmq_per_rad``); a per-shot initial
        condition has its record's index in ``shot``.
    value, start
        The estimate and the value the fit started from.
    std_error
        From the Fisher information (the inverse of J^T W J, scaled by the noise variance
        estimated from the residuals where the data gave none); NaN when not identifiable.
    interval
        95 % interval: the profile-likelihood one where computed, else value +- 1.96 sigma;
        (NaN, NaN) when not identifiable.
    identifiable, reason
        False with the reason ("correlation 0.9991 with interface.eta_hat", "information
        matrix near-singular (condition 3e14)", "profile interval reaches the bound ...").
    """

    path: str
    value: float
    start: float
    std_error: float
    interval: tuple
    identifiable: bool = True
    reason: str = ""
    shot: int | None = None
    profile: bool = False  # whether ``interval`` is the profile-likelihood one

    @property
    def label(self) -> str:
        return self.path if self.shot is None else f"shot {self.shot}: {self.path}"

    def as_dict(self) -> dict:
        def clean(x):
            return None if isinstance(x, float) and not math.isfinite(x) else x

        return {"path": self.path, "shot": self.shot, "value": clean(self.value),
                "start": clean(self.start), "std_error": clean(self.std_error),
                "interval_95": [clean(float(v)) for v in self.interval],
                "interval_kind": "profile likelihood" if self.profile else "Fisher (1.96 sigma)",
                "identifiable": self.identifiable, "reason": self.reason}


@dataclass(frozen=True)
class FittedRecord:
    """One data file: its measured columns, the fitted model's, and the residuals."""

    name: str
    time_s: np.ndarray
    measured: dict
    fitted: dict
    sigma: dict  # the noise used per column (given, or estimated)

    def residual(self, column: str) -> np.ndarray:
        return self.measured[column] - self.fitted[column]

    def rms(self) -> dict:
        return {c: float(np.sqrt(np.mean(self.residual(c) ** 2))) for c in self.measured}


@dataclass(frozen=True)
class IdentificationResult:
    """Everything :func:`iadsim.identify.fit` found."""

    estimates: list
    correlation: np.ndarray
    records: list
    integrations: int
    iterations: int
    cost: float  # final 0.5 sum of squared weighted residuals
    starts: int
    message: str
    noise_estimated: bool = True
    extra: dict = field(default_factory=dict)

    @property
    def residual_rms(self) -> dict:
        return {r.name: r.rms() for r in self.records}

    def as_dict(self) -> dict:
        return {"query": "identify", "message": self.message,
                "estimates": [e.as_dict() for e in self.estimates],
                "parameters": [e.label for e in self.estimates],
                "correlation": [[None if not math.isfinite(v) else float(v) for v in row]
                                for row in np.asarray(self.correlation)],
                "residual_rms": self.residual_rms, "integrations": self.integrations,
                "iterations": self.iterations, "cost": self.cost, "starts": self.starts,
                "noise_estimated": self.noise_estimated}
