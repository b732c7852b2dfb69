"""The backend's arrays: the package's dataclasses as JAX pytrees, and the array namespace
the physics is called with (``jax.numpy`` plus an unrolled solve for small SPD systems), and
the unrolled LU factorisation the Rosenbrock solver's linear systems use.

The frozen dataclasses the equations are made of (vehicle, bodies, interface, aerodynamic
models, atmospheres) are registered here -- not in the core package, which stays
importable without JAX -- as pytrees whose numeric fields are leaves.  A batch of cases is
one such pytree whose leaves carry a leading case axis, and ``jax.vmap`` maps over it.
"""

from iadsim.backends import jax_config  # noqa: F401 -- first: float64 before diffrax

# isort: split

import dataclasses

import jax
import jax.numpy as jnp

# ----------------------------------------------------------------------------- pytrees

_REGISTERED: dict = {}


def _is_static(value) -> bool:
    """Python switches and labels are structure (they select code paths), not leaves."""
    return value is None or isinstance(value, (bool, str))


def _register(cls, example) -> None:
    """Register ``cls``; its static fields are those holding ``None``/bool/str in
    ``example`` (fixed per class, so a tree of booleans made by ``tree_map`` -- as equinox
    filters do -- keeps the same structure)."""
    names = tuple(f.name for f in dataclasses.fields(cls))
    static_names = tuple(name for name in names if _is_static(getattr(example, name)))
    data_names = tuple(name for name in names if name not in static_names)

    def flatten(obj):
        return (tuple(getattr(obj, name) for name in data_names),
                tuple(getattr(obj, name) for name in static_names))

    def unflatten(static, children):
        # Bypass __init__ / __post_init__: leaves may be tracers or batched arrays, which
        # the construction-time validators rightly reject.  The host-side objects the
        # batch was made from were validated when they were built.
        obj = object.__new__(cls)
        for name, value in zip(data_names, children, strict=True):
            object.__setattr__(obj, name, value)
        for name, value in zip(static_names, static, strict=True):
            object.__setattr__(obj, name, value)
        return obj

    jax.tree_util.register_pytree_node(cls, flatten, unflatten)
    _REGISTERED[cls] = static_names


def register_pytrees(obj) -> None:
    """Register the dataclass types found in ``obj`` (recursively) as JAX pytrees.

    Numeric fields (floats, arrays) become leaves; ``None``, booleans and strings stay
    static.  Idempotent.
    """
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        cls = type(obj)
        if hasattr(cls, "tree_flatten") and hasattr(cls, "tree_unflatten"):
            # A class that says which arrays its evaluation reads (TabulatedAero).
            if cls not in _REGISTERED:
                jax.tree_util.register_pytree_node_class(cls)
                _REGISTERED[cls] = ()
            return
        if cls not in _REGISTERED:
            _register(cls, obj)
        for f in dataclasses.fields(obj):
            register_pytrees(getattr(obj, f.name))


def replace_unchecked(obj, **changes):
    """``dataclasses.replace`` without validation, for objects holding batched leaves."""
    new = object.__new__(type(obj))
    for f in dataclasses.fields(obj):
        object.__setattr__(new, f.name, changes.get(f.name, getattr(obj, f.name)))
    return new


# ----------------------------------------------------------------------------- namespace


#: Columns of the table :meth:`_JaxNamespace.materialise` stacks a tree's leaves into.
_TABLE_WIDTH = 4


