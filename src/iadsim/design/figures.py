"""The boundary figure of ``iadsim design``: boundaries over a sweep map.

Plotting functions take an ``ax`` and return it (no pyplot state); :func:`save_figure` uses
the Agg canvas directly.
"""

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import SymLogNorm
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from iadsim.design.output import map_values


def _segments(branch):
    """Runs of consecutive on-boundary points of a branch."""
    run = []
    for point in branch.points:
        if point.on_boundary:
            run.append(point)
        elif run:
            yield run
            run = []
    if run:
        yield run


def plot_boundaries(ax, boundaries, labels=True):
    """Draw each boundary (dynamic solid, static dashed) in the (kappa_hat, eta_hat) plane."""
    colours = {"dynamic": "black", "static": "tab:red"}
    styles = {"dynamic": "-", "static": "--"}
    seen = set()
    for boundary in boundaries:
        for branch in boundary.branches:
            for run in _segments(branch):
                key = (branch.kind, boundary.reference)
                label = None
                if labels and key not in seen:
                    name = (boundary.margin.label if branch.kind == "dynamic"
                            else "real root = 0")
                    label = f"{branch.kind}: {name}" + (
                        f" ({boundary.reference})" if len(boundaries) > 1 else "")
                    seen.add(key)
                ax.plot([p.kappa_hat for p in run], [p.eta_hat for p in run],
                        styles[branch.kind], color=colours[branch.kind], lw=1.6, label=label)
    box = boundaries[0].box
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(*box.kappa_hat)
    ax.set_ylim(*box.eta_hat)
    ax.set_xlabel(r"$\hat\kappa$")
    ax.set_ylabel(r"$\hat\eta$")
    if seen:
        ax.legend(loc="best", fontsize=8)
    return ax


def plot_map(ax, kappa_hat, eta_hat, values, label: str):
    """A sweep map (eta_hat rows x kappa_hat columns) of B, diverging about 0 on a
    symmetric-log scale (linear within 0.01 1/s), so the sign change near B = 0 shows."""
    finite = np.abs(values[np.isfinite(values)])
    limit = max(float(np.percentile(finite, 98)) if finite.size else 1.0, 0.02)
    norm = SymLogNorm(linthresh=0.01, vmin=-limit, vmax=limit)
    mesh = ax.pcolormesh(kappa_hat, eta_hat, values, cmap="RdBu_r", norm=norm,
                         shading="nearest")
    ax.figure.colorbar(mesh, ax=ax, label=label)
    return ax


def save_figure(path, boundaries, dataset=None, title: str = ""):
    """Write the boundaries (over the sweep map when ``dataset`` is given) to ``path``."""
    figure = Figure(figsize=(7.0, 4.8))
    FigureCanvasAgg(figure)
    ax = figure.add_subplot(1, 1, 1)
    if dataset is not None:
        k, e, values, name = map_values(dataset)
        plot_map(ax, k, e, values, f"{name} [1/s]")
    plot_boundaries(ax, boundaries)
    if title:
        ax.set_title(title, fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    return path


def plot_amplitude(ax, kappa_hat, eta_hat, amplitude_deg, title: str = "", limits=None,
                   missing: str = "no oscillation / no data"):
    """A map of settled limit-cycle amplitudes [deg] (eta_hat rows x kappa_hat columns):
    0 (the trim is stable: the motion decays) in white, +inf (grows beyond the scan) in
    black, NaN (``missing``) in grey; ``limits``: (vmin, vmax) of the colour scale."""
    values = np.asarray(amplitude_deg, dtype=float)
    shown = np.where(np.isfinite(values) & (values > 0.0), values, np.nan)
    ax.set_facecolor("0.8")
    ax.pcolormesh(kappa_hat, eta_hat, np.where(values == 0.0, 1.0, np.nan), cmap="Greys",
                  vmin=0.0, vmax=10.0, shading="nearest")
    ax.pcolormesh(kappa_hat, eta_hat, np.where(np.isposinf(values), 1.0, np.nan),
                  cmap="Greys", vmin=0.0, vmax=1.0, shading="nearest")
    vmin, vmax = limits if limits is not None else (None, None)
    mesh = ax.pcolormesh(kappa_hat, eta_hat, shown, cmap="viridis", shading="nearest",
                         vmin=vmin, vmax=vmax)
    ax.figure.colorbar(mesh, ax=ax, label="limit-cycle amplitude [deg]")
    handles = [Patch(facecolor=colour, edgecolor="0.5", label=label) for colour, label, shown
               in (("0.97", "decays (stable trim)", (values == 0.0).any()),
                   ("black", "grows beyond the scan", np.isposinf(values).any()),
                   ("0.8", missing, np.isnan(values).any())) if shown]
    if handles:
        ax.legend(handles=handles, loc="lower right", fontsize=7, framealpha=0.9)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\hat\kappa$")
    ax.set_ylabel(r"$\hat\eta$")
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def save_amplitude_maps(path, panels: dict, suptitle: str = "", missing: dict | None = None):
    """Write one amplitude map per entry {title: (kappa_hat, eta_hat, amplitude_deg)}, on
    one colour scale; ``missing`` {title: what a NaN cell means there}."""
    figure = Figure(figsize=(6.0 * len(panels), 4.8))
    FigureCanvasAgg(figure)
    shown = np.concatenate([np.ravel(v) for _, _, v in panels.values()])
    shown = shown[np.isfinite(shown) & (shown > 0.0)]
    limits = (float(shown.min()), float(shown.max())) if shown.size else None
    for i, (title, (k, e, values)) in enumerate(panels.items()):
        plot_amplitude(figure.add_subplot(1, len(panels), i + 1), k, e, values, title,
                       limits, (missing or {}).get(title, "no oscillation / no data"))
    if suptitle:
        figure.suptitle(suptitle, fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    return path
