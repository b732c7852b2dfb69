"""Parameter sweeps: a spec in, an :class:`xarray.Dataset` out (docs/sweeps.md).

``SweepSpec`` (:mod:`.spec`) describes the grid; :func:`run_sweep` (:mod:`.run`) computes
it with the batched JAX backend, chunk by chunk, resumably (:mod:`.store`), locally or on a
dask cluster (:mod:`.distributed`), and assembles the dataset (:mod:`.dataset`).
Importing this package does not import JAX.
"""

from iadsim.sweep.spec import Axis, SweepSpec, load


def run_sweep(spec, output=None, **options):
    """See :func:`iadsim.sweep.run.run_sweep`."""
    from iadsim.sweep.run import run_sweep as _run

    return _run(spec, output, **options)


__all__ = ["Axis", "SweepSpec", "load", "run_sweep"]
