"""The compiled batched solve: the vector field under ``vmap``, the solvers, the stop
rules as one diffrax event, and the loop over output segments (:func:`solve_batch`).

One diffrax solver runs a whole batch.  The relative (hinge) mode of a stiff interface
(high kappa_hat, eta_hat) has eigenvalues of several thousand 1/s while the aerodynamic
pitch periods are ~0.5 s, so callers group cases by the spectral radius of the Jacobian at
the initial state (:func:`iadsim.backends.jacobians.spectral_radius`): explicit Tsit5 below
:attr:`BackendOptions.stiff_radius_per_s`, :class:`iadsim.backends.rodas4.Rodas4` above.
Each group is its own compiled program, so soft cases pay nothing for the stiff corner.
"""

from __future__ import annotations

from iadsim.backends import jax_config  # noqa: F401 -- first: float64 before diffrax

# isort: split

import dataclasses
from functools import lru_cache

import diffrax
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx
from optimistix._solver.bisection import _BisectionState

from iadsim import checks
from iadsim.backends import program_cache
from iadsim.backends.batches import Batch, BatchResult
from iadsim.backends.jax_linalg import XP
from iadsim.backends.rodas4 import Rodas4
from iadsim.constants import DEG
from iadsim.solver_options import (
    ATOL_FIELDS,
    EXPLICIT,
    IMPLICIT,
    NEWTON,
    BackendOptions,
    output_times,
)
from iadsim.stop_rules import TERMINATIONS, StopRules


@jax.jit
def _rates(eom, t, y):
    """The equations of motion behind one jit boundary: a Rodas4 step calls the vector
    field eight times (and once more under ``jacfwd``), the event and the step controller
    more; JAX traces a jitted function once per argument layout and reuses its jaxpr, so
    tracing a Rodas4 batch program fell from about 14 s to 4 s (XLA inlines the call: the
    compiled program and its run time stay the same)."""
    return eom(t, y, xp=XP)


def _vector_field(t, y, args):
    eom, frozen = args[0], args[3]
    # A stopped case is frozen (zero derivative): the batch carries it at almost no cost.
    return jnp.where(frozen, 0.0, _rates(eom, t, y))


def _solver(name: str, options: BackendOptions):
    if name == "rodas4":
        return Rodas4()
    if name in EXPLICIT:
        return {"tsit5": diffrax.Tsit5, "dopri5": diffrax.Dopri5, "dopri8": diffrax.Dopri8}[name]()
    implicit = {"kvaerno3": diffrax.Kvaerno3, "kvaerno4": diffrax.Kvaerno4,
                "kvaerno5": diffrax.Kvaerno5}[name]
    root_finder = diffrax.VeryChord(rtol=options.rtol, atol=jnp.asarray(options.atol_vector()),
                                    linear_solver=lx.LU())
    return implicit(root_finder=root_finder)


def _stop_margins(y, args, stop_rules: StopRules):
    """The margins of :mod:`iadsim.stop_rules` (args: eom, stop_mach, alpha_limit, ...)."""
    return jnp.stack(stop_rules.margins(y, args[0].atmosphere, args[1], args[2], XP))


def _save_angles(t, y, args):
    """What the output grid keeps: alpha and Delta theta = theta - theta' [deg]."""
    return jnp.arctan2(y[1], y[0]) / DEG, (y[4] - y[5]) / DEG


#: Output points per segment (see :func:`_compiled`).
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


class _BracketBisection(optx.Bisection):
    """Bisection that reads the crossing's direction from the bracket ends.

    diffrax root-finds every batch element when any of them had an event; for the others
    it hands over ``t_end - t`` (root at the upper end, decreasing).  optimistix's
    ``flip='detect'`` raises on that bracket (no sign change strictly inside), so the
    direction is detected here without the check.
    """

    def init(self, fn, y, args, options, f_struct, aux_struct, tags):
        lower = jnp.asarray(options["lower"], f_struct.dtype)
        upper = jnp.asarray(options["upper"], f_struct.dtype)
        lower_val, _ = fn(lower, args)
        upper_val, _ = fn(upper, args)
        return _BisectionState(lower=lower, upper=upper, flip=lower_val > upper_val,
                               error=jnp.array(jnp.inf, f_struct.dtype))


