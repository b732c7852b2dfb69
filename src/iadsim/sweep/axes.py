"""Sweep axes: one grid dimension each, a configuration path and its values, with the CLI
forms ``PATH=LO:HI:N[:log]`` and ``PATH=V1,V2,...`` and the dataset attributes of a path.

Nothing here imports JAX.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from iadsim import checks, paths
from iadsim.errors import InputError

#: Units by the suffix of a path's last key (dataset attributes).
_UNIT_SUFFIXES = (("_kg_m2", "kg m^2"), ("_kg_m3", "kg/m^3"), ("_j_kg_k", "J/(kg K)"),
                  ("_nms_per_rad", "N m s/rad"), ("_nm_per_rad", "N m/rad"),
                  ("_per_rad", "1/rad"), ("_m_s2", "m/s^2"), ("_deg_s", "deg/s"),
                  ("_m_s", "m/s"), ("_m2", "m^2"), ("_kg", "kg"), ("_deg", "deg"),
                  ("_s", "s"), ("_m", "m"), ("_k", "K"))
_LONG = {
    "interface.kappa_hat": "non-dimensional interface stiffness (eq 25)",
    "interface.eta_hat": "non-dimensional interface damping (eqs 26-27)",
    "interface.kappa_nm_per_rad": "interface stiffness",
    "interface.eta_nms_per_rad": "interface damping",
    "vehicle.cmq": "pitch-damping setting (the model's C_mQ, zero, or sign-flipped)",
}

#: Keys of an axis table.
AXIS_KEYS = ("path", "values", "lo", "hi", "n", "log")


def parameter_attributes(path: str) -> dict:
    """``units`` and ``long_name`` of a path (dataset attributes)."""
    leaf = path.rsplit(".", 1)[-1]
    attrs = {"long_name": _LONG.get(path, path.replace(".", " ").replace("_", " "))}
    if path in paths.HAT_PATHS or leaf in ("mach", "gamma", "stop_mach", "ca_max", "tau"):
        attrs["units"] = "1"
    else:
        units = next((u for suffix, u in _UNIT_SUFFIXES if leaf.endswith(suffix)), None)
        if units is not None:
            attrs["units"] = units
    return attrs


# ----------------------------------------------------------------------------- axes


@dataclass(frozen=True)
class Axis:
    """One grid dimension: a configuration path and its values.

    Parameters
    ----------
    path
        Dotted configuration path (:mod:`iadsim.paths`).
    values
        The values, in order (numbers, or names / switches for such paths).
    scale
        'linear', 'log' or 'list': how the values were made (recorded in the dataset).
    """

    path: str
    values: tuple
    scale: str = "list"

    def __post_init__(self) -> None:
        if not isinstance(self.path, str) or not self.path:
            raise InputError("axis.path", "be a configuration path", self.path)
        checks.one_of(f"{self.path}.scale", self.scale, ("linear", "log", "list"))
        values = tuple(self.values) if not isinstance(self.values, str) else (self.values,)
        if not values:
            raise InputError(f"{self.path}.values", "hold at least one value (empty grid)",
                             list(values))
        numeric = [not isinstance(v, str | bool) for v in values]
        if any(numeric) and not all(numeric):
            raise InputError(f"{self.path}.values", "be all numbers or all names", list(values))
        if all(numeric):
            values = tuple(checks.finite(f"{self.path}.values", v) for v in values)
        object.__setattr__(self, "values", values)

    @property
    def size(self) -> int:
        return len(self.values)

    @property
    def numeric(self) -> bool:
        return not isinstance(self.values[0], str | bool)

    @classmethod
    def linear(cls, path: str, lo: float, hi: float, n: int) -> Axis:
        """``n`` evenly spaced values from ``lo`` to ``hi`` (both included)."""
        lo, hi, n = _range_checks(path, lo, hi, n, log=False)
        values = np.linspace(lo, hi, n) if n > 1 else np.array([lo])
        return cls(path, tuple(float(v) for v in values), "linear")

    @classmethod
    def log(cls, path: str, lo: float, hi: float, n: int) -> Axis:
        """``n`` log-spaced values from ``lo`` to ``hi`` (both included, exactly)."""
        lo, hi, n = _range_checks(path, lo, hi, n, log=True)
        values = np.logspace(math.log10(lo), math.log10(hi), n) if n > 1 else np.array([lo])
        values[0], values[-1] = lo, hi
        return cls(path, tuple(float(v) for v in values), "log")

    def array(self) -> np.ndarray:
        return np.asarray(self.values, dtype=float if self.numeric else object)

    def to_dict(self) -> dict:
        return {"path": self.path, "values": list(self.values), "scale": self.scale}


def _range_checks(path, lo, hi, n, log: bool):
    lo = checks.finite(f"{path}.lo", lo)
    hi = checks.finite(f"{path}.hi", hi)
    if isinstance(n, bool) or not isinstance(n, int):
        raise InputError(f"{path}.n", "be an integer >= 1", n)
    if n < 1:
        raise InputError(f"{path}.n", "be >= 1 (empty grid)", n)
    if lo > hi:
        raise InputError(f"{path}.lo", f"be <= hi = {hi}", lo)
    if n > 1 and lo == hi:
        raise InputError(f"{path}.hi", f"exceed lo = {lo} when n > 1", hi)
    if log and lo <= 0.0:
        raise InputError(f"{path}.lo", "be > 0 on a log axis", lo)
    return lo, hi, n


def parse_axis(text: str, where: str = "--axis") -> Axis:
    """An axis from the CLI forms ``PATH=LO:HI:N[:log]`` and ``PATH=V1,V2,...``."""
    path, sep, rest = text.partition("=")
    path = path.strip()
    if not sep or not path or not rest:
        raise InputError(where, "be PATH=LO:HI:N[:log] or PATH=V1,V2,...", text)
    if ":" in rest:
        return parse_range(path, rest, where=where)
    return Axis(path, tuple(parse_value(v) for v in rest.split(",")), "list")


def parse_range(path: str, text: str, log: bool = False, where: str = "--axis") -> Axis:
    """An axis from ``LO:HI:N`` (``:log`` at the end, or ``log=True``, spaces it by log)."""
    parts = text.split(":")
    if len(parts) == 4:
        if parts[3].strip().lower() != "log":
            raise InputError(where, "end in ':log' when it has four parts", text)
        parts, log = parts[:3], True
    if len(parts) != 3:
        raise InputError(where, "be LO:HI:N[:log]", text)
    try:
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise InputError(where, "be LO:HI:N[:log] with numbers", text) from None
    return Axis.log(path, lo, hi, n) if log else Axis.linear(path, lo, hi, n)


def parse_value(text: str):
    """A CLI value: true/false, a number, or a name."""
    lowered = text.strip().lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    try:
        return float(text)
    except ValueError:
        return text.strip()
