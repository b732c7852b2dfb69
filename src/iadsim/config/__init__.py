"""TOML configuration: load and validate a run description, and print presets as TOML.

A config has the sections ``[vehicle]`` (with ``[vehicle.aeroshell]``, ``[vehicle.iad]`` and
their ``aero`` tables), ``[interface]``, ``[environment]``, ``[case]`` (with
``[case.initial]``) and ``[solver]``.  A section may name a ``preset`` and override some of
its keys; without a preset every physical field must be given.  A missing ``[vehicle]``,
``[environment]`` or ``[case]`` section means the paper preset of that section (the CLI says
so in ``iadsim presets``); ``[interface]`` has no default.  Unknown keys, wrong types and
non-physical values raise :class:`InputError` naming the field, the rule and the value.
"""

import copy
import dataclasses
import math
import tomllib
import types
import typing
from dataclasses import dataclass
from pathlib import Path

import tomli_w

from iadsim import atmosphere, checks, nondim, presets
from iadsim.aero.linear import CMQ_SETTINGS
from iadsim.case import Case, InitialState
from iadsim.config.aero import aero_from_table
from iadsim.environment import Environment
from iadsim.errors import InputError
from iadsim.solver_options import SolverOptions
from iadsim.vehicle import Body, Interface, Vehicle

SECTIONS = ("vehicle", "interface", "environment", "case", "solver")
#: Tables of a task on top of a run configuration (a sweep, a Monte Carlo run): a run
#: reads past them, so the same file serves ``iadsim simulate`` and that task.
TASK_SECTIONS = ("sweep", "montecarlo")
BODY_FIELDS = ("mass_kg", "inertia_kg_m2", "x_cm_m", "z_cm_m", "reference_area_m2",
               "reference_length_m", "roll_inertia_kg_m2", "y_cm_m")
INTERFACE_KEYS = ("kappa_hat", "eta_hat", "kappa_nm_per_rad", "eta_nms_per_rad")
ATMOSPHERES = ("exponential", "constant", "us1976", "table")
TABLE_ATMOSPHERE_KEYS = ("file", "gas_constant_j_kg_k", "gamma")


@dataclass(frozen=True)
class RunConfig:
    """A validated run: what :func:`iadsim.simulate` needs, plus where it came from."""

    vehicle: Vehicle
    environment: Environment
    case: Case
    solver: SolverOptions
    kappa_hat: float
    eta_hat: float
    source: dict  # the merged TOML tables, as written to output files

    def to_toml(self) -> str:
        return tomli_w.dumps(self.source)


# ----------------------------------------------------------------------------- helpers


def _typed(value, hint, field: str):
    """Check a TOML value against a dataclass field type; TOML has no null, "none" means None."""
    optional = typing.get_origin(hint) in (typing.Union, types.UnionType) and \
        type(None) in typing.get_args(hint)
    if optional:
        if value == "none":
            return None
        hint = next(arg for arg in typing.get_args(hint) if arg is not type(None))
    if hint is bool:
        if not isinstance(value, bool):
            raise InputError(field, "be true or false", value)
    elif hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError(field, "be a number", value)
        value = float(value)
        if not math.isfinite(value):
            raise InputError(field, "be finite", value)
    elif hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(field, "be an integer", value)
    elif hint is str and not isinstance(value, str):
        raise InputError(field, "be a string", value)
    return value


def _build(cls, table: dict, prefix: str, base=None, defaults_ok: bool = False, **extra):
    """Construct dataclass ``cls`` from ``table``.  Missing fields come from ``base``; the
    class's own defaults are used only where ``defaults_ok`` (numerical settings)."""
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.name not in extra]
    checks.known_keys(table, tuple(names) + ("preset",), prefix)
    values = dict(extra)
    for name in names:
        if name in table:
            values[name] = _typed(table[name], hints[name], f"{prefix}.{name}")
        elif base is not None:
            values[name] = getattr(base, name)
        elif defaults_ok:
            continue
        else:
            raise InputError(f"{prefix}.{name}", "be given (no default without a preset)",
                             "missing")
    try:
        return cls(**values)
    except InputError as error:
        raise error.within(prefix) from None


def _preset_name(table: dict, prefix: str, choices: tuple[str, ...]) -> str | None:
    name = table.get("preset")
    if name is None:
        return None
    if name not in choices:
        raise InputError(f"{prefix}.preset", f"be one of {', '.join(choices)}", name)
    return name


# ----------------------------------------------------------------------------- sections


def _aero(table: dict, body: str, base_dir: Path, cmq: str, base_model):
    if not table:
        if base_model is None:
            raise InputError(f"vehicle.{body}.aero", "be given (no default without a preset)",
                             "missing")
        return base_model
    try:
        return aero_from_table(table, body, base_dir, cmq)
    except InputError as error:
        raise error.within(f"vehicle.{body}") from None


