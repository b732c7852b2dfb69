"""The Monte Carlo specification: a run configuration plus a ``[montecarlo]`` table.

TOML form (docs/montecarlo.md)::

    [case]
    preset = "constant-velocity"
    [vehicle]
    preset = "paper"
    cmq = "neutral"
    [interface]
    kappa_hat = 10.0
    eta_hat = 1.0

    [montecarlo]
    seed = 7
    sampler = "random"          # random | lhs | sobol | saltelli
    n = 1000                    # runs (saltelli: base size N, N (D + 2) runs)
    [[montecarlo.dispersion]]
    path = "interface.kappa_hat"
    distribution = "log-uniform"
    low = 1.0
    high = 100.0
    [[montecarlo.correlation]]  # optional rank (Spearman) correlations
    paths = ["vehicle.iad.mass_kg", "vehicle.iad.inertia_kg_m2"]
    rank = 0.8
    [montecarlo.stop]           # optional: batches until the interval is narrow enough
    regime = "dynamically-unstable"
    half_width = 0.02
    batch = 500

The same file runs with ``iadsim simulate`` (the run configuration reader skips the
``montecarlo`` table).  Nothing here imports JAX.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from iadsim import checks, config, paths
from iadsim.analysis.regime import REGIMES
from iadsim.analysis.regime3d import REGIMES_3D
from iadsim.backends import BackendOptions
from iadsim.errors import InputError
from iadsim.montecarlo import distributions, sampling
from iadsim.montecarlo.distributions import Dispersion
from iadsim.sweep import spec as sweep_spec

SAMPLERS = ("random", "lhs", "sobol", "saltelli")
#: Keys of the ``[montecarlo]`` table.
MONTECARLO_KEYS = ("seed", "sampler", "n", "dispersion", "correlation", "solver",
                   "chunk_size", "fit", "stop")
STOP_KEYS = ("regime", "half_width", "batch")
CORRELATION_KEYS = ("paths", "rank")
#: Outcomes a stop rule may watch: the regimes and a failed run.
OUTCOMES = tuple(dict.fromkeys(REGIMES + REGIMES_3D)) + ("failed",)
DEFAULT_CHUNK_SIZE = 64


@dataclass(frozen=True)
class StopRule:
    """End the run when the 95 % interval of P(``regime``) is narrower than ``half_width``
    each side; runs are computed ``batch`` at a time, up to the spec's ``n``."""

    regime: str
    half_width: float
    batch: int

    def __post_init__(self) -> None:
        checks.one_of("montecarlo.stop.regime", self.regime, OUTCOMES)
        checks.in_range("montecarlo.stop.half_width", self.half_width, 1e-6, 0.5)
        _count("montecarlo.stop.batch", self.batch)


