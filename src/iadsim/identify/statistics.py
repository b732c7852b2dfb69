"""What the data pin down: standard errors, correlations, identifiability, profile
likelihood (:func:`iadsim.identify.fit`).

With the residuals weighted by their noise, the Fisher information is F = J^T J and the
covariance of the estimates its inverse.  A parameter is **not identifiable** when

- the data do not depend on it (its column of J is zero);
- F is near-singular: the scaled information D^-1/2 F D^-1/2 has a condition number above
  :data:`CONDITION_LIMIT`, and the parameter carries at least :data:`NULL_SHARE` of the
  weakest direction;
- it correlates with another beyond :data:`CORRELATION_LIMIT`;
- its 95 % interval reaches a physical bound (kappa_hat, eta_hat, a mass... >= 0): the
  data do not bound it away from it (the profile would be searched towards an unbounded
  side, where a stiff hinge makes every trial integration costly);
- its profile-likelihood interval does not close inside the bounds.

Such a parameter gets no standard error and no interval (NaN), never a small one.  The
others get value +- 1.96 sigma, unless the likelihood is not quadratic there: the half cost
at x +- 1.96 sigma along the conditional direction C e_i / C_ii should rise by
1.96^2 / 2 = 1.92, and a rise outside [QUADRATIC_LOW, QUADRATIC_HIGH] of that asks for the
profile-likelihood interval (the other parameters re-fitted at each trial value, the bound
where the cost has risen by 1.92, chi-squared with one degree of freedom at 95 %).
"""

from __future__ import annotations

import math

import numpy as np

from iadsim.errors import InputError
from iadsim.identify.result import Estimate

CONDITION_LIMIT = 1e10
NULL_SHARE = 0.3
CORRELATION_LIMIT = 0.99
#: 95 % of chi-squared with one degree of freedom, halved (the cost is half the sum).
HALF_CHI2_95 = 0.5 * 3.841458820694124
QUADRATIC_LOW, QUADRATIC_HIGH = 0.75, 1.33
#: The profile searches up to this many standard errors from the estimate.
PROFILE_REACH = 20.0
PROFILE_STEPS = 8


def _cost(problem, x) -> float:
    try:
        residual = problem.evaluate(x)[0]
    except (InputError, RuntimeError):
        return math.inf
    return float(0.5 * residual @ residual)


def _profile_cost(problem, index, value, x_hat, lower, upper) -> float:
    """The least half-cost with parameter ``index`` held at ``value``."""
    from scipy.optimize import least_squares

    if problem.size == 1:
        x = x_hat.copy()
        x[index] = value
        return _cost(problem, x)
    free = [i for i in range(problem.size) if i != index]

    def full(z):
        x = x_hat.copy()
        x[free] = z
        x[index] = value
        return x

    def residuals(z):
        try:
            return problem.evaluate(full(z))[0]
        except (InputError, RuntimeError):
            return np.full(problem.residual_size, 1e6)

    result = least_squares(residuals, np.clip(x_hat[free], lower[free], upper[free]),
                           jac=lambda z: problem.evaluate(full(z))[1][:, free],
                           bounds=(lower[free], upper[free]), method="trf", x_scale="jac",
                           max_nfev=30)
    return float(result.cost)


def _profile_side(problem, index, x_hat, sigma, direction, lower, upper, best):
    """The value on one side where the profile cost has risen by HALF_CHI2_95, or None
    when it does not within the bounds and PROFILE_REACH standard errors."""
    limit = lower[index] if direction < 0 else upper[index]
    reach = x_hat[index] + direction * PROFILE_REACH * sigma
    far = max(reach, limit) if direction < 0 else min(reach, limit)
    low_t, high_t = 0.0, None
    t = 1.96 * sigma
    for _ in range(PROFILE_STEPS):
        value = x_hat[index] + direction * t
        if (direction < 0 and value <= far) or (direction > 0 and value >= far):
            value, t = far, abs(far - x_hat[index])
        rise = _profile_cost(problem, index, value, x_hat, lower, upper) - best
        if rise >= HALF_CHI2_95:
            high_t = t
            break
        low_t = t
        if abs(value - far) <= 1e-12 * max(abs(far), 1.0):
            return None
        t *= 2.0
    if high_t is None:
        return None
    for _ in range(PROFILE_STEPS):  # bisect the crossing
        mid = 0.5 * (low_t + high_t)
        rise = _profile_cost(problem, index, x_hat[index] + direction * mid, x_hat, lower,
                             upper) - best
        low_t, high_t = (mid, high_t) if rise < HALF_CHI2_95 else (low_t, mid)
    return x_hat[index] + direction * 0.5 * (low_t + high_t)


