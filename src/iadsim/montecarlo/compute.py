"""Run a Monte Carlo spec: sample, compute the runs as a sweep, assemble the dataset.

The sampled inputs become the ``point`` list of a :class:`iadsim.sweep.SweepSpec` (one
point per run, a list axis per dispersed path), computed by
:func:`iadsim.sweep.run.run_sweep`: so the runs are chunked, stored and resumable
(``OUT.nc.chunks/``), bit-identical on rerun and whichever workers ran them, on local
processes or a dask cluster, exactly as a sweep.  The dataset is the sweep's with the
``point`` dimension renamed ``run``, every sampled input a variable named by its path (with
its distribution in the attributes), and the Monte Carlo spec in the global attributes.

With a stop rule the runs are computed in batches of ``stop.batch`` (each batch its own
sweep in the same store), and the run ends after the first batch at which the interval on
P(``stop.regime``) has a half-width below ``stop.half_width``, or at the spec's n.  The
batches are prefixes of the design for n, so the decision repeats on rerun.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from iadsim import paths
from iadsim.montecarlo import sampling, statistics
from iadsim.montecarlo.spec import MonteCarloSpec, from_json
from iadsim.sweep import dataset as sweep_dataset
from iadsim.sweep.run import run_sweep
from iadsim.sweep.store import default_directory


@dataclass(frozen=True)
class MonteCarloSummary:
    """What a run did (printed by the CLI)."""

    runs: int
    computed_runs: int
    resumed_runs: int
    failures: int
    batches: int
    wall_time_s: float
    runner: str
    complete: bool
    stop_message: str = ""


def run(spec: MonteCarloSpec, n: int | None = None, output: Path | str | None = None,
        **options):
    """Compute ``spec`` (``n`` runs, default the spec's) and return the
    :class:`xarray.Dataset` (None when ``stop_after_chunks`` cut it short).  ``options``:
    those of :func:`run_with_summary`."""
    dataset, _ = run_with_summary(spec, n, output, **options)
    return dataset


def run_with_summary(spec: MonteCarloSpec, n: int | None = None,
                     output: Path | str | None = None, *,
                     store_directory: Path | str | None = None, workers: int | None = None,
                     scheduler: str | None = None, cluster_workers: int | None = None,
                     client=None, runner=None,
                     progress: Callable[[int, int], None] | None = None,
                     stop_after_chunks: int | None = None):
    """Compute a Monte Carlo spec; ``(dataset or None, MonteCarloSummary)``.

    Parameters
    ----------
    spec, n
        What to compute: ``n`` runs (default ``spec.n``; the Saltelli base size for that
        sampler).
    output
        NetCDF file to write (``.nc``); the runs' store defaults to ``OUTPUT.chunks/``.
    store_directory, workers, scheduler, cluster_workers, client, runner, progress,
    stop_after_chunks
        As for :func:`iadsim.sweep.run.run_sweep` (``progress(done, total)`` counts runs).
    """
    started = time.perf_counter()
    n = spec.require_n(n)
    total = spec.runs(n)
    values = sampling.sample_values(spec, n)
    if store_directory is None and output is not None:
        store_directory = default_directory(output)
    batch = spec.stop.batch if spec.stop is not None else total
    parts, computed, resumed, runner_names, stop_message = [], 0, 0, [], ""
    left = stop_after_chunks
    for start in range(0, total, batch):
        stop = min(start + batch, total)
        sweep = spec.sweep_spec({path: column[start:stop] for path, column in values.items()})

        def report(done, _total, start=start):
            if progress:
                progress(start + done, total)

        dataset, summary = run_sweep(sweep, None, store_directory=store_directory,
                                     workers=workers, scheduler=scheduler,
                                     cluster_workers=cluster_workers, client=client,
                                     runner=runner, progress=report,
                                     stop_after_chunks=left)
        computed += summary.computed_cases
        resumed += summary.resumed_cases
        runner_names.append(summary.runner)
        if left is not None:
            left -= -(-summary.computed_cases // spec.chunk_size)
        if dataset is None:
            return None, MonteCarloSummary(
                runs=total, computed_runs=computed, resumed_runs=resumed, failures=-1,
                batches=len(parts) + 1, wall_time_s=time.perf_counter() - started,
                runner=_runner(runner_names), complete=False)
        parts.append(_as_runs(spec, dataset, start))
        if spec.stop is not None:
            so_far = _concatenate(parts)
            width = statistics.half_width(so_far, spec.stop.regime)
            if width < spec.stop.half_width:
                stop_message = (f"stop rule met after {stop} runs: half-width of the 95 % "
                                f"interval on P({spec.stop.regime}) = {width:.4g} < "
                                f"{spec.stop.half_width:g}")
                break
            if stop == total:
                stop_message = (f"stop rule not met at n = {total}: half-width on "
                                f"P({spec.stop.regime}) = {width:.4g} >= "
                                f"{spec.stop.half_width:g}")
            if left is not None and left <= 0 and stop < total:
                return None, MonteCarloSummary(
                    runs=total, computed_runs=computed, resumed_runs=resumed, failures=-1,
                    batches=len(parts), wall_time_s=time.perf_counter() - started,
                    runner=_runner(runner_names), complete=False)
    dataset = _finish(spec, n, _concatenate(parts), stop_message)
    if output is not None:
        sweep_dataset.write_netcdf(dataset, output)
    failures = int(np.sum(dataset["status"].values != "success"))
    return dataset, MonteCarloSummary(
        runs=int(dataset.sizes["run"]), computed_runs=computed, resumed_runs=resumed,
        failures=failures, batches=len(parts), wall_time_s=time.perf_counter() - started,
        runner=_runner(runner_names), complete=True, stop_message=stop_message)


def _runner(names) -> str:
    used = [name for name in dict.fromkeys(names) if name != "none"]
    return ", ".join(used) or "none"


def _as_runs(spec: MonteCarloSpec, dataset, start: int):
    """A sweep dataset over ``point`` as runs ``start, start + 1, ...``."""
    dataset = dataset.reset_coords().drop_vars("point").rename_dims({"point": "run"})
    dataset = dataset.assign_coords(run=("run", np.arange(start, start + dataset.sizes["run"]),
                                         {"long_name": "index of a Monte Carlo run"}))
    for dispersion in spec.dispersions:
        dataset[dispersion.path].attrs = sampling.input_attributes(dispersion)
    return dataset


def _concatenate(parts):
    if len(parts) == 1:
        return parts[0]
    return xr.concat(parts, dim="run", data_vars="all", coords="minimal",
                     compat="override", combine_attrs="override", join="exact")


def _finish(spec: MonteCarloSpec, n: int, dataset, stop_message: str):
    """The Monte Carlo dataset: inputs first, the Monte Carlo spec in the attributes."""
    order = list(spec.paths) + [name for name in dataset.data_vars if name not in spec.paths]
    dataset = dataset[order]
    attrs = dict(dataset.attrs)
    for key in ("spec_json", "spec_toml", "spec_hash", "dimensions"):
        attrs.pop(key, None)
    attrs.update({
        "title": f"iadsim Monte Carlo, {attrs.get('case', 'custom')} case",
        "montecarlo_json": spec.to_json(),
        "montecarlo_toml": spec.to_toml(),
        "montecarlo_hash": spec.content_hash(),
        "seed": spec.seed,
        "sampler": spec.sampler,
        "n": n,
        "runs": int(dataset.sizes["run"]),
        "dispersed_paths": ", ".join(spec.paths),
        "dimensions": "run",
        "stop_rule": stop_message,
    })
    dataset.attrs = attrs
    return dataset


def run_configuration(dataset, run_index: int) -> dict:
    """The explicit run configuration (the tables ``iadsim simulate`` reads) of one run of a
    Monte Carlo dataset: the spec's configuration with the run's sampled values set."""
    spec = from_json(dataset.attrs["montecarlo_json"])
    values = {}
    for dispersion in spec.dispersions:
        value = dataset[dispersion.path].values[run_index]
        if not dispersion.numeric:
            names = {str(v).lower() if isinstance(v, bool) else v: v
                     for v in dispersion.parameters["values"]}
            value = names[str(value)]
        values[dispersion.path] = value.item() if hasattr(value, "item") else value
    return paths.apply(spec.explicit, values)


__all__ = ["MonteCarloSummary", "run", "run_configuration", "run_with_summary"]
