"""The batched solve's driver: the output segments, the windows of a long run, the
compiled program looked up (:func:`solve_batch`); the program itself is
:mod:`iadsim.backends.segment_program`'s.

One diffrax solver runs a whole batch.  The relative (hinge) mode of a stiff interface
(high kappa_hat, eta_hat) has eigenvalues of several thousand 1/s while the aerodynamic
pitch periods are ~0.5 s, so callers group cases by the spectral radius of the Jacobian at
the initial state (:func:`iadsim.backends.jacobians.spectral_radius`): explicit Tsit5 below
:attr:`BackendOptions.stiff_radius_per_s`, :class:`iadsim.backends.rodas4.Rodas4` above.
Each group is its own compiled program, so soft cases pay nothing for the stiff corner.

This module imports no diffrax: a program found in the cache
(:mod:`iadsim.backends.program_cache`) runs without it, and diffrax, equinox, optimistix and
lineax (0.45-0.65 s to import) are imported only to trace a program not yet exported, or to
word a failed case's message.
"""

from __future__ import annotations

from iadsim.backends import jax_config  # noqa: F401 -- first: float64 before jax.numpy

# isort: split

import dataclasses
from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np

from iadsim import checks
from iadsim.backends import program_cache
from iadsim.backends.batches import Batch, BatchResult
from iadsim.backends.motion import PLANAR, Motion, motion_of
from iadsim.solver_options import (
    ATOL_FIELDS,
    EXPLICIT,
    IMPLICIT,
    NEWTON,
    BackendOptions,
    output_times,
)
from iadsim.stop_rules import TERMINATIONS

#: Output points per segment (see ``iadsim.backends.segment_program._compiled``).
SEGMENT_POINTS = 64
#: First trial step [s]; the controller grows it by up to 10x per accepted step.
FIRST_STEP_S = 1e-4


