"""Seeds of the boundary continuation (:mod:`iadsim.design.continuation`): the coarse
eigen-grid over the box, its edges where a margin changes sign, each refined to a point,
and the test whether a seed lies on a branch already traced.
"""

import math

import numpy as np

from iadsim.design.spectrum import Margin, spectrum


def grid_values(affine, margin: Margin, box, settings):
    """Dynamic excess (NaN: no oscillatory mode) and sign of det J on the seed grid."""
    bounds = box.log_bounds
    log_k = np.linspace(bounds[0, 0], bounds[0, 1], settings.seed_kappa)
    log_e = np.linspace(bounds[1, 0], bounds[1, 1], settings.seed_eta)
    dynamic = np.full((log_e.size, log_k.size), np.nan)
    static = np.zeros((log_e.size, log_k.size))
    for i, le in enumerate(log_e):
        for j, lk in enumerate(log_k):
            dynamic[i, j], static[i, j] = indicators(affine, margin, lk, le)
    return log_k, log_e, dynamic, static


def indicators(affine, margin, log_k: float, log_e: float) -> tuple[float, float]:
    point = spectrum(affine, 10.0 ** log_k, 10.0 ** log_e)
    index = point.least_damped(margin)
    excess = math.nan if index is None else margin.excess(complex(point.values[index]))
    return excess, float(np.sign(np.prod(point.values).real))


def refine_on_edge(function, a: np.ndarray, b: np.ndarray, fa: float, fb: float,
                    iterations: int = 80) -> np.ndarray:
    """A sign change of ``function`` on the segment a-b (Illinois regula falsi)."""
    lo, hi, f_lo, f_hi = 0.0, 1.0, fa, fb
    side = 0
    s = 0.5
    for _ in range(iterations):
        s = (lo * f_hi - hi * f_lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
        if not lo < s < hi:
            s = 0.5 * (lo + hi)
        f_s = function(a + s * (b - a))
        if not math.isfinite(f_s):
            return a + s * (b - a)
        # lo, hi lie in [0, 1], where adjacent floats are <= 1.1e-16 apart: a bracket of
        # 1e-14 (~90 ulp at 1) is one rounding can reach, and the loop ends after
        # ``iterations`` steps in any case, with the best point (never a failure).
        if f_s == 0.0 or hi - lo < 1e-14:
            break
        if (f_s > 0.0) == (f_hi > 0.0):
            hi, f_hi = s, f_s
            if side == 1:
                f_lo *= 0.5
            side = 1
        else:
            lo, f_lo = s, f_s
            if side == -1:
                f_hi *= 0.5
            side = -1
    return a + s * (b - a)


def seed_edges(log_k, log_e, values):
    """Grid edges (a, b, f(a), f(b)) whose end values have opposite signs."""
    edges = []
    for i in range(log_e.size):
        for j in range(log_k.size):
            for di, dj in ((0, 1), (1, 0)):
                ii, jj = i + di, j + dj
                if ii >= log_e.size or jj >= log_k.size:
                    continue
                fa, fb = values[i, j], values[ii, jj]
                if math.isfinite(fa) and math.isfinite(fb) and fa * fb < 0.0:
                    edges.append((np.array([log_k[j], log_e[i]]),
                                  np.array([log_k[jj], log_e[ii]]), fa, fb))
    return edges


def covered(x, eigenvalue, traced, tolerance: float) -> bool:
    """Whether a seed lies on a traced branch (near a segment, same eigenvalue)."""
    for nodes in traced:
        if len(nodes) == 0:
            continue
        xs = np.array([n.x for n in nodes])
        if len(nodes) == 1:
            distance = np.linalg.norm(xs - x, axis=1)
        else:
            a, b = xs[:-1], xs[1:]
            ab = b - a
            length_sq = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
            s = np.clip(np.einsum("ij,ij->i", x - a, ab) / length_sq, 0.0, 1.0)
            distance = np.linalg.norm(a + s[:, None] * ab - x, axis=1)
        nearest = int(np.argmin(distance))
        if distance[nearest] < tolerance:
            value = nodes[min(nearest, len(nodes) - 1)].eigenvalue
            if abs(value - eigenvalue) <= 0.05 * abs(eigenvalue) + 0.05:
                return True
    return False
