"""The eq-28 fit of many records at once: :func:`iadsim.analysis.fit.fit_decay`'s decisions,
its MINPACK iteration compiled and run on the normal equations.

:func:`fit_decay` (the reference, used for single runs) refines each pencil guess with
MINPACK's ``lmder`` through ``scipy.optimize.leastsq``; most of that time goes to the QR
factorisation of the m x n Jacobian at every Jacobian evaluation (~470 us for 3,000 x 8)
and to the evaluations themselves.  :func:`fit_many` keeps everything else -- the checks,
the pencil, the guesses, the choice among the refined guesses, the acceptance -- and runs
the same MINPACK iteration (:mod:`iadsim.analysis.lmder`, numba-compiled) for every guess
of a batch of records, with the residuals and normal equations evaluated by blocks of the
time grid (:mod:`iadsim.analysis.eq28_terms`, :mod:`iadsim.analysis.eq28_kernels`).  In
exact arithmetic the iterates are MINPACK's; in floating point they differ in the last
bits (the normal equations, the block products); where a problem is too ill-conditioned
for its normal equations the eigenvalues come from a QR factorisation of its Jacobian, and
where even that is singular (or the normal equations overflow) the refinement ends at its
last accepted point.  docs/analysis.md lists what this changes on the paper's maps.

Records without a uniform grid of two blocks or more are fitted by :func:`fit_decay`.

Bits do not depend on the process: OpenBLAS splits matrix products differently with its
thread count (the pencil's Gram matrix changed in its last bits between a 2-thread main
process and a 1-thread worker, which made a resumed sweep differ at ~1e-11), so
:func:`fit_many` runs with BLAS held to one thread; and a record's result does not depend
on the other records it is fitted with (each refinement is its own loop nest).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from threadpoolctl import threadpool_limits

from iadsim import checks
from iadsim.analysis import fit as reference
from iadsim.analysis import fit_refinement as refinement
from iadsim.analysis import lmder
from iadsim.analysis.eq28_terms import Problems, blockable
from iadsim.analysis.fit import FitResult, Prepared

#: Records prepared and refined per call of the compiled refinement (~4 guesses each).
RECORDS_PER_BATCH = 64


def _minpack(item: Prepared, guess):
    """The reference refinement of one guess (MINPACK itself)."""
    try:
        return refinement.least_squares(item.time, item.signal, guess, None)
    except (ValueError, np.linalg.LinAlgError):
        return None


def _refine_batch(items: list[Prepared]) -> list[list]:
    """Per record, the refinement of each of its guesses ((modes, offset, residual, how it
    ended) or None), all guesses of all records in one :func:`iadsim.analysis.lmder.lmder`."""
    owners, records, kinds, starts = [], [], [], []
    for record, item in enumerate(items):
        for index, guess in enumerate(item.guesses):
            kind, params = refinement.start_vector(guess)
            owners.append((record, index))
            records.append((item.time, item.signal))
            kinds.append(kind)
            starts.append(params)
    problems = Problems(records, kinds, [False] * len(records))
    x0 = np.array([problems.vector(p, params) for p, params in enumerate(starts)])
    x, evaluation, info, _ = lmder.lmder(
        problems, x0, ftol=refinement.TOLERANCE, xtol=refinement.TOLERANCE,
        gtol=refinement.TOLERANCE, maxfev=refinement.MAX_EVALUATIONS)
    refined = [[None] * len(item.guesses) for item in items]
    for p, (record, index) in enumerate(owners):
        if info[p] == lmder.NOT_FINITE:
            continue  # (the residual is not finite at the start: the reference skips it)
        # RANK_DEFICIENT ends at the last accepted point.  (MINPACK goes on there with a
        # least-squares step of its singular R, and what it then computes is not even
        # reproducible: leastsq from one such start ended at B = 0.331 on its first call
        # and at 0.547 on later calls in the same process.)
        modes = [tuple(float(v) for v in mode)
                 for mode in refinement.unpack(problems.params(p, x[p]), kinds[p])]
        residual = problems.full_residual(p, *evaluation.residual(p))
        stop = ("refinement stopped at its last accepted point (rank-deficient Jacobian)"
                if info[p] == lmder.RANK_DEFICIENT else refinement.refinement_stop(int(info[p])))
        refined[record][index] = (modes, 0.0, residual, stop)
    return refined


def _fit_batch(items: list, r2_threshold: float) -> list[FitResult]:
    batched = [i for i, item in enumerate(items)
               if isinstance(item, Prepared) and blockable(item.time)]
    refined = dict(zip(batched, _refine_batch([items[i] for i in batched]), strict=True)) \
        if batched else {}
    results = []
    for i, item in enumerate(items):
        if isinstance(item, FitResult):
            results.append(item)
            continue
        if i in refined:
            by_guess = {id(guess): value
                        for guess, value in zip(item.guesses, refined[i], strict=True)}
            best = reference.choose(item, lambda guess, table=by_guess: table[id(guess)])
        else:
            best = reference.choose(item, lambda guess, item=item: _minpack(item, guess))
        results.append(reference.finish(item, best, r2_threshold))
    return results


def fit_many(series: Iterable, *, r2_threshold: float = reference.PAPER_R2_THRESHOLD
             ) -> list[FitResult]:
    """The eq-28 fit of each ``(time_s, alpha_deg)`` in ``series`` (a sweep calls this
    once per chunk): :func:`iadsim.analysis.fit.fit_decay`'s parameters and
    :class:`FitResult`, never raises for a bad signal, BLAS held to one thread."""
    checks.in_range("r2_threshold", r2_threshold, 0.0, 1.0)
    results: list[FitResult] = []
    with threadpool_limits(1), np.errstate(over="ignore", invalid="ignore",
                                           divide="ignore", under="ignore"):
        batch = []
        for time_s, alpha_deg in series:
            batch.append(reference.prepare(time_s, alpha_deg))
            if len(batch) == RECORDS_PER_BATCH:
                results += _fit_batch(batch, r2_threshold)
                batch = []
        if batch:
            results += _fit_batch(batch, r2_threshold)
    return results


def compile_kernels() -> None:
    """Compile the refinement's kernels, or load them from numba's cache (about 40 s of
    compilation once per machine and source version, then ~0.5 s per process): ``make``
    calls this after installing, so that sweep workers and test processes start warm."""
    time = np.arange(1000) / 200.0
    alpha = np.exp(-0.2 * time) * np.cos(4.0 * time) + 0.3 * np.exp(-time) * np.cos(25.0 * time)
    fit_many([(time, alpha)])


__all__ = ["RECORDS_PER_BATCH", "compile_kernels", "fit_many"]
