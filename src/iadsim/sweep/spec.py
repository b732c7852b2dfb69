"""The sweep specification: which case, which fixed values, which axes, which solver.

A :class:`SweepSpec` is a value (frozen, hashable, JSON/TOML round-trip).  Its grid is the
outer product of its axes, optionally times one *list* dimension (``points``: several
parameters varied together, one value each per point).  Parameters are named by paths:

=============================  ============================================================
path                           meaning
=============================  ============================================================
``kappa_hat``, ``eta_hat``     interface, non-dimensional (eqs 25-27, this case's q_inf,0)
``interface.kappa_nm_per_rad`` interface stiffness [N m/rad] (instead of the hats)
``interface.eta_nms_per_rad``  interface damping [N m s/rad]
``cmq``                        C_mQ setting: 'stable', 'neutral' or 'unstable' (Table 2)
``aeroshell.<field>``          a :class:`iadsim.Body` field (``mass_kg``, ``x_cm_m``, ...)
``iad.<field>``                the same for the IAD
``aeroshell.aero.<field>``     a :class:`iadsim.aero.LinearAero` field (``cm_alpha_per_rad``)
``initial.<field>``            an :class:`iadsim.InitialState` field (``alpha_deg``, ...)
``environment.<field>``        ``gravity_m_s2`` or a field of the case's atmosphere
                               (constant: ``density_kg_m3``, ``speed_of_sound_m_s``;
                               exponential: ``surface_density_kg_m3``, ``scale_height_m``...)
``case.<field>``               ``stop_mach``, ``max_abs_alpha_deg`` (``duration_s``: base
                               only, it shapes the compiled program)
=============================  ============================================================

TOML form (docs/sweeps.md)::

    case = "free-flight"

    [base]
    cmq = "stable"
    "initial.alpha_deg" = 5.0

    [[axis]]
    name = "kappa_hat"
    lo = 1e-3
    hi = 1e3
    n = 32
    log = true

    [axes.eta_hat]
    values = [0.05, 0.5, 2.0, 5.0]

    [solver]
    rtol = 1e-6

Nothing here imports JAX.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from iadsim import __version__, checks, presets
from iadsim.aero.linear import CMQ_SETTINGS, LinearAero
from iadsim.backends import BackendOptions
from iadsim.case import InitialState
from iadsim.errors import InputError
from iadsim.vehicle import Body

INTERFACE_HATS = ("kappa_hat", "eta_hat")
INTERFACE_DIMENSIONAL = ("interface.kappa_nm_per_rad", "interface.eta_nms_per_rad")
BODY_FIELDS = tuple(f.name for f in dataclasses.fields(Body) if f.name != "aero")
AERO_FIELDS = tuple(f.name for f in dataclasses.fields(LinearAero))
INITIAL_FIELDS = tuple(f.name for f in dataclasses.fields(InitialState))
CASE_FIELDS = ("stop_mach", "max_abs_alpha_deg")
ATMOSPHERE_FIELDS = {
    "constant": ("density_kg_m3", "speed_of_sound_m_s"),
    "exponential": ("surface_density_kg_m3", "scale_height_m", "gas_constant_j_kg_k", "gamma"),
}
#: Switches allowed in ``base`` only (structure, not numbers).
BASE_SWITCHES = ("rigid", "gravity", "case.duration_s")

#: Units and long names of the parameters (dataset attributes).
_UNITS = {
    "mass_kg": "kg", "inertia_kg_m2": "kg m^2", "x_cm_m": "m", "z_cm_m": "m",
    "reference_area_m2": "m^2", "reference_length_m": "m", "ca_max": "1",
    "cn_alpha_per_rad": "1/rad", "cm_alpha_per_rad": "1/rad", "cmq_per_rad": "1/rad",
    "mach": "1", "alpha_deg": "deg", "theta_deg": "deg", "delta_theta_deg": "deg",
    "altitude_m": "m", "q_deg_s": "deg/s", "q_iad_deg_s": "deg/s", "stop_mach": "1",
    "max_abs_alpha_deg": "deg", "density_kg_m3": "kg/m^3", "speed_of_sound_m_s": "m/s",
    "surface_density_kg_m3": "kg/m^3", "scale_height_m": "m", "gas_constant_j_kg_k": "J/(kg K)",
    "gamma": "1", "gravity_m_s2": "m/s^2", "kappa_nm_per_rad": "N m/rad",
    "eta_nms_per_rad": "N m s/rad",
}
_LONG = {
    "kappa_hat": "non-dimensional interface stiffness (eq 25)",
    "eta_hat": "non-dimensional interface damping (eqs 26-27)",
    "cmq": "pitch-damping setting (Table 2 stable, zero, or sign-flipped)",
    "interface.kappa_nm_per_rad": "interface stiffness",
    "interface.eta_nms_per_rad": "interface damping",
}

#: Solver keys of the ``[solver]`` table: BackendOptions fields plus the chunking.
SOLVER_KEYS = tuple(f.name for f in dataclasses.fields(BackendOptions)) + ("chunk_size",)

DEFAULT_CHUNK_SIZE = 64


def atmosphere_kind(case_name: str) -> str:
    """'constant' or 'exponential': the atmosphere of the paper's environment of a case."""
    from iadsim import atmosphere

    env = presets.environment(presets.case_environment(case_name))
    return "constant" if isinstance(env.atmosphere, atmosphere.ConstantAtmosphere) \
        else "exponential"


