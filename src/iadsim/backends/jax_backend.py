"""Batched, compiled integration with JAX + diffrax (float64): the backend's entry point.

The vector field is :class:`iadsim.dynamics.EquationsOfMotion` itself, called with a
``jax.numpy`` array namespace: the physics is written once and shared with the SciPy
reference path (:mod:`iadsim.simulate`).  Importing this module (or any module of the
backend) enables ``jax_enable_x64``.

The backend's rooms, one concern each:

- :mod:`iadsim.backends.jax_config`: float64 and the program cache;
- :mod:`iadsim.backends.jax_linalg`: the package's dataclasses as pytrees, and the array
  namespace :data:`XP` with its unrolled SPD solve;
- :mod:`iadsim.backends.batches`: :class:`Batch`, :class:`Structure`, :class:`BatchResult`;
- :mod:`iadsim.backends.rodas4`: the L-stable Rosenbrock solver :class:`Rodas4`;
- :mod:`iadsim.backends.segments`: the output segments and windows, :func:`solve_batch`;
- :mod:`iadsim.backends.segment_program`: the solvers, the stop-rule event and the
  segment loop that :func:`solve_batch` runs (imported, with diffrax, only to trace a
  program the cache does not hold);
- :mod:`iadsim.backends.jacobians`: :func:`spectral_radius`, :func:`modal_eigenvalues`.

This module re-exports their public names; :class:`Rodas4` and :func:`segment_result`
(diffrax's) are imported when first asked for, and are not in ``__all__`` (a star import
would import diffrax).
"""

from iadsim.backends.batches import (
    Batch,
    BatchResult,
    Structure,
    broadcast_batch,
    concatenate_batches,
    with_interface,
)
from iadsim.backends.jacobians import (
    MODAL_COORDINATES,
    jacobians,
    modal_eigenvalues,
    spectral_radius,
)
from iadsim.backends.jax_linalg import XP, register_pytrees, replace_unchecked, solve_spd_unrolled
from iadsim.backends.segments import FIRST_STEP_S, SEGMENT_POINTS, segment_table, solve_batch
from iadsim.solver_options import SOLVERS, BackendOptions, output_times
from iadsim.stop_rules import STATUSES, TERMINATIONS
from iadsim.vehicle import Interface


def __getattr__(name: str):
    """The names that need diffrax, imported on first use (PEP 562)."""
    if name == "Rodas4":
        from iadsim.backends.rodas4 import Rodas4

        return Rodas4
    if name == "segment_result":
        from iadsim.backends.segment_program import segment_result

        return segment_result
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "FIRST_STEP_S", "MODAL_COORDINATES", "SEGMENT_POINTS", "SOLVERS", "STATUSES",
    "TERMINATIONS", "XP", "BackendOptions", "Batch", "BatchResult", "Interface",
    "Structure", "broadcast_batch", "concatenate_batches", "jacobians", "modal_eigenvalues",
    "output_times", "register_pytrees", "replace_unchecked",
    "segment_table", "solve_batch", "solve_spd_unrolled", "spectral_radius", "with_interface",
]
