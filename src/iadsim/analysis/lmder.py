"""MINPACK's Levenberg-Marquardt (``lmder``, More 1978) on the normal equations, compiled,
for the eq-28 refinement problems of :class:`iadsim.analysis.eq28_terms.Problems`.

MINPACK factors the m x n Jacobian J = Q R at every Jacobian evaluation; everything its
iteration then does (the Gauss-Newton step, the bounds and Newton corrections of the
Levenberg-Marquardt parameter in ``lmpar``, the predicted reduction, the scaled gradient)
uses R only through R^T R = J^T J and Q^T f only through R^T Q^T f = J^T f.  This module
runs the same iteration with those two quantities, so in exact arithmetic its iterates are
MINPACK's (the column pivoting of its QR does not change them for a Jacobian of full
rank).  In MINPACK's scaled variables y = D x, with D^-1 J^T J D^-1 = V diag(lam) V^T and
c = V^T D^-1 J^T f, every quantity ``lmpar`` needs is a sum over the eigenvalues:
y(par) = V c / (lam + par), ||y||^2 = sum c^2 / (lam + par)^2, and its Newton
correction's ||S^-T P^T D w||^2 (w = D^2 x / ||D x||) = sum c^2 / (lam + par)^3 / ||y||^2.
The residuals and normal equations come from :mod:`iadsim.analysis.eq28_kernels` (by
blocks of the time grid, without forming J); each problem is iterated to its end in
compiled code, one after another.

J^T J squares cond(J).  Where the scaled normal matrix's condition exceeds
``MAX_CONDITION``, its eigenvalues and c come from the QR factorisation of the problem's
scaled Jacobian instead (the accuracy MINPACK has); a Jacobian that is singular even so
ends the problem with ``RANK_DEFICIENT`` at its last accepted point.

Constants, tests and their order are those of ``lmder.f`` and ``lmpar.f`` (MINPACK-1,
Argonne 1980, ``mode = 1``, ``factor = 100``); the comments name the Fortran variables.
"""

from __future__ import annotations

import numpy as np

from iadsim.analysis import eq28_kernels as terms
from iadsim.analysis.compiled import fresh_cache, inner, kernel
from iadsim.analysis.eq28_kernels import SLOTS
from iadsim.analysis.eq28_terms import Evaluation
from iadsim.analysis.small_linalg import copy_matrix, copy_vector, singular_pairs, symmetric_eigen

#: Termination codes besides MINPACK's ``info`` (1-8).
RUNNING = 0
RANK_DEFICIENT = -1
NOT_FINITE = -2

#: Largest condition number of the scaled normal matrix used as it is; beyond it the
#: eigenvalues come from a QR factorisation of the Jacobian.
MAX_CONDITION = 1e12

_EPSMCH = float(np.finfo(float).eps)
_DWARF = float(np.finfo(float).tiny)
_FACTOR = 100.0


@inner
def _times(matrix, vector):
    """matrix @ vector (9 x 9 by 9) as a loop."""
    out = np.zeros(SLOTS)
    for a in range(SLOTS):
        for b in range(SLOTS):
            out[a] += matrix[a, b] * vector[b]
    return out



@inner
def _sum_of(values, weights, power):
    """sum weights / values^power (power 0: sum weights)."""
    total = 0.0
    for a in range(SLOTS):
        total += weights[a] / values[a] ** power if power else weights[a]
    return total


@inner
def _scaled_norm(diag, vector):
    """||diag * vector||."""
    total = 0.0
    for a in range(SLOTS):
        total += (diag[a] * vector[a]) ** 2
    return np.sqrt(total)


@inner
def _finite(values):
    for value in values.ravel():
        if not np.isfinite(value):
            return False
    return True


@inner
def _lmpar(lam, c2, delta, par):
    """``lmpar``: the Levenberg-Marquardt parameter for the step bound ``delta``, from the
    scaled normal matrix's eigenvalues ``lam`` and c^2."""
    dxnorm = np.sqrt(_sum_of(lam, c2, 2))
    fp = dxnorm - delta
    if fp <= 0.1 * delta:
        return 0.0  # (the Gauss-Newton step is within the bound)
    parl = (fp / delta) / (_sum_of(lam, c2, 3) / dxnorm ** 2)
    gnorm = np.sqrt(_sum_of(lam, c2, 0))
    paru = gnorm / delta
    if paru == 0.0:
        paru = _DWARF / min(delta, 0.1)
    par = min(max(par, parl), paru)
    if par == 0.0:
        par = gnorm / dxnorm
    shifted = np.empty(SLOTS)
    for iteration in range(1, 11):
        if par <= 0.0:
            par = max(_DWARF, 0.001 * paru)
        for a in range(SLOTS):
            shifted[a] = lam[a] + par
        dxnorm = np.sqrt(_sum_of(shifted, c2, 2))
        previous, fp = fp, dxnorm - delta
        if (abs(fp) <= 0.1 * delta or (parl == 0.0 and fp <= previous and previous < 0.0)
                or iteration == 10):
            return par
        parc = (fp / delta) / (_sum_of(shifted, c2, 3) / dxnorm ** 2)
        if fp > 0.0:
            parl = max(parl, par)
        if fp < 0.0:
            paru = min(paru, par)
        par = max(parl, par + parc)
    return par