def _event(stop_rules: StopRules):
    """One diffrax event for all stop rules: the largest margin crossing zero upwards.

    All margins start negative (the case validates its initial state), so the first rule
    to trip is the first time their maximum crosses zero; which one it was is read from the
    margins at the event time.  One scalar condition lets the root be found by bisection on
    the step's dense output: the step brackets it, and unlike Newton's method bisection
    cannot wander off on |alpha'| (kinked at zero) when the IAD swings fast.
    """
    if not stop_rules.codes:
        return None

    def cond_fn(t, y, args, **kwargs):
        return jnp.max(_stop_margins(y, args, stop_rules))

    return diffrax.Event(cond_fn=cond_fn, direction=True,
                         root_finder=_BracketBisection(rtol=1e-12, atol=1e-12))


def segment_result(code, t_end, t1, finite_slope):
    """diffrax's result code of one segment, corrected for two cases (jnp scalars):

    - a NaN or inf in the vector field makes diffrax reject every step (the error estimate
      is inf) until the minimum step or ``max_steps``: reported as ``nonfinite``;
    - diffrax tests the minimum step on the step it proposes after the last one, which
      the segment's end clips: a remainder below ``min_step_s`` / 10 reports
      ``dt_min_reached`` although the segment reached ``t1``: reported as successful.
    """
    results = diffrax.RESULTS
    gave_up = (code == results.max_steps_reached._value) | \
        (code == results.dt_min_reached._value)
    code = jnp.where(gave_up & ~finite_slope, results.nonfinite._value, code)
    arrived = (code == results.dt_min_reached._value) & (t_end == t1) & finite_slope
    return jnp.where(arrived, results.successful._value, code)


def tolerances(options: BackendOptions) -> np.ndarray:
    """The step control's inputs of a program: ``[rtol, atol per state component (8),
    min_step_s]``.  They are arguments, not constants, so tolerances do not shape a program
    (:func:`program_options`)."""
    return np.concatenate([[options.rtol], options.atol_vector(), [options.min_step_s]])


def _segment_solve(stop_rules: StopRules, solver_name: str, options: BackendOptions):
    """The solve of one case over one output segment, as :func:`_compiled` vmaps it.

    The step controller reads its tolerances and minimum step from ``control``
    (:func:`tolerances`); the Newton iterations of the ESDIRK solvers use ``options``' own.
    Returns the saved angles, the end time and state, the stop rule that fired (its
    :data:`TERMINATIONS` code, 0 for none), the corrected result code (:func:`segment_result`)
    and the step counts.
    """
    event = _event(stop_rules)
    stop_codes = jnp.asarray(list(stop_rules.codes) or [0])
    solver = _solver(solver_name, options)
    gains = ({"pcoeff": options.implicit_pcoeff, "icoeff": options.implicit_icoeff}
             if solver_name in IMPLICIT else {})

    def segment(eom, stop_mach, alpha_limit, y, dt0, frozen, t0, t1, ts, control):
        controller = diffrax.PIDController(rtol=control[0], atol=control[1:-1],
                                           dtmin=control[-1], force_dtmin=False, **gains)
        saveat = diffrax.SaveAt(subs=(diffrax.SubSaveAt(ts=ts, fn=_save_angles),
                                      diffrax.SubSaveAt(t1=True)))
        args = (eom, stop_mach, alpha_limit, frozen)
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(_vector_field), solver, t0=t0, t1=t1, dt0=dt0, y0=y,
            args=args, saveat=saveat,
            stepsize_controller=controller, event=event, max_steps=options.max_steps,
            throw=False, adjoint=diffrax.ForwardMode())
        if event is None:
            which = jnp.asarray(0)
        else:
            reason = stop_codes[jnp.argmax(_stop_margins(sol.ys[1][0], args, stop_rules))]
            which = jnp.where(jnp.asarray(sol.event_mask), reason, 0)
        slope = _vector_field(sol.ts[1][0], sol.ys[1][0], args)
        result = segment_result(sol.result._value, sol.ts[1][0], t1,
                                jnp.all(jnp.isfinite(slope)))
        return (sol.ys[0], sol.ts[1][0], sol.ys[1][0], which, result,
                sol.stats["num_steps"], sol.stats["num_accepted_steps"],
                sol.stats["num_rejected_steps"])

    return segment


