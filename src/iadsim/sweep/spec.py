"""The sweep specification: a run configuration, the axes over its paths, the solver
(the axes themselves: :mod:`iadsim.sweep.axes`).

A :class:`SweepSpec` is a value (frozen, hashable, JSON/TOML round-trip).  Its ``config`` is
a run configuration -- the tables ``iadsim simulate`` reads, presets allowed -- and its
grid is the outer product of its axes, optionally times one *list* dimension (``points``:
several paths varied together, one value each per point).  An axis names a value of the
configuration by its dotted path (:mod:`iadsim.paths`): ``interface.kappa_hat``,
``vehicle.iad.mass_kg``, ``vehicle.aeroshell.aero.geometry.half_angle_deg``,
``environment.scale_height_m``, ``case.initial.alpha_deg``; names (``vehicle.cmq``,
``environment.preset``) and switches (``case.gravity``) take lists.  The same path names
are the dataset's dimensions.

TOML form (docs/sweeps.md): a run configuration plus a ``[sweep]`` table::

    [case]
    preset = "free-flight"
    [vehicle]
    preset = "paper"
    cmq = "stable"

    [sweep]
    chunk_size = 64                 # cases per compiled batch
    [[sweep.axis]]
    path = "interface.kappa_hat"
    lo = 1e-3
    hi = 1e3
    n = 32
    log = true
    [[sweep.axis]]
    path = "interface.eta_hat"
    values = [0.05, 0.5, 2.0, 5.0]
    [sweep.solver]                  # iadsim.backends.BackendOptions
    rtol = 1e-6

Nothing here imports JAX.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from iadsim import __version__, checks, config, paths, presets
from iadsim.backends import BackendOptions
from iadsim.errors import InputError
from iadsim.sweep.axes import (
    AXIS_KEYS,
    Axis,
    parameter_attributes,
    parse_axis,
    parse_range,
    parse_value,
)

#: Keys of the ``[sweep]`` table.
SWEEP_KEYS = ("axis", "points", "solver", "chunk_size", "fit", "linear_only")
DEFAULT_CHUNK_SIZE = 64


# ----------------------------------------------------------------------------- the spec


def _canonical(tables) -> str:
    if isinstance(tables, str):
        tables = json.loads(tables)
    if not isinstance(tables, dict):
        raise InputError("config", "be a table of run-configuration sections", tables)
    return json.dumps(tables, sort_keys=True, separators=(",", ":"))


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep computes.

    Parameters
    ----------
    config
        The base run configuration: the tables ``iadsim simulate`` reads (a dict; stored
        as canonical JSON).  Relative file paths must have been made absolute
        (:func:`load` does).  Its ``[interface]`` may be absent when axes give it.
    axes
        Grid dimensions (outer product), in dataset dimension order.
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

    config: str
    axes: tuple = ()
    points: tuple = ()
    solver: BackendOptions = field(default_factory=BackendOptions)
    chunk_size: int = DEFAULT_CHUNK_SIZE
    fit: bool = True
    linear_only: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "config", _canonical(self.config))
        object.__setattr__(self, "axes", tuple(self.axes))
        object.__setattr__(self, "points", tuple(self.points))
        if not isinstance(self.solver, BackendOptions):
            raise InputError("sweep.solver", "be a BackendOptions", type(self.solver).__name__)
        if isinstance(self.chunk_size, bool) or not isinstance(self.chunk_size, int) or \
                not 1 <= self.chunk_size <= 4096:
            raise InputError("sweep.chunk_size", "be an integer in [1, 4096]", self.chunk_size)
        for name in ("fit", "linear_only"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"sweep.{name}", "be true or false", getattr(self, name))
        self._validate()

    @classmethod
    def of_preset(cls, case: str, fixed: dict | None = None, **options) -> SweepSpec:
        """A spec on the paper vehicle in a paper case (and its environment), with
        ``fixed`` {path: value} set in the configuration."""
        checks.one_of("case", case, presets.CASES)
        tables = {"case": {"preset": case}, "vehicle": {"preset": "paper"}}
        return cls(config=config.merge(tables, paths.overlay(fixed or {})), **options)

    # -- validation

    def _validate(self) -> None:
        known = self.known_paths
        swept = [axis.path for axis in self.axes + self.points]
        for axis in self.axes + self.points:
            if not isinstance(axis, Axis):
                raise InputError("sweep.axis", "hold Axis objects", type(axis).__name__)
            paths.check_path(axis.path, known, "sweep.axis.path")
            wanted = "number" if axis.numeric else "a name or switch"
            if (known[axis.path] == "number") != axis.numeric:
                raise InputError(f"{axis.path}.values", f"not be {wanted}s: the path holds "
                                 f"a {known[axis.path]}", list(axis.values))
            if axis.path in paths.CATEGORICAL:
                for value in axis.values:
                    checks.one_of(f"{axis.path}.values", value, paths.CATEGORICAL[axis.path])
        if len(set(swept)) != len(swept):
            raise InputError("sweep.axis", "name each path once", swept)
        for axis in self.axes:  # (listed points may repeat values; grid axes may not)
            if len(set(axis.values)) != axis.size:
                raise InputError(f"{axis.path}.values", "not repeat a value on a grid axis",
                                 list(axis.values))
        if self.points:
            sizes = {axis.size for axis in self.points}
            if len(sizes) != 1:
                raise InputError("sweep.points", "give every path the same number of values",
                                 {axis.path: axis.size for axis in self.points})
        given = set(swept) | {f"interface.{key}" for key in self.tables.get("interface", {})}
        hats = [path in given for path in paths.HAT_PATHS]
        dims = [path in given for path in paths.DIMENSIONAL_PATHS]
        if any(hats) and any(dims):
            raise InputError("interface", "use kappa_hat/eta_hat or kappa_nm_per_rad/"
                             "eta_nms_per_rad, not both (in the config or as axes)",
                             sorted(given & set(paths.INTERFACE_PATHS)))
        if not (all(hats) or all(dims)):
            raise InputError("interface", "be given: kappa_hat and eta_hat (or the two "
                             "dimensional values), in the config's [interface] or as axes",
                             sorted(given & set(paths.INTERFACE_PATHS)) or "missing")
        # The configuration itself, read as simulate reads it, at the grid's first point.
        first = {path: values[0] for path, values in self.values_at([0]).items()}
        config.from_dict(paths.apply(self.explicit, first))

    # -- the configuration

    @property
    def tables(self) -> dict:
        """The base run configuration (a fresh copy)."""
        return json.loads(self.config)

    @functools.cached_property
    def explicit(self) -> dict:
        """The base configuration with every preset expanded (:mod:`iadsim.paths`)."""
        return paths.explicit_tables(self.tables)

    @functools.cached_property
    def known_paths(self) -> dict:
        return paths.catalogue(self.explicit)

    @property
    def case_name(self) -> str:
        return str(self.explicit["case"].get("name", "custom"))

    @property
    def interface_paths(self) -> tuple[str, str]:
        """The two interface paths of this spec (hats or dimensional)."""
        swept = {axis.path for axis in self.axes + self.points}
        given = swept | {f"interface.{key}" for key in self.tables.get("interface", {})}
        return paths.HAT_PATHS if paths.HAT_PATHS[0] in given else paths.DIMENSIONAL_PATHS

    # -- the grid

    @property
    def dims(self) -> tuple[str, ...]:
        """Dimension names: ``point`` (if any) then the axes' paths."""
        return (("point",) if self.points else ()) + tuple(axis.path for axis in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return ((self.points[0].size,) if self.points else ()) + tuple(
            axis.size for axis in self.axes)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64)) if self.shape else 1

    def values_at(self, flat_index) -> dict[str, np.ndarray]:
        """Every swept path's value at the flat (C-order) case indices."""
        flat = np.asarray(flat_index, dtype=np.int64)
        where = np.unravel_index(flat, self.shape) if self.shape else ()
        out = {}
        for axis in self.points:
            out[axis.path] = axis.array()[where[0]]
        offset = 1 if self.points else 0
        for i, axis in enumerate(self.axes):
            out[axis.path] = axis.array()[where[offset + i]]
        return out

    # -- identity

    def to_dict(self) -> dict:
        """A JSON/TOML-ready description (round-trips through :func:`from_dict`): the run
        configuration's sections plus the ``sweep`` table."""
        sweep = {
            "axis": [axis.to_dict() for axis in self.axes],
            "points": {axis.path: list(axis.values) for axis in self.points},
            "solver": dataclasses.asdict(self.solver),
            "chunk_size": self.chunk_size,
            "fit": self.fit,
            "linear_only": self.linear_only,
        }
        return {**self.tables, "sweep": sweep}

    def to_json(self) -> str:
        return canonical_json(self.to_dict())

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())

    def content_hash(self) -> str:
        """Hash of everything that determines the results (spec and package version)."""
        return content_digest("spec", self.to_dict())

    def replace(self, **changes) -> SweepSpec:
        return dataclasses.replace(self, **changes)


