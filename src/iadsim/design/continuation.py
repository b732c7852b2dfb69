"""Stability boundaries by pseudo-arclength continuation in (log10 kappa_hat, log10 eta_hat).

A coarse eigen-grid over the box finds every edge where the least-damped oscillatory mode's
margin g changes sign (dynamic boundary) or det J does (static boundary: a real root
crossing zero).  Each such edge is refined to a point, Newton-corrected on the tracked
eigenvalue, and continued both ways with a predictor along the tangent (perpendicular to
grad g) and a Newton corrector on [g = 0, t . (x - x_pred) = 0], halving the step when the
corrector fails or the tangent turns too fast and growing it when it converges quickly.
A seed on an already traced branch is skipped, so each branch is traced once, turning
points and closed curves included.  Branches end at the box, on closing, or where the
tracked mode stops oscillating.  See docs/design.md.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from iadsim import checks
from iadsim.design.seeds import covered, grid_values, indicators, refine_on_edge, seed_edges
from iadsim.design.spectrum import STATIC, Margin, decay_and_omega, log_gradient, spectrum
from iadsim.errors import InputError

KINDS = ("dynamic", "static")
#: The paper's map ranges (Figs 6-7).
DEFAULT_KAPPA_HAT_RANGE = (1e-3, 1e3)
DEFAULT_ETA_HAT_RANGE = (0.05, 5.0)


@dataclass(frozen=True)
class Box:
    """The (kappa_hat, eta_hat) rectangle searched, both axes logarithmic."""

    kappa_hat: tuple = DEFAULT_KAPPA_HAT_RANGE
    eta_hat: tuple = DEFAULT_ETA_HAT_RANGE

    def __post_init__(self) -> None:
        for name in ("kappa_hat", "eta_hat"):
            low, high = getattr(self, name)
            checks.positive(f"{name}_range low", low)
            checks.positive(f"{name}_range high", high)
            if not low < high:
                raise InputError(f"{name}_range", "have low < high", (low, high))

    @property
    def log_bounds(self) -> np.ndarray:
        return np.log10(np.array([self.kappa_hat, self.eta_hat], dtype=float))

    def contains(self, x, slack: float = 1e-12) -> bool:
        bounds = self.log_bounds
        return bool(np.all(x >= bounds[:, 0] - slack) and np.all(x <= bounds[:, 1] + slack))

    def describe(self) -> str:
        return (f"kappa_hat {self.kappa_hat[0]:g}...{self.kappa_hat[1]:g}, eta_hat "
                f"{self.eta_hat[0]:g}...{self.eta_hat[1]:g}")


@dataclass(frozen=True)
class ContinuationSettings:
    """Seed grid and step control (steps in decades of the log10 axes).

    ``max_step`` 0.01 decade is under half a cell of a 256 x 256 map of the default box.
    """

    seed_kappa: int = 49
    seed_eta: int = 17
    initial_step: float = 0.004
    max_step: float = 0.01
    min_step: float = 1e-7
    max_turn_rad: float = 0.3
    max_newton: int = 8
    max_points: int = 20000

    def __post_init__(self) -> None:
        for name in ("seed_kappa", "seed_eta"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 2:
                raise InputError(name, "be an integer >= 2", getattr(self, name))
        checks.positive("max_step", self.max_step)
        checks.positive("initial_step", self.initial_step)


@dataclass(frozen=True)
class BoundaryPoint:
    """One refined point of a boundary.

    ``decay_per_s``, ``omega_rad_s``, ``damping_ratio`` are those of the tracked mode
    (Re lambda = B_req to 1e-9 1/s on a dynamic decay boundary, the real root = 0 to 1e-9
    1/s on a static one); ``on_boundary`` says whether that mode is the least-damped
    oscillatory pitch mode there (dynamic) or a pitch root (static).
    """

    kappa_hat: float
    eta_hat: float
    kind: str
    decay_per_s: float
    omega_rad_s: float
    damping_ratio: float
    residual: float
    branch: int
    on_boundary: bool

    def as_dict(self) -> dict:
        zeta = None if math.isnan(self.damping_ratio) else self.damping_ratio
        return {"kappa_hat": self.kappa_hat, "eta_hat": self.eta_hat, "kind": self.kind,
                "decay_per_s": self.decay_per_s, "omega_rad_s": self.omega_rad_s,
                "damping_ratio": zeta, "residual": self.residual, "branch": self.branch}


@dataclass(frozen=True)
class Branch:
    """One continued curve: its points in order and why each end stopped."""

    kind: str
    points: tuple
    ends: tuple  # (reason at the first point, reason at the last point)
    closed: bool = False


@dataclass(frozen=True)
class Boundary:
    """Every branch of the dynamic and static boundaries inside a box at one reference."""

    margin: Margin
    box: Box
    reference: str
    branches: tuple
    seeds: int
    settings: ContinuationSettings = field(default_factory=ContinuationSettings)
    #: (kind, log10 kappa_hat, log10 eta_hat, why) of each seed whose Newton correction
    #: failed (a branch through it is traced only if another seed reaches it).
    failed_seeds: tuple = ()

    @property
    def points(self) -> list:
        """Points on the boundary (the tracked mode is the one that sets it), branch order."""
        return [p for branch in self.branches for p in branch.points if p.on_boundary]

    def of_kind(self, kind: str) -> list:
        return [p for p in self.points if p.kind == kind]


# ----------------------------------------------------------------------------- one point


@dataclass
class _Node:
    x: np.ndarray  # (log10 kappa_hat, log10 eta_hat)
    eigenvalue: complex
    d_eigenvalue: np.ndarray  # complex gradient over x
    g: float
    gradient: np.ndarray
    spectrum: object


def _evaluate(affine, margin: Margin, kind: str, x, predicted: complex) -> _Node:
    point = spectrum(affine, 10.0 ** x[0], 10.0 ** x[1])
    index = point.nearest(predicted, upper_half=(kind == "dynamic"))
    value = complex(point.values[index])
    d_value = np.array(log_gradient(affine, point, index))
    rule = margin if kind == "dynamic" else STATIC
    gradient = np.array([rule.excess_derivative(value, d) for d in d_value])
    return _Node(np.array(x, dtype=float), value, d_value, rule.excess(value), gradient, point)


def _tolerance(margin: Margin, kind: str, node: _Node) -> float:
    """The Newton tolerance on the node's g (:meth:`~iadsim.design.spectrum.Margin.tolerance`)."""
    rule = margin if kind == "dynamic" else STATIC
    return rule.tolerance(node.eigenvalue, node.spectrum.radius)


