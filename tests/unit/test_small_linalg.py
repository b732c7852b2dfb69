"""The fit's compiled linear algebra (``analysis/small_linalg.py``) against its definitions
and LAPACK: Householder R, Jacobi eigen-decomposition and singular values."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from iadsim.analysis import compiled, small_linalg


def graded(seed: int, condition: float, n: int = 9) -> np.ndarray:
    """A symmetric positive definite n x n matrix with eigenvalues from 1 down to
    1/condition (random eigenvectors)."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (q * np.geomspace(1.0, 1.0 / condition, n)) @ q.T


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2 ** 31), exponent=st.floats(0.0, 11.0))
def test_eigen_decomposition_reconstructs_the_matrix(seed, exponent):
    matrix = graded(seed, 10.0 ** exponent)
    values, vectors = small_linalg.symmetric_eigen(matrix)
    assert np.all(np.diff(values) >= 0.0)
    np.testing.assert_allclose(vectors.T @ vectors, np.eye(9), atol=1e-14)
    np.testing.assert_allclose((vectors * values) @ vectors.T, matrix, atol=1e-14)
    np.testing.assert_allclose(values, np.linalg.eigvalsh(matrix), rtol=0,
                               atol=1e-14 * values[-1])


def test_a_diagonal_matrix_is_its_own_decomposition():
    values = np.array([3.0, -1.0, 1e-300, 0.0, 2.5, 7.0, 1e-20, -4.0, 5.0])
    got, vectors = small_linalg.symmetric_eigen(np.diag(values))
    assert np.array_equal(got, np.sort(values))
    assert np.array_equal(np.abs(vectors), np.eye(9)[:, np.argsort(values)])


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2 ** 31), rows=st.integers(9, 80), exponent=st.floats(0.0, 8.0))
def test_householder_r_and_qtf_are_those_of_a_qr_factorisation(seed, rows, exponent):
    rng = np.random.default_rng(seed)
    matrix = rng.normal(size=(rows, 9)) @ np.diag(np.geomspace(1.0, 10.0 ** -exponent, 9))
    rhs = rng.normal(size=rows)
    work = np.column_stack([matrix, rhs])
    small_linalg.householder(work, 9)
    r, qtf = np.triu(work[:9, :9]), work[:9, 9]
    np.testing.assert_allclose(r.T @ r, matrix.T @ matrix, rtol=0,
                               atol=1e-13 * np.abs(matrix.T @ matrix).max())
    np.testing.assert_allclose(r.T @ qtf, matrix.T @ rhs, rtol=0,
                               atol=1e-13 * np.linalg.norm(matrix) * np.linalg.norm(rhs))
    assert np.allclose(work[9:, :9], 0.0)  # (the reflected columns below R)
    # |Q^T f| over all rows is |f|: the reflections are orthogonal.
    assert np.linalg.norm(work[:, 9]) == pytest.approx(np.linalg.norm(rhs), rel=1e-14)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2 ** 31), exponent=st.floats(0.0, 7.0))
def test_singular_pairs_are_those_of_r(seed, exponent):
    rng = np.random.default_rng(seed)
    r = np.triu(rng.normal(size=(9, 9))) @ np.diag(np.geomspace(1.0, 10.0 ** -exponent, 9))
    qtf = rng.normal(size=9)
    sigma, vectors, projected = small_linalg.singular_pairs(r, qtf)
    assert np.all(np.diff(sigma) >= 0.0)
    np.testing.assert_allclose(sigma, np.sort(np.linalg.svd(r, compute_uv=False)),
                               rtol=1e-12, atol=1e-15 * sigma[-1])
    np.testing.assert_allclose(vectors.T @ vectors, np.eye(9), atol=1e-13)
    # V diag(sigma^2) V^T = R^T R and the projection is V^T R^T qtf.
    np.testing.assert_allclose((vectors * sigma ** 2) @ vectors.T, r.T @ r,
                               atol=1e-13 * sigma[-1] ** 2)
    np.testing.assert_allclose(projected, vectors.T @ (r.T @ qtf),
                               atol=1e-13 * sigma[-1] * np.linalg.norm(qtf))


def test_a_singular_r_has_a_zero_singular_value():
    r = np.triu(np.ones((9, 9)))
    r[4] = 0.0  # (rank 8)
    sigma, _, _ = small_linalg.singular_pairs(r, np.ones(9))
    assert sigma[0] <= 1e-15 * sigma[-1] and sigma[1] > 1e-3


class _FakeCache:
    def __init__(self, path):
        self.cache_path, self.flushes = str(path), 0

    def flush(self):
        self.flushes += 1


class _FakeDispatcher:
    def __init__(self, path):
        self._cache = _FakeCache(path)


def test_a_kernel_cache_is_emptied_once_when_any_kernel_source_changes(tmp_path, monkeypatch):
    dispatcher = _FakeDispatcher(tmp_path)
    monkeypatch.setitem(compiled._REGISTERED, "fake.module", [dispatcher])
    compiled.fresh_cache("fake.module")  # no stamp yet: emptied, stamp written
    assert dispatcher._cache.flushes == 1
    compiled.fresh_cache("fake.module")  # same sources: kept
    assert dispatcher._cache.flushes == 1
    # Another source set (as after an edit of one kernel module): emptied again.
    monkeypatch.setattr(compiled, "KERNEL_MODULES", compiled.KERNEL_MODULES[:-1])
    compiled.fresh_cache("fake.module")
    assert dispatcher._cache.flushes == 2