# ----------------------------------------------------------------------------- parsing


def axis_from_table(table: dict, where: str = "sweep.axis") -> Axis:
    """An :class:`Axis` from ``{path, values = [...]}`` or ``{path, lo, hi, n, log}``."""
    if not isinstance(table, dict):
        raise InputError(where, "be a table", table)
    checks.known_keys(table, AXIS_KEYS + ("scale",), where)
    path = table.get("path")
    if path is None:
        raise InputError(f"{where}.path", "be given", "missing")
    log = table.get("log", False)
    if not isinstance(log, bool):
        raise InputError(f"{path}.log", "be true or false", log)
    if "values" in table:
        extra = [key for key in ("lo", "hi", "n") if key in table]
        if extra:
            raise InputError(path, "give values or lo/hi/n, not both", extra)
        values = table["values"]
        if not isinstance(values, list):
            raise InputError(f"{path}.values", "be a list", values)
        return Axis(path, tuple(values), "log" if log else table.get("scale", "list"))
    missing = [key for key in ("lo", "hi", "n") if key not in table]
    if missing:
        raise InputError(path, "give values, or lo, hi and n", f"missing {missing}")
    make = Axis.log if log else Axis.linear
    return make(path, table["lo"], table["hi"], table["n"])


def split_tables(tables: dict) -> tuple[dict, dict]:
    """(run configuration, sweep table) of a parsed spec file."""
    if not isinstance(tables, dict):
        raise InputError("sweep", "be a table", tables)
    run = {key: value for key, value in tables.items() if key != "sweep"}
    sweep = tables.get("sweep", {})
    if not isinstance(sweep, dict):
        raise InputError("sweep", "be a table", sweep)
    checks.known_keys(sweep, SWEEP_KEYS, "sweep")
    checks.known_keys(run, config.SECTIONS, "config")
    return run, sweep