def assess(problem, names, start, x_hat, jacobian, lower, upper, profile: str):
    """([Estimate], correlation matrix) at the optimum ``x_hat``."""
    information = jacobian.T @ jacobian
    diagonal = np.diag(information).copy()
    reasons = ["" for _ in names]
    for i, d in enumerate(diagonal):
        if not d > 0.0:
            reasons[i] = "the data do not depend on it (zero sensitivity)"
    scale = np.sqrt(np.where(diagonal > 0.0, diagonal, 1.0))
    scaled = information / np.outer(scale, scale)
    values, vectors = np.linalg.eigh(scaled)
    condition = values[-1] / max(values[0], 1e-300)
    if condition > CONDITION_LIMIT:
        weakest = vectors[:, 0]
        for i in np.flatnonzero(np.abs(weakest) >= NULL_SHARE):
            reasons[i] = reasons[i] or (f"information matrix near-singular (condition "
                                        f"{condition:.2g})")
    covariance = np.linalg.pinv(scaled) / np.outer(scale, scale)
    sigma = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = covariance / np.outer(sigma, sigma)
    for i in range(len(names)):
        for j in range(len(names)):
            if i != j and abs(correlation[i, j]) > CORRELATION_LIMIT and not reasons[i]:
                reasons[i] = (f"correlation {correlation[i, j]:.4f} with "
                              f"{_label(names[j])}")
    best = _cost(problem, x_hat)
    estimates = []
    for i, (path, shot) in enumerate(names):
        interval, used_profile = (x_hat[i] - 1.96 * sigma[i], x_hat[i] + 1.96 * sigma[i]), False
        if not reasons[i] and (interval[0] < lower[i] or interval[1] > upper[i]):
            bound = lower[i] if interval[0] < lower[i] else upper[i]
            reasons[i] = (f"its 95 % interval ({interval[0]:.4g} .. {interval[1]:.4g}) "
                          f"reaches the bound {bound:g}: the data do not bound it")
        if not reasons[i] and profile != "none":
            needs = profile == "all" or not _quadratic(problem, i, x_hat, covariance, sigma,
                                                       lower, upper, best)
            if needs:
                sides = [_profile_side(problem, i, x_hat, sigma[i], d, lower, upper, best)
                         for d in (-1.0, 1.0)]
                if None in sides:
                    reasons[i] = ("profile-likelihood interval does not close inside the "
                                  f"bounds (within {PROFILE_REACH:g} standard errors)")
                else:
                    interval, used_profile = tuple(sides), True
        if reasons[i]:
            estimates.append(Estimate(path, float(x_hat[i]), float(start[i]), math.nan,
                                      (math.nan, math.nan), False, reasons[i], shot))
        else:
            estimates.append(Estimate(path, float(x_hat[i]), float(start[i]),
                                      float(sigma[i]), tuple(float(v) for v in interval),
                                      True, "", shot, used_profile))
    return estimates, correlation


def _quadratic(problem, i, x_hat, covariance, sigma, lower, upper, best) -> bool:
    """Whether the cost rises as a quadratic would at +-1.96 sigma (module docstring)."""
    if sigma[i] == 0.0:
        return True
    step = covariance[:, i] / covariance[i, i] * 1.96 * sigma[i]
    for sign in (1.0, -1.0):
        x = x_hat + sign * step
        if np.any(x < lower) or np.any(x > upper):
            return False
        rise = _cost(problem, x) - best
        if not QUADRATIC_LOW * HALF_CHI2_95 <= rise <= QUADRATIC_HIGH * HALF_CHI2_95:
            return False
    return True


def _label(name) -> str:
    path, shot = name
    return path if shot is None else f"shot {shot}: {path}"
