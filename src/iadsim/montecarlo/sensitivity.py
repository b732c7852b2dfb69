"""Global sensitivity: Sobol' indices (SALib) of a Saltelli design, and a ranking of the
inputs for any design.

- :func:`sobol_indices` -- first-order S1 and total-order ST indices with their 95 %
  bootstrap intervals (``SALib.analyze.sobol.analyze``, Jansen's ST and Saltelli 2010's S1
  estimators) of one output over a Saltelli design of N (D + 2) runs
  (:func:`iadsim.montecarlo.sampling.unit_points` with ``sampler = "saltelli"``).
- :func:`ranking` -- a table ranking the inputs of a Monte Carlo dataset: by ST when the
  design is Saltelli's, otherwise by |Spearman rank correlation| with the output (with its
  p-value), which any sampler supports.

Outputs analysed: peak |alpha| (``max_abs_alpha_deg``), the final amplitude
(``final_amplitude_deg``) and the least-damped linear decay rate
(``least_damped_decay_per_s``).  A run without a value (a failed run) leaves that output's
Sobol' indices undefined: they are not computed (the reason is returned).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from SALib.analyze import sobol
from scipy import stats

from iadsim.errors import InputError

OUTPUTS = ("max_abs_alpha_deg", "final_amplitude_deg", "least_damped_decay_per_s")
RESAMPLES = 200


def sobol_indices(values, names, base: int, seed: int, confidence: float = 0.95,
                  resamples: int = RESAMPLES) -> dict:
    """S1, S1_conf, ST, ST_conf (half-widths) per input of one output of a Saltelli design.

    Parameters
    ----------
    values
        The output of the N (D + 2) runs, in the design's order.
    names
        The D input names.
    base
        N.
    """
    values = np.asarray(values, dtype=float)
    dimension = len(names)
    if values.size != base * (dimension + 2):
        raise InputError("values", f"hold the N (D + 2) = {base * (dimension + 2)} outputs "
                         "of the Saltelli design", values.size)
    if not np.all(np.isfinite(values)):
        raise InputError("values", "be finite in every run of the design",
                         f"{int(np.sum(~np.isfinite(values)))} runs without a value")
    problem = {"num_vars": dimension, "names": list(names),
               "bounds": [[0.0, 1.0]] * dimension}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # (a constant output: 0/0)
        result = sobol.analyze(problem, values, calc_second_order=False,
                               num_resamples=resamples, conf_level=confidence, seed=seed)
    return {key: np.asarray(result[key], dtype=float) for key in ("S1", "S1_conf", "ST",
                                                                  "ST_conf")}


def dataset_sobol(dataset, output: str, confidence: float = 0.95) -> dict | None:
    """Sobol' indices of ``output`` of a Saltelli Monte Carlo dataset (None for another
    sampler, or {"reason": ...} when they cannot be computed)."""
    if dataset.attrs.get("sampler") != "saltelli":
        return None
    names = _inputs(dataset)
    values = np.asarray(dataset[output].values, dtype=float)
    if not np.all(np.isfinite(values)):
        return {"reason": f"{int(np.sum(~np.isfinite(values)))} runs have no {output}"}
    if np.ptp(values) == 0:
        return {"reason": f"{output} is the same in every run"}
    indices = sobol_indices(values, names, int(dataset.attrs["n"]), int(dataset.attrs["seed"]),
                            confidence)
    return {"names": names, **indices}


def _inputs(dataset) -> list[str]:
    return [name.strip() for name in str(dataset.attrs["dispersed_paths"]).split(",")]


def _numeric(values) -> np.ndarray:
    values = np.asarray(values)
    if values.dtype.kind in "fiu":
        return values.astype(float)
    _, codes = np.unique(values.astype(str), return_inverse=True)  # names: their codes
    return codes.astype(float)


def ranking(dataset, output: str = "max_abs_alpha_deg") -> list[dict]:
    """The inputs ranked by their effect on ``output`` (module docstring), most important
    first: rows {rank, path, measure, value, low, high, ...}."""
    sobol = dataset_sobol(dataset, output)
    rows = []
    if sobol is not None and "reason" not in sobol:
        for j, name in enumerate(sobol["names"]):
            rows.append({"path": name, "measure": "Sobol' total ST",
                         "value": float(sobol["ST"][j]),
                         "low": float(sobol["ST"][j] - sobol["ST_conf"][j]),
                         "high": float(sobol["ST"][j] + sobol["ST_conf"][j]),
                         "s1": float(sobol["S1"][j]), "s1_conf": float(sobol["S1_conf"][j]),
                         "key": abs(float(sobol["ST"][j]))})
    else:
        y = np.asarray(dataset[output].values, dtype=float)
        ok = np.isfinite(y)
        for name in _inputs(dataset):
            x = _numeric(dataset[name].values)
            rho, p_value = math.nan, math.nan
            if ok.sum() >= 3 and np.ptp(x[ok]) > 0 and np.ptp(y[ok]) > 0:
                result = stats.spearmanr(x[ok], y[ok])
                rho, p_value = float(result.statistic), float(result.pvalue)
            rows.append({"path": name, "measure": "Spearman rank correlation", "value": rho,
                         "low": math.nan, "high": math.nan, "p_value": p_value,
                         "key": abs(rho) if math.isfinite(rho) else -1.0})
    rows.sort(key=lambda row: -row["key"])
    for rank, row in enumerate(rows, start=1):
        row["rank"] = rank
        del row["key"]
    return rows


def leading_drivers(dataset, output: str = "max_abs_alpha_deg", count: int = 2) -> list:
    """The ``count`` highest-ranked input paths."""
    return [row["path"] for row in ranking(dataset, output)[:count]]


__all__ = ["OUTPUTS", "dataset_sobol", "leading_drivers", "ranking", "sobol_indices"]
