"""Batched, compiled integration with JAX + diffrax (float64).

The vector field is :class:`iadsim.dynamics.EquationsOfMotion` itself, called with a
``jax.numpy`` array namespace: the physics is written once and shared with the SciPy
reference path (:mod:`iadsim.simulate`).  The frozen dataclasses the equations are made of
(vehicle, bodies, interface, aerodynamic models, atmospheres) are registered here -- not in
the core package, which stays importable without JAX -- as JAX pytrees whose numeric fields
are leaves.  A *batch* of cases is one such pytree whose leaves carry a leading case axis,
and ``jax.vmap`` maps one solve over it.

Importing this module enables ``jax_enable_x64``.

Solvers
-------
``solve_batch`` runs one diffrax solver on a batch.  The relative (hinge) mode of a stiff
interface (high kappa_hat, eta_hat) has eigenvalues of several thousand 1/s while the
aerodynamic pitch periods are ~0.5 s; an explicit solver is then held to steps of ~1e-3 s
by stability, not accuracy.  Callers group cases by the spectral radius of the Jacobian at
the initial state (:func:`spectral_radius`): explicit Tsit5 below
:attr:`BackendOptions.stiff_radius_per_s`, the L-stable Rosenbrock method :class:`Rodas4`
above (written here on diffrax's solver interface: diffrax 0.7.2 has no Rosenbrock
method, and its ESDIRK methods -- Kvaerno3/4/5, selectable -- cost ~3x more per stiff
case under ``vmap`` because of their nested Newton loops).  Each group is
its own compiled program, so soft cases pay nothing for the stiff corner.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache, partial
from typing import ClassVar

import jax

jax.config.update("jax_enable_x64", True)

import diffrax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import lineax as lx  # noqa: E402
import numpy as np  # noqa: E402
import optimistix as optx  # noqa: E402
from optimistix._solver.bisection import _BisectionState  # noqa: E402

from iadsim import checks, modal_coordinates  # noqa: E402
from iadsim.backends import (  # noqa: E402
    EXPLICIT,
    IMPLICIT,
    SOLVERS,
    STATUSES,
    TERMINATIONS,
    BackendOptions,
    output_times,
    program_cache,
)
from iadsim.case import Case  # noqa: E402
from iadsim.constants import DEG  # noqa: E402
from iadsim.dynamics import EquationsOfMotion  # noqa: E402
from iadsim.errors import InputError  # noqa: E402
from iadsim.stop_rules import StopRules  # noqa: E402
from iadsim.trajectory import History, past_last_sample  # noqa: E402
from iadsim.vehicle import Interface  # noqa: E402

program_cache.enable()

# ----------------------------------------------------------------------------- pytrees

_REGISTERED: dict = {}


def _is_static(value) -> bool:
    """Python switches and labels are structure (they select code paths), not leaves."""
    return value is None or isinstance(value, (bool, str))


def _register(cls, example) -> None:
    """Register ``cls``; its static fields are those holding ``None``/bool/str in
    ``example`` (fixed per class, so a tree of booleans made by ``tree_map`` -- as equinox
    filters do -- keeps the same structure)."""
    names = tuple(f.name for f in dataclasses.fields(cls))
    static_names = tuple(name for name in names if _is_static(getattr(example, name)))
    data_names = tuple(name for name in names if name not in static_names)

    def flatten(obj):
        return (tuple(getattr(obj, name) for name in data_names),
                tuple(getattr(obj, name) for name in static_names))

    def unflatten(static, children):
        # Bypass __init__ / __post_init__: leaves may be tracers or batched arrays, which
        # the construction-time validators rightly reject.  The host-side objects the
        # batch was made from were validated when they were built.
        obj = object.__new__(cls)
        for name, value in zip(data_names, children, strict=True):
            object.__setattr__(obj, name, value)
        for name, value in zip(static_names, static, strict=True):
            object.__setattr__(obj, name, value)
        return obj

    jax.tree_util.register_pytree_node(cls, flatten, unflatten)
    _REGISTERED[cls] = static_names


def register_pytrees(obj) -> None:
    """Register the dataclass types found in ``obj`` (recursively) as JAX pytrees.

    Numeric fields (floats, arrays) become leaves; ``None``, booleans and strings stay
    static.  Idempotent.
    """
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        cls = type(obj)
        if hasattr(cls, "tree_flatten") and hasattr(cls, "tree_unflatten"):
            # A class that says which arrays its evaluation reads (TabulatedAero).
            if cls not in _REGISTERED:
                jax.tree_util.register_pytree_node_class(cls)
                _REGISTERED[cls] = ()
            return
        if cls not in _REGISTERED:
            _register(cls, obj)
        for f in dataclasses.fields(obj):
            register_pytrees(getattr(obj, f.name))


def replace_unchecked(obj, **changes):
    """``dataclasses.replace`` without validation, for objects holding batched leaves."""
    new = object.__new__(type(obj))
    for f in dataclasses.fields(obj):
        object.__setattr__(new, f.name, changes.get(f.name, getattr(obj, f.name)))
    return new


# ----------------------------------------------------------------------------- namespace


class _JaxNamespace:
    """``jax.numpy`` with a ``linalg.solve`` for the small SPD systems of the dynamics.

    The equations of motion end in one 4 x 4 solve with the kinetic-energy matrix, which is
    symmetric positive definite.  Under ``vmap`` on CPU, ``jnp.linalg.solve`` is a LAPACK
    call per case and costs about five times the rest of the vector field; unrolled
    Gaussian elimination (no pivoting needed for an SPD matrix) vectorises across the batch.
    Every other function is ``jax.numpy``'s own.
    """

    class linalg:  # noqa: N801  (mirrors the array-API sub-namespace)
        @staticmethod
        def solve(matrix, rhs):
            return solve_spd_unrolled(matrix, rhs)

    def __getattr__(self, name):
        return getattr(jnp, name)


def solve_spd_unrolled(matrix, rhs):
    """Solve ``matrix @ x = rhs`` for small SPD ``matrix`` (..., n, n), ``rhs`` (..., n, k)."""
    size = matrix.shape[-1]
    a = [[matrix[..., i, j] for j in range(size)] for i in range(size)]
    b = [rhs[..., i, :] for i in range(size)]
    for k in range(size):
        for i in range(k + 1, size):
            factor = a[i][k] / a[k][k]
            for j in range(k + 1, size):
                a[i][j] = a[i][j] - factor * a[k][j]
            b[i] = b[i] - factor[..., None] * b[k]
    x = [None] * size
    for i in reversed(range(size)):
        acc = b[i]
        for j in range(i + 1, size):
            acc = acc - a[i][j][..., None] * x[j]
        x[i] = acc / a[i][i][..., None]
    return jnp.stack(x, axis=-2)


#: The array namespace the backend passes to the physics.
XP = _JaxNamespace()

# ----------------------------------------------------------------------------- options
# (jax-free, in iadsim.backends; re-exported here)

# ----------------------------------------------------------------------------- batches


@dataclass(frozen=True)
class Structure:
    """The static part of a batch: one compiled program per structure and solver."""

    duration_s: float
    has_mach_stop: bool
    has_alpha_stop: bool
    has_altitude_range: bool = False

    @classmethod
    def of(cls, case: Case, atmosphere) -> Structure:
        """The structure of ``case`` flown through ``atmosphere``."""
        rules = StopRules.of(case, atmosphere)
        return cls(duration_s=float(case.duration_s), has_mach_stop=rules.mach,
                   has_alpha_stop=rules.alpha, has_altitude_range=rules.altitude_range)

    @property
    def stop_rules(self) -> StopRules:
        return StopRules(mach=self.has_mach_stop, alpha=self.has_alpha_stop,
                         altitude_range=self.has_altitude_range)


@dataclass(frozen=True)
class Batch:
    """A batch of cases: one pytree with a leading case axis on every leaf.

    Attributes
    ----------
    eom
        :class:`EquationsOfMotion` whose numeric leaves have shape (n, ...).
    y0
        Initial states (n, 8).
    stop_mach
        Mach floor per case (n,) (unused without a Mach stop).
    alpha_limit_rad
        |alpha|, |alpha'| limit per case (n,) (unused without an angle stop).
    structure
        The static part.
    """

    eom: EquationsOfMotion
    y0: np.ndarray
    stop_mach: np.ndarray
    alpha_limit_rad: np.ndarray
    structure: Structure

    @property
    def size(self) -> int:
        return int(self.y0.shape[0])

    def take(self, index) -> Batch:
        """The cases at ``index`` (integer array; repeats allowed) as a new batch."""
        index = np.asarray(index, dtype=int)
        eom = jax.tree_util.tree_map(lambda leaf: np.asarray(leaf)[index], self.eom)
        return Batch(eom=eom, y0=self.y0[index], stop_mach=self.stop_mach[index],
                     alpha_limit_rad=self.alpha_limit_rad[index], structure=self.structure)


def broadcast_batch(eom: EquationsOfMotion, y0, stop_mach: float | None,
                    alpha_limit_rad: float | None, size: int, structure: Structure) -> Batch:
    """``size`` copies of one host-side case (then vary leaves, e.g. :func:`with_interface`)."""
    register_pytrees(eom)
    batched = jax.tree_util.tree_map(
        lambda leaf: np.broadcast_to(np.asarray(leaf, dtype=float),
                                     (size,) + np.shape(leaf)).copy(), eom)
    return Batch(eom=batched, y0=np.tile(np.asarray(y0, dtype=float), (size, 1)),
                 stop_mach=np.full(size, np.nan if stop_mach is None else stop_mach),
                 alpha_limit_rad=np.full(size, np.nan if alpha_limit_rad is None
                                         else alpha_limit_rad),
                 structure=structure)


def with_interface(batch: Batch, kappa_nm_per_rad, eta_nms_per_rad) -> Batch:
    """The batch with per-case interface stiffness and damping (arrays of shape (n,))."""
    kappa = np.asarray(kappa_nm_per_rad, dtype=float)
    eta = np.asarray(eta_nms_per_rad, dtype=float)
    if kappa.shape != (batch.size,) or eta.shape != (batch.size,):
        raise InputError("kappa_nm_per_rad", f"have shape ({batch.size},)", kappa.shape)
    joint = replace_unchecked(batch.eom.vehicle.interface, kappa_nm_per_rad=kappa,
                              eta_nms_per_rad=eta)
    vehicle = replace_unchecked(batch.eom.vehicle, interface=joint)
    return dataclasses.replace(batch, eom=replace_unchecked(batch.eom, vehicle=vehicle))


def concatenate_batches(batches) -> Batch:
    """One batch from several of the same structure and pytree layout."""
    batches = list(batches)
    first = batches[0]
    treedef = jax.tree_util.tree_structure(first.eom)
    for other in batches[1:]:
        if jax.tree_util.tree_structure(other.eom) != treedef or \
                other.structure != first.structure:
            raise InputError("batches", "share one structure (same models and switches)",
                             "different structures")
    leaves = [jax.tree_util.tree_leaves(b.eom) for b in batches]
    merged = [np.concatenate([np.asarray(case[i]) for case in leaves])
              for i in range(len(leaves[0]))]
    return Batch(eom=jax.tree_util.tree_unflatten(treedef, merged),
                 y0=np.concatenate([b.y0 for b in batches]),
                 stop_mach=np.concatenate([b.stop_mach for b in batches]),
                 alpha_limit_rad=np.concatenate([b.alpha_limit_rad for b in batches]),
                 structure=first.structure)


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class BatchResult:
    """Host-side (NumPy) results of a batched solve; one row per case.

    Attributes
    ----------
    time_s
        Output grid (m,) shared by the batch (up to the latest stop in it).
    alpha_deg
        Aeroshell angle of attack on the grid (n, m); NaN after a case stopped.
    delta_theta_deg
        Pitch difference theta - theta' on the grid (n, m); NaN after a case stopped.
    n_saved
        Valid grid points per case.
    final_time_s, final_state
        Time (n,) and state (n, 8) where each case stopped: the event root (found by
        bisection on the solver's dense output) or the duration.
    termination
        Index into :data:`TERMINATIONS`.
    status
        Index into :data:`STATUSES`.
    message
        diffrax's message for a failed case ('' otherwise).
    num_steps, num_rejected
        Solver steps (accepted + rejected) and rejected steps.
    solver
        The solver that ran the batch.
    """

    time_s: np.ndarray
    alpha_deg: np.ndarray
    delta_theta_deg: np.ndarray
    n_saved: np.ndarray
    final_time_s: np.ndarray
    final_state: np.ndarray
    termination: np.ndarray
    status: np.ndarray
    message: list
    num_steps: np.ndarray
    num_rejected: np.ndarray
    solver: str

    def series(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """(time [s], alpha [deg]) of one case: its grid samples plus the stopping point
        when that is not a grid point (as the SciPy path's :class:`Trajectory`)."""
        time, alpha, _ = self.history(index)
        return time, alpha

    def history(self, index: int) -> History:
        """The angle histories of one case, on the samples of :meth:`series` (the view
        :meth:`iadsim.Trajectory.history` gives of a SciPy run)."""
        count = int(self.n_saved[index])
        time, alpha = self.time_s[:count], self.alpha_deg[index, :count]
        delta_theta = self.delta_theta_deg[index, :count]
        t_end = float(self.final_time_s[index])
        if self.status[index] == 0 and count and past_last_sample(time, t_end):
            y = self.final_state[index]
            time = np.append(time, t_end)
            alpha = np.append(alpha, math.degrees(math.atan2(y[1], y[0])))
            delta_theta = np.append(delta_theta, math.degrees(y[4] - y[5]))
        return History(time, alpha, delta_theta)

    def termination_name(self, index: int) -> str:
        """The termination of one case (:data:`iadsim.stop_rules.TERMINATIONS`)."""
        return TERMINATIONS[int(self.termination[index])]

    def status_name(self, index: int) -> str:
        """The status of one case (:data:`iadsim.stop_rules.STATUSES`)."""
        return STATUSES[int(self.status[index])]


# ----------------------------------------------------------------------------- the solve


# ----------------------------------------------------------------------------- Rodas4

# RODAS4 of Hairer & Wanner, Solving ODEs II (2nd ed., 1996), sec. IV.7 and their code
# rodas.f (METH = 1), in the transformed form of that code: with W = I / (h gamma) - J,
#   W u_i = f(y0 + sum_j A_ij u_j) + sum_j (C_ij / h) u_j,   y1 = y0 + sum_j M_j u_j.
# The method is stiffly accurate (y1 = the last stage's argument plus u_6) and L-stable;
# the embedded third-order solution differs from y1 by u_6, the error estimate.
_RODAS4_GAMMA = 0.25
_RODAS4_A = (
    (),
    (1.544,),
    (0.9466785280815826, 0.2557011698983284),
    (3.314825187068521, 2.896124015972201, 0.9986419139977817),
    (1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950),
    (1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0),
)
_RODAS4_C = (
    (),
    (-5.6688,),
    (-2.430093356833875, -0.2063599157091915),
    (-0.1073529058151375, -9.594562251023355, -20.47028614809616),
    (7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160),
    (8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136,
     -6.058818238834054),
)


class Rodas4(diffrax.AbstractAdaptiveSolver):
    """L-stable Rosenbrock method of order 4(3) for autonomous ODEs (no time derivative).

    One Jacobian (forward-mode AD of the vector field) and one LU factorisation per step,
    then six linear solves: no Newton iterations, hence no nested loops, which makes a
    step under ``vmap`` about three times cheaper than Kvaerno4's and the program five
    times quicker to trace and compile.  Dense output: cubic Hermite between the steps.
    """

    term_structure: ClassVar = diffrax.AbstractTerm
    interpolation_cls: ClassVar = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

    def order(self, terms):
        return 4

    def error_order(self, terms):
        return 4

    def init(self, terms, t0, t1, y0, args):
        return None

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        h = terms.contr(t0, t1)

        def field(y):
            return terms.vf(t0, y, args)

        f0 = field(y0)
        jacobian = jax.jacfwd(field)(y0)
        w = jnp.eye(y0.shape[0], dtype=y0.dtype) / (h * _RODAS4_GAMMA) - jacobian
        factors = jax.scipy.linalg.lu_factor(w)
        stages = []
        for i in range(6):
            if i == 0:
                value = f0
            else:
                value = field(y0 + sum(a * u for a, u in zip(_RODAS4_A[i], stages, strict=True)))
                value = value + sum((c / h) * u for c, u in zip(_RODAS4_C[i], stages,
                                                               strict=True))
            stages.append(jax.scipy.linalg.lu_solve(factors, value))
        y1 = y0 + sum(m * u for m, u in zip(_RODAS4_A[5], stages[:5], strict=True)) + stages[5]
        y_error = stages[5]
        f1 = field(y1)
        dense_info = {"y0": y0, "y1": y1, "k": jnp.stack([h * f0, h * f1])}
        return y1, y_error, dense_info, None, diffrax.RESULTS.successful

    def func(self, terms, t0, y0, args):
        return terms.vf(t0, y0, args)


def _vector_field(t, y, args):
    eom, frozen = args[0], args[3]
    # A stopped case is frozen (zero derivative): the batch carries it at almost no cost.
    return jnp.where(frozen, 0.0, eom(t, y, xp=XP))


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


def _stop_margins(y, args, structure: Structure):
    """The margins of :mod:`iadsim.stop_rules` (args: eom, stop_mach, alpha_limit, ...)."""
    return jnp.stack(structure.stop_rules.margins(y, args[0].atmosphere, args[1], args[2], XP))


def _stop_codes(structure: Structure) -> list[int]:
    return list(structure.stop_rules.codes)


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


def _event(structure: Structure):
    """One diffrax event for all stop rules: the largest margin crossing zero upwards.

    All margins start negative (the case validates its initial state), so the first rule
    to trip is the first time their maximum crosses zero; which one it was is read from the
    margins at the event time.  One scalar condition lets the root be found by bisection on
    the step's dense output: the step brackets it, and unlike Newton's method bisection
    cannot wander off on |alpha'| (kinked at zero) when the IAD swings fast.
    """
    if not _stop_codes(structure):
        return None

    def cond_fn(t, y, args, **kwargs):
        return jnp.max(_stop_margins(y, args, structure))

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


@lru_cache(maxsize=16)
def _compiled(structure: Structure, solver_name: str, options: BackendOptions):
    """One jitted solve of a whole batch per (structure, solver, options).

    Notes
    -----
    Saving many output points under ``vmap`` makes diffrax copy its whole output buffer at
    every save (the batched inner loop selects between old and new buffers), which cost
    three times the integration itself for 4000 points.  The grid is therefore covered in
    segments of :data:`SEGMENT_POINTS` points: an unbatched ``lax.while_loop`` over
    segments (its output buffer is updated in place) calls the vmapped ``diffeqsolve`` of
    each segment, carrying the state and the step size, until every case has stopped.
    Each case's steps depend on its own state only; a case's result can still differ in the
    last bit with the other cases of its batch (diffrax evaluates the dense output at a
    segment end when any case of the batch had an event there), so sweeps fix the batch
    composition from the spec.
    """
    times, starts, ends, saves = segment_table(structure.duration_s, options.samples_per_s)
    starts, ends, saves = jnp.asarray(starts), jnp.asarray(ends), jnp.asarray(saves)
    n_segments = int(saves.shape[0])
    atol = jnp.asarray(options.atol_vector())
    event = _event(structure)
    stop_codes = jnp.asarray(_stop_codes(structure) or [0])
    solver = _solver(solver_name, options)
    gains = ({"pcoeff": options.implicit_pcoeff, "icoeff": options.implicit_icoeff}
             if solver_name in IMPLICIT else {})
    controller = diffrax.PIDController(rtol=options.rtol, atol=atol, dtmin=options.min_step_s,
                                       force_dtmin=False, **gains)
    successful = diffrax.RESULTS.successful._value
    event_occurred = diffrax.RESULTS.event_occurred._value
    failure = TERMINATIONS.index("solver-failure")

    def segment(eom, stop_mach, alpha_limit, y, dt0, frozen, t0, t1, ts):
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
            reason = stop_codes[jnp.argmax(_stop_margins(sol.ys[1][0], args, structure))]
            which = jnp.where(jnp.asarray(sol.event_mask), reason, 0)
        slope = _vector_field(sol.ts[1][0], sol.ys[1][0], args)
        result = segment_result(sol.result._value, sol.ts[1][0], t1,
                                jnp.all(jnp.isfinite(slope)))
        return (sol.ys[0], sol.ts[1][0], sol.ys[1][0], which, result,
                sol.stats["num_steps"], sol.stats["num_accepted_steps"],
                sol.stats["num_rejected_steps"])

    batched_segment = jax.vmap(segment, in_axes=(0, 0, 0, 0, 0, 0, None, None, None))

    def run(eom, y0, stop_mach, alpha_limit):
        size = y0.shape[0]
        zeros = jnp.zeros(size, dtype=jnp.int64)
        carry = {
            "index": jnp.asarray(0), "y": y0, "dt": jnp.full(size, FIRST_STEP_S),
            "done": jnp.zeros(size, dtype=bool), "t_final": jnp.zeros(size),
            "termination": zeros, "result": zeros, "steps": zeros, "rejected": zeros,
            "alpha": jnp.full((n_segments, size, SEGMENT_POINTS), jnp.nan),
            "delta_theta": jnp.full((n_segments, size, SEGMENT_POINTS), jnp.nan),
        }

        def cond(c):
            return (c["index"] < n_segments) & ~jnp.all(c["done"])

        def body(c):
            k = c["index"]
            t0, t1 = starts[k], ends[k]
            (alpha, delta_theta), t_end, y_end, which, result, steps, accepted, rejected = (
                batched_segment(eom, stop_mach, alpha_limit, c["y"], c["dt"], c["done"], t0,
                                t1, saves[k]))
            active = ~c["done"]
            failed = active & (result != successful) & (result != event_occurred)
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
                "termination": jnp.where(stopped, jnp.where(failed, failure, which),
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

        c = jax.lax.while_loop(cond, body, carry)
        return (c["alpha"], c["delta_theta"], c["index"], c["t_final"], c["y"],
                c["termination"], c["result"], c["steps"], c["rejected"])

    return times, jax.jit(run)


@lru_cache(maxsize=16)
def _flat_program(structure: Structure, solver_name: str, options: BackendOptions, treedef,
                  signature: tuple):
    """The batch program of :func:`_compiled` as a function of the flat leaves, exported once
    per (structure, solver, options, layout, shapes) for every process
    (:mod:`iadsim.backends.program_cache`)."""
    times, run = _compiled(structure, solver_name, options)

    def flat(*arrays):
        eom = jax.tree_util.tree_unflatten(treedef, arrays[:-3])
        return run(eom, *arrays[-3:])

    specs = [jax.ShapeDtypeStruct(shape, np.dtype(dtype)) for shape, dtype in signature]
    return times, program_cache.exported("solve-batch", flat, specs, structure, solver_name,
                                         options, str(treedef))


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
    """Integrate every case of ``batch`` with one compiled call of ``solver_name``.

    The first call for a (structure, solver, options, batch size) compiles; later calls
    reuse the program.  A case that fails (non-finite state, step limit, step size
    collapse) is reported with status 'failed' and diffrax's message; the others are
    unaffected.
    """
    checks.one_of("solver_name", solver_name, EXPLICIT + IMPLICIT)
    leaves, treedef = jax.tree_util.tree_flatten(batch.eom)
    arrays = [jnp.asarray(a) for a in (*leaves, batch.y0, batch.stop_mach,
                                       batch.alpha_limit_rad)]
    signature = tuple((tuple(a.shape), a.dtype.str) for a in arrays)
    times, run = _flat_program(batch.structure, solver_name, options, treedef, signature)
    out = run(*arrays)
    alpha, delta_theta, used, t_final, y_final, termination, result, steps, rejected = (
        np.asarray(x) for x in out)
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


# ----------------------------------------------------------------------------- Jacobians


@jax.jit
def _jacobians(eom, y):
    def one(eom_i, y_i):
        return jax.jacfwd(lambda state: eom_i(0.0, state, xp=XP))(y_i)
    return jax.vmap(one)(eom, y)


@jax.jit
def _eigenvalues(matrices):
    return jnp.linalg.eigvals(matrices)


def jacobians(eom: EquationsOfMotion, y) -> np.ndarray:
    """d(dy/dt)/dy (n, 8, 8) by forward-mode AD of the vector field, at states ``y`` (n, 8)."""
    return np.asarray(_jacobians(eom, jnp.asarray(y, dtype=float)))


def spectral_radius(batch: Batch) -> np.ndarray:
    """Largest |eigenvalue| of the Jacobian at each case's initial state [1/s]."""
    values = np.asarray(_eigenvalues(jnp.asarray(jacobians(batch.eom, batch.y0))))
    return np.max(np.abs(values), axis=1)


#: The coordinates of :mod:`iadsim.modal_coordinates`, in order.
MODAL_COORDINATES = modal_coordinates.COORDINATES


@partial(jax.jit, static_argnames=("keep", "rigid"))
def _modal_jacobians(eom, y_ref, keep: tuple, rigid: bool):
    def one(eom_i, y_i):
        z_ref = modal_coordinates.from_state(y_i, XP)

        def rates(z):
            y = modal_coordinates.to_state(z, y_i, rigid, XP)
            return modal_coordinates.rates(y, eom_i(0.0, y, xp=XP), XP)

        full = jax.jacfwd(rates)(z_ref)
        index = jnp.asarray(keep)
        return full[index][:, index]

    return jax.vmap(one)(eom, y_ref)


def modal_eigenvalues(eom: EquationsOfMotion, y_ref, coordinates) -> np.ndarray:
    """Eigenvalues (n, k) of the linearised motion at states ``y_ref`` (n, 8).

    The Jacobian is taken in the coordinates of :func:`iadsim.analysis.modes.linearise`
    (airspeed, angle of attack, pitch rates, hinge angle, common pitch, altitude), reduced
    to ``coordinates`` (the ones that linearisation keeps), by forward-mode AD instead of
    central differences, vmapped over the cases.  At a trim the coordinates do not matter;
    at a frozen point of a decelerating flight they do, hence the same ones.
    """
    keep = tuple(MODAL_COORDINATES.index(name) for name in coordinates)
    rigid = bool(eom.vehicle.rigid)
    matrices = _modal_jacobians(eom, jnp.asarray(y_ref, dtype=float), keep, rigid)
    return np.asarray(_eigenvalues(matrices))


__all__ = [
    "BackendOptions", "Batch", "BatchResult", "Interface", "SOLVERS", "STATUSES", "Structure",
    "TERMINATIONS", "XP", "broadcast_batch", "concatenate_batches", "jacobians",
    "modal_eigenvalues", "output_times", "register_pytrees", "solve_batch",
    "spectral_radius", "with_interface",
]
