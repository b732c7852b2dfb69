"""Predicted limit-cycle amplitude over kappa_hat x eta_hat, and the least stiffness that
keeps it below a limit (``iadsim design min-stiffness --max-amplitude-deg``).

The Jacobian is affine in the interface (:mod:`iadsim.design.affine`: J0 + c r^T) and in each
body's constant C_mQ (:mod:`iadsim.design.limit_cycle`), so one reference gives every cell:
J(kappa_hat, eta_hat, A) = J0 + c r(kappa_hat, eta_hat)^T + C_mQ,eff,shell(A) D_shell +
C_mQ,eff,iad(A) D_iad, evaluated as stacks of small eigenproblems, no integration.

The **settled amplitude** of a cell is where a small disturbance ends: 0 when the trim is
stable (B < 0 at the smallest amplitude), the smallest stable root of B(A) = 0 when it is
not, +inf when B stays positive over the whole scan (it grows beyond it), NaN when no mode
oscillates.  Roots are bracketed on the scan and bisected (:data:`BISECTIONS` halvings, a
fixed count that rounding cannot defeat).
"""

import math
from dataclasses import dataclass, replace

import numpy as np

from iadsim.aero.describing import ConstantDamping
from iadsim.design.affine import affine_jacobian
from iadsim.design.limit_cycle import (
    BODIES,
    DEFAULT_MAX_AMPLITUDE_DEG,
    MIN_AMPLITUDE_DEG,
    aero_of,
    damping_affine,
    decay_curve,
)
from iadsim.errors import InputError

#: Amplitudes of a map's scan (fewer than a single query's: the roots are bisected).
MAP_SCAN_POINTS = 90
#: Halvings of a root's bracket: 0.5 deg / 2^40, far below any amplitude that matters.
BISECTIONS = 40


@dataclass(frozen=True)
class InterfaceDampingAffine:
    """J = j0 + column r(kappa, eta)^T + c_shell D_shell + c_iad D_iad at one reference."""

    interface: object  # AffineJacobian of the vehicle with both C_mQ = 0
    damping: object  # DampingAffine on the same coordinates

    def j_zero(self, kappa_hat, eta_hat) -> np.ndarray:
        """Stack of Jacobians without damping, one per (kappa_hat, eta_hat) (broadcast)."""
        kappa, eta = np.broadcast_arrays(*self.interface.interface(
            np.asarray(kappa_hat, dtype=float), np.asarray(eta_hat, dtype=float)))
        index = {name: i for i, name in enumerate(self.interface.coordinates)}
        rows = np.zeros(np.shape(kappa) + (len(index),))
        rows[..., index["delta_theta_rad"]] = -kappa
        rows[..., index["q_rad_s"]] = -eta
        rows[..., index["q_iad_rad_s"]] = eta
        return self.interface.j0 + self.interface.column[:, None] * rows[..., None, :]


def interface_damping_affine(vehicle, environment, case, reference_state, label="trim"
                             ) -> InterfaceDampingAffine:
    """Both affine structures at ``reference_state`` (a free hinge)."""
    undamped = replace(vehicle, **{name: replace(getattr(vehicle, name), aero=ConstantDamping(
        getattr(vehicle, name).aero, 0.0)) for name in BODIES})
    interface = affine_jacobian(undamped, environment, case, reference_state, label)
    damping = damping_affine(vehicle, environment, case, reference_state, label)
    missing = set(interface.coordinates) - set(damping.coordinates)
    if missing:
        raise InputError("vehicle", "keep the interface's coordinates in the damping "
                         "linearisation", sorted(missing))
    keep = [damping.coordinates.index(name) for name in interface.coordinates]
    cut = np.ix_(keep, keep)
    damping = replace(damping, coordinates=interface.coordinates,
                      j_zero=interface.j0, d_shell=damping.d_shell[cut],
                      d_iad=damping.d_iad[cut])
    return InterfaceDampingAffine(interface, damping)


@dataclass(frozen=True)
class AmplitudeMap:
    """Settled amplitude (module docstring) and the linear B of each cell, [eta, kappa]."""

    kappa_hat: np.ndarray
    eta_hat: np.ndarray
    settled_amplitude_deg: np.ndarray
    threshold_amplitude_deg: np.ndarray  # the smallest unstable root (NaN: none)
    linear_decay_per_s: np.ndarray
    max_amplitude_deg: float