def parameter_paths(case_name: str) -> tuple[str, ...]:
    """Every parameter path a spec for ``case_name`` may set or sweep."""
    paths = list(INTERFACE_HATS + INTERFACE_DIMENSIONAL + ("cmq",))
    for body in ("aeroshell", "iad"):
        paths += [f"{body}.{name}" for name in BODY_FIELDS]
        paths += [f"{body}.aero.{name}" for name in AERO_FIELDS]
    paths += [f"initial.{name}" for name in INITIAL_FIELDS]
    paths += [f"case.{name}" for name in CASE_FIELDS]
    paths += ["environment.gravity_m_s2"]
    paths += [f"environment.{name}" for name in ATMOSPHERE_FIELDS[atmosphere_kind(case_name)]]
    return tuple(paths)


def parameter_attributes(path: str) -> dict:
    """``units`` and ``long_name`` of a parameter path."""
    leaf = path.rsplit(".", 1)[-1]
    units = "1" if path in INTERFACE_HATS or path == "cmq" else _UNITS.get(leaf, "1")
    long_name = _LONG.get(path, path.replace(".", " ").replace("_", " "))
    attrs = {"long_name": long_name}
    if path != "cmq":
        attrs["units"] = units
    return attrs


def dimension_name(path: str) -> str:
    """Dataset dimension / coordinate name of a parameter path (dots become '__')."""
    return path.replace(".", "__")


# ----------------------------------------------------------------------------- axes


