"""Sampled inputs: points of the unit hypercube, rank correlation, the marginals.

1. :func:`unit_points` draws ``(runs, D)`` points in (0, 1)^D with the spec's sampler,
   seeded by the spec's root seed alone: 'random' (NumPy PCG64), 'lhs' (Latin hypercube,
   ``scipy.stats.qmc.LatinHypercube``), 'sobol' (scrambled Sobol',
   ``scipy.stats.qmc.Sobol``) or 'saltelli' (``SALib.sample.sobol.sample`` without
   second-order terms: N (D + 2) rows, the design :mod:`iadsim.montecarlo.sensitivity`
   analyses).
2. :func:`iman_conover` rearranges each column to the requested rank correlations
   (Iman & Conover, Commun. Statist. B 11(3), 1982): every column keeps its values -- so
   a Latin hypercube stays stratified and the marginals are untouched -- only their order
   changes.  The target Spearman correlation r is imposed on normal scores as the Pearson
   correlation 2 sin(pi r / 6) (the normal-copula relation).
3. Each column goes through its dispersion's inverse CDF
   (:meth:`iadsim.montecarlo.distributions.Dispersion.ppf`).

The first n points of the 'random' and 'sobol' streams do not depend on how many are drawn
(a stop rule's batches are prefixes of the design for the spec's n).  Nothing here imports
JAX.
"""

from __future__ import annotations

import warnings

import numpy as np
import xarray as xr
from SALib.sample import sobol as saltelli
from scipy import stats
from scipy.stats import qmc

from iadsim.errors import InputError
from iadsim.sweep.axes import parameter_attributes


def unit_points(sampler: str, runs: int, dimension: int, seed: int,
                base: int | None = None) -> np.ndarray:
    """``(runs, dimension)`` points in (0, 1); for 'saltelli' ``runs`` must be
    ``base * (dimension + 2)``."""
    if sampler == "random":
        return np.random.default_rng(seed).random((runs, dimension))
    if sampler == "lhs":
        return qmc.LatinHypercube(dimension, rng=np.random.default_rng(seed)).random(runs)
    if sampler == "sobol":
        engine = qmc.Sobol(dimension, scramble=True, rng=np.random.default_rng(seed))
        with warnings.catch_warnings():  # (balance needs 2^m points; any n is a valid RQMC)
            warnings.filterwarnings("ignore", message=".*balance properties.*")
            return engine.random(runs)
    if sampler == "saltelli":
        problem = {"num_vars": dimension, "names": [f"x{i}" for i in range(dimension)],
                   "bounds": [[0.0, 1.0]] * dimension}
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*power of 2.*")
            points = saltelli.sample(problem, base, calc_second_order=False, scramble=True,
                                     seed=seed)
        if points.shape[0] != runs:
            raise InputError("montecarlo.n", "give N (D + 2) Saltelli runs",
                             points.shape[0])
        return points
    raise InputError("montecarlo.sampler", "be random, lhs, sobol or saltelli", sampler)


def iman_conover(points: np.ndarray, rank_correlation: np.ndarray) -> np.ndarray:
    """The columns of ``points`` reordered to the target Spearman correlation matrix.

    Notes
    -----
    Scores S = Phi^-1(rank / (n + 1)) of each column (van der Waerden), their sample
    correlation E = Q Q^T and the target C = P P^T (Cholesky) give T = S Q^-T P^T, whose
    Pearson correlation is C exactly; each column of ``points`` is then sorted into the
    rank order of T's column.  C here is 2 sin(pi r / 6) of the Spearman targets r.
    """
    points = np.asarray(points, dtype=float)
    runs, dimension = points.shape
    target = 2.0 * np.sin(np.pi * np.asarray(rank_correlation, dtype=float) / 6.0)
    np.fill_diagonal(target, 1.0)
    if runs <= dimension:
        return points.copy()  # too few runs to correlate (and nothing to estimate)
    ranks = np.argsort(np.argsort(points, axis=0, kind="stable"), axis=0, kind="stable")
    scores = stats.norm.ppf((ranks + 1.0) / (runs + 1.0))
    q = np.linalg.cholesky(np.corrcoef(scores, rowvar=False))
    p = np.linalg.cholesky(target)
    mixed = scores @ np.linalg.inv(q).T @ p.T
    out = np.empty_like(points)
    for j in range(dimension):
        order = np.argsort(np.argsort(mixed[:, j], kind="stable"), kind="stable")
        out[:, j] = np.sort(points[:, j], kind="stable")[order]
    return out


def sample_units(spec, n: int | None = None, runs: int | None = None) -> np.ndarray:
    """The ``(runs, D)`` unit points of ``spec`` for ``n`` (default the spec's)."""
    n = spec.require_n(n)
    runs = spec.runs(n) if runs is None else runs
    points = unit_points(spec.sampler, spec.runs(n) if spec.sampler == "saltelli" else runs,
                         spec.dimension, spec.seed, base=n)[:runs]
    if spec.correlations:
        points = iman_conover(points, spec.rank_correlation_matrix())
    return points


def sample_values(spec, n: int | None = None, runs: int | None = None) -> dict:
    """{path: sampled values (runs,)} of ``spec`` (see the module docstring)."""
    points = sample_units(spec, n, runs)
    return {d.path: d.ppf(points[:, j]) for j, d in enumerate(spec.dispersions)}


def inputs_dataset(spec, n: int | None = None):
    """The sampled inputs as an :class:`xarray.Dataset` over ``run`` (what a Monte Carlo
    dataset holds, without running anything): a variable per dispersed path, with its
    distribution in the attributes."""
    values = sample_values(spec, n)
    runs = next(iter(values.values())).size
    data = {}
    for dispersion in spec.dispersions:
        column = values[dispersion.path]
        if not dispersion.numeric:
            column = np.asarray([str(v).lower() if isinstance(v, bool) else v
                                 for v in column], dtype=str)
        data[dispersion.path] = ("run", column, input_attributes(dispersion))
    return xr.Dataset(data, coords={"run": ("run", np.arange(runs),
                                            {"long_name": "index of a Monte Carlo run"})})


def input_attributes(dispersion) -> dict:
    return {**parameter_attributes(dispersion.path),
            "distribution": dispersion.describe(), "dispersed": 1}


__all__ = ["iman_conover", "input_attributes", "inputs_dataset", "sample_units",
           "sample_values", "unit_points"]