def _vehicle(table: dict, base_dir: Path) -> tuple[Vehicle, str]:
    checks.known_keys(table, ("preset", "cmq", "rigid", "aeroshell", "iad"), "vehicle")
    preset = _preset_name(table, "vehicle", presets.VEHICLES)
    cmq = table.get("cmq", "neutral")
    if cmq not in CMQ_SETTINGS:
        raise InputError("vehicle.cmq", f"be one of {', '.join(CMQ_SETTINGS)}", cmq)
    rigid = _typed(table.get("rigid", False), bool, "vehicle.rigid")
    base = presets.paper_vehicle(cmq) if preset else None
    bodies = {}
    for name in ("aeroshell", "iad"):
        body_table = dict(table.get(name, {}))
        if base is None and name not in table:
            raise InputError(f"vehicle.{name}", "be given (no default without a preset)",
                             "missing")
        checks.known_keys(body_table, BODY_FIELDS + ("aero",), f"vehicle.{name}")
        aero_table = body_table.pop("aero", {})
        base_body = getattr(base, name) if base else None
        model = _aero(aero_table, name, base_dir, cmq, base_body.aero if base_body else None)
        bodies[name] = _build(Body, body_table, f"vehicle.{name}", base_body, aero=model)
    vehicle = Vehicle(aeroshell=bodies["aeroshell"], iad=bodies["iad"],
                      interface=Interface(0.0, 0.0), rigid=rigid)
    return vehicle, cmq


def _environment(table: dict, case_name: str, base_dir: Path = Path(".")) -> Environment:
    preset = _preset_name(table, "environment", presets.ENVIRONMENTS)
    if preset is None and not table:
        preset = presets.case_environment(case_name)
    base = presets.environment(preset) if preset else None
    kind = table.get("atmosphere")
    if kind is None:
        if base is None:
            raise InputError("environment.atmosphere", f"be one of {', '.join(ATMOSPHERES)}",
                             "missing")
        kind = atmosphere_kind(base.atmosphere)
    if kind not in ATMOSPHERES:
        raise InputError("environment.atmosphere", f"be one of {', '.join(ATMOSPHERES)}", kind)
    rest = {k: v for k, v in table.items() if k not in ("preset", "atmosphere", "gravity_m_s2")}
    base_atmosphere = base.atmosphere if base else None
    if base_atmosphere is not None and atmosphere_kind(base_atmosphere) != kind:
        base_atmosphere = None
    model = _atmosphere(kind, rest, base_atmosphere, preset, base_dir)
    gravity = table.get("gravity_m_s2", base.gravity_m_s2 if base else None)
    if gravity is None:
        raise InputError("environment.gravity_m_s2", "be given (no default without a preset)",
                         "missing")
    try:
        return Environment(atmosphere=model,
                           gravity_m_s2=_typed(gravity, float, "environment.gravity_m_s2"))
    except InputError as error:
        raise error.within("environment") from None


def atmosphere_kind(model) -> str:
    """The ``environment.atmosphere`` name of an atmosphere model."""
    if isinstance(model, atmosphere.ConstantAtmosphere):
        return "constant"
    if isinstance(model, atmosphere.ExponentialAtmosphere):
        return "exponential"
    if model is atmosphere.us1976():
        return "us1976"
    return "table"


def _atmosphere(kind: str, rest: dict, base, preset: str | None, base_dir: Path):
    if kind == "constant":
        return _build(atmosphere.ConstantAtmosphere, rest, "environment", base)
    if kind == "exponential":
        return _build(atmosphere.ExponentialAtmosphere, rest, "environment", base,
                      temperature=atmosphere.GlennMarsTemperature())
    if kind == "us1976":
        checks.known_keys(rest, (), "environment")
        return atmosphere.us1976()
    checks.known_keys(rest, TABLE_ATMOSPHERE_KEYS, "environment")
    if "file" not in rest:
        raise InputError("environment.file", "be given for a tabulated atmosphere (CSV or "
                         "NetCDF: altitude_m, density_kg_m3, temperature_k or "
                         "speed_of_sound_m_s)", "missing")
    gas = presets.GAS_PROPERTIES.get(preset, {})
    values = {}
    for name in ("gas_constant_j_kg_k", "gamma"):
        value = rest.get(name, gas.get(name))
        if value is None:
            raise InputError(f"environment.{name}", "be given for a tabulated atmosphere "
                             "(or name an environment preset)", "missing")
        values[name] = _typed(value, float, f"environment.{name}")
    path = Path(_typed(rest["file"], str, "environment.file"))
    return atmosphere.read_profile(path if path.is_absolute() else base_dir / path, **values)


def _case(table: dict) -> Case:
    preset = _preset_name(table, "case", presets.CASES)
    if preset is None and not table:
        preset = "free-flight"
    base = presets.case(preset) if preset else None
    body = dict(table)
    initial_table = body.pop("initial", {})
    if base is None and not initial_table:
        raise InputError("case.initial", "be given (no default without a preset)", "missing")
    initial = _build(InitialState, initial_table, "case.initial", base.initial if base else None)
    if base is None:
        body.setdefault("name", "custom")
    return _build(Case, body, "case", base, initial=initial)


