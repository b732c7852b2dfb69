"""Batches of cases for the compiled solve, and its host-side results.

A :class:`Batch` is one pytree (:mod:`iadsim.backends.jax_linalg`) whose leaves carry a
leading case axis, plus the static :class:`Structure` that selects the compiled program; a
:class:`BatchResult` holds one row per case, in the vocabulary of :mod:`iadsim.stop_rules`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import jax
import numpy as np

from iadsim.backends.jax_linalg import register_pytrees, replace_unchecked
from iadsim.case import Case
from iadsim.dynamics import EquationsOfMotion
from iadsim.errors import InputError
from iadsim.stop_rules import STATUSES, TERMINATIONS, StopRules
from iadsim.trajectory import History, past_last_sample

# ----------------------------------------------------------------------------- batches


@dataclass(frozen=True)
class Structure:
    """What a batch's cases share: the duration and the stop rules (the rules shape the
    compiled program; the duration only its segment table, see
    :func:`iadsim.backends.segments.segment_capacity`)."""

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

    def padded(self) -> Batch:
        """This batch at :func:`program_size`, padded with copies of its last case (itself
        when already that size)."""
        if program_size(self.size) == self.size:
            return self
        return self.take(padding_rows(self.size))


def program_size(count: int) -> int:
    """The batch size a program is compiled for: ``count`` rounded up to a power of two.

    Batches are padded with copies of their last case (which stop with it, so they add no
    segment and no event), so a sweep's partial chunks, small sweeps and single JAX runs
    reuse a few programs instead of compiling one per batch size.  (No larger minimum: a
    stiff single case padded to 8 rows ran 5.5 times longer, 13.8 s instead of 2.5 s.)
    """
    return 1 << max(int(count) - 1, 0).bit_length()


def padding_rows(count: int, at_least: int = 1) -> np.ndarray:
    """Row indices of a ``count``-case batch padded with its last case to
    :func:`program_size`, and to at least ``at_least`` rows."""
    return np.minimum(np.arange(max(program_size(count), at_least)), count - 1)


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


@dataclass(frozen=True)
class BatchResult:
    """Host-side (NumPy) results of a batched solve; one row per case.

    Attributes
    ----------
    time_s
        Output grid (m,) shared by the batch (up to the latest stop in it).
    saved
        The motion model's series on the grid {name: (n, m)} [deg]
        (:data:`iadsim.backends.motion.PLANAR_SERIES`, or
        :data:`~iadsim.backends.motion.SERIES_3D` in 3-D); NaN after a case stopped.
    final_saved
        The same series where each case stopped {name: (n,)}.
    n_saved
        Valid grid points per case.
    final_time_s, final_state
        Time (n,) and state (n, number of states) where each case stopped: the event root
        (found by bisection on the solver's dense output) or the duration.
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
    motion
        The motion model ("planar" or "3d").
    """

    time_s: np.ndarray
    saved: dict
    final_saved: dict
    n_saved: np.ndarray
    final_time_s: np.ndarray
    final_state: np.ndarray
    termination: np.ndarray
    status: np.ndarray
    message: list
    num_steps: np.ndarray
    num_rejected: np.ndarray
    solver: str
    motion: str = "planar"

    @property
    def alpha_deg(self) -> np.ndarray:
        """Aeroshell angle of attack atan2(w, u) on the grid (n, m)."""
        return self.saved["alpha_deg"]

    @property
    def delta_theta_deg(self) -> np.ndarray:
        """Pitch bend on the grid (n, m): theta - theta' (planar), phi_y (3-D)."""
        return self.saved["delta_theta_deg"]

    def series(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """(time [s], alpha [deg]) of one case: its grid samples plus the stopping point
        when that is not a grid point (as the SciPy path's :class:`Trajectory`)."""
        time, alpha, _ = self.history(index)
        return time, alpha

    def history(self, index: int) -> History:
        """The angle histories of one case, on the samples of :meth:`series` (the view
        :meth:`iadsim.Trajectory.history` gives of a SciPy run)."""
        values = self.saved_history(index, ("alpha_deg", "delta_theta_deg"))
        return History(values["time_s"], values["alpha_deg"], values["delta_theta_deg"])

    def saved_history(self, index: int, names=None) -> dict:
        """{"time_s": ..., name: ...} of one case for the saved series ``names`` (default
        all), on the samples of :meth:`series`."""
        names = tuple(self.saved) if names is None else tuple(names)
        count = int(self.n_saved[index])
        time = self.time_s[:count]
        out = {name: self.saved[name][index, :count] for name in names}
        t_end = float(self.final_time_s[index])
        if self.status[index] == 0 and count and past_last_sample(time, t_end):
            time = np.append(time, t_end)
            out = {name: np.append(values, self.final_saved[name][index])
                   for name, values in out.items()}
        return {"time_s": time, **out}
    def termination_name(self, index: int) -> str:
        """The termination of one case (:data:`iadsim.stop_rules.TERMINATIONS`)."""
        return TERMINATIONS[int(self.termination[index])]

    def status_name(self, index: int) -> str:
        """The status of one case (:data:`iadsim.stop_rules.STATUSES`)."""
        return STATUSES[int(self.status[index])]
