"""JAX as the batched backend uses it: float64 (``jax_enable_x64``) and the program cache
(:mod:`iadsim.backends.program_cache`).

Every module of the backend imports this one first, before diffrax, lineax and optimistix
(so that what they build on import is float64); importing any of them enables float64 for
the process.
"""

import jax

from iadsim.backends import program_cache

jax.config.update("jax_enable_x64", True)
program_cache.enable()