def amplitude_map(model: InterfaceDampingAffine, aero, kappa_hats, eta_hats,
                  max_amplitude_deg: float = DEFAULT_MAX_AMPLITUDE_DEG,
                  points: int = MAP_SCAN_POINTS) -> AmplitudeMap:
    """The settled and threshold amplitudes over the grid ``eta_hats`` x ``kappa_hats``."""
    kappa = np.asarray(kappa_hats, dtype=float)
    eta = np.asarray(eta_hats, dtype=float)
    if kappa.ndim != 1 or eta.ndim != 1 or not kappa.size or not eta.size:
        raise InputError("grid", "be two non-empty 1-D arrays of kappa_hat and eta_hat",
                         (kappa.shape, eta.shape))
    if not 0.0 < max_amplitude_deg <= 90.0:
        raise InputError("max_amplitude_deg", "be in (0, 90]", max_amplitude_deg)
    j0 = model.j_zero(kappa[None, :], eta[:, None]).reshape(-1, *model.interface.j0.shape)
    amplitudes = np.radians(np.linspace(MIN_AMPLITUDE_DEG, max_amplitude_deg, points))
    b = decay_curve(model.damping, aero, amplitudes, j_zero=j0).decay_per_s  # (cells, A)
    settled = np.full(len(j0), math.nan)
    threshold = np.full(len(j0), math.nan)
    growing = b[:, 0] > 0.0
    settled[b[:, 0] < 0.0] = 0.0
    sign = b > 0.0
    change = (sign[:, :-1] != sign[:, 1:]) & np.isfinite(b[:, :-1]) & np.isfinite(b[:, 1:])
    for kind, down in (("stable", True), ("threshold", False)):
        wanted = change & (sign[:, :-1] == down)
        has = wanted.any(axis=1)
        first = np.argmax(wanted, axis=1)
        cells = np.flatnonzero(has)
        if cells.size:
            roots = _bisect_cells(model.damping, aero, j0[cells], amplitudes[first[cells]],
                                  amplitudes[first[cells] + 1], down)
            if kind == "stable":
                settled[cells[growing[cells]]] = np.degrees(roots[growing[cells]])
            else:
                threshold[cells] = np.degrees(roots)
    settled[growing & np.isnan(settled)] = math.inf
    shape = (eta.size, kappa.size)
    return AmplitudeMap(kappa, eta, settled.reshape(shape), threshold.reshape(shape),
                        b[:, 0].reshape(shape), float(max_amplitude_deg))


def _bisect_cells(damping, aero, j0, lo, hi, positive_below):
    """Roots of B in [lo, hi] for each Jacobian of the stack j0 (B > 0 at lo where
    ``positive_below``), by :data:`BISECTIONS` halvings."""
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        b = decay_curve(damping, aero, mid, j_zero=j0, paired=True).decay_per_s
        keep_lo = (b > 0.0) == positive_below
        lo, hi = np.where(keep_lo, mid, lo), np.where(keep_lo, hi, mid)
    return 0.5 * (lo + hi)


def map_dataset(amplitudes: AmplitudeMap):
    """The map as an xarray Dataset (dims eta_hat, kappa_hat; units and long names)."""
    import xarray as xr

    def variable(values, units, long_name):
        return (("eta_hat", "kappa_hat"), values, {"units": units, "long_name": long_name})

    return xr.Dataset(
        {"settled_amplitude_deg": variable(
            amplitudes.settled_amplitude_deg, "deg", "predicted settled limit-cycle amplitude "
            "of the aeroshell alpha (0: decays, inf: grows beyond the scan)"),
         "threshold_amplitude_deg": variable(
            amplitudes.threshold_amplitude_deg, "deg", "smallest unstable limit cycle "
            "(NaN: none)"),
         "linear_decay_per_s": variable(amplitudes.linear_decay_per_s, "1/s",
                                        "B of the least-damped oscillatory mode at small "
                                        "amplitude")},
        coords={"kappa_hat": ("kappa_hat", amplitudes.kappa_hat, {"units": "1"}),
                "eta_hat": ("eta_hat", amplitudes.eta_hat, {"units": "1"})},
        attrs={"title": "iadsim design limit-cycle: predicted amplitude map",
               "max_amplitude_deg": amplitudes.max_amplitude_deg})


def predicted_map(vehicle, environment, case, reference_state, kappa_hats, eta_hats,
                  max_amplitude_deg: float = DEFAULT_MAX_AMPLITUDE_DEG,
                  points: int = MAP_SCAN_POINTS) -> AmplitudeMap:
    """:func:`amplitude_map` of ``vehicle`` at ``reference_state``."""
    model = interface_damping_affine(vehicle, environment, case, reference_state)
    return amplitude_map(model, aero_of(vehicle), kappa_hats, eta_hats, max_amplitude_deg,
                         points)


# ----------------------------------------------------------------------------- requirement

#: kappa_hat points of the scan of min_stiffness_for_amplitude (log-spaced over the box).
STIFFNESS_SCAN_POINTS = 200


@dataclass(frozen=True)
class AmplitudeStiffnessAnswer:
    """The least kappa_hat at eta_hat whose settled amplitude is <= the limit at every
    reference (``kappa_hat`` None when none in the box is)."""

    eta_hat: float
    max_amplitude_deg: float
    kappa_hat: float | None
    kappa_nm_per_rad: float | None
    settled_amplitude_deg: float | None
    lost_again_at_kappa_hat: float | None
    at_box_edge: bool
    worst_reference: str
    message: str

    def as_dict(self) -> dict:
        return {"query": "min-stiffness", "requirement": "max-amplitude",
                **{k: v for k, v in self.__dict__.items()}}