def _interface(table: dict, vehicle: Vehicle, environment: Environment,
               case: Case) -> tuple[Vehicle, float, float]:
    checks.known_keys(table, INTERFACE_KEYS, "interface")
    hats = [k in table for k in ("kappa_hat", "eta_hat")]
    dims = [k in table for k in ("kappa_nm_per_rad", "eta_nms_per_rad")]
    if any(hats) and any(dims):
        raise InputError("interface", "use either kappa_hat/eta_hat or "
                         "kappa_nm_per_rad/eta_nms_per_rad, not both", sorted(table))
    if not (all(hats) or all(dims)):
        raise InputError("interface", "give kappa_hat and eta_hat, or kappa_nm_per_rad and "
                         "eta_nms_per_rad", sorted(table) or "missing")
    values = {k: _typed(v, float, f"interface.{k}") for k, v in table.items()}
    q0, mach0 = presets.initial_flight_condition(environment, case)
    if all(hats):
        try:
            joint = nondim.interface_from_hats(vehicle, values["kappa_hat"], values["eta_hat"],
                                               q0, mach0)
        except InputError as error:
            raise error.within("interface") from None
    else:
        try:
            joint = Interface(values["kappa_nm_per_rad"], values["eta_nms_per_rad"])
        except InputError as error:
            raise error.within("interface") from None
    kappa_hat, eta_hat = nondim.hats_from_interface(vehicle, joint, q0, mach0)
    return vehicle.with_interface(joint), kappa_hat, eta_hat


def merge(base: dict, overlay: dict) -> dict:
    """Deep merge of TOML tables; ``overlay`` wins.  A ``preset`` key in an overlay table
    replaces that whole table (the overlay picks a different starting point)."""
    merged = copy.deepcopy(base)
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict) and "preset" not in value:
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def from_dict(tables: dict, base_dir: Path | str = ".") -> RunConfig:
    """Validate merged TOML tables and build the run."""
    tables = {key: value for key, value in tables.items() if key not in TASK_SECTIONS}
    checks.known_keys(tables, SECTIONS, "config")
    for name in SECTIONS:
        if name in tables and not isinstance(tables[name], dict):
            raise InputError(name, "be a table", tables[name])
    case = _case(tables.get("case", {}))
    case_preset = tables.get("case", {}).get("preset", "free-flight")
    environment = _environment(tables.get("environment", {}),
                               case_preset if case_preset in presets.CASES else "free-flight",
                               Path(base_dir))
    atmosphere.check_altitude(environment.atmosphere, case.initial.altitude_m)
    vehicle, _ = _vehicle(tables.get("vehicle", {"preset": "paper"}), Path(base_dir))
    if "interface" not in tables:
        raise InputError("interface", "be given: kappa_hat and eta_hat, or kappa_nm_per_rad "
                         "and eta_nms_per_rad", "missing")
    vehicle, kappa_hat, eta_hat = _interface(tables["interface"], vehicle, environment, case)
    solver = _build(SolverOptions, tables.get("solver", {}), "solver", defaults_ok=True)
    return RunConfig(vehicle, environment, case, solver, kappa_hat, eta_hat,
                     _recorded_tables(tables, Path(base_dir), solver))


def _recorded_tables(tables: dict, base_dir: Path, solver: SolverOptions) -> dict:
    """The tables as output files record them: every relative ``file`` path made absolute
    against ``base_dir`` (where it was read from) and every solver setting written out, so
    the record alone reruns the case, from any folder."""

    def absolute(table: dict) -> dict:
        out = {}
        for key, value in table.items():
            if isinstance(value, dict):
                out[key] = absolute(value)
            elif key == "file" and isinstance(value, str) and not Path(value).is_absolute():
                out[key] = str((base_dir / value).resolve())
            else:
                out[key] = copy.deepcopy(value)
        return out

    recorded = absolute(tables)
    recorded["solver"] = {f.name: "none" if getattr(solver, f.name) is None
                          else getattr(solver, f.name) for f in dataclasses.fields(solver)}
    return recorded


def read_toml(path: Path | str) -> dict:
    """Parse a TOML file (no code is executed), with errors naming the file and line."""
    path = Path(path)
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except tomllib.TOMLDecodeError as error:
        raise InputError(str(path), "be valid TOML", str(error)) from None
    except UnicodeDecodeError:
        raise InputError(str(path), "be UTF-8 text", "binary data") from None


def load(path: Path | str, overlay: dict | None = None) -> RunConfig:
    """Read, merge ``overlay`` (e.g. CLI flags) over the file, and validate."""
    tables = read_toml(path)
    return from_dict(merge(tables, overlay or {}), Path(path).resolve().parent)