#: The segment loop's state carried from one window of segments to the next, in the
#: programs' argument and result order (see :func:`_initial_carry`).
CARRIED = ("y", "dt", "done", "t_final", "termination", "result", "steps", "rejected")


def _initial_carry(y0) -> tuple:
    """The :data:`CARRIED` state before the first segment (every case active), on the host."""
    size = y0.shape[0]
    zeros = np.zeros(size, dtype=np.int64)
    return (np.asarray(y0, dtype=float), np.full(size, FIRST_STEP_S),
            np.zeros(size, dtype=bool), np.zeros(size), zeros, zeros, zeros, zeros)


def _loop_state(carried, capacity: int) -> dict:
    """The segment loop's state at the start of a window: the carried state, an index of 0
    and empty output buffers of ``capacity`` segments."""
    size = carried[0].shape[0]
    c = dict(zip(CARRIED, carried, strict=True))
    c.update(index=jnp.asarray(0),
             alpha=jnp.full((capacity, size, SEGMENT_POINTS), jnp.nan),
             delta_theta=jnp.full((capacity, size, SEGMENT_POINTS), jnp.nan))
    return c


def _advance(c: dict, segment_out, t0, t1) -> dict:
    """The loop state after segment ``c["index"]`` (from ``t0`` to ``t1``) whose vmapped
    :func:`_segment_solve` output is ``segment_out``: stopped and failed cases are frozen,
    the others carry their end state and step size on."""
    (alpha, delta_theta), t_end, y_end, which, result, steps, accepted, rejected = segment_out
    k = c["index"]
    active = ~c["done"]
    failed = active & (result != _SUCCESSFUL) & (result != _EVENT_OCCURRED)
    good = jnp.all(jnp.isfinite(y_end), axis=1) & ~failed
    failed = failed | (active & ~good)
    stopped = active & ((which > 0) | failed)
    # Next segment's first trial step: the mean accepted step of this one.
    dt_next = jnp.where(active, (t1 - t0) / jnp.maximum(accepted, 1), c["dt"])
    return {
        "index": k + 1,
        "y": jnp.where((active & good)[:, None], y_end, c["y"]),
        "dt": dt_next,
        "done": c["done"] | stopped,
        "t_final": jnp.where(active & good, t_end, c["t_final"]),
        "termination": jnp.where(stopped, jnp.where(failed, _FAILURE, which),
                                 c["termination"]),
        "result": jnp.where(failed, result, c["result"]),
        "steps": c["steps"] + jnp.where(active, steps, 0),
        "rejected": c["rejected"] + jnp.where(active, rejected, 0),
        "alpha": jax.lax.dynamic_update_slice(
            c["alpha"], jnp.where(active[:, None], alpha, jnp.nan)[None], (k, 0, 0)),
        "delta_theta": jax.lax.dynamic_update_slice(
            c["delta_theta"], jnp.where(active[:, None], delta_theta, jnp.nan)[None],
            (k, 0, 0)),
    }


_SUCCESSFUL = diffrax.RESULTS.successful._value
_EVENT_OCCURRED = diffrax.RESULTS.event_occurred._value
_FAILURE = TERMINATIONS.index("solver-failure")