def _correct(affine, margin, kind, x0, predicted, settings, tangent=None):
    """Newton on g = 0 (minimum-norm steps, or with the arclength row t . (x - x0) = 0)."""
    x = np.array(x0, dtype=float)
    for iteration in range(settings.max_newton + 1):
        node = _evaluate(affine, margin, kind, x, predicted)
        if not np.all(np.isfinite(node.gradient)) or not math.isfinite(node.g):
            return None, iteration
        step_norm = math.inf
        if tangent is None:
            norm = float(node.gradient @ node.gradient)
            if norm == 0.0:
                return None, iteration
            step = -node.g * node.gradient / norm
        else:
            matrix = np.array([node.gradient, tangent])
            if abs(np.linalg.det(matrix)) < 1e-300:
                return None, iteration
            step = -np.linalg.solve(matrix, [node.g, tangent @ (x - x0)])
        step_norm = float(np.abs(step).max())
        if abs(node.g) <= _tolerance(margin, kind, node) and (iteration > 0 or
                                                               step_norm < 1e-12):
            return node, iteration
        if step_norm > 0.5:
            return None, iteration
        x = x + step
        predicted = node.eigenvalue + complex(node.d_eigenvalue @ step)
    return None, settings.max_newton


def _tangent(node: _Node, previous=None) -> np.ndarray:
    t = np.array([-node.gradient[1], node.gradient[0]])
    t /= np.linalg.norm(t)
    if previous is not None and t @ previous < 0.0:
        t = -t
    return t


def _admissible(kind: str, node: _Node) -> bool:
    """The tracked eigenvalue keeps its nature: oscillatory (dynamic) or real (static)."""
    values = node.spectrum.values
    scale = max(float(np.abs(values).max()), 1.0)
    if kind == "dynamic":
        return node.eigenvalue.imag > 1e-8 * scale
    return abs(node.eigenvalue.imag) <= 1e-8 * scale


