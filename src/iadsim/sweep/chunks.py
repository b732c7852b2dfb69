"""The compute side of a sweep: plan the chunks, compute one (:func:`compute_chunk`, the
function the workers run), and the linear-only map.  Imports JAX (the backend).

1. **Plan** (:func:`plan_chunks`).  The spectral radius of every case's Jacobian at t = 0
   picks its solver (``BackendOptions.solver_for``); within a solver the cases are ordered
   by radius (similar stiffness, similar step counts in one batch) and cut into chunks of
   ``spec.chunk_size``.  The plan depends on the spec only, and is saved in the store's
   manifest before anything is computed: a resumed run reuses it verbatim.
2. **Compute** (:func:`compute_chunk`).  A chunk is one
   compiled batched solve of exactly ``chunk_size`` cases (the last chunk of a solver is
   padded by repeating its last case), then (``spec.fit``) the eq-28 fits of the chunk's
   cases (one call of :func:`iadsim.analysis.fast_fit.fit_many`), and per case the motion
   summary (peak |alpha|, |alpha| over the last second, peak |Delta theta|), the envelope's
   growth rate (:func:`iadsim.analysis.growth.envelope_growth`), the regime,
   the least-damped linearised mode at the initial condition and the mode matching the
   fitted frequency.  A case's numbers depend only on the spec
   and its chunk, never on the runner or on which chunks ran before: an interrupted and
   resumed sweep is identical to an uninterrupted one.

Storing, resuming and assembling are :mod:`iadsim.sweep.run`'s, which imports this module
only when something is to be computed.
"""

from __future__ import annotations

import math

import numpy as np

from iadsim.analysis import modes as modes_module
from iadsim.analysis.fast_fit import compile_kernels as load_fit_kernels
from iadsim.analysis.fast_fit import fit_many
from iadsim.analysis.growth import envelope_growth
from iadsim.analysis.modes import linear_modes, matching_mode
from iadsim.analysis.regime import classify_regime
from iadsim.analysis.regime3d import classify_3d
from iadsim.backends import jax_backend as jb
from iadsim.backends.jax_backend import Structure
from iadsim.backends.motion import motion_of
from iadsim.errors import InputError
from iadsim.simulate import equations_for
from iadsim.sweep import cases as sweep_cases
from iadsim.sweep import dataset as sweep_dataset
from iadsim.sweep import history
from iadsim.sweep.spec import SweepSpec, from_json
from iadsim.sweep.store import Chunk

#: Cases per call when the plan computes spectral radii (bounds memory for big maps).
PLAN_BLOCK = 8192


# ----------------------------------------------------------------------------- batches


def _structure(group):
    return Structure.of(group.case, group.environment.atmosphere)


def build_batch(spec: SweepSpec, indices):
    """The backend batch of the cases at flat ``indices``, in that order, and their groups.

    Returns
    -------
    (batch, groups, where)
        ``where[i] = (group, position in group)`` of the i-th case.
    """
    indices = np.asarray(indices, dtype=np.int64)
    found = sweep_cases.groups(spec, indices)
    structures = {_structure(group) for group in found}
    if len(structures) != 1:
        raise InputError("sweep", "keep the stop rules, the duration and the kind of "
                         "atmosphere fixed across the grid", sorted(map(str, structures)))
    structure = structures.pop()
    parts, order, where = [], [], [None] * indices.size
    for g, group in enumerate(found):
        eom = group.equations()
        batch = jb.broadcast_batch(eom, group.initial_state(), group.case.stop_mach,
                                   sweep_cases.alpha_limit_rad(group.case), group.indices.size,
                                   structure)
        parts.append(jb.with_interface(batch, group.kappa_nm_per_rad, group.eta_nms_per_rad))
        order.append(group.positions)
        for p, position in enumerate(group.positions):
            where[position] = (g, p)
    batch = jb.concatenate_batches(parts)
    rows = np.empty(indices.size, dtype=np.int64)
    rows[np.concatenate(order)] = np.arange(indices.size)
    return batch.take(rows), found, where


