"""Compiled batched backends.

:mod:`iadsim.backends.jax_backend` (JAX + diffrax) imports JAX and enables float64 when it
is imported; this package module does not, so the sweep spec and the command line stay
quick to import.  The backend's options are :mod:`iadsim.solver_options`' (re-exported).
"""

import os

from iadsim.solver_options import (
    EXPLICIT,
    IMPLICIT,
    SOLVERS,
    BackendOptions,
    output_times,
)
from iadsim.stop_rules import STATUSES, TERMINATIONS

# Equinox's runtime checks as NaN, not host callbacks: the backend's programs stay
# exportable and cacheable (:mod:`iadsim.backends.program_cache`).  Equinox reads this when
# it is imported (by diffrax), so it is set here, before any module of this package loads.
os.environ.setdefault("EQX_ON_ERROR", "nan")

__all__ = ["EXPLICIT", "IMPLICIT", "SOLVERS", "STATUSES", "TERMINATIONS", "BackendOptions",
           "output_times"]