def _on_boundary(kind: str, margin: Margin, node: _Node) -> bool:
    point = node.spectrum
    index = int(np.argmin(np.abs(point.values - node.eigenvalue)))
    if kind == "static":
        return True
    best = point.least_damped(margin)
    return best is not None and (best == index or margin.excess(
        complex(point.values[best])) <= node.g + 1e-9)


# ----------------------------------------------------------------------------- a branch


def _edge_point(affine, margin, kind, inside: _Node, outside: _Node, box: Box, settings):
    """Where the branch leaves the box: the boundary point on the box edge."""
    bounds = box.log_bounds
    delta = outside.x - inside.x
    fractions = []
    for axis in (0, 1):
        for side in (0, 1):
            if delta[axis] != 0.0:
                s = (bounds[axis, side] - inside.x[axis]) / delta[axis]
                if 0.0 <= s <= 1.0:
                    fractions.append((s, axis, side))
    if not fractions:
        return None
    s, axis, side = min(fractions)
    x = inside.x + s * delta
    x[axis] = bounds[axis, side]
    free = 1 - axis
    predicted = inside.eigenvalue + complex(inside.d_eigenvalue @ (x - inside.x))
    for _ in range(settings.max_newton + 1):
        node = _evaluate(affine, margin, kind, x, predicted)
        if abs(node.g) <= _tolerance(margin, kind, node):
            return node if box.contains(node.x, 1e-9) else None
        if node.gradient[free] == 0.0:
            return None
        step = -node.g / node.gradient[free]
        if abs(step) > 0.5:
            return None
        x = x.copy()
        x[free] += step
        predicted = node.eigenvalue + node.d_eigenvalue[free] * step
    return None


def _half_branch(affine, margin, kind, start: _Node, direction: np.ndarray, box: Box,
                 settings: ContinuationSettings):
    """Continue from ``start`` along ``direction``; returns (nodes, end reason, closed)."""
    nodes: list[_Node] = []
    node, previous_t, step = start, direction, settings.initial_step
    travelled = 0.0
    while len(nodes) < settings.max_points:
        t = _tangent(node, previous_t)
        predicted_x = node.x + step * t
        predicted = node.eigenvalue + complex(node.d_eigenvalue @ (step * t))
        new, iterations = _correct(affine, margin, kind, predicted_x, predicted, settings, t)
        ok = new is not None and _admissible(kind, new)
        if ok:
            turn = math.acos(min(1.0, max(-1.0, float(_tangent(new, t) @ t))))
            ok = turn <= settings.max_turn_rad
        if not ok:
            step *= 0.5
            if step < settings.min_step:
                return nodes, _stall_reason(kind, node, new), False
            continue
        if not box.contains(new.x):
            edge = _edge_point(affine, margin, kind, node, new, box, settings)
            if edge is not None:
                nodes.append(edge)
            return nodes, "box edge", False
        travelled += float(np.linalg.norm(new.x - node.x))
        nodes.append(new)
        if travelled > 4.0 * settings.max_step and \
                float(np.linalg.norm(new.x - start.x)) < 1.01 * step and \
                float((start.x - new.x) @ _tangent(new, t)) >= 0.0:
            return nodes, "closed", True
        node, previous_t = new, t
        step = min(step * (1.5 if iterations <= 3 else 1.0), settings.max_step)
    return nodes, "point limit", False


def _stall_reason(kind: str, node: _Node, new) -> str:
    """Why the step fell below the minimum: mostly a mode about to turn aperiodic (two
    roots coalescing: Re lambda has a square-root singularity there)."""
    if new is not None and not _admissible(kind, new):
        return "the mode turns aperiodic"
    if kind == "dynamic" and abs(node.eigenvalue.imag) < 0.2 * abs(node.eigenvalue):
        return "the mode turns aperiodic"
    return "step below the minimum"


def _to_points(nodes, kind, margin, branch_index) -> tuple:
    out = []
    for node in nodes:
        decay, omega, zeta = decay_and_omega(node.eigenvalue)
        out.append(BoundaryPoint(
            kappa_hat=float(10.0 ** node.x[0]), eta_hat=float(10.0 ** node.x[1]), kind=kind,
            decay_per_s=decay, omega_rad_s=omega, damping_ratio=zeta, residual=float(node.g),
            branch=branch_index, on_boundary=_on_boundary(kind, margin, node)))
    return tuple(out)