def program_options(options: BackendOptions, solver_name: str) -> BackendOptions:
    """``options`` with the fields that do not shape ``solver_name``'s program set to their
    defaults: the solver selection, the output rate (the segment table is an input), the
    minimum step, the tolerances except for the Newton solvers (inputs: :func:`tolerances`)
    and the PI gains except for the implicit ones.  Programs are cached by this."""
    defaults = BackendOptions()
    kept = {"solver": defaults.solver, "soft_solver": defaults.soft_solver,
            "stiff_solver": defaults.stiff_solver, "samples_per_s": defaults.samples_per_s,
            "stiff_radius_per_s": defaults.stiff_radius_per_s,
            "min_step_s": defaults.min_step_s}
    if solver_name not in IMPLICIT:
        kept.update(implicit_pcoeff=defaults.implicit_pcoeff,
                    implicit_icoeff=defaults.implicit_icoeff)
    if solver_name not in NEWTON:  # Newton's iterations are built with rtol and atol
        kept.update(rtol=defaults.rtol, **{name: getattr(defaults, name) for name in ATOL_FIELDS})
    return dataclasses.replace(options, **kept)


@lru_cache(maxsize=16)
def _compiled(stop_rules, capacity: int, solver_name: str, options: BackendOptions):
    """One jitted solve of a whole batch per (stop rules, segment capacity, solver,
    :func:`program_options`).

    Notes
    -----
    Saving many output points under ``vmap`` makes diffrax copy its whole output buffer at
    every save (the batched inner loop selects between old and new buffers), which cost
    three times the integration itself for 4000 points.  The grid is therefore covered in
    segments of :data:`SEGMENT_POINTS` points: an unbatched ``lax.while_loop`` over
    segments (its output buffer is updated in place) calls the vmapped ``diffeqsolve`` of
    each segment (:func:`_segment_solve`), carrying the state and the step size
    (:func:`_advance`), until every case has stopped or the table's ``n_segments`` are
    done.  The table (:func:`segment_table`, padded to ``capacity`` rows) is an argument,
    so the duration and the output rate do not shape the program; so is the carried state
    (:data:`CARRIED`), which the program returns: a table longer than ``capacity`` is run
    window by window, each call going on from the state the last one returned, with the
    same steps as one long loop (and output buffers of ``capacity`` segments, not of the
    whole duration: a free flight of 200 s stops by Mach at ~20 s).  Each case's steps
    depend on its own state only; a case's result can still differ in the last bit with
    the other cases of its batch (diffrax evaluates the dense output at a segment end when
    any case of the batch had an event there) and with its place in the batch (rotating
    a batch changed the bits of 1 case in 8, docs/sweeps.md), so sweeps fix the batch
    composition and order from the spec.
    """
    batched_segment = jax.vmap(_segment_solve(stop_rules, solver_name, options),
                               in_axes=(0, 0, 0, 0, 0, 0, None, None, None, None))

    def run(eom, stop_mach, alpha_limit, starts, ends, saves, n_segments, control, *carried):
        def cond(c):
            return (c["index"] < n_segments) & ~jnp.all(c["done"])

        def body(c):
            t0, t1 = starts[c["index"]], ends[c["index"]]
            out = batched_segment(eom, stop_mach, alpha_limit, c["y"], c["dt"], c["done"], t0,
                                  t1, saves[c["index"]], control)
            return _advance(c, out, t0, t1)

        c = jax.lax.while_loop(cond, body, _loop_state(carried, capacity))
        return (c["alpha"], c["delta_theta"], c["index"], *(c[name] for name in CARRIED))

    return jax.jit(run)


