"""Output-error maximum likelihood: the parameters that make the simulated histories match
the measured ones (``iadsim.identify.fit``).

The residual of record k, column c, sample j is (measured - simulated) / sigma_kc; the fit
minimises half their sum of squares with SciPy's trust-region reflective least squares on
the exact Jacobian (:mod:`iadsim.identify.sensitivity`: one integration of the state with
its sensitivities per evaluation).  Shared parameters (the aerodynamics, the interface)
are one value for every record; per-shot ones (initial conditions) one value per record:
several records make a multi-fit.  Where the data give no sigma, the fit runs twice: with
unit weights, then with each column's noise estimated from its residuals
(sigma^2 = RSS / (N - p_k), p_k the parameters the record informs).  Then
:mod:`iadsim.identify.statistics` says what the data pin down.
"""

from __future__ import annotations

import math

import numpy as np

from iadsim import paths
from iadsim.errors import InputError
from iadsim.identify import sensitivity, statistics
from iadsim.identify.records import OUTPUT_COLUMNS
from iadsim.identify.result import FittedRecord, IdentificationResult

#: Initial conditions estimated per record unless told otherwise (the ones not estimated
#: as shared parameters).
DEFAULT_PER_SHOT = ("case.initial.alpha_deg", "case.initial.q_deg_s")
#: Values that must stay positive (their lower bound is 0), by path suffix.
POSITIVE_SUFFIXES = ("kappa_hat", "eta_hat", "kappa_nm_per_rad", "eta_nms_per_rad",
                     "mass_kg", "inertia_kg_m2", "reference_area_m2", "reference_length_m",
                     "roll_inertia_kg_m2")
#: An estimated noise is never below this many integration tolerances (rtol) of the
#: column's largest value: below it the residuals are the integrators' differences (two
#: integrators at rtol 1e-8 differ by ~5 rtol on the paper's alpha, and bias eta_hat by
#: 4e-7 relative on noise-free data, which a floor of 100 rtol still did not cover), not
#: a noise whose likelihood the statistics could use.
NOISE_FLOOR_RTOLS = 1000.0
#: Largest number of residual evaluations of one least-squares run.
MAX_EVALUATIONS = 40
#: Spread of the extra starts: each parameter times exp(N(0, START_SPREAD)).
START_SPREAD = 0.5


