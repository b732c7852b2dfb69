"""MINPACK's Levenberg-Marquardt (``lmder``, More 1978) on the normal equations, for many
least-squares problems at once.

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
So the problems advance together, one residual evaluation each per pass, as arrays.

J^T J squares cond(J).  Where the scaled normal matrix's condition exceeds
``MAX_CONDITION``, its eigenvalues and c come from the QR factorisation of the problem's
scaled Jacobian instead (the accuracy MINPACK has); a Jacobian that is singular even so
ends the problem with ``RANK_DEFICIENT``.

Constants, tests and their order are those of ``lmder.f`` and ``lmpar.f`` (MINPACK-1,
Argonne 1980, ``mode = 1``, ``factor = 100``); the comments name the Fortran variables.
"""

from __future__ import annotations

import numpy as np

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


def _times(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Each matrix times its vector, as a product of contiguous operands (a problem's bits
    must not depend on how many problems share the call; einsum's loops do)."""
    return (np.ascontiguousarray(matrices) @ vectors[:, :, None])[:, :, 0]


def _lmpar(lam: np.ndarray, c2: np.ndarray, delta: np.ndarray, par: np.ndarray
           ) -> np.ndarray:
    """``lmpar`` for each problem (rows): the Levenberg-Marquardt parameter for the step
    bound ``delta``, from the scaled normal matrix's eigenvalues ``lam`` and c^2."""
    inverse = 1.0 / lam
    weighted = c2 * inverse * inverse
    dxnorm = np.sqrt(weighted.sum(axis=1))
    fp = dxnorm - delta
    gauss_newton = fp <= 0.1 * delta
    parl = (fp / delta) / ((weighted * inverse).sum(axis=1) / dxnorm ** 2)
    gnorm = np.sqrt(c2.sum(axis=1))
    paru = gnorm / delta
    paru = np.where(paru == 0.0, _DWARF / np.minimum(delta, 0.1), paru)
    par = np.minimum(np.maximum(par, parl), paru)
    par = np.where(par == 0.0, gnorm / dxnorm, par)
    done = gauss_newton.copy()
    for iteration in range(1, 11):
        par = np.where(~done & (par <= 0.0), np.maximum(_DWARF, 0.001 * paru), par)
        inverse = 1.0 / (lam + par[:, None])
        weighted = c2 * inverse * inverse
        dxnorm = np.sqrt(weighted.sum(axis=1))
        previous, new_fp = fp, dxnorm - delta
        fp = np.where(done, fp, new_fp)
        stop = (np.abs(fp) <= 0.1 * delta) | ((parl == 0.0) & (fp <= previous)
                                               & (previous < 0.0))
        if iteration == 10:
            break
        go = ~done & ~stop
        if not go.any():
            break
        done |= stop
        parc = (fp / delta) / ((weighted * inverse).sum(axis=1) / dxnorm ** 2)
        parl = np.where(go & (fp > 0.0), np.maximum(parl, par), parl)
        paru = np.where(go & (fp < 0.0), np.minimum(paru, par), paru)
        par = np.where(go, np.maximum(parl, par + parc), par)
    return np.where(gauss_newton, 0.0, par)


class _State:
    """Per-problem MINPACK state (rows: problems)."""

    def __init__(self, x: np.ndarray, fnorm: np.ndarray) -> None:
        n, slots = x.shape
        self.x = x
        self.fnorm = fnorm.copy()
        self.par = np.zeros(n)
        self.delta = np.zeros(n)
        self.xnorm = np.zeros(n)
        self.diag = np.ones((n, slots))
        self.first = np.ones(n, dtype=bool)  # (iter == 1)
        self.nfev = np.ones(n, dtype=np.int64)
        self.info = np.where(np.isfinite(fnorm), RUNNING, NOT_FINITE)
        self.lam = np.ones((n, slots))
        self.vectors = np.zeros((n, slots, slots))
        self.c = np.zeros((n, slots))
        self.gnorm = np.zeros(n)


def lmder(problems, x0: np.ndarray, *, ftol: float, xtol: float, gtol: float,
          maxfev: int):
    """Minimise each problem's ||f(x)||^2 from its row of ``x0`` as MINPACK's ``lmder``
    (``mode = 1``) does; returns (x, evaluation, info, nfev) per problem.

    ``problems`` provides ``evaluate(index, x) -> evaluation`` (an object with the
    residual norms ``fnorm`` and ``take(rows)``),
    ``normal_equations(index, x, evaluation) -> (J^T J, J^T f)`` (inactive parameters:
    zero rows), ``scaled_r(index, x, evaluation, scale) -> (R, Q^T f)`` of
    [J diag(scale)^-1 | f] (an inactive parameter's column a unit vector of its own) and
    ``active`` (problems x parameters).
    """
    x0 = np.array(x0, dtype=float)
    everyone = np.arange(x0.shape[0])
    with np.errstate(over="ignore", invalid="ignore"):
        evaluation = problems.evaluate(everyone, x0)
    state = _State(x0, evaluation.fnorm)
    # The problems whose point has just been accepted (all at the start) need a Jacobian
    # there; the evaluation at the point is handed on, never stored for every problem.
    accepted = everyone
    while True:
        running = state.info[accepted] == RUNNING
        if not running.all():
            accepted, evaluation = accepted[running], evaluation.take(np.flatnonzero(running))
        _jacobian_step(problems, state, accepted, evaluation, gtol)
        running = np.flatnonzero(state.info == RUNNING)
        if running.size == 0:
            break
        accepted, evaluation = _trial_step(problems, state, running, ftol, xtol, maxfev)
    with np.errstate(over="ignore", invalid="ignore"):
        final = problems.evaluate(everyone, state.x)
    return state.x, final, state.info, state.nfev


def _jacobian_step(problems, state: _State, index: np.ndarray, evaluation, gtol: float
                   ) -> None:
    """The outer loop's head for problems ``index`` (``evaluation``: theirs at their
    points): Jacobian, scaling, gradient test, and the scaled normal matrix's
    eigen-decomposition."""
    if index.size == 0:
        return
    x = state.x[index]
    normal, gradient = problems.normal_equations(index, x, evaluation)
    active = problems.active[index]
    acnorm = np.sqrt(np.maximum(np.diagonal(normal, axis1=1, axis2=2), 0.0))  # (wa2)
    finite = np.all(np.isfinite(normal), axis=(1, 2)) & np.all(np.isfinite(gradient), axis=1)
    first = state.first[index]
    diag = np.where(first[:, None], np.where(acnorm == 0.0, 1.0, acnorm), state.diag[index])
    xnorm = np.sqrt(((diag * x) ** 2).sum(axis=1))
    delta = np.where(first, np.where(xnorm == 0.0, _FACTOR, _FACTOR * xnorm),
                     state.delta[index])
    fnorm = state.fnorm[index]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.abs(gradient / fnorm[:, None]) / acnorm
    gnorm = np.where(fnorm == 0.0, 0.0,
                     np.max(np.where(acnorm != 0.0, ratio, 0.0), axis=1, initial=0.0))
    diag = np.maximum(diag, acnorm)
    scale = np.where(active, diag, 1.0)
    with np.errstate(invalid="ignore", over="ignore"):
        scaled = normal / (scale[:, :, None] * scale[:, None, :])
    scaled = np.where(active[:, :, None] & active[:, None, :], scaled, 0.0)
    eye = np.eye(scaled.shape[1], dtype=bool)
    scaled[:, eye] = np.where(active, scaled[:, eye], 1.0)
    scaled_gradient = np.where(active, gradient / scale, 0.0)
    scaled = np.where(finite[:, None, None], scaled, np.eye(scaled.shape[1]))
    lam, vectors = np.linalg.eigh(scaled)
    c = _times(vectors.transpose(0, 2, 1), scaled_gradient)
    regular = (lam[:, 0] * MAX_CONDITION > lam[:, -1]) & (lam[:, -1] > 0.0) & finite
    refactor = np.flatnonzero(~regular & finite)
    if refactor.size:
        lam[refactor], vectors[refactor], c[refactor], regular[refactor] = _from_qr(
            problems, index[refactor], x[refactor], evaluation.take(refactor),
            scale[refactor])
    state.diag[index], state.delta[index], state.gnorm[index] = diag, delta, gnorm
    state.xnorm[index] = np.where(first, xnorm, state.xnorm[index])
    state.lam[index], state.vectors[index], state.c[index] = lam, vectors, c
    info = state.info[index]
    info = np.where(gnorm <= gtol, 4, info)
    info = np.where(regular | (info != RUNNING), info, RANK_DEFICIENT)
    state.info[index] = info


def _from_qr(problems, index, x, evaluation, scale):
    """(lam, V, c, regular) of problems ``index`` from the QR factorisation of their scaled
    Jacobians, R and Q^T f (``problems.scaled_r``): with R = U S W^T, the scaled normal
    matrix is W S^2 W^T and c = W^T R^T Q^T f = S U^T Q^T f (MINPACK's accuracy where
    J^T J is too ill-conditioned)."""
    r, qtf = problems.scaled_r(index, x, evaluation, scale)
    finite = np.all(np.isfinite(r), axis=(1, 2)) & np.all(np.isfinite(qtf), axis=1)
    r = np.where(finite[:, None, None], r, np.eye(r.shape[1]))
    u, sigma, vt = np.linalg.svd(r)
    sigma, u, vt = sigma[:, ::-1], u[:, :, ::-1], vt[:, ::-1]  # ascending, as eigh
    c = sigma * _times(u.transpose(0, 2, 1), qtf)
    return sigma ** 2, vt.transpose(0, 2, 1), c, finite & (sigma[:, 0] > 0.0)


def _trial_step(problems, state: _State, index: np.ndarray, ftol: float, xtol: float,
                maxfev: int):
    """The inner loop's body for problems ``index``: lmpar, a trial point, its residual,
    the step-bound update, acceptance and the convergence tests; returns the problems whose
    trial point was accepted and their evaluation there."""
    lam, c = state.lam[index], state.c[index]
    delta, par, diag = state.delta[index], state.par[index], state.diag[index]
    fnorm, first = state.fnorm[index], state.first[index]
    par = _lmpar(lam, c * c, delta, par)
    inverse = 1.0 / (lam + par[:, None])
    y = _times(state.vectors[index], c * inverse)
    step = -y / diag  # (wa1)
    trial = state.x[index] + step  # (wa2)
    pnorm = np.sqrt(((diag * step) ** 2).sum(axis=1))
    delta = np.where(first, np.minimum(delta, pnorm), delta)
    with np.errstate(over="ignore", invalid="ignore"):
        evaluation = problems.evaluate(index, trial)
    fnorm1 = evaluation.fnorm
    state.nfev[index] += 1
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        actred = np.where(0.1 * fnorm1 < fnorm, 1.0 - (fnorm1 / fnorm) ** 2, -1.0)
        temp1 = np.sqrt((lam * (c * inverse) ** 2).sum(axis=1)) / fnorm
        temp2 = (np.sqrt(par) * pnorm) / fnorm
        prered = temp1 ** 2 + temp2 ** 2 / 0.5
        dirder = -(temp1 ** 2 + temp2 ** 2)
        ratio = np.where(prered != 0.0, actred / prered, 0.0)
        shrink = ratio <= 0.25
        temp = np.where(actred >= 0.0, 0.5, 0.5 * dirder / (dirder + 0.5 * actred))
        temp = np.where((0.1 * fnorm1 >= fnorm) | (temp < 0.1), 0.1, temp)
        grow = ~shrink & ((par == 0.0) | (ratio >= 0.75))
        delta = np.where(shrink, temp * np.minimum(delta, pnorm / 0.1),
                         np.where(grow, pnorm / 0.5, delta))
        par = np.where(shrink, par / temp, np.where(grow, 0.5 * par, par))
    success = ratio >= 1e-4
    rows = np.flatnonzero(success)
    accepted = index[rows]
    state.x[accepted] = trial[rows]
    state.fnorm[accepted] = fnorm1[rows]
    xnorm = state.xnorm[index]
    xnorm[rows] = np.sqrt(((diag[rows] * trial[rows]) ** 2).sum(axis=1))
    state.xnorm[index] = xnorm
    state.first[accepted] = False
    state.delta[index], state.par[index] = delta, par
    small = (np.abs(actred) <= ftol) & (prered <= ftol) & (0.5 * ratio <= 1.0)
    info = np.where(small, 1, RUNNING)
    bounded = delta <= xtol * xnorm
    info = np.where(bounded, np.where(info == 1, 3, 2), info)
    stringent = np.full(index.size, RUNNING)
    stringent = np.where(state.nfev[index] >= maxfev, 5, stringent)
    stringent = np.where((np.abs(actred) <= _EPSMCH) & (prered <= _EPSMCH)
                         & (0.5 * ratio <= 1.0), 6, stringent)
    stringent = np.where(delta <= _EPSMCH * xnorm, 7, stringent)
    stringent = np.where(state.gnorm[index] <= _EPSMCH, 8, stringent)
    state.info[index] = np.where(info != RUNNING, info, stringent)
    return accepted, (evaluation if rows.size == index.size else evaluation.take(rows))


__all__ = ["MAX_CONDITION", "NOT_FINITE", "RANK_DEFICIENT", "RUNNING", "lmder"]
