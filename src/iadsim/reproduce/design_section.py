"""The ``reproduce`` report's design section: the Fig 6 B = 0 line by continuation, drawn
on the fitted map, with its largest distance from the map's own sign change in cells."""

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from iadsim import presets
from iadsim.design.continuation import Box, trace_boundaries
from iadsim.design.figures import plot_boundaries, plot_map
from iadsim.design.references import trim_reference
from iadsim.reproduce import figures
from iadsim.reproduce.report import Section


def row_sign_changes(log_kappa: np.ndarray, values: np.ndarray, usable: np.ndarray) -> list:
    """(j, log10 kappa_hat) of each sign change between adjacent usable cells of one row,
    the crossing linearly interpolated in log10 kappa_hat."""
    out = []
    for j in range(values.size - 1):
        a, b = values[j], values[j + 1]
        if usable[j] and usable[j + 1] and np.isfinite(a) and np.isfinite(b) and a * b < 0:
            out.append((j, log_kappa[j] + (log_kappa[j + 1] - log_kappa[j]) * a / (a - b)))
    return out


def curve_crossings(points, eta_hat: float) -> list:
    """log10 kappa_hat where the polyline of each branch crosses the row eta = ``eta_hat``."""
    out = []
    branches = {}
    for p in points:
        branches.setdefault(p.branch, []).append(p)
    target = math.log10(eta_hat)
    for run in branches.values():
        xs = np.log10([p.kappa_hat for p in run])
        ys = np.log10([p.eta_hat for p in run])
        for i in range(len(run) - 1):
            lo, hi = sorted((ys[i], ys[i + 1]))
            if lo <= target <= hi and hi > lo:
                s = (target - ys[i]) / (ys[i + 1] - ys[i])
                out.append(float(xs[i] + s * (xs[i + 1] - xs[i])))
    return out


def distance_in_cells(points, kappa_hat, eta_hat, values, usable) -> tuple[float, int]:
    """Largest distance (in kappa_hat cells) from each row's sign change to the nearest
    crossing of the curve in that row; and the number of sign changes compared."""
    log_k = np.log10(kappa_hat)
    cell = float(np.mean(np.diff(log_k)))
    worst, count = 0.0, 0
    for i, eta in enumerate(eta_hat):
        changes = row_sign_changes(log_k, values[i], usable[i])
        if not changes:
            continue
        crossings = curve_crossings(points, float(eta))
        for _, x in changes:
            count += 1
            nearest = min((abs(c - x) for c in crossings), default=math.inf)
            worst = max(worst, nearest / cell)
    return worst, count


#: The PNG text entry holding the section's paragraph (beside the inputs digest).
TEXT_KEY = "iadsim-section-text"


def fig6_section(root, maps):
    """Section and figure (``design_fig06.png`` under ``root``) from the reproduction's
    :class:`iadsim.reproduce.claims.Maps`.

    The continuation and the figure are made again only when the map, the package source
    or matplotlib changed: the PNG carries the digest of its inputs and the section's
    paragraph (:mod:`iadsim.reproduce.figures`), so a rerun on finished sweeps reads both
    back (about 3 s saved)."""
    path = Path(root) / "design_fig06.png"
    k, e = np.asarray(maps.kappa_hat), np.asarray(maps.eta_hat)
    fitted = np.where(maps.cv_accepted, maps.cv_fit_b, np.nan)
    key = figures.inputs_digest("fig6_section", [k, e, fitted, maps.cv_accepted])
    text = _stored_text(path, key)
    if text is None:
        text = _draw_fig6_boundary(path, k, e, fitted, maps.cv_accepted, key)
    return Section("Design: the Fig 6 B = 0 line by continuation", [text], [],
                   [(path.name, "Fitted B of Fig 6 (masked where the fit is not "
                     "accepted) with the continued B = 0 line (black).")])


def _stored_text(path: Path, key: str | None) -> str | None:
    """The paragraph stored in ``path`` when it was drawn from inputs with digest ``key``."""
    entries = figures.png_text(path) if key is not None else {}
    return entries.get(TEXT_KEY) if entries.get(figures.INPUTS_KEY) == key else None


def _draw_fig6_boundary(path: Path, k, e, fitted, accepted, key: str | None) -> str:
    """Trace the B = 0 line, draw it on the fitted map into ``path``; the paragraph."""
    scenario = presets.paper_scenario("constant-velocity", 1.0, 1.0, "neutral")
    trim = trim_reference(scenario.vehicle, scenario.environment, scenario.case)
    boundary = trace_boundaries(trim, box=Box((float(k[0]), float(k[-1])),
                                              (float(e[0]), float(e[-1]))),
                                kinds=("dynamic",))
    points = boundary.points
    worst, count = distance_in_cells(points, k, e, fitted, accepted)
    text = (f"The B = 0 line of Fig 6 traced by pseudo-arclength continuation of the "
            f"linearised least-damped mode (iadsim design boundary): {len(points)} points on "
            f"{len(boundary.branches)} branch(es), largest |B| on them "
            f"{max(abs(p.decay_per_s) for p in points):.1e} 1/s. Compared "
            f"with the {count} sign changes of the fitted map between accepted cells, row by "
            f"row, the largest distance is {worst:.2f} kappa_hat cells." if count else
            "No sign change between accepted cells of the fitted map to compare with.")
    figure = Figure(figsize=(7.0, 4.8))
    FigureCanvasAgg(figure)
    ax = figure.add_subplot(1, 1, 1)
    plot_map(ax, k, e, fitted, "fitted B [1/s]")
    plot_boundaries(ax, [boundary])
    ax.set_title("Fig 6: fitted B with the B = 0 line by continuation", fontsize=9)
    figure.tight_layout()
    metadata = {figures.INPUTS_KEY: key, TEXT_KEY: text} if key else None
    figure.savefig(path, dpi=120, metadata=metadata)
    return text