@dataclass(frozen=True)
class Axis:
    """One grid dimension: a parameter and its values.

    Parameters
    ----------
    name
        Parameter path (module docstring).
    values
        The values, in order (strings for ``cmq``, numbers otherwise).
    scale
        'linear', 'log' or 'list': how the values were made (recorded in the dataset).
    """

    name: str
    values: tuple
    scale: str = "list"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InputError("axis.name", "be a parameter path", self.name)
        checks.one_of(f"{self.name}.scale", self.scale, ("linear", "log", "list"))
        values = tuple(self.values) if not isinstance(self.values, str) else (self.values,)
        if not values:
            raise InputError(f"{self.name}.values", "hold at least one value (empty grid)",
                             list(values))
        if self.name == "cmq":
            for value in values:
                checks.one_of(f"{self.name}.values", value, CMQ_SETTINGS)
        else:
            values = tuple(checks.finite(f"{self.name}.values", v) for v in values)
        object.__setattr__(self, "values", values)

    @property
    def size(self) -> int:
        return len(self.values)

    @classmethod
    def linear(cls, name: str, lo: float, hi: float, n: int) -> Axis:
        """``n`` evenly spaced values from ``lo`` to ``hi`` (both included)."""
        lo, hi, n = _range_checks(name, lo, hi, n, log=False)
        values = np.linspace(lo, hi, n) if n > 1 else np.array([lo])
        return cls(name, tuple(float(v) for v in values), "linear")

    @classmethod
    def log(cls, name: str, lo: float, hi: float, n: int) -> Axis:
        """``n`` log-spaced values from ``lo`` to ``hi`` (both included, exactly)."""
        lo, hi, n = _range_checks(name, lo, hi, n, log=True)
        values = np.logspace(math.log10(lo), math.log10(hi), n) if n > 1 else np.array([lo])
        values[0], values[-1] = lo, hi
        return cls(name, tuple(float(v) for v in values), "log")

    def to_dict(self) -> dict:
        return {"name": self.name, "values": list(self.values), "scale": self.scale}


def _range_checks(name, lo, hi, n, log: bool):
    lo = checks.finite(f"{name}.lo", lo)
    hi = checks.finite(f"{name}.hi", hi)
    if isinstance(n, bool) or not isinstance(n, int) or isinstance(n, float):
        raise InputError(f"{name}.n", "be an integer >= 1", n)
    if n < 1:
        raise InputError(f"{name}.n", "be >= 1 (empty grid)", n)
    if lo > hi:
        raise InputError(f"{name}.lo", f"be <= hi = {hi}", lo)
    if n > 1 and lo == hi:
        raise InputError(f"{name}.hi", f"exceed lo = {lo} when n > 1", hi)
    if log and lo <= 0.0:
        raise InputError(f"{name}.lo", "be > 0 on a log axis", lo)
    return lo, hi, n


def parse_range(name: str, text: str, log: bool) -> Axis:
    """An axis from the CLI form ``LO:HI:N``."""
    parts = text.split(":")
    if len(parts) != 3:
        raise InputError(f"--{name.replace('_', '-')}", "be LO:HI:N", text)
    try:
        lo, hi = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise InputError(f"--{name.replace('_', '-')}", "be LO:HI:N with numbers", text) \
            from None
    return Axis.log(name, lo, hi, n) if log else Axis.linear(name, lo, hi, n)


