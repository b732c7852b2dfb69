"""From a spec to concrete cases: one validated run configuration per group of grid points.

Cases that share every swept value except the interface form a *group*: the explicit base
configuration with the group's values set (:func:`iadsim.paths.apply`) is read once by the
one configuration reader (:func:`iadsim.config.from_dict`), so a sweep point is exactly
what ``iadsim simulate`` builds from the same configuration; the interface varies along the
group as arrays.  kappa and eta come from the hats with the arithmetic of
:func:`iadsim.nondim.interface_from_hats`, applied element-wise (bit-identical to calling
it per case).  Nothing here imports JAX.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from iadsim import config, nondim, paths, presets
from iadsim.dynamics import equations_for, initial_state
from iadsim.errors import InputError
from iadsim.stop_rules import alpha_limit_rad
from iadsim.sweep.spec import SweepSpec
from iadsim.vehicle import Vehicle


@dataclass(frozen=True)
class Group:
    """Cases differing only in their interface.

    Attributes
    ----------
    indices
        Flat case indices (C order over the spec's grid).
    positions
        Where these cases sit in the ``indices`` that :func:`groups` was given.
    run
        The group's :class:`iadsim.config.RunConfig` (its interface: the first case's).
    kappa_hat, eta_hat, kappa_nm_per_rad, eta_nms_per_rad
        Per-case interface values (arrays as long as ``indices``).
    parameters
        The shared swept values {path: value}.
    """

    indices: np.ndarray
    positions: np.ndarray
    run: config.RunConfig
    kappa_hat: np.ndarray
    eta_hat: np.ndarray
    kappa_nm_per_rad: np.ndarray
    eta_nms_per_rad: np.ndarray
    parameters: dict

    @property
    def vehicle(self) -> Vehicle:
        return self.run.vehicle

    @property
    def environment(self):
        return self.run.environment

    @property
    def case(self):
        return self.run.case

    def equations(self):
        """The group's equations of motion (its motion model's: planar or 3-D), with the
        first case's interface."""
        return equations_for(self.vehicle, self.environment, self.case)

    def initial_state(self) -> np.ndarray:
        """The state at t = 0 in the group's motion model (the interface does not enter)."""
        h0 = self.case.initial.altitude_m
        return initial_state(self.equations(), self.case,
                             float(self.environment.atmosphere.speed_of_sound(h0)))

    def vehicle_at(self, position: int) -> Vehicle:
        """The validated vehicle of the group's ``position``-th case (its bending spring
        and damper; a twist spring the group shares)."""
        joint = dataclasses.replace(self.vehicle.interface,
                                    kappa_nm_per_rad=float(self.kappa_nm_per_rad[position]),
                                    eta_nms_per_rad=float(self.eta_nms_per_rad[position]))
        return self.vehicle.with_interface(joint)


def point_tables(spec: SweepSpec, values: dict) -> dict:
    """The explicit run configuration of one set of swept values {path: value}."""
    return paths.apply(spec.explicit, values)


def run_config(spec: SweepSpec, values: dict) -> config.RunConfig:
    """The validated run configuration of one grid point (every path of ``values``)."""
    return config.from_dict(point_tables(spec, values))


def interface_arrays(vehicle: Vehicle, environment, case, values: dict):
    """(kappa_hat, eta_hat, kappa, eta) arrays from hats or dimensional values, by
    :func:`iadsim.nondim.kappa_eta_from_hats` or :func:`iadsim.nondim.hats_from_kappa_eta`
    (eqs 25-27) element-wise."""
    q0, mach0 = presets.initial_flight_condition(environment, case)
    if "interface.kappa_hat" in values:
        kappa_hat = np.asarray(values["interface.kappa_hat"], dtype=float)
        eta_hat = np.asarray(values["interface.eta_hat"], dtype=float)
        _check_non_negative(("interface.kappa_hat", kappa_hat), ("interface.eta_hat", eta_hat))
        kappa, eta = nondim.kappa_eta_from_hats(vehicle, kappa_hat, eta_hat, q0, mach0)
        return kappa_hat, eta_hat, kappa, eta
    kappa = np.asarray(values["interface.kappa_nm_per_rad"], dtype=float)
    eta = np.asarray(values["interface.eta_nms_per_rad"], dtype=float)
    _check_non_negative(("interface.kappa_nm_per_rad", kappa),
                        ("interface.eta_nms_per_rad", eta))
    kappa_hat, eta_hat = nondim.hats_from_kappa_eta(vehicle, kappa, eta, q0, mach0)
    return kappa_hat, eta_hat, kappa, eta


def _check_non_negative(*named) -> None:
    for name, array in named:
        if np.any(array < 0) or not np.all(np.isfinite(array)):
            raise InputError(name, "be >= 0 and finite", array[~(array >= 0)][:3].tolist())


def groups(spec: SweepSpec, indices=None) -> list[Group]:
    """The cases at flat ``indices`` (default: all), grouped by non-interface values.

    Within each group the cases keep the order of ``indices``.
    """
    indices = np.arange(spec.size) if indices is None else np.asarray(indices, dtype=np.int64)
    swept = spec.values_at(indices)
    base_interface = {f"interface.{key}": value
                      for key, value in spec.tables.get("interface", {}).items()}
    shared_names = [name for name in swept if name not in paths.INTERFACE_PATHS]
    keys = list(zip(*(swept[name].tolist() for name in shared_names), strict=True)) \
        if shared_names else [()] * indices.size
    order: dict[tuple, list[int]] = {}
    for position, key in enumerate(keys):
        order.setdefault(key, []).append(position)
    out = []
    for key, positions in order.items():
        positions = np.asarray(positions)
        shared = dict(zip(shared_names, key, strict=True))
        interface_values = {name: (swept[name][positions] if name in swept
                                   else np.full(positions.size, float(base_interface[name])))
                            for name in spec.interface_paths}
        first = {name: float(values[0]) for name, values in interface_values.items()}
        run = run_config(spec, {**shared, **first})
        kappa_hat, eta_hat, kappa, eta = interface_arrays(run.vehicle, run.environment,
                                                          run.case, interface_values)
        out.append(Group(indices=indices[positions], positions=positions, run=run,
                         kappa_hat=kappa_hat, eta_hat=eta_hat, kappa_nm_per_rad=kappa,
                         eta_nms_per_rad=eta, parameters=shared))
    return out


def describe_base(spec: SweepSpec) -> dict:
    """The first case's explicit configuration (every value written out) for the dataset
    attributes, with its hats and dimensional interface."""
    group = groups(spec, [0])[0]
    return {"config": group.run.source, "kappa_hat": float(group.kappa_hat[0]),
            "eta_hat": float(group.eta_hat[0]),
            "kappa_nm_per_rad": float(group.kappa_nm_per_rad[0]),
            "eta_nms_per_rad": float(group.eta_nms_per_rad[0])}


__all__ = ["Group", "alpha_limit_rad", "describe_base", "groups", "interface_arrays",
           "point_tables", "run_config"]
