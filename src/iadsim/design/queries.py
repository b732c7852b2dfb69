"""Requirement queries: the least stiffness for a margin, the best damping, along a flight.

Each query scans one axis of the box on a fine log grid (1/40 decade by default), finds
where the requirement changes between "met" and "broken", and refines each change by
Newton on the eigenvalue that sets it to |g| <= 1e-10 (1/s for a decay margin; more where
the eigenvalues' rounding is larger, :meth:`~iadsim.design.spectrum.Margin.tolerance`).  "Met"
means: the least-damped oscillatory pitch mode meets the margin and there is no
divergence: no more positive real roots than at the stiff end of the box (kappa_hat at its
upper edge, the same eta_hat), where the pair moves as one statically stable body (a
free flight's frozen path drift root, positive at every kappa_hat, is not a divergence of
the pair).  See docs/design.md.
"""

import math
from dataclasses import dataclass

import numpy as np

from iadsim import checks
from iadsim.design.continuation import Box
from iadsim.design.spectrum import STATIC, Margin, log_gradient, spectrum
from iadsim.errors import InputError

#: Scan points per decade of the queried axis.
SCAN_PER_DECADE = 40


@dataclass(frozen=True)
class Crossing:
    """Where the requirement changes along the scanned axis."""

    kappa_hat: float
    eta_hat: float
    cause: str  # 'dynamic' or 'static'
    becomes: str  # 'met' or 'broken' with increasing kappa_hat
    decay_per_s: float
    omega_rad_s: float
    reference: str
    residual: float
    note: str = ""  # how it was found where Newton did not converge ("" when it did)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class StiffnessAnswer:
    """The smallest kappa_hat meeting the margin at one eta_hat, and what lies above it.

    Attributes
    ----------
    kappa_hat, kappa_nm_per_rad
        The smallest stiffness meeting the margin (the box's lower edge when met there;
        None when met nowhere in the box).
    lost_again_at_kappa_hat
        Where the margin is lost again above it (None: held up to the box's upper edge).
    intervals
        Every (low, high) kappa_hat interval of the box meeting the margin.
    worst_reference
        The reference (frozen point) that sets ``kappa_hat`` (along a flight).
    message
        One sentence saying what was found.
    """

    eta_hat: float
    margin: Margin
    box: Box
    kappa_hat: float | None
    kappa_nm_per_rad: float | None
    at_box_edge: bool
    lost_again_at_kappa_hat: float | None
    intervals: tuple
    crossings: tuple
    worst_reference: str
    message: str

    def as_dict(self) -> dict:
        return {"query": "min-stiffness", "eta_hat": self.eta_hat,
                "margin": {"kind": self.margin.kind, "value": self.margin.value},
                "kappa_hat": self.kappa_hat, "kappa_nm_per_rad": self.kappa_nm_per_rad,
                "at_box_edge": self.at_box_edge,
                "lost_again_at_kappa_hat": self.lost_again_at_kappa_hat,
                "intervals": [list(i) for i in self.intervals],
                "crossings": [c.as_dict() for c in self.crossings],
                "worst_reference": self.worst_reference, "message": self.message,
                "box": {"kappa_hat": list(self.box.kappa_hat),
                        "eta_hat": list(self.box.eta_hat)},
                "units": {"kappa_hat": "1", "kappa_nm_per_rad": "N m/rad", "eta_hat": "1",
                          "decay_per_s": "1/s", "omega_rad_s": "rad/s"}}


@dataclass(frozen=True)
class DampingAnswer:
    """The eta_hat giving the most damping of the least-damped mode at one kappa_hat."""

    kappa_hat: float
    eta_hat: float
    eta_nms_per_rad: float
    decay_per_s: float
    damping_ratio: float
    omega_rad_s: float
    objective: str
    at_box_edge: bool
    box: Box
    message: str

    def as_dict(self) -> dict:
        out = {k: v for k, v in self.__dict__.items() if k != "box"}
        out["query"] = "best-damping"
        out["box"] = {"kappa_hat": list(self.box.kappa_hat), "eta_hat": list(self.box.eta_hat)}
        out["units"] = {"eta_nms_per_rad": "N m s/rad", "decay_per_s": "1/s",
                        "omega_rad_s": "rad/s", "damping_ratio": "1"}
        return out


