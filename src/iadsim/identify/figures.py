"""The figure of ``iadsim identify --figure``: per measured column, the measured and the
fitted history over time with the residuals beneath; one column of panels per data file.

Plotting functions take an ``ax`` and return it (no pyplot state); :func:`save_fit_figure`
uses the Agg canvas directly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from iadsim.identify.output import measured_columns, units

#: Size of one record's panels for one column [in]: width, height (history + residual).
PANEL_IN = (4.6, 2.9)


def plot_fit(ax, time_s, measured, fitted, column: str):
    """Measured samples (dots) and the fitted history (line) of one column."""
    ax.plot(time_s, measured, ".", ms=2.5, color="0.45", label="measured")
    ax.plot(time_s, fitted, "-", lw=1.2, color="tab:blue", label="fitted")
    ax.set_ylabel(f"{column}\n[{units(column)}]", fontsize=8)
    ax.tick_params(labelsize=7, labelbottom=False)
    ax.grid(alpha=0.3)
    return ax


def plot_residual(ax, time_s, residual, sigma, column: str):
    """Residuals (measured - fitted) of one column, with the +-2 sigma band of the noise
    the fit used where it is known."""
    band = 2.0 * np.broadcast_to(np.asarray(sigma, dtype=float), np.shape(time_s))
    if np.all(np.isfinite(band)):
        ax.fill_between(time_s, -band, band, color="tab:orange", alpha=0.2, lw=0,
                        label=r"$\pm 2\sigma$")
    ax.axhline(0.0, color="0.3", lw=0.6)
    ax.plot(time_s, residual, ".", ms=2.0, color="tab:red")
    ax.set_ylabel(f"residual\n[{units(column)}]", fontsize=7)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)
    return ax


def save_fit_figure(path: Path | str, result, title: str = "") -> Path:
    """Write the figure of ``result`` (an :class:`~iadsim.identify.IdentificationResult`)
    to ``path`` (PNG, PDF or SVG by its suffix)."""
    path = Path(path)
    columns = measured_columns(result)
    records = result.records
    figure = Figure(figsize=(PANEL_IN[0] * len(records) + 0.6,
                             PANEL_IN[1] * len(columns) + 0.8))
    FigureCanvasAgg(figure)
    grid = figure.add_gridspec(2 * len(columns), len(records),
                               height_ratios=[3.0, 1.3] * len(columns))
    for j, record in enumerate(records):
        first = last = None
        for i, column in enumerate(columns):
            top = figure.add_subplot(grid[2 * i, j], sharex=first)
            first = first or top
            bottom = figure.add_subplot(grid[2 * i + 1, j], sharex=first)
            if column not in record.measured:
                for ax in (top, bottom):
                    ax.set_axis_off()
                top.text(0.5, 0.5, f"{column}: not measured", ha="center", va="center",
                         transform=top.transAxes, fontsize=8, color="0.4")
                continue
            plot_fit(top, record.time_s, record.measured[column], record.fitted[column],
                     column)
            plot_residual(bottom, record.time_s, record.residual(column),
                          record.sigma.get(column, np.nan), column)
            last = bottom
            if i == 0:
                top.set_title(Path(record.name).name, fontsize=9)
                top.legend(loc="best", fontsize=7)
                if bottom.get_legend_handles_labels()[0]:
                    bottom.legend(loc="upper right", fontsize=6)
        if last is not None:
            last.set_xlabel("time [s]", fontsize=8)
    if title:
        figure.suptitle(title, fontsize=9)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    return path