@lru_cache(maxsize=16)
def _flat_program(stop_rules, capacity: int, solver_name: str, options: BackendOptions,
                  treedef, signature: tuple):
    """The batch program of :func:`_compiled` as a function of the flat leaves (the EOM's,
    then the stop values, segment table, tolerances and carried state), exported once per (stop
    rules, capacity, solver, options, layout, shapes) for every process
    (:mod:`iadsim.backends.program_cache`)."""
    run = _compiled(stop_rules, capacity, solver_name, options)

    inputs = 7 + len(CARRIED)  # stop values, table, tolerances, then the carried state

    def flat(*arrays):
        eom = jax.tree_util.tree_unflatten(treedef, arrays[:-inputs])
        return run(eom, *arrays[-inputs:])

    return program_cache.exported("solve-batch", flat, program_cache.specs(signature),
                                  stop_rules, capacity, solver_name, options, str(treedef))


def _result_messages() -> dict[int, str]:
    """diffrax (and optimistix, lineax) result messages by code."""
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
    padded = batch.padded()
    times, starts, ends, saves = segment_table(batch.structure.duration_s,
                                               options.samples_per_s)
    capacity = segment_capacity(starts.size)
    leaves, treedef = jax.tree_util.tree_flatten(padded.eom)
    fixed = [jnp.asarray(a) for a in (*leaves, padded.stop_mach, padded.alpha_limit_rad)]
    carried = _initial_carry(padded.y0)
    run, alpha, delta_theta = None, [], []
    for first in range(0, starts.size, capacity):
        window = slice(first, first + capacity)
        arrays = [*fixed, *(jnp.asarray(a) for a in _padded_table(
            starts[window], ends[window], saves[window], capacity)),
            jnp.asarray(np.int64(starts[window].size)), jnp.asarray(tolerances(options)),
            *(jnp.asarray(a) for a in carried)]
        if run is None:
            run = _flat_program(batch.structure.stop_rules, capacity, solver_name,
                                program_options(options, solver_name), treedef,
                                program_cache.signature(arrays))
        saved_alpha, saved_delta, segments_run, *carried = (
            np.asarray(x) for x in run(*arrays))
        alpha.append(saved_alpha[:int(segments_run)])
        delta_theta.append(saved_delta[:int(segments_run)])
        if np.all(carried[CARRIED.index("done")]) or segments_run < starts[window].size:
            break
    count = batch.size  # the padding's rows are dropped
    alpha = np.concatenate(alpha)[:, :count]
    delta_theta = np.concatenate(delta_theta)[:, :count]
    used = alpha.shape[0]
    y_final, _, _, t_final, termination, result, steps, rejected = (
        x[:count] for x in carried)
    alpha = _on_grid(alpha, used, times, np.degrees(np.arctan2(batch.y0[:, 1],
                                                               batch.y0[:, 0])))
    delta_theta = _on_grid(delta_theta, used, times,
                           np.degrees(batch.y0[:, 4] - batch.y0[:, 5]))
    delta_theta = np.where(np.isfinite(alpha), delta_theta, np.nan)
    left_range = termination == TERMINATIONS.index("altitude-range")
    failed = (termination == TERMINATIONS.index("solver-failure")) | left_range
    messages = _result_messages()
    message = [(messages.get(int(r), "") or "non-finite state") if f else ""
               for r, f in zip(result, failed, strict=True)]
    for row in np.flatnonzero(left_range):
        message[row] = (f"left the atmosphere's valid altitude range at t = "
                        f"{float(t_final[row]):.6g} s, altitude {float(y_final[row, 6]):.6g} m")
    return BatchResult(
        time_s=times[:alpha.shape[1]], alpha_deg=alpha, delta_theta_deg=delta_theta,
        n_saved=np.isfinite(alpha).sum(axis=1), final_time_s=t_final, final_state=y_final,
        termination=termination.astype(np.int64), status=failed.astype(np.int64),
        message=message, num_steps=steps.astype(np.int64),
        num_rejected=rejected.astype(np.int64), solver=solver_name)
