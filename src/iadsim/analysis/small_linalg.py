"""The dense linear algebra of the eq-28 refinement, compiled: Householder QR, and the
eigen-decomposition and singular values of 9 x 9 matrices by Jacobi rotations.

numba compiles ``np.linalg`` through general wrappers (layouts, workspace queries, error
messages) that cost it tens of seconds on a first run; these loops compile in a few and
are as accurate: Householder reflections are LAPACK's ``dgeqr2`` without pivoting, and
Jacobi's method (cyclic, rotations skipped below eps relative to the diagonal, Demmel &
Veselic 1992) resolves the small eigenvalues of a well-scaled matrix to high relative
accuracy.  References: Golub & Van Loan, Matrix Computations (4th ed.), 5.1.2, 8.5, 8.6.3.
"""

from __future__ import annotations

import numpy as np

from iadsim.analysis.compiled import fresh_cache, inner, kernel

_EPS = float(np.finfo(float).eps)

#: Jacobi sweeps before giving up (a 9 x 9 matrix converges in 6-10).
MAX_SWEEPS = 60

@kernel
def copy_vector(source, target):
    """target[:] = source[:len(target)] as a loop (numba's array assignment compiles shape
    checks with formatted messages: seconds per call site)."""
    for i in range(target.shape[0]):
        target[i] = source[i]


@kernel
def copy_matrix(source, target):
    """target[:, :] = source[:rows, :columns] of target's shape, as loops."""
    for i in range(target.shape[0]):
        for j in range(target.shape[1]):
            target[i, j] = source[i, j]


@kernel
def householder(matrix, reflections):
    """Reduce ``matrix`` (m x n, in place) by ``reflections`` Householder reflections from
    the left: its first ``reflections`` columns become R (upper triangle of the leading
    rows) and every further column c becomes Q^T c."""
    rows, columns = matrix.shape
    for k in range(min(reflections, rows)):
        alpha = matrix[k, k]
        tail = 0.0
        for i in range(k + 1, rows):
            tail += matrix[i, k] ** 2
        if tail == 0.0:
            continue  # (H = I)
        beta = -np.sqrt(alpha * alpha + tail) if alpha >= 0.0 else np.sqrt(alpha * alpha + tail)
        tau = (beta - alpha) / beta
        scale = 1.0 / (alpha - beta)
        for i in range(k + 1, rows):
            matrix[i, k] *= scale  # (v, with v_k = 1)
        matrix[k, k] = beta
        for j in range(k + 1, columns):
            w = matrix[k, j]
            for i in range(k + 1, rows):
                w += matrix[i, k] * matrix[i, j]
            w *= tau
            matrix[k, j] -= w
            for i in range(k + 1, rows):
                matrix[i, j] -= w * matrix[i, k]
        for i in range(k + 1, rows):
            matrix[i, k] = 0.0


@inner
def _rotation(theta):
    """(c, s) of the Jacobi rotation with cot 2 phi = theta (the smaller angle)."""
    if abs(theta) > 1e150:
        t = 0.5 / theta
    else:
        t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
        if theta < 0.0:
            t = -t
    c = 1.0 / np.sqrt(t * t + 1.0)
    return c, t * c


@inner
def _rotate_columns(matrix, p, q, c, s):
    for k in range(matrix.shape[0]):
        mp, mq = matrix[k, p], matrix[k, q]
        matrix[k, p] = c * mp - s * mq
        matrix[k, q] = s * mp + c * mq


@inner
def _ascending(values, vectors, weights):
    """Sort ``values`` ascending, with the columns of ``vectors`` and ``weights``."""
    n = values.size
    for i in range(1, n):
        j = i
        while j > 0 and values[j - 1] > values[j]:
            values[j - 1], values[j] = values[j], values[j - 1]
            weights[j - 1], weights[j] = weights[j], weights[j - 1]
            for k in range(vectors.shape[0]):
                vectors[k, j - 1], vectors[k, j] = vectors[k, j], vectors[k, j - 1]
            j -= 1


@kernel
def symmetric_eigen(matrix):
    """(eigenvalues ascending, eigenvectors as columns) of a symmetric matrix (cyclic
    Jacobi).  Off-diagonal entries below eps sqrt(|a_pp a_qq|) count as zero."""
    n = matrix.shape[0]
    a = matrix.copy()
    vectors = np.eye(n)
    for _ in range(MAX_SWEEPS):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = a[p, q]
                if abs(apq) <= _EPS * np.sqrt(abs(a[p, p] * a[q, q])):
                    continue
                rotated = True
                c, s = _rotation((a[q, q] - a[p, p]) / (2.0 * apq))
                _rotate_columns(a, p, q, c, s)
                for k in range(n):  # (rows p, q: A <- J^T A J)
                    ap, aq = a[p, k], a[q, k]
                    a[p, k] = c * ap - s * aq
                    a[q, k] = s * ap + c * aq
                a[p, q] = a[q, p] = 0.0
                _rotate_columns(vectors, p, q, c, s)
        if not rotated:
            break
    values = np.empty(n)
    for i in range(n):
        values[i] = a[i, i]
    _ascending(values, vectors, np.empty(n))
    return values, vectors


@kernel
def singular_pairs(r, qtf):
    """For R (n x n) with R V = W (one-sided Jacobi, Hestenes 1958: columns of W
    orthogonal): (singular values ascending, V, W^T qtf), i.e. the eigenvalues' square
    roots, eigenvectors of R^T R and V^T R^T qtf."""
    n = r.shape[1]
    w = r.copy()
    vectors = np.eye(n)
    for _ in range(MAX_SWEEPS):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                alpha = beta = gamma = 0.0
                for k in range(w.shape[0]):
                    alpha += w[k, p] ** 2
                    beta += w[k, q] ** 2
                    gamma += w[k, p] * w[k, q]
                if gamma == 0.0 or abs(gamma) <= _EPS * np.sqrt(alpha * beta):
                    continue
                rotated = True
                c, s = _rotation((beta - alpha) / (2.0 * gamma))
                _rotate_columns(w, p, q, c, s)
                _rotate_columns(vectors, p, q, c, s)
        if not rotated:
            break
    sigma, projected = np.empty(n), np.zeros(n)
    for i in range(n):
        total = 0.0
        for k in range(w.shape[0]):
            total += w[k, i] ** 2
            projected[i] += w[k, i] * qtf[k]
        sigma[i] = np.sqrt(total)
    _ascending(sigma, vectors, projected)
    return sigma, vectors, projected


fresh_cache(__name__)

__all__ = ["copy_matrix", "copy_vector", "householder", "singular_pairs", "symmetric_eigen"]
