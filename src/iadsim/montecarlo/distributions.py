"""Distributions of dispersed inputs: one :class:`Dispersion` per configuration path.

A dispersion maps a point ``u`` of the unit interval to a value of its path through the
inverse CDF (``ppf``) of its distribution, so every sampler (pseudo-random, Latin
hypercube, scrambled Sobol', a Saltelli design) and the rank correlation of
:mod:`iadsim.montecarlo.sampling` act on uniform numbers and the marginals are exact.

==================  ==============================  =========================================
distribution        parameters                      meaning
==================  ==============================  =========================================
normal              mean, sigma                     N(mean, sigma^2), sigma > 0
truncated-normal    mean, sigma, low and/or high    N(mean, sigma^2) restricted to [low, high]
uniform             low, high                       U(low, high), low < high
log-uniform         low, high                       log X uniform, 0 < low < high
lognormal           median (or mu), sigma           ln X ~ N(ln median, sigma^2), sigma > 0
choice              values, weights (optional)      one of ``values`` with probabilities
                                                    ``weights`` (>= 0, summing to 1; equal
                                                    when absent)
==================  ==============================  =========================================

Nothing here imports JAX.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from iadsim import checks
from iadsim.errors import InputError

DISTRIBUTIONS = ("normal", "truncated-normal", "uniform", "log-uniform", "lognormal",
                 "choice")
#: Parameters each distribution takes (required ones first; see the module table).
PARAMETERS = {
    "normal": ("mean", "sigma"),
    "truncated-normal": ("mean", "sigma", "low", "high"),
    "uniform": ("low", "high"),
    "log-uniform": ("low", "high"),
    "lognormal": ("median", "mu", "sigma"),
    "choice": ("values", "weights"),
}
#: Keys of a ``[[montecarlo.dispersion]]`` table.
DISPERSION_KEYS = ("path", "distribution") + tuple(sorted({p for ps in PARAMETERS.values()
                                                             for p in ps}))
#: How close the weights of a choice must sum to 1.
WEIGHT_TOLERANCE = 1e-9
#: Unit-interval points are kept this far from 0 and 1 (a pseudo-random 0.0 would map to
#: -inf through a normal ppf).
UNIT_MARGIN = 1e-16


@dataclass(frozen=True)
class Dispersion:
    """A configuration path and the distribution of its value.

    Parameters
    ----------
    path
        Dotted configuration path (:mod:`iadsim.paths`), e.g. ``interface.kappa_hat``.
    distribution
        One of :data:`DISTRIBUTIONS`.
    parameters
        The distribution's parameters (module table), e.g. ``{"mean": 1.0, "sigma": 0.1}``.
    """

    path: str
    distribution: str
    parameters: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = f"montecarlo.dispersion[{self.path}]"
        if not isinstance(self.path, str) or not self.path:
            raise InputError("montecarlo.dispersion.path", "be a configuration path",
                             self.path)
        checks.one_of(f"{where}.distribution", self.distribution, DISTRIBUTIONS)
        allowed = PARAMETERS[self.distribution]
        for key in self.parameters:
            if key not in allowed:
                raise InputError(f"{where}.{key}", f"not be given for a {self.distribution} "
                                 f"distribution (its parameters: {', '.join(allowed)})", key)
        object.__setattr__(self, "parameters", _validated(where, self.distribution,
                                                          dict(self.parameters)))

    @property
    def where(self) -> str:
        """How errors name this entry."""
        return f"montecarlo.dispersion[{self.path}]"

    @property
    def numeric(self) -> bool:
        """Whether the values are numbers (a choice may hold names or switches)."""
        if self.distribution != "choice":
            return True
        return not isinstance(self.parameters["values"][0], str | bool)

    def frozen(self):
        """The scipy.stats distribution (None for a choice)."""
        p = self.parameters
        if self.distribution == "normal":
            return stats.norm(loc=p["mean"], scale=p["sigma"])
        if self.distribution == "truncated-normal":
            a = (p["low"] - p["mean"]) / p["sigma"]
            b = (p["high"] - p["mean"]) / p["sigma"]
            return stats.truncnorm(a, b, loc=p["mean"], scale=p["sigma"])
        if self.distribution == "uniform":
            return stats.uniform(loc=p["low"], scale=p["high"] - p["low"])
        if self.distribution == "log-uniform":
            return stats.loguniform(p["low"], p["high"])
        if self.distribution == "lognormal":
            return stats.lognorm(s=p["sigma"], scale=math.exp(p["mu"]))
        return None

    def ppf(self, u) -> np.ndarray:
        """Values at unit-interval points ``u`` (the inverse CDF)."""
        u = np.clip(np.asarray(u, dtype=float), UNIT_MARGIN, 1.0 - UNIT_MARGIN)
        if self.distribution == "choice":
            values = self.parameters["values"]
            edges = np.cumsum(self.parameters["weights"])[:-1]
            index = np.searchsorted(edges, u, side="right")
            return np.asarray(values, dtype=float if self.numeric else object)[index]
        if self.distribution == "log-uniform":  # exact in log space (scipy's is the same)
            low, high = math.log(self.parameters["low"]), math.log(self.parameters["high"])
            return np.exp(low + u * (high - low))
        return np.asarray(self.frozen().ppf(u), dtype=float)

    def describe(self) -> str:
        """One line: the distribution and its parameters."""
        shown = {k: v for k, v in self.parameters.items()
                 if not (self.distribution == "lognormal" and k == "mu")}
        if self.distribution == "truncated-normal":
            shown = {k: v for k, v in shown.items() if math.isfinite(v) or k in ("mean",
                                                                                 "sigma")}
        text = ", ".join(f"{k} = {_short(v)}" for k, v in shown.items())
        return f"{self.distribution}({text})"

    def to_dict(self) -> dict:
        table = {"path": self.path, "distribution": self.distribution}
        for key, value in self.parameters.items():
            if self.distribution == "lognormal" and key == "mu":
                continue
            if isinstance(value, float) and not math.isfinite(value):
                continue  # an open bound of a truncated normal
            table[key] = list(value) if isinstance(value, tuple) else value
        return table


def _short(value) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(_short(v) for v in value) + "]"
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _validated(where: str, distribution: str, p: dict) -> dict:
    """The parameters, checked and completed (defaults of optional ones)."""

    def need(*names):
        missing = [name for name in names if name not in p]
        if missing:
            raise InputError(where, f"give {' and '.join(names)} for a {distribution} "
                             "distribution", f"missing {missing}")
        return [checks.finite(f"{where}.{name}", p[name]) for name in names]

    def bounds(low, high):
        if not low < high:
            raise InputError(f"{where}.low", f"be < high = {high} (inverted or empty bounds)",
                             low)

    if distribution == "normal":
        mean, sigma = need("mean", "sigma")
        _positive_sigma(where, sigma)
        return {"mean": mean, "sigma": sigma}
    if distribution == "truncated-normal":
        mean, sigma = need("mean", "sigma")
        _positive_sigma(where, sigma)
        if "low" not in p and "high" not in p:
            raise InputError(where, "give low and/or high for a truncated-normal distribution "
                             "(use normal for no bounds)", "missing [low, high]")
        low = checks.finite(f"{where}.low", p["low"]) if "low" in p else -math.inf
        high = checks.finite(f"{where}.high", p["high"]) if "high" in p else math.inf
        bounds(low, high)
        return {"mean": mean, "sigma": sigma, "low": low, "high": high}
    if distribution in ("uniform", "log-uniform"):
        low, high = need("low", "high")
        if distribution == "log-uniform" and low <= 0.0:
            raise InputError(f"{where}.low", "be > 0 for a log-uniform distribution", low)
        bounds(low, high)
        return {"low": low, "high": high}
    if distribution == "lognormal":
        if ("median" in p) == ("mu" in p):
            raise InputError(where, "give exactly one of median (> 0) and mu (= ln median) "
                             "for a lognormal distribution", sorted(k for k in p
                                                                   if k != "sigma"))
        (sigma,) = need("sigma")
        _positive_sigma(where, sigma)
        if "median" in p:
            median = checks.finite(f"{where}.median", p["median"])
            if median <= 0.0:
                raise InputError(f"{where}.median", "be > 0", median)
            return {"median": median, "mu": math.log(median), "sigma": sigma}
        mu = checks.finite(f"{where}.mu", p["mu"])
        return {"median": math.exp(mu), "mu": mu, "sigma": sigma}
    return _choice(where, p)


def _positive_sigma(where: str, sigma: float) -> None:
    if sigma <= 0.0:
        raise InputError(f"{where}.sigma", "be > 0", sigma)


def _choice(where: str, p: dict) -> dict:
    values = p.get("values")
    if not isinstance(values, list | tuple) or not values:
        raise InputError(f"{where}.values", "be a non-empty list for a choice", values)
    numeric = [not isinstance(v, str | bool) for v in values]
    if any(numeric) and not all(numeric):
        raise InputError(f"{where}.values", "be all numbers or all names", list(values))
    if all(numeric):
        values = [checks.finite(f"{where}.values", v) for v in values]
    if len(set(values)) != len(values):
        raise InputError(f"{where}.values", "not repeat a value", list(values))
    if "weights" in p:
        weights = p["weights"]
        if not isinstance(weights, list | tuple) or len(weights) != len(values):
            raise InputError(f"{where}.weights", f"be a list of {len(values)} numbers (one "
                             "per value)", weights)
        weights = [checks.non_negative(f"{where}.weights", w) for w in weights]
        total = math.fsum(weights)
        if abs(total - 1.0) > WEIGHT_TOLERANCE:
            raise InputError(f"{where}.weights", "sum to 1", weights, f"they sum to {total!r}")
    else:
        weights = [1.0 / len(values)] * len(values)
    return {"values": tuple(values), "weights": tuple(weights)}


def from_table(table: dict, index: int = 0) -> Dispersion:
    """A :class:`Dispersion` from a ``[[montecarlo.dispersion]]`` table."""
    where = f"montecarlo.dispersion[{index}]"
    if not isinstance(table, dict):
        raise InputError(where, "be a table", table)
    path = table.get("path")
    if not isinstance(path, str) or not path:
        raise InputError(f"{where}.path", "be given (a configuration path)",
                         path if path is not None else "missing")
    checks.known_keys(table, DISPERSION_KEYS, f"montecarlo.dispersion[{path}]")
    if "distribution" not in table:
        raise InputError(f"montecarlo.dispersion[{path}].distribution", "be given (one of "
                         f"{', '.join(DISTRIBUTIONS)})", "missing")
    parameters = {k: v for k, v in table.items() if k not in ("path", "distribution")}
    return Dispersion(path, table["distribution"], parameters)


__all__ = ["DISTRIBUTIONS", "Dispersion", "PARAMETERS", "from_table"]
