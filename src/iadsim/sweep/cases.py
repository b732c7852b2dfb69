"""From a spec to concrete cases: vehicle, environment and case objects per grid point.

Cases that share every parameter except the interface form a *group*: its vehicle,
environment and case are built (and validated) once; the interface varies along the group
as arrays.  kappa and eta come from the hats with the arithmetic of
:func:`iadsim.nondim.interface_from_hats`, applied element-wise (bit-identical to calling
it per case).  Nothing here imports JAX.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from iadsim import nondim, presets
from iadsim.case import Case, initial_state_vector
from iadsim.constants import DEG
from iadsim.environment import Environment
from iadsim.errors import InputError
from iadsim.sweep.spec import INTERFACE_DIMENSIONAL, INTERFACE_HATS, SweepSpec
from iadsim.vehicle import Interface, Vehicle

INTERFACE_PATHS = INTERFACE_HATS + INTERFACE_DIMENSIONAL


@dataclass(frozen=True)
class Group:
    """Cases differing only in their interface.

    Attributes
    ----------
    indices
        Flat case indices (C order over the spec's grid).
    positions
        Where these cases sit in the ``indices`` that :func:`groups` was given.
    vehicle, environment, case
        The shared objects (the vehicle's interface is a placeholder).
    kappa_hat, eta_hat, kappa_nm_per_rad, eta_nms_per_rad
        Per-case interface values (arrays as long as ``indices``).
    parameters
        The shared swept values {path: value}.
    """

    indices: np.ndarray
    positions: np.ndarray
    vehicle: Vehicle
    environment: Environment
    case: Case
    kappa_hat: np.ndarray
    eta_hat: np.ndarray
    kappa_nm_per_rad: np.ndarray
    eta_nms_per_rad: np.ndarray
    parameters: dict

    def initial_state(self) -> np.ndarray:
        h0 = self.case.initial.altitude_m
        return initial_state_vector(self.case.initial,
                                    float(self.environment.atmosphere.speed_of_sound(h0)))

    def vehicle_at(self, position: int) -> Vehicle:
        """The validated vehicle of the group's ``position``-th case."""
        return self.vehicle.with_interface(Interface(float(self.kappa_nm_per_rad[position]),
                                                     float(self.eta_nms_per_rad[position])))


def _override(obj, changes: dict, prefix: str):
    if not changes:
        return obj
    try:
        return dataclasses.replace(obj, **changes)
    except InputError as error:
        raise error.within(prefix) from None


def scenario(spec: SweepSpec, values: dict) -> tuple[Vehicle, Environment, Case]:
    """Vehicle (interface unset), environment and case for one set of parameter values."""
    by_prefix: dict[str, dict] = {}
    for path, value in values.items():
        if path in INTERFACE_PATHS or path == "cmq" or path in ("rigid", "gravity"):
            continue
        prefix, _, name = path.rpartition(".")
        by_prefix.setdefault(prefix, {})[name] = value
    case = presets.case(spec.case)
    initial = _override(case.initial, by_prefix.pop("initial", {}), "initial")
    case_changes = by_prefix.pop("case", {})
    if values.get("gravity") is not None:
        case_changes["gravity"] = values["gravity"]
    case = _override(dataclasses.replace(case, initial=initial) if initial is not case.initial
                     else case, case_changes, "case")
    environment = presets.environment(presets.case_environment(spec.case))
    env_changes = by_prefix.pop("environment", {})
    gravity = env_changes.pop("gravity_m_s2", None)
    held = _override(environment.atmosphere, env_changes, "environment")
    environment = Environment(atmosphere=held, gravity_m_s2=environment.gravity_m_s2
                              if gravity is None else gravity)
    vehicle = presets.paper_vehicle(values["cmq"])
    bodies = {}
    for body_name in ("aeroshell", "iad"):
        body = getattr(vehicle, body_name)
        aero = _override(body.aero, by_prefix.pop(f"{body_name}.aero", {}), f"{body_name}.aero")
        changes = {**by_prefix.pop(body_name, {}), "aero": aero}
        bodies[body_name] = _override(body, changes, body_name)
    if by_prefix:
        raise InputError("parameters", "name known paths", sorted(by_prefix))
    vehicle = Vehicle(aeroshell=bodies["aeroshell"], iad=bodies["iad"],
                      interface=Interface(0.0, 0.0))
    if values.get("rigid"):
        vehicle = vehicle.locked()
    return vehicle, environment, case


def interface_arrays(vehicle: Vehicle, environment: Environment, case: Case, values: dict):
    """(kappa_hat, eta_hat, kappa, eta) arrays from hats or dimensional values.

    Notes
    -----
    kappa = kappa_hat * (-C_m,alpha,comb q0 (S + S') d') and
    eta = eta_hat * 2 sqrt(kappa I_eff) -- eqs (25)-(27) exactly as
    :func:`iadsim.nondim.interface_from_hats` evaluates them, element-wise.
    """
    q0, mach0 = presets.initial_flight_condition(environment, case)
    stiffness = nondim.aerodynamic_stiffness(vehicle, q0, mach0)
    inertia = nondim.effective_inertia(vehicle)
    if "kappa_hat" in values:
        kappa_hat = np.asarray(values["kappa_hat"], dtype=float)
        eta_hat = np.asarray(values["eta_hat"], dtype=float)
        for name, array in (("kappa_hat", kappa_hat), ("eta_hat", eta_hat)):
            if np.any(array < 0) or not np.all(np.isfinite(array)):
                raise InputError(name, "be >= 0 and finite", array[~(array >= 0)][:3].tolist())
        kappa = kappa_hat * stiffness
        eta = eta_hat * 2.0 * np.sqrt(kappa * inertia)
    else:
        kappa = np.asarray(values["interface.kappa_nm_per_rad"], dtype=float)
        eta = np.asarray(values["interface.eta_nms_per_rad"], dtype=float)
        for name, array in (("interface.kappa_nm_per_rad", kappa),
                            ("interface.eta_nms_per_rad", eta)):
            if np.any(array < 0) or not np.all(np.isfinite(array)):
                raise InputError(name, "be >= 0 and finite", array[~(array >= 0)][:3].tolist())
        kappa_hat = kappa / stiffness
        critical = 2.0 * np.sqrt(kappa * inertia)
        with np.errstate(divide="ignore", invalid="ignore"):
            eta_hat = np.where(critical > 0, eta / np.where(critical > 0, critical, 1.0),
                               np.where(eta == 0, 0.0, math.inf))
    return kappa_hat, eta_hat, kappa, eta


def groups(spec: SweepSpec, indices=None) -> list[Group]:
    """The cases at flat ``indices`` (default: all), grouped by non-interface parameters.

    Within each group the cases keep the order of ``indices``.
    """
    indices = np.arange(spec.size) if indices is None else np.asarray(indices, dtype=np.int64)
    swept = spec.values_at(indices)
    base = spec.base_dict
    shared_names = [name for name in swept if name not in INTERFACE_PATHS]
    keys = list(zip(*(swept[name].tolist() for name in shared_names), strict=True)) \
        if shared_names else [()] * indices.size
    order: dict[tuple, list[int]] = {}
    for position, key in enumerate(keys):
        order.setdefault(key, []).append(position)
    out = []
    for key, positions in order.items():
        positions = np.asarray(positions)
        shared = dict(zip(shared_names, key, strict=True))
        values = {**base, **shared}
        vehicle, environment, case = scenario(spec, values)
        interface_values = {name: (swept[name][positions] if name in swept
                                   else np.full(positions.size, base[name]))
                            for name in INTERFACE_PATHS if name in swept or name in base}
        kappa_hat, eta_hat, kappa, eta = interface_arrays(vehicle, environment, case,
                                                          interface_values)
        out.append(Group(indices=indices[positions], positions=positions, vehicle=vehicle,
                         environment=environment, case=case, kappa_hat=kappa_hat, eta_hat=eta_hat,
                         kappa_nm_per_rad=kappa, eta_nms_per_rad=eta, parameters=shared))
    return out


def describe_base(spec: SweepSpec) -> dict:
    """The resolved first case (every physical value written out) for the dataset attrs."""
    group = groups(spec, [0])[0]

    def plain(obj):
        if dataclasses.is_dataclass(obj):
            return {"type": type(obj).__name__,
                    **{f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}}
        if isinstance(obj, np.ndarray):
            return obj.tolist()
        return obj

    return {"vehicle": plain(group.vehicle_at(0)), "environment": plain(group.environment),
            "case": plain(group.case), "kappa_hat": float(group.kappa_hat[0]),
            "eta_hat": float(group.eta_hat[0])}


def alpha_limit_rad(case: Case) -> float | None:
    return None if case.max_abs_alpha_deg is None else case.max_abs_alpha_deg * DEG


__all__ = ["Group", "alpha_limit_rad", "describe_base", "groups", "interface_arrays",
           "scenario"]
