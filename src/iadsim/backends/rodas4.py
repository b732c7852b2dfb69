"""The L-stable Rosenbrock method Rodas4 on diffrax's solver interface.

diffrax 0.7.2 has no Rosenbrock method, and its ESDIRK methods (Kvaerno3/4/5) cost ~3x more
per stiff case under ``vmap`` because of their nested Newton loops; the batched backend
therefore integrates stiff cases (a stiff interface: eigenvalues of several thousand 1/s)
with this method.  Tested for its order and on a stiff linear problem
(``tests/unit/test_rodas4.py``).
"""

from iadsim.backends import jax_config  # noqa: F401 -- first: float64 before diffrax

# isort: split

from typing import ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp

from iadsim.backends.jax_linalg import (
    difference_jacobian,
    lu_factor_unrolled,
    lu_solve_unrolled,
)

# RODAS4 of Hairer & Wanner, Solving ODEs II (2nd ed., 1996), sec. IV.7 and their code
# rodas.f (METH = 1), in the transformed form of that code: with W = I / (h gamma) - J,
#   W u_i = f(y0 + sum_j A_ij u_j) + sum_j (C_ij / h) u_j,   y1 = y0 + sum_j M_j u_j.
# The method is stiffly accurate (y1 = the last stage's argument plus u_6) and L-stable;
# the embedded third-order solution differs from y1 by u_6, the error estimate.
_RODAS4_GAMMA = 0.25
_RODAS4_A = (
    (),
    (1.544,),
    (0.9466785280815826, 0.2557011698983284),
    (3.314825187068521, 2.896124015972201, 0.9986419139977817),
    (1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950),
    (1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0),
)
_RODAS4_C = (
    (),
    (-5.6688,),
    (-2.430093356833875, -0.2063599157091915),
    (-0.1073529058151375, -9.594562251023355, -20.47028614809616),
    (7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160),
    (8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136,
     -6.058818238834054),
)


class Rodas4(diffrax.AbstractAdaptiveSolver):
    """L-stable Rosenbrock method of order 4(3) for autonomous ODEs (no time derivative).

    One Jacobian (forward-mode AD of the vector field) and one LU factorisation per step,
    then six linear solves: no Newton iterations, hence no nested loops, which makes a
    step under ``vmap`` about three times cheaper than Kvaerno4's and the program five
    times quicker to trace and compile.  Dense output: cubic Hermite between the steps.

    ``jacobian``: "ad" (forward-mode AD, the planar programs') or "differences"
    (:func:`~iadsim.backends.jax_linalg.difference_jacobian`, as rodas.f itself does
    by default: a Rosenbrock method keeps its order with a Jacobian accurate to
    sqrt(eps)), which the 3-D programs use, whose AD Jacobian takes minutes to compile.
    """

    jacobian: str = eqx.field(static=True, default="ad")

    term_structure: ClassVar = diffrax.AbstractTerm
    interpolation_cls: ClassVar = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

    def order(self, terms):
        return 4

    def error_order(self, terms):
        return 4

    def init(self, terms, t0, t1, y0, args):
        return None

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        h = terms.contr(t0, t1)

        def field(y):
            return terms.vf(t0, y, args)

        f0 = field(y0)
        if self.jacobian == "ad":
            jacobian = jax.jacfwd(field)(y0)
        else:
            jacobian = difference_jacobian(field, y0, f0)
        w = jnp.eye(y0.shape[0], dtype=y0.dtype) / (h * _RODAS4_GAMMA) - jacobian
        factors = lu_factor_unrolled(w)
        stages = []
        for i in range(6):
            if i == 0:
                value = f0
            else:
                value = field(y0 + sum(a * u for a, u in zip(_RODAS4_A[i], stages, strict=True)))
                value = value + sum((c / h) * u for c, u in zip(_RODAS4_C[i], stages,
                                                               strict=True))
            stages.append(lu_solve_unrolled(factors, value))
        y1 = y0 + sum(m * u for m, u in zip(_RODAS4_A[5], stages[:5], strict=True)) + stages[5]
        y_error = stages[5]
        f1 = field(y1)
        dense_info = {"y0": y0, "y1": y1, "k": jnp.stack([h * f0, h * f1])}
        return y1, y_error, dense_info, None, diffrax.RESULTS.successful

    def func(self, terms, t0, y0, args):
        return terms.vf(t0, y0, args)
