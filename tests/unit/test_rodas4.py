"""Rodas4 (iadsim.backends.rodas4) as a solver library tests its solvers: the measured
order of convergence on a smooth nonlinear problem, and a stiff linear problem against its
exact solution."""

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.linalg import expm, lu_factor

from iadsim.backends.jax_linalg import lu_factor_unrolled, lu_solve_unrolled
from iadsim.backends.rodas4 import Rodas4

#: Logistic growth y' = y (1 - y), y(0) = 0.1: smooth, nonlinear, autonomous (Rodas4 here
#: takes no time derivative), exact y(t) = 1 / (1 + 9 exp(-t)).
LOGISTIC_T1 = 4.0
#: Stiff linear y' = A y: eigenvalues -1e4 and -1 (the stiffness ratio of the paper's
#: stiff interface against its aerodynamic modes), eigenvectors (1, -1) and (1, 1).
STIFF = np.array([[-5000.5, 4999.5], [4999.5, -5000.5]])
STIFF_Y0 = np.array([1.0, 0.0])


@jax.jit
def _logistic_fixed(dt):
    term = diffrax.ODETerm(lambda t, y, args: y * (1.0 - y))
    sol = diffrax.diffeqsolve(term, Rodas4(), t0=0.0, t1=LOGISTIC_T1, dt0=dt,
                              y0=jnp.array([0.1]), stepsize_controller=diffrax.ConstantStepSize(),
                              max_steps=1024)
    return sol.ys[-1, 0]


def _stiff(dt, controller):
    """y(1) and the step count of the stiff problem (``dt``: first or fixed step)."""
    matrix = jnp.asarray(STIFF)
    term = diffrax.ODETerm(lambda t, y, args: matrix @ y)
    sol = diffrax.diffeqsolve(term, Rodas4(), t0=0.0, t1=1.0, dt0=dt, y0=jnp.asarray(STIFF_Y0),
                              stepsize_controller=controller, max_steps=4096)
    return sol.ys[-1], sol.stats["num_steps"]


_stiff_adaptive = jax.jit(lambda dt: _stiff(dt, diffrax.PIDController(rtol=1e-8, atol=1e-10)))
_stiff_fixed = jax.jit(lambda dt: _stiff(dt, diffrax.ConstantStepSize()))


def test_fourth_order_convergence_on_a_smooth_nonlinear_problem():
    exact = 1.0 / (1.0 + 9.0 * np.exp(-LOGISTIC_T1))
    steps = np.array([8, 16, 32, 64])
    errors = np.array([abs(float(_logistic_fixed(LOGISTIC_T1 / n)) - exact) for n in steps])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all((orders > 3.6) & (orders < 4.6)), (errors, orders)
    assert errors[-1] < 1e-8, errors


def test_stiff_linear_problem_matches_the_matrix_exponential():
    exact = expm(STIFF * 1.0) @ STIFF_Y0
    y1, steps = _stiff_adaptive(1e-4)
    assert np.allclose(np.asarray(y1), exact, rtol=1e-8, atol=1e-9), (np.asarray(y1), exact)
    # L-stable: after the fast transient the steps follow the slow mode (161 measured),
    # where an explicit method would be held to |lambda| dt < ~3, ~3000 steps.
    assert int(steps) < 400, int(steps)


@pytest.mark.parametrize(("dt", "tolerance"), [(0.05, 5e-9), (0.1, 1e-7)])
def test_fixed_steps_far_beyond_the_stiff_eigenvalue_stay_stable(dt, tolerance):
    # h lambda = -500 and -1000: an explicit method would blow up; Rodas4 damps the fast
    # mode (R(inf) = 0) and keeps the slow one to its fourth-order accuracy (measured
    # errors 8.4e-10 and 1.4e-8: halving the step gains 2^4).
    exact = expm(STIFF * 1.0) @ STIFF_Y0
    y1, _ = _stiff_fixed(dt)
    assert np.allclose(np.asarray(y1), exact, rtol=0.0, atol=tolerance), (np.asarray(y1), exact)


# ----------------------------------------------------------------------------- its LU


def _permutation_from_pivots(pivots, size):
    """LAPACK's getrf pivots (row i swapped with pivots[i], in turn) as a row order."""
    rows = np.arange(size)
    for i, p in enumerate(pivots):
        rows[[i, p]] = rows[[p, i]]
    return rows


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_unrolled_lu_is_lapacks_factorisation_under_vmap(seed):
    """A batch of W = I / (h gamma) - J matrices, one with a zero leading entry (pivoting
    required): the same pivots and factors as LAPACK's getrf, and solutions of residual
    at rounding level."""
    rng = np.random.default_rng(seed)
    size = 8
    diagonal = np.eye(size) * rng.uniform(0.1, 10.0, (16, 1, 1))
    matrices = diagonal - 50.0 * rng.normal(size=(16, size, size))
    matrices[0, 0, 0] = 0.0
    rhs = rng.normal(size=(16, size))
    lu, rows = jax.vmap(lu_factor_unrolled)(jnp.asarray(matrices))
    x = jax.vmap(lambda f0, f1, b: lu_solve_unrolled((f0, f1), b))(lu, rows, jnp.asarray(rhs))
    for m, a in enumerate(matrices):
        reference, pivots = lu_factor(a)
        assert np.array_equal(np.asarray(rows[m]), _permutation_from_pivots(pivots, size))
        assert np.allclose(np.asarray(lu[m]), reference, rtol=1e-12, atol=1e-12 * np.abs(a).max())
        residual = a @ np.asarray(x[m]) - rhs[m]
        assert np.max(np.abs(residual)) < 1e-12 * np.abs(a).max() * np.abs(np.asarray(x[m])).max()
