"""Aerodynamic models from TOML tables (``[vehicle.aeroshell.aero]``, ``[vehicle.iad.aero]``).

``model`` selects the kind (docs/aerodynamics.md, "Configuration"):

``model = "paper"``
    Table 2 of the paper for this body (:func:`iadsim.presets.paper_aero`).
``model = "linear"``
    ``ca_max``, ``cn_alpha_per_rad``, ``cm_alpha_per_rad``, ``cmq_per_rad`` (all required);
    ``cmq_per_rad`` is the stable value the cmq setting acts on, as for the paper preset.
``model = "newtonian"``
    ``geometry`` (a preset name: ``"paper"`` for this body's, ``"paper-aeroshell"``,
    ``"paper-iad"``; or a table with ``shape = "sphere-cone" | "isotensoid" | "profile"``),
    ``mach`` (a number or a list), exactly one of ``gamma`` (C_p,max from the pitot formula)
    or ``cp_max`` (a user value), and the numerical settings ``alpha_max_deg`` (90),
    ``alpha_step_deg`` (1), ``panels`` (400).
``model = "table"``
    ``file = "path.csv"`` (columns alpha_deg, mach, ca, cn, cm[, cmq]; a relative path is
    taken from ``base_dir``, the config file's folder), or the same columns inline as
    arrays: ``alpha_deg``, ``mach``, ``ca``, ``cn``, ``cm`` [, ``cmq``] with the 2-D ones
    indexed [alpha][mach].

The run's cmq setting ("stable", "neutral", "unstable") acts on every model the same way:
"stable" keeps the model's C_mQ (Table 2's, the given ``cmq_per_rad``, the computed or the
tabulated one), "neutral" makes it zero, "unstable" flips its sign.  A table without a cmq
column accepts only "neutral".

Every model but "paper" also takes ``moment_reference_x_m`` (default 0): the point P on the
body's axis that its coefficients are about, as x relative to C in the body's frame (x
forward, like ``x_cm_m``).  alpha is P's, and the moment is moved from P to C in flight
(docs/theory.md, "Loads").  A Newtonian model computes its coefficients about P.  The
linear model also takes ``cnq_per_rad`` (default 0), the normal force due to pitch rate,
and ``cmq_alpha2_per_rad3``, ``cmq_alpha4_per_rad5`` (default 0): C_mQ(alpha) =
``cmq_per_rad`` + c2 alpha^2 + c4 alpha^4 (alpha in rad), on which the cmq setting acts as
a whole.

Every model, "paper" included, takes ``clp_per_rad`` (default 0): the roll-damping
coefficient dC_l / d(p d / (2V)) [1/rad], a constant that only the 3-D model reads (the
paper has none; Newtonian pressures act through the axis of an axisymmetric body and give
none either, so a Newtonian or tabulated model takes it as a given value).  The cmq setting
leaves it as it is.

Unknown keys raise :class:`InputError` naming ``aero.<key>``.  Nothing is evaluated: TOML
values are checked as numbers, strings and arrays only.
"""

import copy
import dataclasses
import functools
import json
import math
from pathlib import Path

import numpy as np

from iadsim import checks, presets
from iadsim.aero.geometry import DEFAULT_PANELS, Isotensoid, Profile, SphereCone, read_profile_csv
from iadsim.aero.linear import CMQ_SETTINGS, LinearAero
from iadsim.aero.newtonian import alpha_grid_deg, coefficient_table
from iadsim.aero.tabulated import TabulatedAero, read_aero_table_csv
from iadsim.errors import InputError
from iadsim.presets.paper_geometry import BODIES, GEOMETRY_PRESETS, paper_geometry

MODELS = ("paper", "linear", "newtonian", "table")
LINEAR_KEYS = ("ca_max", "cn_alpha_per_rad", "cm_alpha_per_rad", "cmq_per_rad")
LINEAR_OPTIONAL_KEYS = ("cmq_alpha2_per_rad3", "cmq_alpha4_per_rad5", "cnq_per_rad")
#: The moment reference point P, accepted by every model but "paper".
REFERENCE_KEY = "moment_reference_x_m"
#: The roll damping C_lp, accepted by every model (:func:`iadsim.aero.optional.roll_damping`).
ROLL_DAMPING_KEY = "clp_per_rad"
NEWTONIAN_KEYS = ("geometry", "mach", "gamma", "cp_max", "alpha_max_deg", "alpha_step_deg",
                  "panels")
