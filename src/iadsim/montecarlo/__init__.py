"""Monte Carlo dispersions and global sensitivity (docs/montecarlo.md).

A :class:`MonteCarloSpec` (:mod:`.spec`) is a run configuration plus dispersions over its
dotted paths (:mod:`.distributions`); :mod:`.sampling` draws the inputs (pseudo-random,
Latin hypercube, scrambled Sobol' or a Saltelli design, optional rank correlations);
:func:`run` (:mod:`.compute`) computes the runs on the sweep machinery and returns an
:class:`xarray.Dataset` over ``run``; :mod:`.statistics` gives outcome probabilities and
percentiles with intervals, :mod:`.sensitivity` Sobol' indices (SALib) and a ranking, and
:mod:`.report` the figures and ``report.html`` / ``report.md``.  Importing this package
does not import JAX.
"""

from iadsim.montecarlo.distributions import DISTRIBUTIONS, Dispersion
from iadsim.montecarlo.sampling import inputs_dataset, sample_values
from iadsim.montecarlo.spec import SAMPLERS, MonteCarloSpec, StopRule, from_dict, load

# The runs import JAX (through iadsim.sweep.chunks): loaded when called, so that reading and
# checking a spec (the CLI's start-up) does not pay for it.


def run(spec, n=None, output=None, **options):
    """See :func:`iadsim.montecarlo.compute.run`: the :class:`xarray.Dataset` of the runs."""
    from iadsim.montecarlo.compute import run as _run

    return _run(spec, n, output, **options)


def run_configuration(dataset, run_index: int) -> dict:
    """See :func:`iadsim.montecarlo.compute.run_configuration`."""
    from iadsim.montecarlo.compute import run_configuration as _configuration

    return _configuration(dataset, run_index)


__all__ = ["DISTRIBUTIONS", "SAMPLERS", "Dispersion", "MonteCarloSpec", "StopRule",
           "from_dict", "inputs_dataset", "load", "run", "run_configuration",
           "sample_values"]