def plan_chunks(spec: SweepSpec) -> tuple[list[Chunk], np.ndarray]:
    """(chunks, spectral radius per case) for ``spec`` (see the module docstring)."""
    radius = np.empty(spec.size)
    motion = np.empty(spec.size, dtype=object)
    for start in range(0, spec.size, PLAN_BLOCK):
        block = np.arange(start, min(start + PLAN_BLOCK, spec.size))
        batch, _, _ = build_batch(spec, block)
        radius[block] = jb.spectral_radius(batch)
        motion[block] = motion_of(batch.eom).name
    options = spec.solver
    solvers = np.array([options.solver_for(r, m) for r, m in zip(radius, motion, strict=True)])
    # The stiff (slow) class first, so its chunks start early.
    names = [options.stiff_solver, options.soft_solver] if options.solver == "auto" \
        else [options.solver]
    chunks = []
    for name in dict.fromkeys(names):
        members = np.flatnonzero(solvers == name)
        members = members[np.argsort(radius[members], kind="stable")]
        for start in range(0, members.size, spec.chunk_size):
            part = members[start:start + spec.chunk_size]
            chunks.append(Chunk(len(chunks), name, tuple(int(i) for i in part)))
    return chunks, radius


# ----------------------------------------------------------------------------- one chunk


#: The series a case's eq-28 fit, envelope growth and planar regime read, by motion model:
#: alpha; in 3-D alpha in the non-rolling frame (whose epicyclic modes are damped
#: sinusoids, as the planar alpha's are).
FITTED_SERIES = {"planar": "alpha_deg", "3d": "alpha_nr_deg"}


def _fitted_series(result, row) -> tuple[np.ndarray, np.ndarray]:
    """(time [s], the :data:`FITTED_SERIES` [deg]) of one case."""
    name = FITTED_SERIES[result.motion]
    values = result.saved_history(row, (name,))
    return values["time_s"], values[name]


def _chunk_fits(result, count: int) -> dict:
    """The eq-28 fit of every successful case of a chunk, by row: one call of
    :func:`iadsim.analysis.fast_fit.fit_many` (the reference fit's decisions and MINPACK's
    iteration, for the whole chunk at once, BLAS held to one thread: its bits do not depend
    on the process, so a chunk recomputed on resume is identical)."""
    rows = [row for row in range(count) if result.status_name(row) == "success"]
    return dict(zip(rows, fit_many(_fitted_series(result, row) for row in rows),
                    strict=True))


#: ``growth_reason`` of a 3-D case, which has no envelope growth rate (nor has a 3-D
#: ``iadsim simulate``): the envelope of one component of the complex angle beats between
#: the two circular modes, so a two-cycle window's growth rate is not the motion's; and its
#: fits cost 36 ms a case (of a 3-D Monte Carlo's 80 ms).
NO_GROWTH_3D = ("3-D: none (the non-rolling angle's envelope beats between the circular "
                "modes; the regime is iadsim.analysis.regime3d's)")


def _analyse_case(spec, group, position, time_s, alpha_deg, termination, out, row,
                  fit, saved=None) -> None:
    """Regime, linear modes at the initial condition and (with ``spec.fit``) the given
    eq-28 fit of one successful case, into ``out[row]``.  ``alpha_deg``: the
    :data:`FITTED_SERIES`; ``saved``: a 3-D case's saved series (None: planar), whose
    regime is :func:`iadsim.analysis.regime3d.classify_3d`'s and which has no linear modes
    here (:func:`iadsim.analysis.modes.linear_modes` linearises the planar model)."""
    if fit is not None:
        for name in ("b1_per_s", "omega1_rad_s", "b2_per_s", "omega2_rad_s", "b_long_per_s",
                     "r2"):
            out[name][row] = getattr(fit, name)
        out["fit_accepted"][row] = bool(fit.accepted)
        out["fit_reason"][row] = fit.reason
        out["fit_refinement"][row] = fit.refinement
    if time_s.size >= 3:
        if saved is None:
            growth = envelope_growth(time_s, alpha_deg)
            _growth_summary(growth, out, row)
            regime = classify_regime(time_s, alpha_deg, termination, growth)
            out["limit_cycle_amplitude_deg"][row] = regime.limit_cycle_amplitude_deg
            out["settled_growth_per_cycle"][row] = regime.settled_growth_per_cycle
        else:
            out["growth_reason"][row] = NO_GROWTH_3D
            regime = classify_3d(time_s, saved["alpha_nr_deg"], saved["beta_nr_deg"],
                                 saved["total_alpha_deg"], termination)
            out["coning_angle_deg"][row] = regime.coning_angle_deg
            out["coning_rate_deg_s"][row] = regime.coning_rate_deg_s
            out["turns"][row] = regime.turns
        out["regime"][row] = regime.regime
        out["start_amplitude_deg"][row] = regime.start_amplitude_deg
        out["end_amplitude_deg"][row] = regime.end_amplitude_deg
    if saved is not None:
        return
    modes = linear_modes(group.vehicle_at(position), group.environment, group.case)
    oscillating = [m for m in modes if m.oscillatory]
    if oscillating:
        least = max(oscillating, key=lambda m: m.decay_per_s)
        out["least_damped_decay_per_s"][row] = least.decay_per_s
        out["least_damped_omega_rad_s"][row] = least.omega_rad_s
        out["least_damped_mode_kind"][row] = least.kind
    omega = fit.omega_long_rad_s if fit is not None else math.nan
    mode = None
    if math.isfinite(omega) and oscillating:
        mode = matching_mode(modes, omega)
    else:
        # no fitted oscillation: the oscillatory pitch mode, else (an overdamped pitch
        # motion) its least-damped root
        pitch = sorted((m for m in modes if m.kind == "aeroshell-pitch"),
                       key=lambda m: (not m.oscillatory, -m.decay_per_s))
        mode = pitch[0] if pitch else None
    if mode is not None:
        out["linear_decay_per_s"][row] = mode.decay_per_s
        out["linear_omega_rad_s"][row] = mode.omega_rad_s
        out["linear_mode_kind"][row] = mode.kind