def segment_table(duration_s: float, samples_per_s: float):
    """The output grid cut into segments of :data:`SEGMENT_POINTS` points.

    Returns
    -------
    (times (m,), starts (k,), ends (k,), saves (k, SEGMENT_POINTS))
        Segment j integrates from starts[j] to ends[j] and saves at saves[j]; the last
        segment repeats its end time where the grid runs out.
    """
    times = output_times(duration_s, samples_per_s)
    body = times[1:]
    count = -(-body.size // SEGMENT_POINTS)
    padded = np.concatenate([body, np.full(count * SEGMENT_POINTS - body.size, body[-1])])
    saves = padded.reshape(count, SEGMENT_POINTS)
    ends = saves[:, -1].copy()
    starts = np.concatenate([[0.0], ends[:-1]])
    return times, starts, ends, saves


#: Fewest segments a program holds (16 x 64 points: 5 s at 200 samples/s).
MIN_SEGMENT_CAPACITY = 16
#: Most segments a program holds (64 x 64 points: 20.48 s at 200 samples/s); a longer
#: table is integrated in windows of this many segments, one call each (see
#: :func:`solve_batch`).
MAX_SEGMENT_CAPACITY = 64


def segment_capacity(count: int) -> int:
    """The number of segments a program is compiled for: ``count`` rounded up to a power of
    two, at least :data:`MIN_SEGMENT_CAPACITY` and at most :data:`MAX_SEGMENT_CAPACITY`.

    The segment table is an input of the program, not a constant in it, so runs of any
    duration and output rate whose segments fit share one program, and so do all runs of
    more than :data:`MAX_SEGMENT_CAPACITY` segments.
    """
    rounded = max(MIN_SEGMENT_CAPACITY, 1 << max(int(count) - 1, 0).bit_length())
    return min(rounded, MAX_SEGMENT_CAPACITY)


def _padded_table(starts, ends, saves, capacity: int):
    """The segment table filled up to ``capacity`` rows with copies of its last segment
    (never integrated: the loop stops at the table's own length)."""
    rows = np.minimum(np.arange(capacity), starts.size - 1)
    return starts[rows], ends[rows], saves[rows]


def tolerances(options: BackendOptions, motion: Motion = PLANAR) -> np.ndarray:
    """The step control's inputs of a program: ``[rtol, atol per state component of the
    motion model (8 planar, 20 in 3-D), min_step_s]``.  They are arguments, not constants,
    so tolerances do not shape a program (:func:`program_options`)."""
    atol = options.atol_vector(None if motion.name == "planar" else motion.state_names)
    return np.concatenate([[options.rtol], atol, [options.min_step_s]])


#: The segment loop's state carried from one window of segments to the next, in the
#: programs' argument and result order (see :func:`_initial_carry`).
CARRIED = ("y", "dt", "done", "t_final", "termination", "result", "steps", "rejected")


def _initial_carry(y0) -> tuple:
    """The :data:`CARRIED` state before the first segment (every case active), on the host."""
    size = y0.shape[0]
    zeros = np.zeros(size, dtype=np.int64)
    return (np.asarray(y0, dtype=float), np.full(size, FIRST_STEP_S),
            np.zeros(size, dtype=bool), np.zeros(size), zeros, zeros, zeros, zeros)


def program_options(options: BackendOptions, solver_name: str) -> BackendOptions:
    """``options`` with the fields that do not shape ``solver_name``'s program set to their
    defaults: the solver selection, the output rate (the segment table is an input), the
    minimum step, the tolerances except for the Newton solvers (inputs: :func:`tolerances`)
    and the PI gains except for the implicit ones.  Programs are cached by this."""
    defaults = BackendOptions()
    kept = {"solver": defaults.solver, "soft_solver": defaults.soft_solver,
            "stiff_solver": defaults.stiff_solver, "samples_per_s": defaults.samples_per_s,
            "stiff_radius_per_s": defaults.stiff_radius_per_s,
            "stiff_radius_3d_per_s": defaults.stiff_radius_3d_per_s,
            "min_step_s": defaults.min_step_s}
    if solver_name not in IMPLICIT:
        kept.update(implicit_pcoeff=defaults.implicit_pcoeff,
                    implicit_icoeff=defaults.implicit_icoeff)
    if solver_name not in NEWTON:  # Newton's iterations are built with rtol and atol
        kept.update(rtol=defaults.rtol, **{name: getattr(defaults, name) for name in ATOL_FIELDS})
    return dataclasses.replace(options, **kept)


@lru_cache(maxsize=16)
def _flat_program(stop_rules, capacity: int, solver_name: str, options: BackendOptions,
                  treedef, signature: tuple, motion: Motion = PLANAR):
    """The batch program of :func:`iadsim.backends.segment_program.flat_program`, exported
    once per (stop rules, capacity, solver, options, layout, shapes, motion model) for every
    process (:mod:`iadsim.backends.program_cache`); traced (importing diffrax) only on a
    miss."""
    def build():
        from iadsim.backends import segment_program

        return segment_program.flat_program(stop_rules, capacity, solver_name, options,
                                            treedef, motion)

    return program_cache.exported("solve-batch", build, program_cache.specs(signature),
                                  stop_rules, capacity, solver_name, options, str(treedef),
                                  motion.name)


def _failure_messages(failed, left_range, result, t_final, altitude) -> list[str]:
    """Per case, why it failed ("" if it did not): diffrax's message of its result code,
    or where it left the atmosphere's altitude range (diffrax is imported only for a
    failure of the solver's own)."""
    messages = _result_messages() if np.any(failed & ~left_range) else {}
    message = [(messages.get(int(r), "") or "non-finite state") if f else ""
               for r, f in zip(result, failed, strict=True)]
    for row in np.flatnonzero(left_range):
        message[row] = (f"left the atmosphere's valid altitude range at t = "
                        f"{float(t_final[row]):.6g} s, altitude {float(altitude[row]):.6g} m")
    return message


def _result_messages() -> dict[int, str]:
    """diffrax (and optimistix, lineax) result messages by code."""
    import diffrax

    return {index: message.split("\n")[0] for index, message in
            enumerate(diffrax.RESULTS._index_to_message)}


def _on_grid(saved, used, times, initial) -> np.ndarray:
    """(segments, cases, points) -> (cases, grid): the segments used, ``initial`` (the
    value at t = 0) prepended, non-finite values as NaN."""
    size = saved.shape[1]
    values = np.moveaxis(saved[:int(used)], 1, 0).reshape(size, -1)[:, :times.size - 1]
    values = np.concatenate([np.asarray(initial)[:, None], values], axis=1)
    return np.where(np.isfinite(values), values, np.nan)


def solve_batch(batch: Batch, options: BackendOptions, solver_name: str) -> BatchResult:
    """Integrate every case of ``batch`` with one compiled program of ``solver_name``: one
    call per window of :func:`segment_capacity` segments (one for a run of up to
    :data:`MAX_SEGMENT_CAPACITY`), until every case has stopped.

    The first call for a (stop rules, :func:`segment_capacity`, solver,
    :func:`program_options`, :func:`~iadsim.backends.batches.program_size`) compiles; later
    calls reuse the program.  A case that fails (non-finite state, step limit, step size
    collapse) is reported with status 'failed' and diffrax's message; the others are
    unaffected.
    """
    checks.one_of("solver_name", solver_name, EXPLICIT + IMPLICIT)
    motion = motion_of(batch.eom)
    padded = batch.padded()
    times, starts, ends, saves = segment_table(batch.structure.duration_s,
                                               options.samples_per_s)
    capacity = segment_capacity(starts.size)
    leaves, treedef = jax.tree_util.tree_flatten(padded.eom)
    fixed = [jnp.asarray(a) for a in (*leaves, padded.stop_mach, padded.alpha_limit_rad)]
    carried = _initial_carry(padded.y0)
    run, parts = None, []
    series = len(motion.series)
    for first in range(0, starts.size, capacity):
        window = slice(first, first + capacity)
        arrays = [*fixed, *(jnp.asarray(a) for a in _padded_table(
            starts[window], ends[window], saves[window], capacity)),
            jnp.asarray(np.int64(starts[window].size)),
            jnp.asarray(tolerances(options, motion)), *(jnp.asarray(a) for a in carried)]
        if run is None:
            run = _flat_program(batch.structure.stop_rules, capacity, solver_name,
                                program_options(options, solver_name), treedef,
                                program_cache.signature(arrays), motion)
        outputs = [np.asarray(x) for x in run(*arrays)]
        segments_run, carried = outputs[series], outputs[series + 1:]
        parts.append([saved[:int(segments_run)] for saved in outputs[:series]])
        if np.all(carried[CARRIED.index("done")]) or segments_run < starts[window].size:
            break
    count = batch.size  # the padding's rows are dropped
    y_final, _, _, t_final, termination, result, steps, rejected = (
        x[:count] for x in carried)
    initial = motion.at_rows(batch.y0)
    saved = {}
    for k, name in enumerate(motion.series):
        values = np.concatenate([part[k] for part in parts])[:, :count]
        saved[name] = _on_grid(values, values.shape[0], times, initial[name])
    alpha = saved[motion.series[0]]
    for name in motion.series[1:]:
        saved[name] = np.where(np.isfinite(alpha), saved[name], np.nan)
    left_range = termination == TERMINATIONS.index("altitude-range")
    failed = (termination == TERMINATIONS.index("solver-failure")) | left_range
    final_saved = [motion.at_point(y) for y in y_final]
    return BatchResult(
        time_s=times[:alpha.shape[1]], saved=saved,
        final_saved={name: np.array([point[name] for point in final_saved])
                     for name in motion.series},
        n_saved=np.isfinite(alpha).sum(axis=1), final_time_s=t_final, final_state=y_final,
        termination=termination.astype(np.int64), status=failed.astype(np.int64),
        message=_failure_messages(failed, left_range, result, t_final,
                                  y_final[:, motion.altitude_index]),
        num_steps=steps.astype(np.int64),
        num_rejected=rejected.astype(np.int64), solver=solver_name, motion=motion.name)
