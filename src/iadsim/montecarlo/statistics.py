"""Statistics of a Monte Carlo dataset: outcome probabilities with intervals, percentiles
with bootstrap intervals, and the stop rule's test.

- **Probabilities.**  Each outcome (the regimes of :mod:`iadsim.analysis.regime`, and
  'failed' for a run the solver did not finish) is a binomial proportion k/n over all runs,
  with a Wilson score interval (default) or the Clopper--Pearson ("exact") interval at
  95 %.  Wilson: centre (k + z^2/2) / (n + z^2), half-width
  z sqrt(k (n - k) / n + z^2 / 4) / (n + z^2), z = Phi^-1(0.975) (Wilson, JASA 22, 1927);
  Clopper--Pearson: the Beta(k, n - k + 1) and Beta(k + 1, n - k) quantiles.
- **Percentiles** P50/P90/P99 of the peak |alpha| (``max_abs_alpha_deg``) and of the final
  amplitude (``final_amplitude_deg``, the largest |alpha| over the last second); in 3-D of
  the total angle of attack alpha_T (``max_total_alpha_deg``,
  ``final_total_alpha_amplitude_deg``); over the
  runs that finished, each with a 95 % percentile-bootstrap interval
  (``scipy.stats.bootstrap``, 2000 resamples, generator seeded from the spec's seed so the
  numbers repeat).

Nothing here imports JAX.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from iadsim import checks
from iadsim.analysis.regime import REGIMES
from iadsim.analysis.regime3d import REGIMES_3D

OUTCOMES = REGIMES + ("failed",)
#: The outcomes of a 3-D dataset (dataset attribute ``motion`` = "3d").
OUTCOMES_3D = REGIMES_3D + ("failed",)
INTERVAL_METHODS = ("wilson", "clopper-pearson")
PERCENTILES = (50.0, 90.0, 99.0)
#: Per-run outputs the percentiles are given for: the peak and the final amplitude of
#: |alpha| (planar) or of the total angle of attack alpha_T (3-D).
PERCENTILE_OUTPUTS = ("max_abs_alpha_deg", "final_amplitude_deg")
PERCENTILE_OUTPUTS_3D = ("max_total_alpha_deg", "final_total_alpha_amplitude_deg")


def _three_d(dataset) -> bool:
    return dataset.attrs.get("motion") == "3d"


def outcome_names(dataset) -> tuple[str, ...]:
    """The outcomes of a dataset's motion model: :data:`OUTCOMES`, or :data:`OUTCOMES_3D`."""
    return OUTCOMES_3D if _three_d(dataset) else OUTCOMES


def percentile_outputs(dataset) -> tuple[str, str]:
    """(peak, final amplitude) outputs of a dataset's motion model."""
    return PERCENTILE_OUTPUTS_3D if _three_d(dataset) else PERCENTILE_OUTPUTS
BOOTSTRAP_RESAMPLES = 2000
CONFIDENCE = 0.95


def proportion_interval(k: int, n: int, confidence: float = CONFIDENCE,
                        method: str = "wilson") -> tuple[float, float, float]:
    """(estimate k/n, low, high) of a binomial proportion (module docstring)."""
    checks.one_of("method", method, INTERVAL_METHODS)
    checks.in_range("confidence", confidence, 0.5, 0.9999)
    if n <= 0:
        return math.nan, math.nan, math.nan
    p = k / n
    if method == "clopper-pearson":
        alpha = 1.0 - confidence
        low = 0.0 if k == 0 else float(stats.beta.ppf(alpha / 2, k, n - k + 1))
        high = 1.0 if k == n else float(stats.beta.ppf(1 - alpha / 2, k + 1, n - k))
        return p, low, high
    z = float(stats.norm.ppf(0.5 + confidence / 2))
    centre = (k + z * z / 2) / (n + z * z)
    half = z * math.sqrt(k * (n - k) / n + z * z / 4) / (n + z * z)
    return p, max(0.0, centre - half), min(1.0, centre + half)