class _Problem:
    """The residuals and their Jacobian over every record, for a parameter vector."""

    def __init__(self, run_config, records, shared, per_shot):
        tables = run_config.source
        self.explicit = paths.explicit_tables(tables)
        known = paths.catalogue(self.explicit)
        for path in (*shared, *per_shot):
            paths.check_path(path, known, "--estimate")
            if known[path] != "number":
                raise InputError(path, "be a number to be estimated", known[path])
        self.records, self.shared, self.per_shot = records, list(shared), list(per_shot)
        self.solver = run_config.solver
        self.columns = [[c for c in OUTPUT_COLUMNS if c in r.columns] for r in records]
        for record, columns in zip(records, self.columns, strict=True):
            if not columns:
                raise InputError(record.name, f"hold one of {', '.join(OUTPUT_COLUMNS)}",
                                 sorted(record.columns))
        self.sigma = [{c: np.broadcast_to(np.asarray(r.sigma.get(c, 1.0), dtype=float),
                                          r.time_s.shape) for c in cols}
                      for r, cols in zip(records, self.columns, strict=True)]
        self.residual_size = sum(len(r.time_s) * len(cols)
                                 for r, cols in zip(records, self.columns, strict=True))
        self.integrations = 0
        self.floored = set()
        self._cache = None

    @property
    def size(self) -> int:
        return len(self.shared) + len(self.per_shot) * len(self.records)

    def names(self) -> list[tuple[str, int | None]]:
        return ([(p, None) for p in self.shared]
                + [(p, k) for k in range(len(self.records)) for p in self.per_shot])

    def values_of(self, x, k: int) -> dict:
        shared = dict(zip(self.shared, x[:len(self.shared)], strict=True))
        start = len(self.shared) + k * len(self.per_shot)
        own = dict(zip(self.per_shot, x[start:start + len(self.per_shot)], strict=True))
        return {**shared, **own}

    def evaluate(self, x):
        """(residuals, Jacobian, simulated outputs per record) at x (cached)."""
        x = np.asarray(x, dtype=float)
        if self._cache is not None and np.array_equal(self._cache[0], x):
            return self._cache[1]
        blocks, jacobians, simulated = [], [], []
        for k, record in enumerate(self.records):
            values = self.values_of(x, k)
            own = self.shared + self.per_shot
            eom, y0, tree, tangents = sensitivity.directions(self.explicit, values, own)
            outputs, d_outputs, _ = sensitivity.simulate_with_sensitivities(
                eom, y0, tree, tangents, record.time_s, self.solver)
            self.integrations += 1
            rows_r, rows_j, fitted = [], [], {}
            for column in self.columns[k]:
                c = sensitivity.OUTPUT_ORDER.index(column)
                sigma = self.sigma[k][column]
                fitted[column] = outputs[:, c]
                rows_r.append((outputs[:, c] - record.columns[column]) / sigma)
                full = np.zeros((len(record.time_s), self.size))
                local = d_outputs[:, :, c] / sigma[:, None]
                full[:, :len(self.shared)] = local[:, :len(self.shared)]
                start = len(self.shared) + k * len(self.per_shot)
                full[:, start:start + len(self.per_shot)] = local[:, len(self.shared):]
                rows_j.append(full)
            blocks += rows_r
            jacobians += rows_j
            simulated.append(fitted)
        answer = (np.concatenate(blocks), np.concatenate(jacobians), simulated)
        self._cache = (x.copy(), answer)
        return answer

    def estimate_noise(self, x) -> None:
        """sigma of each column without a given one, from the residuals at x."""
        _, _, simulated = self.evaluate(x)
        informed = len(self.shared) + len(self.per_shot)
        for k, record in enumerate(self.records):
            for column in self.columns[k]:
                if column in record.sigma:
                    continue
                residual = record.columns[column] - simulated[k][column]
                dof = max(len(residual) - informed, 1)
                rms = math.sqrt(float(np.sum(residual**2)) / dof)
                floor = NOISE_FLOOR_RTOLS * self.solver.rtol * max(
                    float(np.abs(record.columns[column]).max()), 1e-300)
                if rms < floor:
                    self.floored.add(f"{record.name}: {column}")
                self.sigma[k][column] = np.full(record.time_s.shape, max(rms, floor))
        self._cache = None


def _bounds(names) -> tuple[np.ndarray, np.ndarray]:
    lower = [0.0 if path.endswith(POSITIVE_SUFFIXES) else -np.inf for path, _ in names]
    return np.array(lower), np.full(len(names), np.inf)


def _start(problem: _Problem, records) -> np.ndarray:
    """The configuration's values; a per-shot alpha or q from the record's first sample."""
    known = paths.leaves(problem.explicit)
    first = {"case.initial.alpha_deg": "alpha_deg", "case.initial.q_deg_s": "q_rate_deg_s",
             "case.initial.delta_theta_deg": "delta_theta_deg",
             "case.initial.q_iad_deg_s": "q_rate_iad_deg_s"}
    x = []
    for path, shot in problem.names():
        column = first.get(path)
        if shot is not None and column in records[shot].columns:
            x.append(float(records[shot].columns[column][0]))
        elif path in known:
            x.append(float(known[path]))
        else:
            raise InputError(path, "have a starting value in the configuration", "missing")
    return np.array(x)


def _least_squares(problem: _Problem, x0, lower, upper):
    from scipy.optimize import least_squares

    def residuals(x):
        try:
            return problem.evaluate(x)[0]
        except (InputError, sensitivity.IntegrationError):
            return np.full(problem.residual_size, 1e6)

    def jacobian(x):
        return problem.evaluate(x)[1]

    x0 = np.clip(x0, np.where(np.isfinite(lower), lower + 1e-12 * np.abs(x0), lower), upper)
    return least_squares(residuals, x0, jac=jacobian, bounds=(lower, upper), method="trf",
                         x_scale="jac", max_nfev=MAX_EVALUATIONS, xtol=1e-10, ftol=1e-12,
                         gtol=1e-10)


