"""The batched solve's compiled program: the vector field under ``vmap``, the solvers, the
stop rules as one diffrax event, and the loop over output segments.

:mod:`iadsim.backends.segments` drives it (the segment table, the windows of a long run,
the results) and imports this module only to trace a program that is not in the cache.
"""

from __future__ import annotations

from iadsim.backends import jax_config  # noqa: F401 -- first: float64 before diffrax

# isort: split

from functools import lru_cache

import diffrax
import jax
import jax.numpy as jnp
import lineax as lx
import optimistix as optx
from optimistix._solver.bisection import _BisectionState

from iadsim.backends.jax_linalg import XP
from iadsim.backends.motion import PLANAR, Motion
from iadsim.backends.rodas4 import Rodas4
from iadsim.backends.segments import CARRIED, SEGMENT_POINTS
from iadsim.solver_options import EXPLICIT, IMPLICIT, BackendOptions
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


def _solver(name: str, options: BackendOptions, motion: Motion):
    if name == "rodas4":
        return Rodas4() if motion.name == "planar" else Rodas4(jacobian="differences")
    if name in EXPLICIT:
        return {"tsit5": diffrax.Tsit5, "dopri5": diffrax.Dopri5, "dopri8": diffrax.Dopri8}[name]()
    implicit = {"kvaerno3": diffrax.Kvaerno3, "kvaerno4": diffrax.Kvaerno4,
                "kvaerno5": diffrax.Kvaerno5}[name]
    atol = options.atol_vector(None if motion.name == "planar" else motion.state_names)
    root_finder = diffrax.VeryChord(rtol=options.rtol, atol=jnp.asarray(atol),
                                    linear_solver=lx.LU())
    return implicit(root_finder=root_finder)


def _stop_margins(y, args, stop_rules: StopRules):
    """The margins of :mod:`iadsim.stop_rules` (args: eom, stop_mach, alpha_limit, ...)."""
    return jnp.stack(stop_rules.margins(y, args[0], args[1], args[2], XP))


def _saver(motion: Motion):
    """What the output grid keeps: the motion model's series (:mod:`iadsim.backends.motion`;
    planar: alpha and Delta theta = theta - theta' [deg])."""
    def save(t, y, args):
        return motion.on_grid(y, jnp)

    return save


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

    def terminate(self, fn, y, args, options, state, tags):
        """optimistix's test (bracket below atol + rtol |t| and |margin| < atol), or a
        bracket of adjacent floats: a margin in metres (the altitude range) changes by more
        than atol = 1e-12 between two adjacent times once |dh/dt| ulp(t) > 1e-12 m, so
        ``|margin| < atol`` alone could never be met there and the root find would end at
        its step limit, a failed case."""
        done, result = super().terminate(fn, y, args, options, state, tags)
        width = jnp.abs(state.lower - state.upper)
        resolution = 4.0 * jnp.finfo(width.dtype).eps * jnp.maximum(
            jnp.abs(state.lower), jnp.abs(state.upper))
        return done | (width <= resolution), result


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


