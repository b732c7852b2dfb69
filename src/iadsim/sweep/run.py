"""Run a sweep: plan the chunks, compute the missing ones, store them, assemble the dataset.

``run_sweep(spec, output=...)`` is the entry point.  The steps:

1. **Plan**: :func:`iadsim.sweep.chunks.plan_chunks`, saved in the store's manifest before
   anything is computed (a resumed run reuses it verbatim).
2. **Compute** the missing chunks (:func:`iadsim.sweep.chunks.compute_chunk`) on a runner
   (:mod:`iadsim.sweep.distributed`).
3. **Store** each finished chunk atomically (:mod:`iadsim.sweep.store`).
4. **Assemble** the :class:`xarray.Dataset` from all chunks (:mod:`iadsim.sweep.dataset`),
   or, for a finished sweep whose output still holds the assembly of its chunks, read that
   output back.

This module does not import JAX: :mod:`iadsim.sweep.chunks` (which does, about 3 s) is
imported when a plan is made or a chunk computed (:func:`_compute_side`, a stated exception
to importing at the top), so a rerun of a finished sweep, :func:`kept_cases` and the
command line's bad-input errors never wait for it.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from iadsim.sweep import cases as sweep_cases
from iadsim.sweep import dataset as sweep_dataset
from iadsim.sweep import history
from iadsim.sweep.distributed import make_runner
from iadsim.sweep.spec import SweepSpec
from iadsim.sweep.store import Chunk, ChunkStore, default_directory


@dataclass(frozen=True)
class SweepSummary:
    """What a run did (printed by the CLI)."""

    cases: int
    computed_cases: int
    resumed_cases: int
    failures: int
    wall_time_s: float
    chunks: int
    runner: str
    complete: bool


def _compute_side():
    """:mod:`iadsim.sweep.chunks`, imported when first needed (see the module docstring)."""
    from iadsim.sweep import chunks

    return chunks


def _interface_values(spec: SweepSpec) -> dict[str, np.ndarray]:
    out = {name: np.empty(spec.size) for name in sweep_dataset.INTERFACE_COORDINATES}
    for group in sweep_cases.groups(spec):
        for name in out:
            out[name][group.indices] = getattr(group, name)
    return out


def _resolve_plan(spec: SweepSpec, store: ChunkStore | None):
    manifest = store.read_manifest() if store else None
    if manifest is not None:
        chunks = [Chunk.from_dict(c) for c in manifest["chunks"]]
        radius = np.asarray(manifest["spectral_radius_per_s"], dtype=float)
        return chunks, radius
    chunks, radius = _compute_side().plan_chunks(spec)
    if store:
        store.write_manifest({"spec": spec.to_dict(), "chunks": [c.to_dict() for c in chunks],
                              "spectral_radius_per_s": radius.tolist()})
    return chunks, radius


def kept_cases(spec: SweepSpec, output: Path | str) -> int:
    """Cases in the finished chunks of ``spec`` in the store next to ``output`` (what a
    rerun will not compute again); 0 before the manifest is written."""
    store = ChunkStore(default_directory(output), spec.content_hash())
    manifest = store.read_manifest()
    if manifest is None:
        return 0
    sizes = {c["index"]: len(c["cases"]) for c in manifest["chunks"]}
    return sum(sizes.get(index, 0) for index in store.completed())


def run_sweep(spec: SweepSpec, output: Path | str | None = None, *,
              store_directory: Path | str | None = None, workers: int | None = None,
              scheduler: str | None = None, cluster_workers: int | None = None, client=None,
              runner=None, progress: Callable[[int, int], None] | None = None,
              stop_after_chunks: int | None = None):
    """Compute a sweep (resuming from its store) and return ``(dataset, summary)``.

    Parameters
    ----------
    spec
        What to compute.
    output
        NetCDF file to write (``.nc``); its store defaults to ``OUTPUT.chunks/``.
    store_directory
        Where chunks go (None and no ``output``: nothing is stored, nothing resumes).
    workers, scheduler, cluster_workers, client
        Where chunks run (:func:`iadsim.sweep.distributed.make_runner`): local processes
        (``workers``; by default threads of this process for up to one chunk per core, else
        one process per core), a dask scheduler address, a local dask cluster of N
        workers, or an existing ``distributed.Client``.
    runner
        An open runner to use instead (not closed here): several sweeps in one pool keep
        the programs its workers compiled (``iadsim reproduce``).
    progress
        Called as ``progress(cases_done, cases_total)`` at the start and after each chunk.
    stop_after_chunks
        Compute at most this many missing chunks, then return ``(None, summary)`` (the
        store keeps them; used to exercise resumption).

    Returns
    -------
    (xarray.Dataset or None, SweepSummary)
    """
    started = time.perf_counter()
    if spec.linear_only:
        return _run_linear(spec, output, progress, started)
    if store_directory is None and output is not None:
        store_directory = default_directory(output)
    store = ChunkStore(store_directory, spec.content_hash()) if store_directory else None
    with store.locked() if store else contextlib.nullcontext():
        return _run_chunks(spec, output, store, started, workers=workers, scheduler=scheduler,
                           cluster_workers=cluster_workers, client=client, runner=runner,
                           progress=progress, stop_after_chunks=stop_after_chunks)


def _run_chunks(spec, output, store, started, *, workers, scheduler, cluster_workers, client,
                runner, progress, stop_after_chunks):
    """:func:`run_sweep` of a chunked (not linear-only) spec, its store held."""
    chunks, radius = _resolve_plan(spec, store)
    results: dict[int, dict] = {}
    done = store.completed() if store else set()
    done &= {c.index for c in chunks}
    resumed = sum(len(chunks[i].cases) for i in done)
    missing = [c for c in chunks if c.index not in done]
    if stop_after_chunks is not None:
        missing = missing[:stop_after_chunks]
    if progress:
        progress(resumed, spec.size)
    computed, runner_name = 0, "none"
    if missing:
        own = runner is None
        if own:
            runner = make_runner(workers, scheduler, cluster_workers, client,
                                 chunks=len(missing))
        runner_name = runner.name
        try:
            computed = _compute(spec, missing, radius, runner, store, results,
                                progress and (lambda count: progress(resumed + count, spec.size)),
                                writing=output is not None)
        except BaseException:
            if own:
                runner.close(cancel=True)
            raise
        if own:
            runner.close()
    complete = resumed + computed == spec.size
    summary = dict(cases=spec.size, computed_cases=computed, resumed_cases=resumed,
                   chunks=len(chunks), runner=runner_name, complete=complete)
    if not complete:
        return None, SweepSummary(failures=-1, wall_time_s=time.perf_counter() - started,
                                  **summary)
    if not computed and output is not None and store and store.assembled_output(output):
        dataset = sweep_dataset.read(output)  # a finished sweep, already assembled
        failures = int(np.sum(dataset["status"].values != "success"))
    else:
        dataset, failures = _assemble(spec, chunks, store, results)
        if output is not None:
            sweep_dataset.write_netcdf(dataset, output)
            if store:
                store.record_assembled(output)
    return dataset, SweepSummary(failures=failures, wall_time_s=time.perf_counter() - started,
                                 **summary)


def _compute(spec, missing, radius, runner, store, results, report, *, writing) -> int:
    """Run the ``missing`` chunks on ``runner``, each finished one into ``store`` (or
    ``results``); ``report(cases computed so far)`` after each unless ``report`` is None
    (``writing``: a NetCDF file will be written). Returns the cases computed."""
    spec_json = spec.to_json()
    compute_chunk = _compute_side().compute_chunk
    submitted, chunk_of = [], {}
    for chunk in dispatch_order(missing):
        handle = runner.submit(compute_chunk, spec_json, chunk.to_dict(),
                               radius[list(chunk.cases)])
        submitted.append(handle)  # keeps the handles alive: their ids are the keys
        chunk_of[id(handle)] = chunk
    while_chunks_run(runner, fit=spec.fit, writing=writing)
    computed = 0
    for handle, arrays in runner.as_completed(submitted):
        chunk = chunk_of[id(handle)]
        if store:
            store.write(chunk.index, arrays)
        else:
            results[chunk.index] = arrays
        computed += len(chunk.cases)
        if report:
            report(computed)
    return computed


def while_chunks_run(runner, *, fit: bool, writing: bool) -> None:
    """What this process would otherwise wait for after the chunks, done while a
    ``concurrent`` runner runs them: the imports of assembling (and, ``writing``, of
    writing) the dataset (:func:`iadsim.sweep.dataset.preload_lazy_imports`, 0.4 s) and,
    with ``fit`` and chunks in this process's threads, the fit's compiled kernels loaded
    from numba's cache (0.3 s, under Python's lock) while the chunks integrate (without
    it).  A warm 64-case free-flight sweep in two threads: 3.41-3.52 s wall against
    3.60-3.84 s without (R 1.39-1.43).  Nothing for a runner whose chunks run only when
    their results are asked for (:class:`iadsim.sweep.distributed.SerialRunner`)."""
    if not getattr(runner, "concurrent", False):  # (optional attributes of a runner)
        return
    sweep_dataset.preload_lazy_imports(writing=writing)
    if fit and getattr(runner, "in_this_process", False):
        _compute_side().load_fit_kernels()


def dispatch_order(chunks) -> list:
    """The chunks in the order the runner gets them: the first chunk of each solver, then
    the others in plan order.

    On an empty program cache, the first worker to meet a solver compiles its program and
    the others wait for it (:mod:`iadsim.backends.program_cache`'s lock).  In plan order
    (the stiff solver's chunks first) two workers would both start on Rodas4, one compiling
    while the other waits, and then do the same for Tsit5; with one chunk of each solver
    first they compile the two programs at once.  The order of computing does not change a
    result: a chunk's cases and its index are the plan's.
    """
    seen, first, rest = set(), [], []
    for chunk in chunks:
        (rest if chunk.solver in seen else first).append(chunk)
        seen.add(chunk.solver)
    return first + rest


def _assemble(spec, chunks, store, results):
    """(dataset, failed cases) from every chunk (stored, or in ``results``)."""
    arrays = sweep_dataset.empty_results(spec.size)
    histories = history.empty(spec.size)
    interface = {name: np.empty(spec.size) for name in sweep_dataset.INTERFACE_COORDINATES}
    interface_stored = True
    for chunk in chunks:
        part = store.read(chunk.index) if store else results[chunk.index]
        where = np.asarray(part["case_index"], dtype=np.int64)
        for name in arrays:
            if name in part:  # (a chunk stored before the variable existed keeps its fill)
                arrays[name][where] = part[name]
        history.scatter(histories, part, where)
        for name in sweep_dataset.INTERFACE_COORDINATES:
            if f"interface_{name}" in part:
                interface[name][where] = part[f"interface_{name}"]
            else:
                interface_stored = False
    if not interface_stored:  # chunks stored before they carried the interface
        interface = _interface_values(spec)
    dataset = sweep_dataset.assemble(spec, arrays, interface,
                                     sweep_cases.describe_base(spec),
                                     extra=history.dataset_variables(histories, spec.shape))
    return dataset, int(np.sum(arrays["status"] != "success"))


def _run_linear(spec, output, progress, started):
    if progress:
        progress(0, spec.size)
    values = _compute_side().linear_map(spec)
    extra = {
        name: (values.pop(name).reshape(spec.shape + (-1,)), "mode",
               {"long_name": long_name, "units": units})
        for name, (_, units, long_name) in sweep_dataset.MODE_RESULTS.items()
    }
    dataset = sweep_dataset.assemble(spec, values, _interface_values(spec),
                                     sweep_cases.describe_base(spec),
                                     catalogue=sweep_dataset.LINEAR_RESULTS, extra=extra)
    if progress:
        progress(spec.size, spec.size)
    if output is not None:
        sweep_dataset.write_netcdf(dataset, output)
    return dataset, SweepSummary(cases=spec.size, computed_cases=spec.size, resumed_cases=0,
                                 failures=0, wall_time_s=time.perf_counter() - started,
                                 chunks=1, runner="serial", complete=True)


__all__ = ["Chunk", "SweepSummary", "kept_cases", "run_sweep"]