@inner
def _from_qr(x, p, data, tables, residual_blocks, residual_extra, scale, lam, vectors, c):
    """lam, V, c (written) from the QR factorisation of the scaled Jacobian, R and Q^T f:
    with R W = U S (one-sided Jacobi), the scaled normal matrix is W S^2 W^T and
    c = S U^T Q^T f.  Returns whether R is regular."""
    r, qtf = np.empty((SLOTS, SLOTS)), np.empty(SLOTS)
    terms.scaled_r(x, p, data, tables, residual_blocks, residual_extra, scale, r, qtf)
    finite = _finite(r) and _finite(qtf)
    if not finite:
        r = np.eye(SLOTS)
    sigma, right, projected = singular_pairs(r, qtf)
    for a in range(SLOTS):
        lam[a], c[a] = sigma[a] ** 2, projected[a]
    copy_matrix(right, vectors)
    return finite and sigma[0] > 0.0


@inner
def _jacobian(x, p, data, tables, residual_blocks, residual_extra, first, diag, fnorm,
              lam, vectors, c):
    """The outer loop's head: the Jacobian, the scaling, the scaled normal matrix's
    eigen-decomposition (lam, V, c written) and diag updated.  Returns (gnorm, regular,
    xnorm, delta), the last two meaningful on the first iteration."""
    active = data[8][p]
    normal, gradient = np.empty((SLOTS, SLOTS)), np.empty(SLOTS)
    terms.normal_equations(x, p, data, tables, residual_blocks, residual_extra, normal,
                           gradient)
    finite = _finite(normal) and _finite(gradient)
    acnorm = np.empty(SLOTS)  # (wa2)
    for a in range(SLOTS):
        acnorm[a] = np.sqrt(max(normal[a, a], 0.0))
    xnorm = delta = 0.0
    if first:
        for a in range(SLOTS):
            diag[a] = 1.0 if acnorm[a] == 0.0 else acnorm[a]
        xnorm = _scaled_norm(diag, x)
        delta = _FACTOR if xnorm == 0.0 else _FACTOR * xnorm
    gnorm = 0.0
    if fnorm != 0.0:
        for a in range(SLOTS):
            if acnorm[a] != 0.0:
                gnorm = max(gnorm, abs(gradient[a] / fnorm) / acnorm[a])
    scale = np.ones(SLOTS)
    for a in range(SLOTS):
        diag[a] = max(diag[a], acnorm[a])
        if active[a]:
            scale[a] = diag[a]
    scaled = np.eye(SLOTS)
    scaled_gradient = np.zeros(SLOTS)
    if finite:
        for a in range(SLOTS):
            if active[a]:
                scaled_gradient[a] = gradient[a] / scale[a]
                for b in range(SLOTS):
                    if active[b]:
                        scaled[a, b] = normal[a, b] / (scale[a] * scale[b])
    values, eigenvectors = symmetric_eigen(scaled)
    copy_vector(values, lam)
    copy_matrix(eigenvectors, vectors)
    copy_vector(_times(vectors.T.copy(), scaled_gradient), c)
    regular = lam[0] * MAX_CONDITION > lam[SLOTS - 1] and lam[SLOTS - 1] > 0.0 and finite
    if finite and not regular:
        regular = _from_qr(x, p, data, tables, residual_blocks, residual_extra, scale, lam,
                           vectors, c)
    return gnorm, regular, xnorm, delta


@inner
def _updated_bound(ratio, actred, dirder, fnorm1, fnorm, delta, pnorm, par):
    """The step bound and Levenberg-Marquardt parameter after a trial step (delta, par)."""
    if ratio <= 0.25:
        temp = 0.5 if actred >= 0.0 else 0.5 * dirder / (dirder + 0.5 * actred)
        if 0.1 * fnorm1 >= fnorm or temp < 0.1:
            temp = 0.1
        return temp * min(delta, pnorm / 0.1), par / temp
    if par == 0.0 or ratio >= 0.75:
        return pnorm / 0.5, 0.5 * par
    return delta, par


@inner
def _convergence(actred, prered, ratio, delta, xnorm, gnorm, nfev, ftol, xtol, maxfev):
    """MINPACK's tests after a trial step: ``info`` (RUNNING: go on)."""
    info = RUNNING
    if abs(actred) <= ftol and prered <= ftol and 0.5 * ratio <= 1.0:
        info = 1
    if delta <= xtol * xnorm:
        info = 3 if info == 1 else 2
    if info != RUNNING:
        return info
    if nfev >= maxfev:
        info = 5
    if abs(actred) <= _EPSMCH and prered <= _EPSMCH and 0.5 * ratio <= 1.0:
        info = 6
    if delta <= _EPSMCH * xnorm:
        info = 7
    if gnorm <= _EPSMCH:
        info = 8
    return info