def fit(run_config, records, estimate, *, per_shot=None, seed: int = 0, starts: int = 1,
        profile: str = "auto") -> IdentificationResult:
    """Estimate ``estimate`` (configuration paths) from ``records`` (module docstring).

    Parameters
    ----------
    run_config
        An :class:`iadsim.config.RunConfig`: the known values and the starting values of the
        unknowns.
    records
        :class:`iadsim.identify.Record` s; several make a multi-fit (shared aerodynamics,
        each its own initial conditions).
    estimate
        Shared paths to estimate.
    per_shot
        Paths estimated once per record (default :data:`DEFAULT_PER_SHOT` minus
        ``estimate``; ``()`` for none).
    seed, starts
        Extra deterministic starts (``starts - 1`` of them, seeded), the best kept.
    profile
        "auto" (profile-likelihood intervals where the likelihood is not quadratic), "all"
        or "none".
    """
    if not records:
        raise InputError("--data", "be given at least once", "missing")
    if not estimate:
        raise InputError("--estimate", "be given at least once", "missing")
    if len(set(estimate)) != len(estimate):
        raise InputError("--estimate", "name each path once", list(estimate))
    if starts < 1:
        raise InputError("--starts", "be >= 1", starts)
    if profile not in ("auto", "all", "none"):
        raise InputError("profile", "be auto, all or none", profile)
    if per_shot is None:
        per_shot = tuple(p for p in DEFAULT_PER_SHOT if p not in estimate)
    overlap = set(per_shot) & set(estimate)
    if overlap:
        raise InputError("--per-shot", "not repeat an --estimate path", sorted(overlap))
    problem = _Problem(run_config, records, estimate, per_shot)
    names = problem.names()
    lower, upper = _bounds(names)
    first = _start(problem, records)
    for (path, _), value, low in zip(names, first, lower, strict=True):
        if value < low:
            raise InputError(path, f"start at a value >= {low:g}", value)
    rng = np.random.default_rng(seed)
    candidates = [first] + [
        first * np.where(np.array([s is None for _, s in names]),
                         np.exp(rng.normal(0.0, START_SPREAD, len(names))), 1.0)
        for _ in range(starts - 1)]
    noise_estimated = any(c not in r.sigma for r, cols in zip(records, problem.columns,
                                                               strict=True) for c in cols)
    best = None
    for x0 in candidates:
        result = _least_squares(problem, x0, lower, upper)
        if best is None or result.cost < best.cost:
            best = result
    iterations = int(best.nfev)
    if noise_estimated:
        problem.estimate_noise(best.x)
        best = _least_squares(problem, best.x, lower, upper)
        iterations += int(best.nfev)
        problem.estimate_noise(best.x)
    residual, jacobian, simulated = problem.evaluate(best.x)
    estimates, correlation = statistics.assess(problem, names, first, best.x, jacobian,
                                               lower, upper, profile)
    fitted = [FittedRecord(r.name, r.time_s, {c: r.columns[c] for c in cols}, simulated[k],
                           {c: problem.sigma[k][c] for c in cols})
              for k, (r, cols) in enumerate(zip(records, problem.columns, strict=True))]
    unidentified = [e.label for e in estimates if not e.identifiable]
    message = (f"{len(estimates) - len(unidentified)} of {len(estimates)} parameters "
               f"identified from {len(records)} record(s) in {problem.integrations} "
               f"integrations" + (f"; not identifiable: {', '.join(unidentified)}"
                                  if unidentified else ""))
    if problem.floored:
        message += (f"; residuals below the integration's accuracy (noise-free data?): the "
                    f"noise of {', '.join(sorted(problem.floored))} was floored at "
                    f"{NOISE_FLOOR_RTOLS:g} rtol of the column's largest value")
    return IdentificationResult(estimates, correlation, fitted, problem.integrations,
                                iterations, float(0.5 * residual @ residual), starts, message,
                                noise_estimated)