def options_from_table(sweep: dict) -> dict:
    """The SweepSpec keyword arguments of a ``[sweep]`` table."""
    listed = sweep.get("axis", [])
    if not isinstance(listed, list):
        raise InputError("sweep.axis", "be an array of tables ([[sweep.axis]])", listed)
    axes = tuple(axis_from_table(table, f"sweep.axis[{i}]") for i, table in enumerate(listed))
    points_table = sweep.get("points", {})
    if not isinstance(points_table, dict):
        raise InputError("sweep.points", "be a table of equal-length lists", points_table)
    points = []
    for path, values in paths.leaves(points_table).items():
        if not isinstance(values, list):
            raise InputError(f"sweep.points.{path}", "be a list", values)
        points.append(Axis(path, tuple(values), "list"))
    solver_table = sweep.get("solver", {})
    checks.known_keys(solver_table, tuple(f.name for f in dataclasses.fields(BackendOptions)),
                      "sweep.solver")
    try:
        solver = BackendOptions(**solver_table)
    except InputError as error:
        raise error.within("sweep.solver") from None
    return {"axes": axes, "points": tuple(points), "solver": solver,
            "chunk_size": sweep.get("chunk_size", DEFAULT_CHUNK_SIZE),
            "fit": sweep.get("fit", True), "linear_only": sweep.get("linear_only", False)}


def from_dict(tables: dict, base_dir: Path | str | None = None) -> SweepSpec:
    """Validate parsed TOML tables (or :meth:`SweepSpec.to_dict` output) into a spec.
    Relative file paths of the configuration are taken from ``base_dir``."""
    run, sweep = split_tables(tables)
    if base_dir is not None:
        run = absolute_files(run, Path(base_dir))
    return SweepSpec(config=run, **options_from_table(sweep))


def absolute_files(tables: dict, base_dir: Path) -> dict:
    """Every relative ``file`` value made absolute against ``base_dir``."""
    out = {}
    for key, value in tables.items():
        if isinstance(value, dict):
            out[key] = absolute_files(value, base_dir)
        elif key == "file" and isinstance(value, str) and not Path(value).is_absolute():
            out[key] = str((base_dir / value).resolve())
        else:
            out[key] = copy.deepcopy(value)
    return out


def load(path: Path | str) -> SweepSpec:
    """Read a sweep spec TOML file (a run configuration plus ``[sweep]``)."""
    path = Path(path)
    tables = config.read_toml(path)
    return from_dict(tables, path.resolve().parent)


def from_json(text: str) -> SweepSpec:
    return from_dict(json.loads(text))


def canonical_json(table: dict) -> str:
    """``table`` as compact JSON with sorted keys: the same text for the same content."""
    return json.dumps(table, sort_keys=True, separators=(",", ":"))


def content_digest(label: str, table: dict) -> str:
    """16 hex digits of SHA-256 over ``{label: table, "iadsim": version}`` (canonical JSON):
    a spec's content hash, the name of its chunk store."""
    return hashlib.sha256(canonical_json({label: table, "iadsim": __version__})
                          .encode()).hexdigest()[:16]


__all__ = ["Axis", "SweepSpec", "absolute_files", "axis_from_table", "from_dict",
           "from_json", "load", "options_from_table", "parameter_attributes", "parse_axis",
           "parse_range", "parse_value", "split_tables"]
