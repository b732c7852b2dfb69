"""Dotted paths into a run configuration (``vehicle.iad.mass_kg``, ``interface.kappa_hat``).

A sweep axis, a Monte Carlo dispersion and a ``--set`` flag all name a value of the run
configuration that ``iadsim simulate`` reads, by the path of its TOML keys.  To make every
value addressable, a configuration is first made *explicit*: each section preset (the paper
vehicle, an environment, a case) and each preset geometry of a Newtonian body is replaced by
the tables it stands for.  The explicit tables load to the same objects as the original ones
(tested), and a value set at any of their leaves is read by the one configuration reader,
:func:`iadsim.config.from_dict`, with its validation.

Paths that are not leaves of the explicit tables but are still valid:

- ``interface.kappa_hat``, ``interface.eta_hat``, ``interface.kappa_nm_per_rad``,
  ``interface.eta_nms_per_rad`` (the interface may come from the axes alone);
- ``interface.twist_kappa_nm_per_rad``, ``interface.twist_eta_nms_per_rad`` (the 3-D
  model's twist spring-damper: setting either frees the twist);
- ``environment.preset`` (a list of environment presets: the whole section is replaced).
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math

from iadsim import config, presets
from iadsim.case import MOTIONS
from iadsim.config.aero import (
    LINEAR_OPTIONAL_KEYS,
    REFERENCE_KEY,
    ROLL_DAMPING_KEY,
    aero_to_table,
    geometry_from_table,
    geometry_to_table,
)
from iadsim.errors import InputError
from iadsim.solver_options import SolverOptions

INTERFACE_PATHS = ("interface.kappa_hat", "interface.eta_hat", "interface.kappa_nm_per_rad",
                   "interface.eta_nms_per_rad")
HAT_PATHS = INTERFACE_PATHS[:2]
DIMENSIONAL_PATHS = INTERFACE_PATHS[2:]
#: The twist spring-damper of the 3-D model (either frees the twist).
TWIST_PATHS = tuple(f"interface.{key}" for key in config.TWIST_KEYS)
#: Paths whose values are names, with the names allowed.
CATEGORICAL = {"environment.preset": presets.ENVIRONMENTS, "case.motion": MOTIONS}


def _fields(obj, skip=()) -> dict:
    """The dataclass's fields as TOML values; a NaN float is a value not given (a planar
    body's roll inertia) and is left out."""
    values = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)
              if f.name not in skip}
    return {name: ("none" if value is None else value) for name, value in values.items()
            if not (isinstance(value, float) and math.isnan(value))}


def vehicle_preset_tables(name: str) -> dict:
    """The bodies of a vehicle preset as explicit tables (aero with the stable C_mQ, which
    the vehicle's ``cmq`` setting acts on when loaded)."""
    vehicle = presets.paper_vehicle("stable") if name == "paper" else None
    if vehicle is None:
        raise InputError("vehicle.preset", f"be one of {', '.join(presets.VEHICLES)}", name)
    return {body: {**_fields(getattr(vehicle, body), skip=("aero",)),
                   "aero": _explicit_aero(aero_to_table(getattr(vehicle, body).aero), body)}
            for body in ("aeroshell", "iad")}


def environment_preset_tables(name: str) -> dict:
    """An environment preset as an explicit table."""
    environment = presets.environment(name)
    held = environment.atmosphere
    kind = config.atmosphere_kind(held)
    table = {"atmosphere": kind}
    if kind in ("constant", "exponential"):
        table.update(_fields(held, skip=("temperature",)))
    table["gravity_m_s2"] = environment.gravity_m_s2
    return table


def case_preset_tables(name: str) -> dict:
    case = presets.case(name)
    return {**_fields(case, skip=("initial",)), "initial": _fields(case.initial)}


def merge(base: dict, overlay: dict) -> dict:
    """Deep merge of TOML tables, ``overlay`` wins (as :func:`iadsim.config.merge`)."""
    return config.merge(base, overlay)


def explicit_tables(tables: dict) -> dict:
    """The configuration with every preset expanded (module docstring).

    A section naming a preset becomes the preset's tables with the section's own keys over
    them; an absent ``[vehicle]``, ``[environment]`` or ``[case]`` is the preset the
    configuration reader would take (paper vehicle, the case's environment, free flight).
    """
    out = copy.deepcopy(tables)
    case = dict(out.get("case", {}))
    case_name = case.get("preset", "free-flight" if not case else None)
    if case_name is not None:
        case.pop("preset", None)
        out["case"] = merge(case_preset_tables(case_name), case)
    environment = dict(out.get("environment", {}))
    env_name = environment.pop("preset", None)
    if env_name is None and "atmosphere" not in environment:  # values over the default
        env_name = presets.case_environment(case_name if case_name in presets.CASES
                                            else "free-flight")
    if env_name is not None:
        expanded = environment_preset_tables(env_name)
        if environment.get("atmosphere", expanded["atmosphere"]) != expanded["atmosphere"]:
            expanded = {"gravity_m_s2": expanded["gravity_m_s2"],
                        **presets.GAS_PROPERTIES.get(env_name, {})}
        out["environment"] = merge(expanded, environment)
    vehicle = dict(out.get("vehicle", {"preset": "paper"}))
    vehicle_name = vehicle.pop("preset", None)
    if vehicle_name is None and not ({"aeroshell", "iad"} & set(vehicle)):
        vehicle_name = "paper"  # settings over the default vehicle
    vehicle.setdefault("cmq", "neutral")  # the reader's setting when none is given
    vehicle.setdefault("rigid", False)
    bodies = vehicle_preset_tables(vehicle_name) if vehicle_name else {}
    for body in ("aeroshell", "iad"):
        own = dict(vehicle.get(body, {}))
        aero = own.pop("aero", None)
        table = merge(bodies.get(body, {}), own)
        if aero is not None:
            table["aero"] = _explicit_aero(aero, body)
        if table:
            vehicle[body] = table
    out["vehicle"] = vehicle
    return out