def _worst_settled(models, aero, kappa_hat, eta_hat, max_amplitude_deg):
    """(largest settled amplitude over the references, index of that reference) for each
    kappa_hat of an array."""
    amplitudes = np.stack([amplitude_map(m, aero, kappa_hat, [eta_hat],
                                         max_amplitude_deg=min(90.0, 2.0 * max_amplitude_deg)
                                         ).settled_amplitude_deg[0] for m in models])
    amplitudes = np.where(np.isnan(amplitudes), math.inf, amplitudes)  # no oscillation:
    # nothing settles to report, so it cannot meet the requirement either
    return amplitudes.max(axis=0), amplitudes.argmax(axis=0)


def min_stiffness_for_amplitude(models, aero, eta_hat: float, max_amplitude_deg: float,
                                kappa_hat_range=(1e-3, 1e3)) -> AmplitudeStiffnessAnswer:
    """Least kappa_hat in the box at ``eta_hat`` with settled amplitude <= the limit.

    ``models``: :class:`InterfaceDampingAffine` of each reference (the trim, or the frozen
    points of a flight: the limit must hold at all).  The scan brackets the first cell that
    meets the limit and :data:`BISECTIONS` halvings in log kappa_hat refine it.
    """
    if not 0.0 < max_amplitude_deg <= 45.0:
        raise InputError("--max-amplitude-deg", "be in (0, 45]", max_amplitude_deg)
    low, high = (math.log10(v) for v in kappa_hat_range)
    grid = np.logspace(low, high, STIFFNESS_SCAN_POINTS)
    worst, where = _worst_settled(models, aero, grid, eta_hat, max_amplitude_deg)
    meets = worst <= max_amplitude_deg
    labels = [m.interface.label for m in models]
    if not meets.any():
        return AmplitudeStiffnessAnswer(
            eta_hat, max_amplitude_deg, None, None, None, None, False, labels[int(where[0])],
            f"no kappa_hat in [{grid[0]:g}, {grid[-1]:g}] keeps the settled amplitude <= "
            f"{max_amplitude_deg:g} deg at eta_hat {eta_hat:g} (smallest: "
            f"{worst.min():.4g} deg)")
    first = int(np.argmax(meets))
    if first == 0:
        kappa_hat = float(grid[0])
    else:
        lo, hi = math.log10(grid[first - 1]), math.log10(grid[first])
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            value, _ = _worst_settled(models, aero, np.array([10.0 ** mid]), eta_hat,
                                      max_amplitude_deg)
            lo, hi = (lo, mid) if value[0] <= max_amplitude_deg else (mid, hi)
        kappa_hat = 10.0 ** hi
    settled, index = _worst_settled(models, aero, np.array([kappa_hat]), eta_hat,
                                    max_amplitude_deg)
    lost = np.flatnonzero(~meets[first:])
    lost_at = float(grid[first + lost[0]]) if lost.size else None
    kappa = float(kappa_hat * models[int(index[0])].interface.stiffness_scale_nm_per_rad)
    message = (f"kappa_hat >= {kappa_hat:.6g} keeps the settled amplitude <= "
               f"{max_amplitude_deg:g} deg at eta_hat {eta_hat:g} ({settled[0]:.4g} deg there"
               f", worst at {labels[int(index[0])]})")
    if lost_at is not None:
        message += f"; exceeded again from kappa_hat ~ {lost_at:.4g} (scan cell)"
    return AmplitudeStiffnessAnswer(eta_hat, max_amplitude_deg, kappa_hat, kappa,
                                    float(settled[0]), lost_at, first == 0,
                                    labels[int(index[0])], message)


def predicted_for_sweep(dataset) -> AmplitudeMap | None:
    """The predicted map over a constant-velocity sweep's own kappa_hat x eta_hat, or None
    when the sweep is not one (other axes, a free flight, a locked hinge) or no body's
    C_mQ depends on alpha (then no amplitude balances)."""
    from iadsim import config, paths
    from iadsim.design.references import is_trimmed
    from iadsim.sweep.spec import from_json

    rows, columns = paths.HAT_PATHS[1], paths.HAT_PATHS[0]
    if "spec_json" not in dataset.attrs:
        return None
    spec = from_json(dataset.attrs["spec_json"])
    if set(spec.dims) != {rows, columns}:
        return None
    run = config.from_dict(paths.apply(spec.explicit, {columns: 1.0, rows: 1.0}))
    if not is_trimmed(run.case) or run.vehicle.rigid:
        return None
    probe = np.radians([1e-3, 5.0, 20.0])
    if all(np.ptp(_damping_curve(getattr(run.vehicle, name).aero, probe, run.case)) == 0.0
           for name in BODIES):
        return None
    from iadsim.analysis.modes import trim_state

    return predicted_map(run.vehicle, run.environment, run.case,
                         trim_state(run.environment, run.case), dataset[columns].values,
                         dataset[rows].values)


def _damping_curve(model, alpha_rad, case):
    return np.asarray(model.pitch_damping(alpha_rad, case.initial.mach, np), dtype=float)