def _count(field_name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InputError(field_name, "be an integer >= 1", value)
    if value < 1:
        raise InputError(field_name, "be >= 1", value)
    return int(value)


@dataclass(frozen=True)
class MonteCarloSpec:
    """What a Monte Carlo run computes.

    Parameters
    ----------
    config
        The base run configuration (tables ``iadsim simulate`` reads; stored as canonical
        JSON), relative file paths made absolute (:func:`load` does).
    dispersions
        One :class:`~iadsim.montecarlo.distributions.Dispersion` per dispersed path.
    seed
        Root seed (an integer >= 0): it alone fixes every sample.
    sampler
        'random' (NumPy PCG64), 'lhs' (Latin hypercube), 'sobol' (scrambled Sobol'
        points) or 'saltelli' (the Saltelli design of Sobol' indices, SALib).
    n
        Number of runs (for 'saltelli' the base size N: N (D + 2) runs).  May be None in
        a file when the command line gives it.
    correlations
        ((path, path, rank correlation), ...): Iman--Conover rank correlations.
    solver, chunk_size
        As for a sweep (:class:`iadsim.sweep.SweepSpec`).
    fit
        Also compute the eq-28 fit of every run (slow; the regime needs no fit).
    stop
        Optional :class:`StopRule`.
    """

    config: str
    dispersions: tuple
    seed: int
    sampler: str = "random"
    n: int | None = None
    correlations: tuple = ()
    solver: BackendOptions = field(default_factory=BackendOptions)
    chunk_size: int = DEFAULT_CHUNK_SIZE
    fit: bool = False
    stop: StopRule | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "config", sweep_spec._canonical(self.config))
        object.__setattr__(self, "dispersions", tuple(self.dispersions))
        object.__setattr__(self, "correlations", tuple(
            (str(a), str(b), float(r)) for a, b, r in self.correlations))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) \
                or self.seed < 0:
            raise InputError("montecarlo.seed", "be an integer >= 0", self.seed)
        object.__setattr__(self, "seed", int(self.seed))
        checks.one_of("montecarlo.sampler", self.sampler, SAMPLERS)
        if self.n is not None:
            object.__setattr__(self, "n", _count("montecarlo.n", self.n))
        if not isinstance(self.solver, BackendOptions):
            raise InputError("montecarlo.solver", "be a BackendOptions",
                             type(self.solver).__name__)
        if isinstance(self.chunk_size, bool) or not isinstance(self.chunk_size, int) or \
                not 1 <= self.chunk_size <= 4096:
            raise InputError("montecarlo.chunk_size", "be an integer in [1, 4096]",
                             self.chunk_size)
        if not isinstance(self.fit, bool):
            raise InputError("montecarlo.fit", "be true or false", self.fit)
        if self.stop is not None and not isinstance(self.stop, StopRule):
            raise InputError("montecarlo.stop", "be a StopRule", type(self.stop).__name__)
        self._validate()

    # -- validation

    def _validate(self) -> None:
        if not self.dispersions:
            raise InputError("montecarlo.dispersion", "hold at least one entry "
                             "([[montecarlo.dispersion]])", "none")
        known = paths.catalogue(paths.explicit_tables(self.tables))
        seen = set()
        for dispersion in self.dispersions:
            if not isinstance(dispersion, Dispersion):
                raise InputError("montecarlo.dispersion", "hold Dispersion objects",
                                 type(dispersion).__name__)
            paths.check_path(dispersion.path, known, f"{dispersion.where}.path")
            if dispersion.path in seen:
                raise InputError(f"{dispersion.where}.path", "name each path once",
                                 dispersion.path)
            seen.add(dispersion.path)
            kind = known[dispersion.path]
            if (kind == "number") != dispersion.numeric:
                raise InputError(dispersion.where, f"give values the path can hold (a {kind})",
                                 dispersion.describe())
            if dispersion.path in paths.CATEGORICAL:
                for value in dispersion.parameters["values"]:
                    checks.one_of(f"{dispersion.where}.values", value,
                                  paths.CATEGORICAL[dispersion.path])
        self._validate_correlations(seen)
        if self.sampler == "saltelli":
            if self.correlations:
                raise InputError("montecarlo.correlation", "be empty with the saltelli sampler "
                                 "(Sobol' indices assume independent inputs)",
                                 [list(c) for c in self.correlations])
            if self.stop is not None:
                raise InputError("montecarlo.stop", "not be used with the saltelli sampler "
                                 "(the design is used whole)", "given")
        # The run configuration at the first sample, read as simulate reads it (and the
        # interface rules of a sweep).
        self.sweep_spec(sampling.sample_values(self, 1, runs=1))

    def _validate_correlations(self, dispersed: set) -> None:
        pairs = set()
        for a, b, rank in self.correlations:
            where = f"montecarlo.correlation[{a}, {b}]"
            for path in (a, b):
                if path not in dispersed:
                    raise InputError(f"{where}.paths", "name dispersed paths", path)
            if a == b or frozenset((a, b)) in pairs:
                raise InputError(f"{where}.paths", "name two different paths, each pair once",
                                 [a, b])
            pairs.add(frozenset((a, b)))
            if not -1.0 < rank < 1.0:
                raise InputError(f"{where}.rank", "lie strictly between -1 and 1", rank)
        if self.correlations:
            matrix = self.rank_correlation_matrix()
            if np.linalg.eigvalsh(matrix).min() <= 1e-10:
                raise InputError("montecarlo.correlation", "form a positive-definite "
                                 "correlation matrix", [list(c) for c in self.correlations])

    # -- views

    @property
    def tables(self) -> dict:
        return json.loads(self.config)

    @functools.cached_property
    def explicit(self) -> dict:
        return paths.explicit_tables(self.tables)

    @property
    def dimension(self) -> int:
        return len(self.dispersions)

    @property
    def paths(self) -> tuple[str, ...]:
        return tuple(d.path for d in self.dispersions)

    def runs(self, n: int | None = None) -> int:
        """Number of runs for ``n`` (default the spec's): ``n``, or N (D + 2) for Saltelli."""
        n = self.require_n(n)
        return n * (self.dimension + 2) if self.sampler == "saltelli" else n

    def require_n(self, n: int | None = None) -> int:
        n = self.n if n is None else n
        if n is None:
            raise InputError("montecarlo.n", "be given (in [montecarlo] or with -n)", "missing")
        return _count("montecarlo.n", n)

    def rank_correlation_matrix(self) -> np.ndarray:
        """The target Spearman correlation matrix (identity off the given pairs)."""
        index = {path: i for i, path in enumerate(self.paths)}
        matrix = np.eye(self.dimension)
        for a, b, rank in self.correlations:
            matrix[index[a], index[b]] = matrix[index[b], index[a]] = rank
        return matrix

    def sweep_spec(self, values: dict) -> sweep_spec.SweepSpec:
        """The sweep whose ``point`` list holds the sampled ``values`` ({path: array})."""
        points = tuple(sweep_spec.Axis(path, tuple(np.asarray(values[path]).tolist()), "list")
                       for path in self.paths)
        return sweep_spec.SweepSpec(config=self.tables, points=points, solver=self.solver,
                                    chunk_size=self.chunk_size, fit=self.fit)

    # -- identity

    def to_dict(self) -> dict:
        """A JSON/TOML-ready description (round-trips through :func:`from_dict`)."""
        table = {"seed": self.seed, "sampler": self.sampler,
                 "dispersion": [d.to_dict() for d in self.dispersions],
                 "solver": dataclasses.asdict(self.solver), "chunk_size": self.chunk_size,
                 "fit": self.fit}
        if self.n is not None:
            table["n"] = self.n
        if self.correlations:
            table["correlation"] = [{"paths": [a, b], "rank": r}
                                    for a, b, r in self.correlations]
        if self.stop is not None:
            table["stop"] = dataclasses.asdict(self.stop)
        return {**self.tables, "montecarlo": table}

    def to_json(self) -> str:
        return sweep_spec.canonical_json(self.to_dict())

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())

    def content_hash(self) -> str:
        return sweep_spec.content_digest("montecarlo", self.to_dict())

    def replace(self, **changes) -> MonteCarloSpec:
        return dataclasses.replace(self, **changes)