def _explicit_aero(aero: dict, body: str) -> dict:
    """An aero table with its optional values written out (the moment reference point,
    the roll damping, the linear model's C_NQ) and a Newtonian geometry preset written out
    as a table."""
    if isinstance(aero, dict) and aero.get("model") == "paper":
        aero = {ROLL_DAMPING_KEY: 0.0, **aero}
    if isinstance(aero, dict) and aero.get("model") in ("linear", "newtonian", "table"):
        defaults = {REFERENCE_KEY: 0.0, ROLL_DAMPING_KEY: 0.0}
        if aero["model"] == "linear":
            defaults.update(dict.fromkeys(LINEAR_OPTIONAL_KEYS, 0.0))
        aero = {**defaults, **aero}
    if not isinstance(aero, dict) or aero.get("model") != "newtonian" \
            or "geometry" not in aero:
        return copy.deepcopy(aero)
    geometry = aero["geometry"]
    if isinstance(geometry, str) or (isinstance(geometry, dict) and "preset" in geometry):
        preset = geometry if isinstance(geometry, str) else geometry["preset"]
        rest = {} if isinstance(geometry, str) else {k: v for k, v in geometry.items()
                                                      if k != "preset"}
        base = geometry_to_table(geometry_from_table(preset, body=body,
                                                     prefix=f"vehicle.{body}.aero.geometry"))
        return {**aero, "geometry": merge(base, rest)}
    return copy.deepcopy(aero)


def leaves(tables: dict, prefix: str = "") -> dict:
    """Every leaf {dotted path: value} of nested tables (arrays are leaves)."""
    out = {}
    for key, value in tables.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out.update(leaves(value, path))
        else:
            out[path] = value
    return out


def catalogue(explicit: dict) -> dict:
    """{path: 'number' | 'name' | 'switch'} of every path an axis may set (not the
    ``solver`` section: the batched backend has its own options)."""
    out = {}
    for path, value in leaves(explicit).items():
        if path.startswith("solver."):
            continue
        if isinstance(value, bool):
            out[path] = "switch"
        elif isinstance(value, int | float):
            out[path] = "number"
        elif isinstance(value, str):
            out[path] = "name"
    out.update({path: "number" for path in INTERFACE_PATHS + TWIST_PATHS})
    out.update({path: "name" for path in CATEGORICAL})
    return out


def check_path(path: str, known: dict, field: str = "path") -> str:
    """``path`` if it is in ``known``, else an error listing the closest valid paths."""
    if not isinstance(path, str) or path not in known:
        close = difflib.get_close_matches(str(path), sorted(known), n=4, cutoff=0.5)
        hint = ("closest valid paths: " + ", ".join(close)) if close else \
            "see docs/sweeps.md for the paths of a configuration"
        raise InputError(field, "be a path of the run configuration", path, hint)
    return path


def overlay(values: dict) -> dict:
    """Nested tables from {dotted path: value}; ``environment.preset`` replaces the whole
    environment section."""
    out: dict = {}
    for path, value in values.items():
        keys = path.split(".")
        table = out
        for key in keys[:-1]:
            table = table.setdefault(key, {})
        table[keys[-1]] = value.item() if hasattr(value, "item") else value
    return out


def apply(explicit: dict, values: dict) -> dict:
    """The explicit tables with ``values`` ({path: value}) set."""
    tables = copy.deepcopy(explicit)
    if "environment.preset" in values:
        tables["environment"] = {"preset": values["environment.preset"]}
        values = {k: v for k, v in values.items() if k != "environment.preset"}
    for path, value in values.items():
        keys = path.split(".")
        table = tables
        for key in keys[:-1]:
            table = table.setdefault(key, {})
        old = table.get(keys[-1])
        value = value.item() if hasattr(value, "item") else value
        if isinstance(old, int) and not isinstance(old, bool) and isinstance(value, float) \
                and value.is_integer():
            value = int(value)  # an integer setting (panels) on a numeric axis
        table[keys[-1]] = value
    return tables


__all__ = ["CATEGORICAL", "DIMENSIONAL_PATHS", "HAT_PATHS", "INTERFACE_PATHS", "TWIST_PATHS",
           "apply", "catalogue", "check_path", "explicit_tables", "leaves", "overlay"]


def preset_tables(case_name: str = "free-flight", kappa_hat: float = 3.0,
                  eta_hat: float = 2.0, cmq: str = "neutral", motion: str = "planar") -> dict:
    """A complete, explicit config (every physical value written out) for the paper setup:
    the presets expanded by :func:`explicit_tables` (aero tables carry Table
    2's stable C_mQ; the ``cmq`` setting applies it on load), flown by the ``motion``
    model ("planar" or "3d")."""
    tables = explicit_tables({"case": {"preset": case_name, "motion": motion},
                              "vehicle": {"preset": "paper", "cmq": cmq}})
    solver = SolverOptions()
    return {"vehicle": tables["vehicle"],
            "interface": {"kappa_hat": kappa_hat, "eta_hat": eta_hat},
            "environment": tables["environment"], "case": tables["case"],
            "solver": {f.name: getattr(solver, f.name) for f in dataclasses.fields(solver)}}