def _segment_solve(stop_rules: StopRules, solver_name: str, options: BackendOptions,
                   motion: Motion):
    """The solve of one case over one output segment, as :func:`_compiled` vmaps it.

    The step controller reads its tolerances and minimum step from ``control``
    (:func:`~.segments.tolerances`); the Newton iterations of the ESDIRK solvers use
    ``options``' own.
    Returns the saved series (:func:`_saver`), the end time and state, the stop rule that fired (its
    :data:`TERMINATIONS` code, 0 for none), the corrected result code (:func:`segment_result`)
    and the step counts.
    """
    event = _event(stop_rules)
    stop_codes = jnp.asarray(list(stop_rules.codes) or [0])
    solver = _solver(solver_name, options, motion)
    gains = ({"pcoeff": options.implicit_pcoeff, "icoeff": options.implicit_icoeff}
             if solver_name in IMPLICIT else {})

    def segment(eom, stop_mach, alpha_limit, y, dt0, frozen, t0, t1, ts, control):
        controller = diffrax.PIDController(rtol=control[0], atol=control[1:-1],
                                           dtmin=control[-1], force_dtmin=False, **gains)
        saveat = diffrax.SaveAt(subs=(diffrax.SubSaveAt(ts=ts, fn=_saver(motion)),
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


def _loop_state(carried, capacity: int, series: int) -> dict:
    """The segment loop's state at the start of a window: the carried state, an index of 0
    and empty output buffers of ``capacity`` segments, one per saved series."""
    size = carried[0].shape[0]
    c = dict(zip(CARRIED, carried, strict=True))
    c.update(index=jnp.asarray(0),
             saved=tuple(jnp.full((capacity, size, SEGMENT_POINTS), jnp.nan)
                         for _ in range(series)))
    return c


def _advance(c: dict, segment_out, t0, t1) -> dict:
    """The loop state after segment ``c["index"]`` (from ``t0`` to ``t1``) whose vmapped
    :func:`_segment_solve` output is ``segment_out``: stopped and failed cases are frozen,
    the others carry their end state and step size on."""
    saved, t_end, y_end, which, result, steps, accepted, rejected = segment_out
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
        "saved": tuple(
            jax.lax.dynamic_update_slice(
                buffer, jnp.where(active[:, None], values, jnp.nan)[None], (k, 0, 0))
            for buffer, values in zip(c["saved"], saved, strict=True)),
    }


_SUCCESSFUL = diffrax.RESULTS.successful._value
_EVENT_OCCURRED = diffrax.RESULTS.event_occurred._value
_FAILURE = TERMINATIONS.index("solver-failure")


@lru_cache(maxsize=16)
def _compiled(stop_rules, capacity: int, solver_name: str, options: BackendOptions,
              motion: Motion = PLANAR):
    """One jitted solve of a whole batch per (stop rules, segment capacity, solver,
    :func:`~.segments.program_options`, motion model).

    Notes
    -----
    Saving many output points under ``vmap`` makes diffrax copy its whole output buffer at
    every save (the batched inner loop selects between old and new buffers), which cost
    three times the integration itself for 4000 points.  The grid is therefore covered in
    segments of :data:`SEGMENT_POINTS` points: an unbatched ``lax.while_loop`` over
    segments (its output buffer is updated in place) calls the vmapped ``diffeqsolve`` of
    each segment (:func:`_segment_solve`), carrying the state and the step size
    (:func:`_advance`), until every case has stopped or the table's ``n_segments`` are
    done.  The table (:func:`~.segments.segment_table`, padded to ``capacity`` rows) is an
    argument, so the duration and the output rate do not shape the program; so is the carried state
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
    batched_segment = jax.vmap(_segment_solve(stop_rules, solver_name, options, motion),
                               in_axes=(0, 0, 0, 0, 0, 0, None, None, None, None))

    def run(eom, stop_mach, alpha_limit, starts, ends, saves, n_segments, control, *carried):
        def cond(c):
            return (c["index"] < n_segments) & ~jnp.all(c["done"])

        def body(c):
            t0, t1 = starts[c["index"]], ends[c["index"]]
            out = batched_segment(eom, stop_mach, alpha_limit, c["y"], c["dt"], c["done"], t0,
                                  t1, saves[c["index"]], control)
            return _advance(c, out, t0, t1)

        c = jax.lax.while_loop(cond, body, _loop_state(carried, capacity,
                                                       len(motion.series)))
        return (*c["saved"], c["index"], *(c[name] for name in CARRIED))

    return jax.jit(run)


def flat_program(stop_rules, capacity: int, solver_name: str, options: BackendOptions,
                 treedef, motion: Motion = PLANAR):
    """The program of :func:`_compiled` as a function of flat arrays: the EOM's leaves (of
    layout ``treedef``, equations of the motion model ``motion``), then the stop values,
    the segment table, the tolerances and the :data:`~iadsim.backends.segments.CARRIED`
    state.  It returns one buffer per saved series (``motion.series``), the number of
    segments run and the carried state."""
    run = _compiled(stop_rules, capacity, solver_name, options, motion)

    inputs = 7 + len(CARRIED)  # stop values, table, tolerances, then the carried state

    def flat(*arrays):
        eom = jax.tree_util.tree_unflatten(treedef, arrays[:-inputs])
        return run(eom, *arrays[-inputs:])

    return flat


__all__ = ["flat_program", "segment_result"]