TABLE_ARRAYS = ("alpha_deg", "mach", "ca", "cn", "cm", "cmq")
SHAPES = {"sphere-cone": SphereCone, "isotensoid": Isotensoid}
PROFILE_KEYS = ("file", "station_m", "radius_m", "reference_area_m2", "reference_length_m",
                "reference_station_m")

#: Numerical defaults of the Newtonian tables (not physical values).
DEFAULT_ALPHA_MAX_DEG = 90.0
DEFAULT_ALPHA_STEP_DEG = 1.0


# ----------------------------------------------------------------------------- TOML values


def _number(value, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(field, "be a number", value)
    if not math.isfinite(value):
        raise InputError(field, "be finite", value)
    return float(value)


def _numbers(value, field: str) -> list[float]:
    """A number or a non-empty array of numbers."""
    if isinstance(value, list):
        if not value:
            raise InputError(field, "be a non-empty array of numbers", value)
        return [_number(item, f"{field}[{i}]") for i, item in enumerate(value)]
    return [_number(value, field)]


def _matrix(value, field: str, shape: tuple[int, int]) -> np.ndarray:
    if not isinstance(value, list) or len(value) != shape[0]:
        raise InputError(field, f"be an array of {shape[0]} rows (one per alpha)", value)
    rows = []
    for i, row in enumerate(value):
        values = _numbers(row, f"{field}[{i}]")
        if len(values) != shape[1]:
            raise InputError(f"{field}[{i}]", f"have {shape[1]} values (one per Mach)", row)
        rows.append(values)
    return np.array(rows)


def _string(value, field: str) -> str:
    if not isinstance(value, str):
        raise InputError(field, "be a string", value)
    return value


def _integer(value, field: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(field, "be an integer", value)
    return value


# ----------------------------------------------------------------------------- geometry


def geometry_from_table(spec, base_dir: Path | str = ".", body: str | None = None,
                        prefix: str = "geometry"):
    """A geometry from a preset name or a TOML table (see the module docstring).

    A table may name a ``preset`` and override some of its keys.  ``"paper"`` means the
    preset of ``body``.  File paths are relative to ``base_dir``.
    """
    base_dir = Path(base_dir)
    if isinstance(spec, str):
        return _geometry_preset(spec, body, prefix)
    checks.known_keys(spec, ("shape", "preset") + PROFILE_KEYS + _shape_fields(), prefix)
    base = _geometry_preset(_string(spec["preset"], f"{prefix}.preset"), body,
                            f"{prefix}.preset") if "preset" in spec else None
    if base is not None:
        shape = next(name for name, cls in SHAPES.items() if isinstance(base, cls))
        if "shape" in spec and spec["shape"] != shape:
            raise InputError(f"{prefix}.shape", f"be {shape} (the preset's shape) or omitted",
                             spec["shape"])
    elif "shape" not in spec:
        raise InputError(f"{prefix}.shape", f"be given ({', '.join((*SHAPES, 'profile'))})",
                         "missing")
    else:
        shape = _string(spec["shape"], f"{prefix}.shape")
    if shape == "profile":
        return _profile_from_table(spec, base_dir, prefix)
    if shape not in SHAPES:
        raise InputError(f"{prefix}.shape", f"be one of {', '.join((*SHAPES, 'profile'))}",
                         shape)
    cls = SHAPES[shape]
    names = [f.name for f in dataclasses.fields(cls)]
    checks.known_keys(spec, ("shape", "preset", *names), prefix)
    values = {}
    for f in dataclasses.fields(cls):
        if f.name in spec:
            values[f.name] = _number(spec[f.name], f"{prefix}.{f.name}")
        elif base is not None:
            values[f.name] = getattr(base, f.name)
        elif f.default is dataclasses.MISSING:
            raise InputError(f"{prefix}.{f.name}", "be given", "missing")
    try:
        return cls(**values)
    except InputError as error:
        raise error.within(prefix) from None


def _shape_fields() -> tuple[str, ...]:
    names: list[str] = []
    for cls in SHAPES.values():
        names += [f.name for f in dataclasses.fields(cls) if f.name not in names]
    return tuple(names)


def _geometry_preset(name: str, body: str | None, field: str):
    if name == "paper":
        if body is None:
            raise InputError(field, "name a body's preset (paper-aeroshell, paper-iad)", name)
        return paper_geometry(body)
    if name not in GEOMETRY_PRESETS:
        choices = ("paper", *GEOMETRY_PRESETS) if body else tuple(GEOMETRY_PRESETS)
        raise InputError(field, f"be one of {', '.join(choices)}", name)
    return GEOMETRY_PRESETS[name]()


def _profile_from_table(spec: dict, base_dir: Path, prefix: str) -> Profile:
    checks.known_keys(spec, ("shape",) + PROFILE_KEYS, prefix)
    refs = {}
    for name in ("reference_area_m2", "reference_length_m", "reference_station_m"):
        if name not in spec:
            raise InputError(f"{prefix}.{name}", "be given for a profile", "missing")
        refs[name] = _number(spec[name], f"{prefix}.{name}")
    inline = [name for name in ("station_m", "radius_m") if name in spec]
    if ("file" in spec) == bool(inline):
        raise InputError(f"{prefix}.file", "be given, or station_m and radius_m arrays "
                         "instead (one of the two)", sorted(spec))
    if "file" in spec:
        path = _resolve(_string(spec["file"], f"{prefix}.file"), base_dir)
        return read_profile_csv(path, refs["reference_area_m2"], refs["reference_length_m"],
                                refs["reference_station_m"])
    if len(inline) != 2:
        raise InputError(f"{prefix}.station_m", "come with radius_m (both arrays)", inline)
    station = _numbers(spec["station_m"], f"{prefix}.station_m")
    radius = _numbers(spec["radius_m"], f"{prefix}.radius_m")
    try:
        return Profile(np.array(station), np.array(radius), **refs)
    except InputError as error:
        raise error.within(prefix) from None


def geometry_to_table(geometry) -> dict:
    """The TOML table of a geometry (inverse of :func:`geometry_from_table`)."""
    for shape, cls in SHAPES.items():
        if isinstance(geometry, cls):
            table = {"shape": shape}
            for f in dataclasses.fields(cls):
                value = getattr(geometry, f.name)
                if value is not None:
                    table[f.name] = float(value)
            return table
    if isinstance(geometry, Profile):
        return {"shape": "profile", "station_m": geometry.station_m.tolist(),
                "radius_m": geometry.radius_m.tolist(),
                "reference_area_m2": geometry.reference_area_m2,
                "reference_length_m": geometry.reference_length_m,
                "reference_station_m": geometry.reference_station_m}
    raise InputError("geometry", "be a SphereCone, Isotensoid or Profile",
                     type(geometry).__name__)


def _resolve(name: str, base_dir: Path) -> Path:
    path = Path(name)
    return path if path.is_absolute() else base_dir / path


# ----------------------------------------------------------------------------- models


def aero_from_table(table: dict, body: str, base_dir: Path | str = ".",
                    cmq: str = "neutral"):
    """Aerodynamic model of ``body`` ('aeroshell' or 'iad') from its TOML ``aero`` table.

    Parameters
    ----------
    table
        The ``[vehicle.<body>.aero]`` table; ``model`` picks the kind (module docstring).
    body
        Which body: the "paper" model and geometry presets depend on it.
    base_dir
        Folder that relative file paths are taken from (the config file's folder).
    cmq
        Pitch-damping setting: "stable" keeps the model's C_mQ, "neutral" zeroes it,
        "unstable" flips its sign.
    """
    checks.one_of("body", body, BODIES)
    checks.one_of("cmq", cmq, CMQ_SETTINGS)
    base_dir = Path(base_dir)
    if not isinstance(table, dict):
        raise InputError("aero", "be a table", table)
    if "model" not in table:
        raise InputError("aero.model", f"be given ({', '.join(MODELS)})", "missing")
    model = table["model"]
    if model not in MODELS:
        raise InputError("aero.model", f"be one of {', '.join(MODELS)}", model)
    table = dict(table)
    clp = _number(table.pop(ROLL_DAMPING_KEY, 0.0), f"aero.{ROLL_DAMPING_KEY}")
    if model == "paper":
        checks.known_keys(table, ("model",), "aero")
        built = presets.paper_aero(body, cmq)
    elif model == "linear":
        built = _linear(table, cmq)
    elif model == "newtonian":  # (without C_lp: a sweep over it derives the table once)
        built = _newtonian(table, body, base_dir, cmq)
    else:
        built = _table(table, base_dir, cmq)
    return built if clp == 0.0 else dataclasses.replace(built, clp_per_rad=clp)


def _reference(table: dict) -> float:
    return _number(table.get(REFERENCE_KEY, 0.0), f"aero.{REFERENCE_KEY}")


def _linear(table: dict, cmq: str) -> LinearAero:
    checks.known_keys(table, ("model", REFERENCE_KEY) + LINEAR_KEYS + LINEAR_OPTIONAL_KEYS,
                      "aero")
    values = {}
    for name in LINEAR_KEYS:
        if name not in table:
            raise InputError(f"aero.{name}", "be given for a linear model", "missing")
        values[name] = _number(table[name], f"aero.{name}")
    for name in LINEAR_OPTIONAL_KEYS + (REFERENCE_KEY,):
        if name in table:
            values[name] = _number(table[name], f"aero.{name}")
    try:
        model = LinearAero(**values)
    except InputError as error:
        raise error.within("aero") from None
    return model.with_cmq_setting(cmq)


def _newtonian(table: dict, body: str, base_dir: Path, cmq: str) -> TabulatedAero:
    """The Newtonian model of a table, derived once per distinct table (a sweep builds the
    same geometry for every grid point that does not change it)."""
    key = json.dumps({"table": table, "body": body, "base_dir": str(base_dir), "cmq": cmq},
                     sort_keys=True, default=str)
    return _newtonian_cached(key)


@functools.lru_cache(maxsize=64)
def _newtonian_cached(key: str) -> TabulatedAero:
    spec = json.loads(key)
    return _derive_newtonian(spec["table"], spec["body"], Path(spec["base_dir"]), spec["cmq"])


def _derive_newtonian(table: dict, body: str, base_dir: Path, cmq: str) -> TabulatedAero:
    checks.known_keys(table, ("model", REFERENCE_KEY) + NEWTONIAN_KEYS, "aero")
    for name in ("geometry", "mach"):
        if name not in table:
            raise InputError(f"aero.{name}", "be given for a newtonian model", "missing")
    geometry = geometry_from_table(table["geometry"], base_dir, body, "aero.geometry")
    mach = _numbers(table["mach"], "aero.mach")
    gamma = _number(table["gamma"], "aero.gamma") if "gamma" in table else None
    cp_max = _number(table["cp_max"], "aero.cp_max") if "cp_max" in table else None
    if (gamma is None) == (cp_max is None):
        raise InputError("aero.gamma", "be given, or cp_max instead (exactly one of the two)",
                         sorted(k for k in ("gamma", "cp_max") if k in table) or "missing")
    alpha_max = _number(table.get("alpha_max_deg", DEFAULT_ALPHA_MAX_DEG), "aero.alpha_max_deg")
    alpha_step = _number(table.get("alpha_step_deg", DEFAULT_ALPHA_STEP_DEG),
                         "aero.alpha_step_deg")
    panels = _integer(table.get("panels", DEFAULT_PANELS), "aero.panels")
    reference = _reference(table)
    try:
        coefficients = coefficient_table(geometry, alpha_grid_deg(alpha_max, alpha_step), mach,
                                         gamma=gamma, cp_max=cp_max, panels=panels,
                                         moment_reference_x_m=reference)
    except InputError as error:
        raise error.within("aero") from None
    source = copy.deepcopy(table)
    if isinstance(source["geometry"], str) and source["geometry"] == "paper":
        source["geometry"] = f"paper-{body}"
    return _with_cmq(TabulatedAero.from_coefficient_table(coefficients, source, reference), cmq)


def _table(table: dict, base_dir: Path, cmq: str) -> TabulatedAero:
    checks.known_keys(table, ("model", "file", REFERENCE_KEY) + TABLE_ARRAYS, "aero")
    reference = _reference(table)
    inline = [name for name in TABLE_ARRAYS if name in table]
    if ("file" in table) == bool(inline):
        raise InputError("aero.file", "be given, or the arrays alpha_deg, mach, ca, cn, cm "
                         "[, cmq] instead (one of the two)", sorted(table))
    if "file" in table:
        path = _resolve(_string(table["file"], "aero.file"), base_dir)
        source = {"model": "table", "file": str(path.resolve())}
        if REFERENCE_KEY in table:
            source[REFERENCE_KEY] = reference
        model = read_aero_table_csv(path, source)
        return _with_cmq(dataclasses.replace(model, moment_reference_x_m=reference), cmq)
    for name in TABLE_ARRAYS[:-1]:
        if name not in table:
            raise InputError(f"aero.{name}", "be given with the other table arrays", "missing")
    alpha = _numbers(table["alpha_deg"], "aero.alpha_deg")
    mach = _numbers(table["mach"], "aero.mach")
    shape = (len(alpha), len(mach))
    arrays = {name: _matrix(table[name], f"aero.{name}", shape)
              for name in ("ca", "cn", "cm", "cmq") if name in table}
    has_cmq = "cmq" in arrays
    arrays.setdefault("cmq", np.zeros(shape))
    try:
        model = TabulatedAero(alpha_deg=alpha, mach=mach, has_cmq=has_cmq,
                              source=copy.deepcopy(table), moment_reference_x_m=reference,
                              **arrays)
    except InputError as error:
        raise error.within("aero") from None
    return _with_cmq(model, cmq)


def _with_cmq(model: TabulatedAero, cmq: str) -> TabulatedAero:
    try:
        return model.with_cmq_setting(cmq)
    except InputError as error:
        raise error.within("aero") from None


def aero_to_table(model) -> dict:
    """The TOML ``aero`` table that rebuilds ``model`` (inverse of :func:`aero_from_table`).

    A tabulated model is written with the table that built it (the cmq setting is the
    vehicle's and is applied again on loading), or, built in code, with its arrays inline.
    A linear model is written with its current values, i.e. with the cmq setting already
    applied: reloading it under "stable" (or "neutral" when it is already zero) gives it
    back, while "unstable" would flip its C_mQ a second time.
    """
    if isinstance(model, LinearAero):
        optional = LINEAR_OPTIONAL_KEYS + (REFERENCE_KEY, ROLL_DAMPING_KEY)
        return {"model": "linear", **{f.name: float(getattr(model, f.name))
                                      for f in dataclasses.fields(model)
                                      if f.name not in optional or getattr(model, f.name)}}
    if isinstance(model, TabulatedAero):
        if model.source is not None:
            table = copy.deepcopy(model.source)
            for key in (REFERENCE_KEY, ROLL_DAMPING_KEY):  # also values set in code
                table.pop(key, None)
                if getattr(model, key) != 0.0:
                    table[key] = float(getattr(model, key))
            return table
        table = {"model": "table", "alpha_deg": model.alpha_deg.tolist(),
                 "mach": model.mach.tolist(), "ca": model.ca.tolist(), "cn": model.cn.tolist(),
                 "cm": model.cm.tolist()}
        if model.has_cmq:
            table["cmq"] = model.cmq.tolist()
        for key in (REFERENCE_KEY, ROLL_DAMPING_KEY):
            if getattr(model, key) != 0.0:
                table[key] = float(getattr(model, key))
        return table
    raise InputError("aero", "be a LinearAero or TabulatedAero to be written as TOML",
                     type(model).__name__)