def outcomes(dataset) -> np.ndarray:
    """The outcome of every run: its regime, or 'failed' (solver failure or no regime)."""
    regime = np.asarray(dataset["regime"].values, dtype=str)
    status = np.asarray(dataset["status"].values, dtype=str)
    known = outcome_names(dataset)[:-1]
    return np.where((status == "success") & np.isin(regime, known), regime, "failed")


def probabilities(dataset, confidence: float = CONFIDENCE, method: str = "wilson") -> list:
    """One row per outcome: {outcome, count, runs, p, low, high}."""
    found = outcomes(dataset)
    rows = []
    for outcome in outcome_names(dataset):
        k = int(np.sum(found == outcome))
        p, low, high = proportion_interval(k, found.size, confidence, method)
        rows.append({"outcome": outcome, "count": k, "runs": int(found.size), "p": p,
                     "low": low, "high": high})
    return rows


def half_width(dataset, outcome: str, confidence: float = CONFIDENCE,
               method: str = "wilson") -> float:
    """Half the width of the interval on P(outcome) (the stop rule's test)."""
    found = outcomes(dataset)
    _, low, high = proportion_interval(int(np.sum(found == outcome)), found.size, confidence,
                                       method)
    return (high - low) / 2


def percentiles(values, seed: int, percentiles_: tuple = PERCENTILES,
                confidence: float = CONFIDENCE, resamples: int = BOOTSTRAP_RESAMPLES) -> list:
    """One row per percentile: {percentile, value, low, high} of the finite ``values``."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    rows = []
    for index, q in enumerate(percentiles_):
        if values.size == 0:
            rows.append({"percentile": q, "value": math.nan, "low": math.nan,
                         "high": math.nan})
            continue
        value = float(np.percentile(values, q))
        low = high = math.nan
        if values.size >= 2 and np.ptp(values) > 0:
            result = stats.bootstrap(
                (values,), lambda x, axis, q=q: np.percentile(x, q, axis=axis),
                n_resamples=resamples, vectorized=True, method="percentile",
                confidence_level=confidence, rng=np.random.default_rng([seed, index]))
            low = float(result.confidence_interval.low)
            high = float(result.confidence_interval.high)
        elif values.size >= 1:
            low = high = value
        rows.append({"percentile": q, "value": value, "low": low, "high": high})
    return rows


def summarise(dataset, seed: int | None = None, confidence: float = CONFIDENCE,
              method: str = "wilson") -> dict:
    """Probabilities and percentiles of a Monte Carlo dataset (``seed``: the bootstrap's,
    default the dataset's ``seed`` attribute)."""
    seed = int(dataset.attrs.get("seed", 0)) if seed is None else seed
    ok = np.asarray(dataset["status"].values, dtype=str) == "success"
    out = {"runs": int(dataset.sizes["run"]), "confidence": confidence,
           "interval": method, "probabilities": probabilities(dataset, confidence, method),
           "percentiles": {}}
    for name in percentile_outputs(dataset):
        if name in dataset:
            values = np.asarray(dataset[name].values, dtype=float)[ok]
            out["percentiles"][name] = percentiles(values, seed, confidence=confidence)
    return out


def text(summary: dict) -> str:
    """The summary as aligned text lines (the CLI's output)."""
    level = f"{100 * summary['confidence']:g} %"
    lines = [f"{summary['runs']} runs; probabilities with {level} {summary['interval']} "
             "intervals:"]
    for row in summary["probabilities"]:
        lines.append(f"  P({row['outcome']:<20}) = {row['p']:.4f}  [{row['low']:.4f}, "
                     f"{row['high']:.4f}]  ({row['count']} of {row['runs']})")
    for name, rows in summary["percentiles"].items():
        cells = ", ".join(f"P{row['percentile']:g} = {row['value']:.4g} [{row['low']:.4g}, "
                          f"{row['high']:.4g}]" for row in rows)
        lines.append(f"  {name} (deg): {cells}")
    return "\n".join(lines)


__all__ = ["OUTCOMES", "OUTCOMES_3D", "PERCENTILE_OUTPUTS", "PERCENTILE_OUTPUTS_3D",
           "half_width", "outcome_names", "outcomes", "percentile_outputs", "percentiles",
           "probabilities", "proportion_interval", "summarise", "text"]