@inner
def _refine(x, p, data, tables, ftol, xtol, gtol, maxfev, buffers, extras):
    """MINPACK's lmder from slots ``x`` (updated in place) for problem ``p``; the residual
    at the end point is left in ``buffers[k]``, ``extras[k]``.  Returns (info, nfev, k,
    the residual norm there)."""
    current = 0
    fnorm = terms.residual(x, p, data, buffers[0], extras[0])
    nfev = 1
    if not np.isfinite(fnorm):
        return NOT_FINITE, nfev, current, fnorm
    diag = np.ones(SLOTS)
    par = delta = xnorm = gnorm = 0.0
    first = need_jacobian = nfev == 1  # (True; a computed bool, so no literal-typed copy)
    lam, vectors, c = np.ones(SLOTS), np.eye(SLOTS), np.zeros(SLOTS)
    trial, step, scaled_step = np.empty(SLOTS), np.empty(SLOTS), np.empty(SLOTS)
    while True:
        if need_jacobian:
            gnorm, regular, xnorm0, delta0 = _jacobian(
                x, p, data, tables, buffers[current], extras[current], first, diag, fnorm,
                lam, vectors, c)
            if first:
                xnorm, delta = xnorm0, delta0
            if gnorm <= gtol:
                return 4, nfev, current, fnorm
            if not regular:
                return RANK_DEFICIENT, nfev, current, fnorm
            need_jacobian = False
        par = _lmpar(lam, c * c, delta, par)
        for a in range(SLOTS):
            scaled_step[a] = c[a] / (lam[a] + par)
        y = _times(vectors, scaled_step)
        predicted = 0.0
        for a in range(SLOTS):
            step[a] = -y[a] / diag[a]  # (wa1)
            trial[a] = x[a] + step[a]  # (wa2)
            predicted += lam[a] * scaled_step[a] ** 2
        pnorm = _scaled_norm(diag, step)
        if first:
            delta = min(delta, pnorm)
        other = 1 - current
        fnorm1 = terms.residual(trial, p, data, buffers[other], extras[other])
        nfev += 1
        actred = 1.0 - (fnorm1 / fnorm) ** 2 if 0.1 * fnorm1 < fnorm else -1.0
        temp1 = np.sqrt(predicted) / fnorm
        temp2 = (np.sqrt(par) * pnorm) / fnorm
        prered = temp1 ** 2 + temp2 ** 2 / 0.5
        dirder = -(temp1 ** 2 + temp2 ** 2)
        ratio = actred / prered if prered != 0.0 else 0.0
        delta, par = _updated_bound(ratio, actred, dirder, fnorm1, fnorm, delta, pnorm, par)
        if ratio >= 1e-4:  # (successful iteration)
            copy_vector(trial, x)
            current, fnorm = other, fnorm1
            xnorm = _scaled_norm(diag, trial)
            first = False
            need_jacobian = True
        info = _convergence(actred, prered, ratio, delta, xnorm, gnorm, nfev, ftol, xtol,
                            maxfev)
        if info != RUNNING:
            return info, nfev, current, fnorm


@kernel
def _refine_all(x, data, tables, ftol, xtol, gtol, maxfev, out_blocks, out_extra, out_fnorm,
                out_info, out_nfev):
    width, extra_width = data[5].shape[1], data[6].shape[1]
    buffers = np.empty((2, width, terms.BLOCK))
    extras = np.empty((2, extra_width))
    for p in range(x.shape[0]):
        info, nfev, k, out_fnorm[p] = _refine(x[p], p, data, tables, ftol, xtol, gtol,
                                              maxfev, buffers, extras)
        copy_matrix(buffers[k], out_blocks[p])
        copy_vector(extras[k], out_extra[p])
        out_info[p], out_nfev[p] = info, nfev


def lmder(problems, x0: np.ndarray, *, ftol: float, xtol: float, gtol: float, maxfev: int):
    """Minimise each problem's ||f(x)||^2 from its row of ``x0`` (its nine slots) as
    MINPACK's ``lmder`` (``mode = 1``) does; returns (x, evaluation at x, info, nfev) per
    problem (``problems``: :class:`iadsim.analysis.eq28_terms.Problems`)."""
    x = np.array(x0, dtype=float)
    n = x.shape[0]
    blocks = np.empty((n, problems.signal_blocks.shape[1], terms.BLOCK))
    extra = np.empty((n, problems.signal_extra.shape[1]))
    fnorm = np.empty(n)
    info, nfev = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    _refine_all(x, problems.data, problems.tables, ftol, xtol, gtol, maxfev, blocks, extra,
                fnorm, info, nfev)
    return x, Evaluation(blocks, extra, fnorm), info, nfev


fresh_cache(__name__)

__all__ = ["MAX_CONDITION", "NOT_FINITE", "RANK_DEFICIENT", "RUNNING", "lmder"]
