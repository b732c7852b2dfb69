"""Jacobians of the vector field by forward-mode AD, vmapped over a batch: the spectral
radius that picks a case's solver, and the eigenvalues of the linearised motion in the
coordinates of :mod:`iadsim.modal_coordinates` (those of :mod:`iadsim.analysis.modes`).
"""

from __future__ import annotations

from iadsim.backends import jax_config  # noqa: F401 -- first: float64 before diffrax

# isort: split

from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np

from iadsim import modal_coordinates
from iadsim.backends import program_cache
from iadsim.backends.batches import Batch, padding_rows
from iadsim.backends.jax_linalg import XP, difference_jacobian
from iadsim.backends.motion import motion_of
from iadsim.dynamics import EquationsOfMotion


def _jacobians(eom, y):
    def one(eom_i, y_i):
        return jax.jacfwd(lambda state: eom_i(0.0, state, xp=XP))(y_i)
    return jax.vmap(one)(eom, y)


def _difference_jacobians(eom, y):
    """:func:`_jacobians` by forward differences
    (:func:`~iadsim.backends.jax_linalg.difference_jacobian`): the 3-D model's, whose AD
    program takes minutes to compile."""
    def one(eom_i, y_i):
        return difference_jacobian(lambda state: eom_i(0.0, state, xp=XP), y_i)
    return jax.vmap(one)(eom, y)


@jax.jit
def _eigenvalues(matrices):
    return jnp.linalg.eigvals(matrices)


#: The fewest rows a Jacobian program is compiled for.  A Jacobian costs microseconds and
#: its program seconds to compile (about 3 s on a 2-core machine), so every batch of up to
#: this many cases -- a sweep's chunk, a small sweep, one case -- shares one program.
MIN_ROWS = 64


def _padded_call(function, eom, y, *settings):
    """``function(eom, y, *settings)`` of ``y.shape[0]`` cases, computed by the program of
    :func:`_program` for :func:`~iadsim.backends.batches.padding_rows`, at least
    :data:`MIN_ROWS`."""
    rows = padding_rows(y.shape[0], MIN_ROWS)
    leaves, treedef = jax.tree_util.tree_flatten(eom)
    arrays = [np.asarray(leaf)[rows] for leaf in leaves] + [np.asarray(y)[rows]]
    return _program(function, treedef, program_cache.signature(arrays), settings)(*arrays)


@lru_cache(maxsize=32)
def _program(function, treedef, signature: tuple, settings: tuple):
    """``function`` as a program of flat arrays (the EOM's leaves, then the states),
    exported once for every process (:mod:`iadsim.backends.program_cache`): tracing the
    vector field's Jacobian took ~1.5 s of every sweep's start."""
    def flat(*arrays):
        return function(jax.tree_util.tree_unflatten(treedef, arrays[:-1]), arrays[-1],
                        *settings)

    return program_cache.exported(function.__name__, lambda: flat, program_cache.specs(signature),
                                  str(treedef), settings)


def jacobians(eom: EquationsOfMotion, y) -> np.ndarray:
    """d(dy/dt)/dy (n, 8, 8) by forward-mode AD of the vector field, at states ``y`` (n, 8)
    (padded to at least :data:`MIN_ROWS` rows, so few sizes compile)."""
    return np.asarray(_padded_call(_jacobians, eom, np.asarray(y, dtype=float)))[:len(y)]


def spectral_radius(batch: Batch) -> np.ndarray:
    """Largest |eigenvalue| of the Jacobian at each case's initial state [1/s] (planar: by
    AD; 3-D: by forward differences, accurate to ~1e-8 relative, which the choice of a
    solver at :attr:`~iadsim.solver_options.BackendOptions.stiff_radius_per_s` does not
    feel)."""
    function = _jacobians if motion_of(batch.eom).name == "planar" else _difference_jacobians
    values = np.asarray(_eigenvalues(_padded_call(function, batch.eom, batch.y0)))[:batch.size]
    return np.max(np.abs(values), axis=1)


#: The coordinates of :mod:`iadsim.modal_coordinates`, in order.
MODAL_COORDINATES = modal_coordinates.COORDINATES


def _modal_jacobians(eom, y_ref, keep: tuple, rigid: bool):
    def one(eom_i, y_i):
        z_ref = modal_coordinates.from_state(y_i, XP)

        def rates(z):
            y = modal_coordinates.to_state(z, y_i, rigid, XP)
            return modal_coordinates.rates(y, eom_i(0.0, y, xp=XP), XP)

        full = jax.jacfwd(rates)(z_ref)
        index = jnp.asarray(keep)
        return full[index][:, index]

    return jax.vmap(one)(eom, y_ref)


def modal_eigenvalues(eom: EquationsOfMotion, y_ref, coordinates) -> np.ndarray:
    """Eigenvalues (n, k) of the linearised motion at states ``y_ref`` (n, 8).

    The Jacobian is taken in the coordinates of :func:`iadsim.analysis.modes.linearise`
    (airspeed, angle of attack, pitch rates, hinge angle, common pitch, altitude), reduced
    to ``coordinates`` (the ones that linearisation keeps), by forward-mode AD instead of
    central differences, vmapped over the cases.  At a trim the coordinates do not matter;
    at a frozen point of a decelerating flight they do, hence the same ones.  Padded as
    :func:`jacobians`.
    """
    keep = tuple(MODAL_COORDINATES.index(name) for name in coordinates)
    rigid = bool(eom.vehicle.rigid)
    y_ref = np.asarray(y_ref, dtype=float)
    matrices = _padded_call(_modal_jacobians, eom, y_ref, keep, rigid)
    return np.asarray(_eigenvalues(matrices))[:len(y_ref)]