def _status(affine, margin: Margin, kappa_hat: float, eta_hat: float, baseline: int = 0):
    """(met, dynamic excess g, divergent) at one point; ``baseline``: positive real roots
    that are not a divergence (the count at the stiff end of the box)."""
    point = spectrum(affine, kappa_hat, eta_hat)
    index = point.least_damped(margin)
    excess = -math.inf if index is None else margin.excess(complex(point.values[index]))
    divergent = point.positive_real_roots() > baseline
    return (excess <= 0.0 and not divergent), excess, divergent


def _baseline(affine, box: Box, eta_hat: float) -> int:
    return spectrum(affine, box.kappa_hat[1], eta_hat).positive_real_roots()


#: Newton steps at most before a root counts as not found (quadratic convergence from a
#: bracket of 1/40 decade needs ~5).
NEWTON_STEPS = 30


def _rounding_step(log_k: float) -> float:
    """The smallest meaningful step in log10 kappa_hat: a few ulp of log_k itself."""
    return 8.0 * np.finfo(float).eps * max(1.0, abs(log_k))


def _newton_kappa(affine, rule: Margin, eta_hat: float, log_k: float, eigenvalue: complex,
                  static: bool, polish: bool = False
                  ) -> tuple[tuple[float, complex, float] | None, str]:
    """Solve g(kappa_hat) = 0 at fixed eta_hat for the eigenvalue nearest ``eigenvalue``.

    Returns ``((log10 kappa_hat, eigenvalue, g), "")``, or ``(None, reason)`` when no root
    was found.

    ``polish`` (for finite differences of the root): after |g| <= tolerance, go on while
    Newton's steps still shrink quadratically; stop at the first step that is not below half
    the one before (g is then at its rounding floor, which depends on the LAPACK kernels that
    computed the eigenvalues) or that is below a few ulp of log10 kappa_hat.  No absolute
    floor on the step: under OpenBLAS's Haswell kernels the eigenvalues' rounding never let
    a step fall below 1e-13 decade, the rule this replaces."""
    previous = math.inf
    for _ in range(NEWTON_STEPS):
        point = spectrum(affine, 10.0 ** log_k, eta_hat)
        index = point.nearest(eigenvalue, upper_half=not static)
        value = complex(point.values[index])
        g = rule.excess(value)
        d_k, _ = log_gradient(affine, point, index)
        slope = rule.excess_derivative(value, d_k)
        if slope == 0.0 or not math.isfinite(slope):
            return None, (f"dg/dlog10(kappa_hat) is {slope:g} at kappa_hat = "
                          f"{10.0 ** log_k:.6g}: not a transversal crossing")
        step = max(-0.25, min(0.25, -g / slope))
        tolerance = point.tolerance(rule, index)
        if abs(g) <= tolerance and (
                not polish or abs(step) <= _rounding_step(log_k)
                or abs(step) > 0.5 * previous):
            return (log_k, value, g), ""
        previous = abs(step)
        log_k += step
        eigenvalue = value + d_k * step
    return None, (f"Newton did not converge in {NEWTON_STEPS} steps (|g| = {abs(g):.3g}, "
                  f"last step {abs(step):.3g} decade, tolerance {tolerance:g})")


def _bisect_status(affine, margin, eta_hat, lo: float, hi: float, cause: str, baseline: int):
    """Narrow [lo, hi] (log10 kappa_hat) around the change of ``cause``; returns midpoint."""
    def flag(log_k):
        _, excess, divergent = _status(affine, margin, 10.0 ** log_k, eta_hat, baseline)
        return divergent if cause == "static" else excess > 0.0
    f_lo = flag(lo)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if flag(mid) == f_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _refine(affine, margin, eta_hat, lo, hi, before, after, baseline) -> Crossing:
    """The crossing between scan points lo < hi (log10 kappa_hat)."""
    cause = "static" if before[2] != after[2] else "dynamic"
    x = _bisect_status(affine, margin, eta_hat, lo, hi, cause, baseline)
    point = spectrum(affine, 10.0 ** x, eta_hat)
    if cause == "static":
        real = np.abs(point.values.imag) <= 1e-8 * max(np.abs(point.values).max(), 1.0)
        candidates = np.flatnonzero(real)
        index = int(candidates[np.argmin(np.abs(point.values[candidates]))])
        rule = STATIC
    else:
        index = point.least_damped(margin)
        rule = margin
    note = ""
    if index is None:
        solved, note = None, "no oscillatory mode at the crossing: the bisection midpoint"
    else:
        solved, reason = _newton_kappa(affine, rule, eta_hat, x, complex(point.values[index]),
                                       cause == "static")
        if solved is not None and not lo - 1e-9 <= solved[0] <= hi + 1e-9:
            solved, reason = None, (f"Newton left the bracket (log10 kappa_hat "
                                    f"{solved[0]:.6g} outside {lo:.6g}...{hi:.6g})")
        if solved is None:
            note = f"the bisection midpoint (to 2e-14 decade): {reason}"
    if solved is None:
        value = complex(point.values[index]) if index is not None else complex(math.nan)
        solved = (x, value, rule.excess(value) if index is not None else math.nan)
    log_k, value, g = solved
    return Crossing(kappa_hat=float(10.0 ** log_k), eta_hat=eta_hat, cause=cause,
                    becomes="met" if after[0] else "broken", decay_per_s=float(value.real),
                    omega_rad_s=abs(float(value.imag)), reference=affine.label,
                    residual=float(g), note=note)