# ----------------------------------------------------------------------------- parsing


def split_tables(tables: dict) -> tuple[dict, dict]:
    """(run configuration, montecarlo table) of a parsed spec file."""
    if not isinstance(tables, dict):
        raise InputError("spec", "be a table", tables)
    if "sweep" in tables:
        raise InputError("sweep", "not be in a Monte Carlo spec (its runs are the sampled "
                         "points; use iadsim sweep for grids)", "a [sweep] table")
    table = tables.get("montecarlo")
    if table is None:
        raise InputError("montecarlo", "be given: a [montecarlo] table with seed, sampler "
                         "and [[montecarlo.dispersion]] entries", "missing")
    checks.known_keys(table, MONTECARLO_KEYS, "montecarlo")
    run = {key: value for key, value in tables.items() if key != "montecarlo"}
    checks.known_keys(run, config.SECTIONS, "config")
    return run, table


def options_from_table(table: dict) -> dict:
    """The :class:`MonteCarloSpec` keyword arguments of a ``[montecarlo]`` table (without
    ``config``)."""
    listed = table.get("dispersion", [])
    if not isinstance(listed, list):
        raise InputError("montecarlo.dispersion", "be an array of tables "
                         "([[montecarlo.dispersion]])", listed)
    dispersions = tuple(distributions.from_table(entry, i) for i, entry in enumerate(listed))
    correlations = []
    listed = table.get("correlation", [])
    if not isinstance(listed, list):
        raise InputError("montecarlo.correlation", "be an array of tables "
                         "([[montecarlo.correlation]])", listed)
    for i, entry in enumerate(listed):
        where = f"montecarlo.correlation[{i}]"
        checks.known_keys(entry, CORRELATION_KEYS, where)
        pair = entry.get("paths")
        if not isinstance(pair, list) or len(pair) != 2 or \
                not all(isinstance(p, str) for p in pair):
            raise InputError(f"{where}.paths", "be a list of two paths", pair)
        if "rank" not in entry:
            raise InputError(f"{where}.rank", "be given (a rank correlation in (-1, 1))",
                             "missing")
        correlations.append((pair[0], pair[1],
                             checks.finite(f"{where}.rank", entry["rank"])))
    solver_table = table.get("solver", {})
    checks.known_keys(solver_table, tuple(f.name for f in dataclasses.fields(BackendOptions)),
                      "montecarlo.solver")
    try:
        solver = BackendOptions(**solver_table)
    except InputError as error:
        raise error.within("montecarlo.solver") from None
    stop = table.get("stop")
    if stop is not None:
        checks.known_keys(stop, STOP_KEYS, "montecarlo.stop")
        missing = [key for key in STOP_KEYS if key not in stop]
        if missing:
            raise InputError("montecarlo.stop", f"give {', '.join(STOP_KEYS)}",
                             f"missing {missing}")
        stop = StopRule(**stop)
    if "seed" not in table:
        raise InputError("montecarlo.seed", "be given (an integer >= 0: the root seed)",
                         "missing")
    return {"dispersions": dispersions, "seed": table["seed"],
            "sampler": table.get("sampler", "random"), "n": table.get("n"),
            "correlations": tuple(correlations), "solver": solver,
            "chunk_size": table.get("chunk_size", DEFAULT_CHUNK_SIZE),
            "fit": table.get("fit", False), "stop": stop}


def from_dict(tables: dict, base_dir: Path | str | None = None, **overrides) -> MonteCarloSpec:
    """Validate parsed TOML tables (or :meth:`MonteCarloSpec.to_dict` output) into a spec;
    ``overrides`` (seed, sampler, n, fit, ...) replace the file's values."""
    run, table = split_tables(tables)
    if base_dir is not None:
        run = sweep_spec.absolute_files(run, Path(base_dir))
    given = {k: v for k, v in overrides.items() if v is not None}
    options = options_from_table({**table, **({"seed": given["seed"]} if "seed" in given
                                              else {})})
    options.update(given)
    return MonteCarloSpec(config=run, **options)


def load(path: Path | str, **overrides) -> MonteCarloSpec:
    """Read a Monte Carlo spec TOML file (a run configuration plus ``[montecarlo]``)."""
    path = Path(path)
    return from_dict(config.read_toml(path), path.resolve().parent, **overrides)


def from_json(text: str) -> MonteCarloSpec:
    return from_dict(json.loads(text))


__all__ = ["MonteCarloSpec", "OUTCOMES", "SAMPLERS", "StopRule", "from_dict", "from_json",
           "load", "split_tables"]