# ----------------------------------------------------------------------------- driver


def _boundary_function(affine, margin: Margin, kind: str):
    """The scalar whose zero is the ``kind`` boundary at x = (log10 kappa_hat, log10
    eta_hat): the margin excess (dynamic), or the signed smallest |eigenvalue| (static)."""
    def scalar(x):
        excess, sign = indicators(affine, margin, x[0], x[1])
        if kind == "dynamic":
            return excess
        point = spectrum(affine, 10.0 ** x[0], 10.0 ** x[1])
        return sign * float(np.min(np.abs(point.values)))
    return scalar


def _seed_index(point, kind: str, margin: Margin) -> int | None:
    """The eigenvalue a seed continues: the least damped against the margin (dynamic), or
    the real one nearest zero (static); None when there is none."""
    if kind == "dynamic":
        return point.least_damped(margin)
    real = np.abs(point.values.imag) <= 1e-8 * max(np.abs(point.values).max(), 1)
    candidates = np.flatnonzero(real)
    if not candidates.size:
        return None
    return int(candidates[np.argmin(np.abs(point.values[candidates]))])


def _whole_branch(affine, margin: Margin, kind: str, start, box: Box,
                  settings: ContinuationSettings):
    """(nodes, ends, closed) of the branch through ``start``: continued forward, and
    backward too unless it closed on itself."""
    direction = _tangent(start)
    forward, end_f, closed = _half_branch(affine, margin, kind, start, direction, box,
                                          settings)
    if closed:
        return [start, *forward], ("closed", "closed"), True
    backward, end_b, _ = _half_branch(affine, margin, kind, start, -direction, box, settings)
    return [*reversed(backward), start, *forward], (end_b, end_f), False


def trace_boundaries(affine, margin: Margin | None = None, box: Box | None = None,
                     settings: ContinuationSettings | None = None,
                     kinds: tuple = KINDS) -> Boundary:
    """Every branch of the dynamic (margin) and static (real root = 0) boundaries in ``box``.

    Parameters
    ----------
    affine
        :class:`iadsim.design.affine.AffineJacobian` of the reference (trim or frozen point).
    margin
        The dynamic requirement (default B = 0).
    box, settings
        Search rectangle and continuation settings (defaults: the paper's maps).
    kinds
        Which boundaries to trace.

    Returns
    -------
    Boundary
        Branches of refined points: |g| <= 1e-10 (1/s for a decay margin) at every point.
    """
    margin = margin or Margin()
    box = box or Box()
    settings = settings or ContinuationSettings()
    for kind in kinds:
        checks.one_of("kind", kind, KINDS)
    log_k, log_e, dynamic, static = grid_values(affine, margin, box, settings)
    cell = min(np.diff(log_k).min(), np.diff(log_e).min())
    branches, traced = [], {kind: [] for kind in KINDS}
    seeds, failed = 0, []
    for kind, values in (("dynamic", dynamic), ("static", static)):
        if kind not in kinds:
            continue
        scalar = _boundary_function(affine, margin, kind)
        for a, b, fa, fb in seed_edges(log_k, log_e, values):
            if kind == "static":
                fa, fb = scalar(a), scalar(b)
            x = refine_on_edge(scalar, a, b, fa, fb)
            point = spectrum(affine, 10.0 ** x[0], 10.0 ** x[1])
            index = _seed_index(point, kind, margin)
            if index is None:
                continue
            start, steps = _correct(affine, margin, kind, x, complex(point.values[index]),
                                    settings)
            if start is None:
                failed.append((kind, float(x[0]), float(x[1]),
                               f"Newton correction failed after {steps} steps"))
                continue
            if not box.contains(start.x, 1e-9) or \
                    covered(start.x, start.eigenvalue, traced[kind], 0.3 * cell):
                continue
            seeds += 1
            nodes, ends, closed = _whole_branch(affine, margin, kind, start, box, settings)
            traced[kind].append(nodes)
            branches.append(Branch(kind, _to_points(nodes, kind, margin, len(branches)), ends,
                                   closed))
    return Boundary(margin, box, affine.label, tuple(branches), seeds, settings, tuple(failed))