def _growth_summary(growth, out, row) -> None:
    """The envelope's growth rate at the stop, its range and why it is missing."""
    out["growth_rate_at_stop_per_s"][row] = growth.at_stop_per_s
    out["growth_rate_min_per_s"][row] = growth.extreme(np.min)
    out["growth_rate_max_per_s"][row] = growth.extreme(np.max)
    out["growth_windows"][row] = int(np.count_nonzero(growth.fitted))
    out["growth_reason"][row] = growth.stop_reason


#: Span at the end of a run over which ``final_amplitude_deg`` is taken [s].
FINAL_WINDOW_S = 1.0


def _motion_summary(time_s, alpha_deg, delta_theta_deg, out, row) -> None:
    """Peak |alpha|, |alpha| over the last second and peak |Delta theta| of one case."""
    magnitude = np.abs(alpha_deg)
    out["max_abs_alpha_deg"][row] = float(np.max(magnitude))
    late = time_s >= time_s[-1] - FINAL_WINDOW_S
    out["final_amplitude_deg"][row] = float(np.max(magnitude[late]))
    out["max_abs_delta_theta_deg"][row] = float(np.max(np.abs(delta_theta_deg)))


def _motion_summary_3d(saved: dict, final_state, out, row) -> None:
    """The summaries of :data:`iadsim.sweep.dataset.RESULTS_3D` of one case: the total
    angle of attack (peak, over the last second, at the stop), the sideslip, the yaw bend
    and the roll rate at the stop; for a planar case (``saved`` without beta) their planar
    values: alpha_T = |alpha|, no sideslip, no yaw bend, no roll."""
    time_s = saved["time_s"]
    late = time_s >= time_s[-1] - FINAL_WINDOW_S
    if "total_alpha_deg" in saved:
        total = saved["total_alpha_deg"]
        beta, delta_psi = saved["beta_deg"], saved["delta_psi_deg"]
        roll_rate = math.degrees(float(final_state[3]))
    else:
        total = np.abs(saved["alpha_deg"])
        beta = delta_psi = np.zeros_like(total)
        roll_rate = 0.0
    out["max_total_alpha_deg"][row] = float(np.max(total))
    out["final_total_alpha_amplitude_deg"][row] = float(np.max(total[late]))
    out["final_total_alpha_deg"][row] = float(total[-1])
    out["max_abs_beta_deg"][row] = float(np.max(np.abs(beta)))
    out["final_beta_deg"][row] = float(beta[-1])
    out["max_abs_delta_psi_deg"][row] = float(np.max(np.abs(delta_psi)))
    out["final_roll_rate_deg_s"][row] = roll_rate