def _scan_grid(low: float, high: float) -> np.ndarray:
    count = max(int(math.ceil((math.log10(high) - math.log10(low)) * SCAN_PER_DECADE)), 2) + 1
    return np.linspace(math.log10(low), math.log10(high), count)


def _met_intervals(log_k, met) -> list:
    intervals, start = [], None
    for j, flag in enumerate(met):
        if flag and start is None:
            start = j
        if not flag and start is not None:
            intervals.append((start, j - 1))
            start = None
    if start is not None:
        intervals.append((start, len(met) - 1))
    return intervals


def min_stiffness(affines, eta_hat: float, margin: Margin | None = None,
                  box: Box | None = None) -> StiffnessAnswer:
    """The smallest kappa_hat meeting ``margin`` at ``eta_hat`` at every reference.

    Parameters
    ----------
    affines
        One :class:`~iadsim.design.affine.AffineJacobian` (a trim) or several (the frozen
        points of a flight: the margin must hold at all of them).
    eta_hat
        Non-dimensional damping (> 0, inside the box's eta_hat range is not required).
    margin, box
        Requirement (default B = 0) and the kappa_hat range searched.

    Returns
    -------
    StiffnessAnswer
        With the lower end of the lowest met interval, where the margin is lost again above
        it, and (for a flight) which frozen point sets it.
    """
    margin = margin or Margin()
    box = box or Box()
    checks.positive("eta_hat", eta_hat)
    references = list(affines) if isinstance(affines, (list, tuple)) else [affines]
    if not references:
        raise InputError("references", "hold at least one reference point", references)
    log_k = _scan_grid(*box.kappa_hat)
    baselines = [_baseline(a, box, eta_hat) for a in references]
    statuses = [[_status(a, margin, 10.0 ** x, eta_hat, n) for x in log_k]
                for a, n in zip(references, baselines, strict=True)]
    met = np.array([all(s[j][0] for s in statuses) for j in range(log_k.size)])
    crossings = []
    for j in range(log_k.size - 1):
        if met[j] == met[j + 1]:
            continue
        # The reference whose status changes here (the binding one).
        for a, s, n in zip(references, statuses, baselines, strict=True):
            if s[j][0] != s[j + 1][0] and (s[j][0] == met[j] or s[j + 1][0] == met[j + 1]):
                crossings.append(_refine(a, margin, eta_hat, log_k[j], log_k[j + 1], s[j],
                                         s[j + 1], n))
                break
    intervals = _met_intervals(log_k, met)
    return _answer(references, eta_hat, margin, box, met, log_k, intervals, crossings)