# ----------------------------------------------------------------------------- the spec


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep computes.

    Parameters
    ----------
    case
        'free-flight' or 'constant-velocity' (the paper's presets, with their environment).
    axes
        Grid dimensions (outer product), in dataset dimension order.
    base
        Fixed values: parameter paths (module docstring) plus the switches ``rigid``,
        ``gravity`` and ``case.duration_s``.  The interface must be complete over base and
        axes: kappa_hat and eta_hat, or the two dimensional values.  ``cmq`` too.
    points
        Optional list dimension ``point``: axes of equal length varied together.
    solver
        :class:`iadsim.backends.BackendOptions` settings.
    chunk_size
        Cases per compiled batch and per stored chunk.  Part of the spec: the batch a case
        is computed in is fixed by the spec, so results do not depend on scheduling.
    fit
        Compute the eq-28 fit, regime and matching linear mode of each case.
    linear_only
        Only the linearised modes at the trim (no integration; fast maps).
    """

    case: str
    axes: tuple = ()
    base: tuple = ()
    points: tuple = ()
    solver: BackendOptions = field(default_factory=BackendOptions)
    chunk_size: int = DEFAULT_CHUNK_SIZE
    fit: bool = True
    linear_only: bool = False

    def __post_init__(self) -> None:
        checks.one_of("case", self.case, presets.CASES)
        base = dict(self.base.items()) if isinstance(self.base, dict) else dict(self.base)
        object.__setattr__(self, "base", tuple(sorted(base.items())))
        object.__setattr__(self, "axes", tuple(self.axes))
        object.__setattr__(self, "points", tuple(self.points))
        if not isinstance(self.solver, BackendOptions):
            raise InputError("solver", "be a BackendOptions", type(self.solver).__name__)
        if isinstance(self.chunk_size, bool) or not isinstance(self.chunk_size, int) or \
                not 1 <= self.chunk_size <= 4096:
            raise InputError("chunk_size", "be an integer in [1, 4096]", self.chunk_size)
        for name in ("fit", "linear_only"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(name, "be true or false", getattr(self, name))
        self._validate()

    # -- validation

    def _validate(self) -> None:
        allowed = set(parameter_paths(self.case))
        swept = [axis.name for axis in self.axes + self.points]
        for axis in self.axes + self.points:
            if not isinstance(axis, Axis):
                raise InputError("axes", "hold Axis objects", type(axis).__name__)
            if axis.name not in allowed:
                raise InputError("axis.name", f"be a parameter of the {self.case} case "
                                 "(see docs/sweeps.md)", axis.name, _hint(axis.name, allowed))
        if len(set(swept)) != len(swept):
            raise InputError("axes", "name each parameter once", swept)
        for axis in self.axes:  # (listed points may repeat values; grid axes may not)
            if len(set(axis.values)) != axis.size:
                raise InputError(f"{axis.name}.values", "not repeat a value on a grid axis",
                                 list(axis.values))
        for key, value in self.base:
            if key in BASE_SWITCHES:
                if key == "case.duration_s":
                    checks.positive("base.case.duration_s", value)
                elif key == "rigid":
                    if not isinstance(value, bool):
                        raise InputError("base.rigid", "be true or false", value)
                elif value is not None and not isinstance(value, bool):
                    raise InputError("base.gravity", "be true, false or absent", value)
                continue
            if key not in allowed:
                raise InputError("base", f"name parameters of the {self.case} case",
                                 key, _hint(key, allowed))
            if key in swept:
                raise InputError(f"base.{key}", "not also be swept", value)
            if key == "cmq":
                checks.one_of("base.cmq", value, CMQ_SETTINGS)
            else:
                checks.finite(f"base.{key}", value)
        if self.points:
            sizes = {axis.size for axis in self.points}
            if len(sizes) != 1:
                raise InputError("points", "give every parameter the same number of values",
                                 {axis.name: axis.size for axis in self.points})
        given = set(swept) | {key for key, _ in self.base}
        hats = [name in given for name in INTERFACE_HATS]
        dims = [name in given for name in INTERFACE_DIMENSIONAL]
        if any(hats) and any(dims):
            raise InputError("interface", "use kappa_hat/eta_hat or interface.kappa_nm_per_rad"
                             "/interface.eta_nms_per_rad, not both", sorted(given))
        if not (all(hats) or all(dims)):
            raise InputError("interface", "be given: kappa_hat and eta_hat (or the two "
                             "dimensional values), in base or as axes", sorted(given))
        if "cmq" not in given:
            raise InputError("cmq", "be given (stable, neutral or unstable), in base or as "
                             "an axis", "missing")
        if "cmq" in given and any(f"{b}.aero.cmq_per_rad" in given for b in ("aeroshell", "iad")):
            raise InputError("cmq", "not be combined with aero.cmq_per_rad", sorted(given))
        if self.linear_only and not (all(hats) or all(dims)):
            raise InputError("linear_only", "need an interface", sorted(given))

    # -- the grid

    @property
    def base_dict(self) -> dict:
        return dict(self.base)

    @property
    def dims(self) -> tuple[str, ...]:
        """Dimension names: ``point`` (if any) then the axes'."""
        return (("point",) if self.points else ()) + tuple(
            dimension_name(axis.name) for axis in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return ((self.points[0].size,) if self.points else ()) + tuple(
            axis.size for axis in self.axes)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64)) if self.shape else 1

    def values_at(self, flat_index) -> dict[str, np.ndarray]:
        """Every swept parameter's value at the flat (C-order) case indices."""
        flat = np.asarray(flat_index, dtype=np.int64)
        if self.shape:
            where = np.unravel_index(flat, self.shape)
        else:
            where = ()
        out = {}
        position = 0
        if self.points:
            for axis in self.points:
                out[axis.name] = np.asarray(axis.values, dtype=object if axis.name == "cmq"
                                            else float)[where[0]]
            position = 1
        for offset, axis in enumerate(self.axes):
            out[axis.name] = np.asarray(axis.values, dtype=object if axis.name == "cmq"
                                        else float)[where[position + offset]]
        return out

    # -- identity

    def to_dict(self) -> dict:
        """A JSON/TOML-ready description (round-trips through :func:`from_dict`)."""
        solver = dataclasses.asdict(self.solver)
        return {
            "case": self.case,
            "base": {key: value for key, value in self.base if value is not None},
            "axis": [axis.to_dict() for axis in self.axes],
            "points": {axis.name: list(axis.values) for axis in self.points},
            "solver": {**solver, "chunk_size": self.chunk_size},
            "fit": self.fit,
            "linear_only": self.linear_only,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    def to_toml(self) -> str:
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    def content_hash(self) -> str:
        """Hash of everything that determines the results (spec and package version)."""
        text = json.dumps({"spec": self.to_dict(), "iadsim": __version__},
                          sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def replace(self, **changes) -> SweepSpec:
        return dataclasses.replace(self, **changes)


def _hint(name: str, allowed) -> str:
    import difflib

    close = difflib.get_close_matches(name, sorted(allowed), n=3)
    return f"did you mean {', '.join(close)}?" if close else "see docs/sweeps.md"


# ----------------------------------------------------------------------------- parsing


def _flatten(table: dict, prefix: str = "") -> dict:
    """Nested TOML tables to dotted keys: {'aeroshell': {'mass_kg': 1}} -> 'aeroshell.mass_kg'."""
    out = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out.update(_flatten(value, path))
        else:
            out[path] = value
    return out


AXIS_KEYS = ("name", "values", "lo", "hi", "n", "log", "scale")


def axis_from_table(table: dict, name: str | None = None, where: str = "axis") -> Axis:
    """An :class:`Axis` from ``{values = [...]}`` or ``{lo, hi, n, log}``."""
    if not isinstance(table, dict):
        raise InputError(where, "be a table", table)
    for key in table:
        if key not in AXIS_KEYS:
            raise InputError(f"{where}.{key}", f"be one of {', '.join(AXIS_KEYS)}", key)
    name = table.get("name", name)
    if name is None:
        raise InputError(f"{where}.name", "be given", "missing")
    if "name" in table and name != table["name"]:
        raise InputError(f"{where}.name", f"match the table name {name!r}", table["name"])
    log = table.get("log", False)
    if not isinstance(log, bool):
        raise InputError(f"{name}.log", "be true or false", log)
    if "values" in table:
        extra = [key for key in ("lo", "hi", "n") if key in table]
        if extra:
            raise InputError(f"{name}", "give values or lo/hi/n, not both", extra)
        values = table["values"]
        if not isinstance(values, list):
            raise InputError(f"{name}.values", "be a list", values)
        return Axis(name, tuple(values), "log" if log else table.get("scale", "list"))
    missing = [key for key in ("lo", "hi", "n") if key not in table]
    if missing:
        raise InputError(f"{name}", "give values, or lo, hi and n", f"missing {missing}")
    make = Axis.log if log else Axis.linear
    return make(name, table["lo"], table["hi"], table["n"])


TOP_KEYS = ("case", "base", "axis", "axes", "points", "solver", "fit", "linear_only")


def from_dict(tables: dict) -> SweepSpec:
    """Validate parsed TOML tables (or :meth:`SweepSpec.to_dict` output) into a spec."""
    if not isinstance(tables, dict):
        raise InputError("sweep", "be a table", tables)
    for key in tables:
        if key not in TOP_KEYS:
            raise InputError(key, f"be one of {', '.join(TOP_KEYS)}", key)
    base_table = tables.get("base", {})
    if not isinstance(base_table, dict):
        raise InputError("base", "be a table", base_table)
    base = _flatten(base_table)
    case = tables.get("case", base.pop("case", None))
    if "case" in base:
        if base["case"] != case:
            raise InputError("base.case", f"agree with case = {case!r}", base["case"])
        base.pop("case")
    if case is None:
        raise InputError("case", f"be given ({', '.join(presets.CASES)})", "missing")
    axes = []
    listed = tables.get("axis", [])
    if not isinstance(listed, list):
        raise InputError("axis", "be an array of tables ([[axis]])", listed)
    for i, table in enumerate(listed):
        axes.append(axis_from_table(table, where=f"axis[{i}]"))
    named = tables.get("axes", {})
    if not isinstance(named, dict):
        raise InputError("axes", "be a table of axes ([axes.<name>])", named)
    for key, table in _axes_tables(named).items():
        axes.append(axis_from_table(table, name=key, where=f"axes.{key}"))
    points_table = tables.get("points", {})
    if not isinstance(points_table, dict):
        raise InputError("points", "be a table of equal-length lists", points_table)
    points = []
    for key, values in _flatten(points_table).items():
        if not isinstance(values, list):
            raise InputError(f"points.{key}", "be a list", values)
        points.append(Axis(key, tuple(values), "list"))
    solver_table = dict(tables.get("solver", {}))
    if not isinstance(solver_table, dict):
        raise InputError("solver", "be a table", solver_table)
    for key in solver_table:
        if key not in SOLVER_KEYS:
            raise InputError(f"solver.{key}", f"be one of {', '.join(SOLVER_KEYS)}", key)
    chunk_size = solver_table.pop("chunk_size", DEFAULT_CHUNK_SIZE)
    try:
        solver = BackendOptions(**solver_table)
    except InputError as error:
        raise error.within("solver") from None
    except TypeError as error:
        raise InputError("solver", "hold valid settings", str(error)) from None
    return SweepSpec(case=case, axes=tuple(axes), base=base, points=tuple(points),
                     solver=solver, chunk_size=chunk_size, fit=tables.get("fit", True),
                     linear_only=tables.get("linear_only", False))


def _axes_tables(named: dict) -> dict:
    """``[axes.<name>]`` tables; a dotted name may arrive nested ([axes.aeroshell.mass_kg])."""
    out = {}

    def walk(table, prefix):
        if any(key in AXIS_KEYS for key in table) or not table:
            out[prefix] = table
            return
        for key, value in table.items():
            if not isinstance(value, dict):
                raise InputError(f"axes.{prefix}.{key}" if prefix else f"axes.{key}",
                                 "be an axis table", value)
            walk(value, f"{prefix}.{key}" if prefix else key)

    for key, value in named.items():
        if not isinstance(value, dict):
            raise InputError(f"axes.{key}", "be an axis table", value)
        walk(value, key)
    return out


def load(path: Path | str) -> SweepSpec:
    """Read a sweep spec TOML file."""
    path = Path(path)
    try:
        with path.open("rb") as handle:
            tables = tomllib.load(handle)
    except tomllib.TOMLDecodeError as error:
        raise InputError(str(path), "be valid TOML", str(error)) from None
    return from_dict(tables)


def from_json(text: str) -> SweepSpec:
    return from_dict(json.loads(text))


__all__ = ["Axis", "SweepSpec", "from_dict", "from_json", "load", "parameter_paths",
           "parse_range", "dimension_name", "parameter_attributes"]