def compute_chunk(spec_json: str, chunk: dict, radius) -> dict[str, np.ndarray]:
    """Compute one chunk (the function workers run; arguments are plain data).

    Returns
    -------
    dict
        ``case_index``, every variable of :data:`iadsim.sweep.dataset.RESULTS` and the
        decimated histories (:mod:`iadsim.sweep.history`, arrays (cases, samples)).
    """
    spec = from_json(spec_json)
    chunk = Chunk.from_dict(chunk)
    cases = np.asarray(chunk.cases, dtype=np.int64)
    batch, found, where = build_batch(spec, cases)
    padded = np.concatenate([np.arange(cases.size),
                             np.full(spec.chunk_size - cases.size, cases.size - 1)])
    result = jb.solve_batch(batch.take(padded), spec.solver, chunk.solver)
    out = sweep_dataset.empty_results(cases.size)
    out.update(history.empty(cases.size))
    out["case_index"] = cases
    for name in sweep_dataset.INTERFACE_COORDINATES:  # (the dataset's interface
        out[f"interface_{name}"] = np.empty(cases.size)  # coordinates, without a second pass)
    out["spectral_radius_per_s"][:] = np.asarray(radius, dtype=float)
    fits = _chunk_fits(result, cases.size) if spec.fit else {}
    equations = [group.equations() for group in found]
    for row in range(cases.size):
        group_index, position = where[row]
        group, eom = found[group_index], equations[group_index]
        for name in sweep_dataset.INTERFACE_COORDINATES:
            out[f"interface_{name}"][row] = getattr(group, name)[position]
        termination = result.termination_name(row)
        status = result.status_name(row)
        out["termination"][row] = termination
        out["status"][row] = status
        out["message"][row] = result.message[row]
        out["solver"][row] = chunk.solver
        out["num_steps"][row] = result.num_steps[row]
        out["num_rejected"][row] = result.num_rejected[row]
        history.fill(out, row, *result.history(row))
        if status != "success":
            out["fit_reason"][row] = f"solver failed: {result.message[row]}"
            continue
        out["final_time_s"][row] = result.final_time_s[row]
        state = result.final_state[row]
        out["final_mach"][row] = float(eom.mach(np.asarray(state)))
        out["final_alpha_deg"][row] = result.final_saved["alpha_deg"][row]
        out["final_altitude_m"][row] = float(state[eom.altitude_index])
        time_s, alpha_deg, delta_theta_deg = result.history(row)
        _motion_summary(time_s, alpha_deg, delta_theta_deg, out, row)
        saved = result.saved_history(row)
        _motion_summary_3d(saved, state, out, row)
        three_d = result.motion == "3d"
        _analyse_case(spec, group, position, time_s,
                      saved[FITTED_SERIES[result.motion]], termination, out, row,
                      fits.get(row), saved if three_d else None)
    return out


# ----------------------------------------------------------------------------- linear map


def linear_map(spec: SweepSpec) -> dict[str, np.ndarray]:
    """Modes of the linearisation at each case's trim (no integration).

    The Jacobian is the vector field's, by forward-mode AD, vmapped over the cases, in the
    coordinates :func:`iadsim.analysis.modes.linearise` keeps for the case, so the
    eigenvalues are those of :func:`iadsim.analysis.modes.linear_modes`
    (:func:`iadsim.backends.jax_backend.modal_eigenvalues`).
    """
    out = sweep_dataset.empty_results(spec.size, sweep_dataset.LINEAR_RESULTS)
    mode_values: list = [None] * spec.size
    for start in range(0, spec.size, PLAN_BLOCK):
        block = np.arange(start, min(start + PLAN_BLOCK, spec.size))
        for group in sweep_cases.groups(spec, block):
            eom = equations_for(group.vehicle_at(0), group.environment, group.case)
            trim = modes_module.trim_state(group.environment, group.case)
            coordinates = modes_module.linearise(eom, trim).coordinates
            batch = jb.broadcast_batch(equations_for(group.vehicle, group.environment,
                                                     group.case), trim, None, None,
                                       group.indices.size, _structure(group))
            batch = jb.with_interface(batch, group.kappa_nm_per_rad, group.eta_nms_per_rad)
            values = jb.modal_eigenvalues(batch.eom, batch.y0, coordinates)
            for row, index in enumerate(group.indices):
                mode_values[index] = values[row]
    width = max(v.size for v in mode_values)
    decay = np.full((spec.size, width), np.nan)
    omega = np.full((spec.size, width), np.nan)
    for index, values in enumerate(mode_values):
        d, w = _modes_from_eigenvalues(values)
        decay[index, :d.size], omega[index, :w.size] = d, w
        oscillating = np.flatnonzero(w > 0)
        if oscillating.size:
            out["linear_decay_per_s"][index] = d[oscillating[0]]
            out["linear_omega_rad_s"][index] = w[oscillating[0]]
        out["max_decay_per_s"][index] = d.max()
        out["spectral_radius_per_s"][index] = np.abs(values).max()
    out["mode_decay_per_s"], out["mode_omega_rad_s"] = decay, omega
    return out


def _modes_from_eigenvalues(values) -> tuple[np.ndarray, np.ndarray]:
    """(decay, omega) of each mode: conjugate pairs once, sorted by frequency then decay,
    as :func:`iadsim.analysis.modes.modes_of` (:func:`iadsim.analysis.modes.mode_eigenvalues`)."""
    _, kept = modes_module.mode_eigenvalues(values)
    omega, decay = np.abs(kept.imag), kept.real
    order = np.lexsort((decay, omega))
    return decay[order], omega[order]


__all__ = ["build_batch", "compute_chunk", "linear_map", "load_fit_kernels", "plan_chunks"]