def _answer(references, eta_hat, margin, box, met, log_k, intervals, crossings):
    edge = box.kappa_hat
    bounds = []
    ups = [c for c in crossings if c.becomes == "met"]
    downs = [c for c in crossings if c.becomes == "broken"]
    for start, stop in intervals:
        low = edge[0] if start == 0 else min(
            (c.kappa_hat for c in ups if 10 ** log_k[start - 1] <= c.kappa_hat
             <= 10 ** log_k[start] * (1 + 1e-9)), default=10 ** log_k[start])
        high = edge[1] if stop == log_k.size - 1 else max(
            (c.kappa_hat for c in downs if 10 ** log_k[stop] * (1 - 1e-9) <= c.kappa_hat
             <= 10 ** log_k[stop + 1]), default=10 ** log_k[stop])
        bounds.append((float(low), float(high)))
    where = (f"at eta_hat = {eta_hat:g}" + (f" over {len(references)} frozen points"
                                            if len(references) > 1 else ""))
    span = f"kappa_hat {edge[0]:g}...{edge[1]:g}"
    if not bounds:
        return StiffnessAnswer(eta_hat, margin, box, None, None, False, None, (),
                               tuple(crossings), "", f"{margin.label} is met nowhere in {span} "
                               f"{where}")
    low, high = bounds[0]
    first = ups[0] if ups and bounds[0][0] != edge[0] else None
    worst = first.reference if first and len(references) > 1 else ""
    at_edge = low == edge[0]
    kappa = low * references[0].stiffness_scale_nm_per_rad
    lost = None if high == edge[1] else high
    if at_edge and lost is None and len(bounds) == 1:
        message = f"stable everywhere in {span} {where} ({margin.label} met throughout)"
    else:
        message = (f"{margin.label} met from kappa_hat = {low:.6g}" +
                   (" (the box's lower edge: no minimum inside the box)" if at_edge else "") +
                   (f" up to the box's upper edge {edge[1]:g}" if lost is None else
                    f"; lost again above kappa_hat = {lost:.6g}") + f" {where}")
        if len(bounds) > 1:
            message += "; met again in " + ", ".join(f"{a:.4g}...{b:.4g}" for a, b in
                                                    bounds[1:])
    if worst:
        message += f"; set by the point {worst}"
    return StiffnessAnswer(eta_hat, margin, box, float(low), float(kappa), at_edge, lost,
                           tuple(bounds), tuple(crossings), worst, message)


def best_damping(affine, kappa_hat: float, margin: Margin | None = None,
                 box: Box | None = None) -> DampingAnswer:
    """The eta_hat in the box that maximises the damping of the least-damped mode.

    The objective is -g of the margin: the decay rate -Re lambda of the least-damped
    oscillatory pitch mode (decay margin) or its damping ratio (damping-ratio margin).  A
    scan at 1/40 decade is refined by golden-section search in log10 eta_hat, its interval
    narrowed to 1e-10 decade (a fixed number of steps, ~45: no test of the objective's
    values, which rounding could fail); near a smooth optimum rounding of -g at ~1e-14 makes
    its location good to ~1e-7 decade.
    """
    margin = margin or Margin()
    box = box or Box()
    checks.positive("kappa_hat", kappa_hat)
    log_e = _scan_grid(*box.eta_hat)

    def objective(x):
        _, excess, _ = _status(affine, margin, kappa_hat, 10.0 ** x)
        return -excess if math.isfinite(excess) else -math.inf

    values = np.array([objective(x) for x in log_e])
    if not np.isfinite(values).any():
        raise InputError("kappa_hat", "give an oscillatory pitch mode somewhere in eta_hat "
                         f"{box.eta_hat[0]:g}...{box.eta_hat[1]:g}", kappa_hat)
    j = int(np.argmax(values))
    lo, hi = log_e[max(j - 1, 0)], log_e[min(j + 1, log_e.size - 1)]
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo + (1 - ratio) * (hi - lo), lo + ratio * (hi - lo)
    fa, fb = objective(a), objective(b)
    while hi - lo > 1e-10:
        if fa >= fb:
            hi, b, fb = b, a, fa
            a = lo + (1 - ratio) * (hi - lo)
            fa = objective(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + ratio * (hi - lo)
            fb = objective(b)
    best = max([(values[j], log_e[j]), (fa, a), (fb, b)])
    log_best = best[1]
    eta_hat = float(10.0 ** log_best)
    point = spectrum(affine, kappa_hat, eta_hat)
    value = complex(point.values[point.least_damped(margin)])
    _, eta = affine.interface(kappa_hat, eta_hat)
    at_edge = bool(np.isclose(log_best, log_e[0], atol=1e-6) or
                   np.isclose(log_best, log_e[-1], atol=1e-6))
    zeta = -value.real / abs(value)
    objective_name = ("decay rate -B of the least-damped oscillatory mode"
                      if margin.kind == "decay" else "damping ratio of the least-damped mode")
    message = (f"eta_hat = {eta_hat:.6g} maximises the {objective_name} at kappa_hat = "
               f"{kappa_hat:g}: B = {value.real:.6g} 1/s, zeta = {zeta:.4g}" +
               (" (at the box's edge: the optimum may lie outside)" if at_edge else ""))
    return DampingAnswer(float(kappa_hat), eta_hat, float(eta), float(value.real), float(zeta),
                         abs(float(value.imag)), objective_name, at_edge, box, message)