class _JaxNamespace:
    """``jax.numpy`` with a ``linalg.solve`` for the small SPD systems of the dynamics, and
    :meth:`materialise` for the intermediates the 3-D equations share.

    The equations of motion end in one 4 x 4 solve with the kinetic-energy matrix, which is
    symmetric positive definite.  Under ``vmap`` on CPU, ``jnp.linalg.solve`` is a LAPACK
    call per case and costs about five times the rest of the vector field; unrolled
    Gaussian elimination (no pivoting needed for an SPD matrix) vectorises across the batch.
    Every other function is ``jax.numpy``'s own.
    """

    class linalg:  # noqa: N801  (mirrors the array-API sub-namespace)
        @staticmethod
        def solve(matrix, rhs):
            return solve_spd_unrolled(matrix, rhs)

    @staticmethod
    def materialise(tree):
        """``tree`` (a pytree of scalars per case) computed once, in one buffer.

        XLA's CPU fusion recomputes a cheap shared intermediate inside every fusion that
        consumes it: the 3-D field's kinematics and loads were computed again for each row
        of its mass matrix (3,279 arithmetic operations compiled of 1,796 traced).  Stacked
        into one 2-D table and indexed back, they are kept as a buffer (XLA neither fuses
        through the table nor removes it, as it does an ``optimization_barrier`` or a 1-D
        stack): 2,703 compiled with the kinematics, loads and inertia remainders
        materialised; the vmapped field 3.3 -> 0.8-1.2 us a case (64 cases), a 64-case
        3-D Tsit5 free-flight chunk 4.8 -> 0.85 s (R = 1.6-1.7 s).
        """
        leaves, treedef = jax.tree_util.tree_flatten(tree)
        width = _TABLE_WIDTH
        rows = -(-len(leaves) // width)
        cells = [jnp.asarray(leaf, dtype=jnp.float64) for leaf in leaves]
        cells += [jnp.zeros((), dtype=jnp.float64)] * (rows * width - len(leaves))
        table = jnp.asarray([cells[r * width:(r + 1) * width] for r in range(rows)])
        return jax.tree_util.tree_unflatten(
            treedef, [table[i // width, i % width] for i in range(len(leaves))])

    def __getattr__(self, name):
        return getattr(jnp, name)


def solve_spd_unrolled(matrix, rhs):
    """Solve ``matrix @ x = rhs`` for small SPD ``matrix`` (..., n, n), ``rhs`` (..., n, k)."""
    size = matrix.shape[-1]
    a = [[matrix[..., i, j] for j in range(size)] for i in range(size)]
    b = [rhs[..., i, :] for i in range(size)]
    for k in range(size):
        for i in range(k + 1, size):
            factor = a[i][k] / a[k][k]
            for j in range(k + 1, size):
                a[i][j] = a[i][j] - factor * a[k][j]
            b[i] = b[i] - factor[..., None] * b[k]
    x = [None] * size
    for i in reversed(range(size)):
        acc = b[i]
        for j in range(i + 1, size):
            acc = acc - a[i][j][..., None] * x[j]
        x[i] = acc / a[i][i][..., None]
    return jnp.stack(x, axis=-2)


#: The array namespace the backend passes to the physics.
XP = _JaxNamespace()


# ----------------------------------------------------------------------------- LU


def lu_factor_unrolled(matrix):
    """LU factorisation with partial pivoting of one small square matrix (n, n), unrolled.

    ``jax.scipy.linalg.lu_factor`` is a LAPACK call per matrix under ``vmap`` on CPU, and
    its ``lu_solve`` a triangular solve per right-hand side.  For the 8 x 8 systems of a
    Rodas4 step (one factorisation, six solves) on a batch of 64 they took 210 us, this
    loop, which XLA fuses across the batch, 48 us; a stiff free-flight chunk's integration
    ~20 % less time (docs/sweeps.md).

    Returns
    -------
    (lu, rows)
        L (unit diagonal, below) and U (on and above the diagonal) in one matrix, and the
        row of ``matrix`` each row of ``L @ U`` is: ``matrix[rows] == L @ U``.  The pivot is
        the first largest |entry| of the column, as LAPACK's ``getrf`` picks it.
    """
    size = matrix.shape[-1]
    index = jnp.arange(size)
    lu, rows = matrix, index
    for k in range(size - 1):
        pivot = k + jnp.argmax(jnp.abs(lu[k:, k]))
        swap = jnp.where(index == k, pivot, jnp.where(index == pivot, k, index))
        lu, rows = lu[swap], rows[swap]
        below = lu[k + 1:, k] / lu[k, k]
        lu = lu.at[k + 1:, k].set(below)
        lu = lu.at[k + 1:, k + 1:].add(-below[:, None] * lu[k, k + 1:][None, :])
    return lu, rows


def lu_solve_unrolled(factors, rhs):
    """Solve ``matrix @ x = rhs`` (rhs (n,)) with ``factors = lu_factor_unrolled(matrix)``."""
    lu, rows = factors
    size = lu.shape[-1]
    b = rhs[rows]
    y = []
    for i in range(size):
        y.append(b[i] - sum((lu[i, j] * y[j] for j in range(i)), jnp.zeros_like(b[i])))
    x = [None] * size
    for i in reversed(range(size)):
        acc = sum((lu[i, j] * x[j] for j in range(i + 1, size)), jnp.zeros_like(y[i]))
        x[i] = (y[i] - acc) / lu[i, i]
    return jnp.stack(x)


# ----------------------------------------------------------------------------- Jacobian


def difference_jacobian(field, y, f0=None):
    """d field / dy (n, n) at ``y`` (n,) by forward differences, the n perturbed states in
    one ``vmap`` (one copy of ``field`` in the program, where ``jax.jacfwd`` traces its
    tangent).  The increment of component j is sqrt(eps max(1e-5, |y_j|)), that of
    Hairer & Wanner's rodas.f; the error is of the order of sqrt(eps) relative.

    A 3-D vector field (:class:`iadsim.dynamics3d.EquationsOfMotion3D`) has 14 times the
    planar one's operations; its ``jacfwd`` program took 81 s to compile on a 2-core
    machine, this one the field's own 13 s.
    """
    f0 = field(y) if f0 is None else f0
    step = jnp.sqrt(jnp.finfo(y.dtype).eps * jnp.maximum(1e-5, jnp.abs(y)))
    shifted = y[None, :] + jnp.diag(step)
    columns = jax.vmap(field)(shifted)  # row j: field at y + step_j e_j
    return ((columns - f0[None, :]) / step[:, None]).T
