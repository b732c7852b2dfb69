"""Paper figures as PNG files, drawn with :mod:`iadsim.plotting`.

Each PNG carries, as a text entry (:data:`INPUTS_KEY`), the digest of what it was drawn
from: its data, its title, the package source and matplotlib's version.  A drawing
function whose files all hold the digest of its current arguments does not draw again, so
a rerun of ``iadsim reproduce`` on finished sweeps redraws only what changed.
"""

import contextvars
import functools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from iadsim import plotting, plotting3d, provenance  # noqa: E402

#: Print-legible defaults for every figure written here.
STYLE = {"font.size": 10, "axes.grid": True, "grid.alpha": 0.3, "savefig.dpi": 150,
         "figure.constrained_layout.use": True}
#: The PNG text entry holding the digest of a figure's inputs.
INPUTS_KEY = "iadsim-inputs"
#: The digest of the figure being drawn (written into its PNG files by :func:`_save`).
_drawing = contextvars.ContextVar("figure inputs", default=None)


def inputs_digest(name: str, inputs) -> str | None:
    """The digest of drawing ``name`` from ``inputs`` with this code, style and matplotlib
    (:func:`iadsim.provenance.inputs_digest`); None when an input has no stable digest (the
    figure is then always drawn)."""
    try:
        return provenance.inputs_digest(name, matplotlib.__version__, STYLE, inputs)
    except TypeError:
        return None


def png_text(path: Path) -> dict:
    """The text entries of the PNG at ``path``; empty when it is missing or unreadable."""
    try:
        with Image.open(path) as image:
            return dict(getattr(image, "text", {}))
    except OSError:  # missing, or not an image
        return {}


def drawn_from(path: Path) -> str | None:
    """The inputs digest stored in the PNG at ``path``; None when it is missing, unreadable
    or has none."""
    return png_text(path).get(INPUTS_KEY)


def _redrawn_when_changed(draw):
    """``draw(*inputs_and_paths)`` (its ``Path`` arguments are the files it writes), skipped
    when every one of its files holds the digest of its other arguments.  Returns the last
    path, as the drawing functions do."""
    @functools.wraps(draw)
    def wrapper(*args):
        paths = [a for a in args if isinstance(a, Path)]
        key = inputs_digest(draw.__qualname__, [a for a in args if not isinstance(a, Path)])
        if key is not None and all(drawn_from(path) == key for path in paths):
            return paths[-1]
        token = _drawing.set(key)
        try:
            return draw(*args)
        finally:
            _drawing.reset(token)
    return wrapper


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    key = _drawing.get()
    fig.savefig(path, metadata={INPUTS_KEY: key} if key else None)
    plt.close(fig)
    return path


@_redrawn_when_changed
def time_history(trajectory, title: str, path: Path) -> Path:
    """Figs 8-11: alpha, alpha' (top) and Delta theta (bottom) against time."""
    with plt.rc_context(STYLE):
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.5, 5.0), sharex=True)
        plotting.angle_history(top, trajectory, title)
        plotting.pitch_difference_history(bottom, trajectory)
        top.set_xlabel("")
        return _save(fig, path)


@_redrawn_when_changed
def motion_3d(trajectory, title: str, stop_angle_deg, path: Path) -> Path:
    """A 3-D run: the alpha-beta rosette in the non-rolling frame (left, the IAD dashed),
    alpha_T(t) of both bodies (right, top) and the bend (right, bottom)."""
    with plt.rc_context(STYLE):
        fig = plt.figure(figsize=(11.0, 5.0))
        grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.25))
        left = fig.add_subplot(grid[:, 0])
        top = fig.add_subplot(grid[0, 1])
        bottom = fig.add_subplot(grid[1, 1], sharex=top)
        plotting3d.rosette(left, trajectory, stop_angle_deg, iad=True,
                           title="non-rolling frame")
        plotting3d.total_alpha_history(top, trajectory, stop_angle_deg)
        plotting3d.bend_history(bottom, trajectory)
        top.set_xlabel("")
        fig.suptitle(title)
        return _save(fig, path)


@_redrawn_when_changed
def moment_breakdown(trajectory, title: str, path_components: Path, path_total: Path):
    """Fig 12a (components) and Fig 12b (total) about the aeroshell CM."""
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(6.5, 3.8))
        plotting.moment_components(ax, trajectory)
        ax.set_title(title + " — components")
        _save(fig, path_components)
        fig, ax = plt.subplots(figsize=(6.5, 3.2))
        plotting.moment_total(ax, trajectory)
        ax.set_title(title + " — total")
        return _save(fig, path_total)


@_redrawn_when_changed
def validation(trajectory, envelope, title: str, path: Path) -> Path:
    """Rigid-body validation: simulated alpha(t) against the closed-form envelope."""
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(6.5, 3.8))
        ax.plot(trajectory.time_s, trajectory["alpha_deg"], lw=0.9,
                label="simulated $\\alpha$ (locked hinge)")
        ax.plot(trajectory.time_s, envelope, "k--", lw=1.2, label="closed-form envelope")
        ax.plot(trajectory.time_s, -envelope, "k--", lw=1.2)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("angle of attack [deg]")
        ax.set_title(title)
        ax.legend(fontsize="small")
        return _save(fig, path)


@_redrawn_when_changed
def validation_curve(time_s, simulated_deg, closed_deg, title: str, path: Path) -> Path:
    """Rigid-body validation: simulated alpha(t) against a closed-form alpha(t)."""
    with plt.rc_context(STYLE):
        fig, (ax, lower) = plt.subplots(2, 1, figsize=(6.5, 4.8), sharex=True,
                                        gridspec_kw={"height_ratios": (3, 1)})
        ax.plot(time_s, simulated_deg, lw=1.6,
                label="simulated $\\alpha$ at the pair's CM (locked hinge)")
        ax.plot(time_s, closed_deg, "k--", lw=1.0, label="closed form (Bessel $J_0$, $Y_0$)")
        ax.set_ylabel("angle of attack [deg]")
        ax.set_title(title)
        ax.legend(fontsize="small")
        lower.plot(time_s, np.asarray(simulated_deg) - np.asarray(closed_deg), lw=0.9)
        lower.set_xlabel("time [s]")
        lower.set_ylabel("difference [deg]")
        return _save(fig, path)


@_redrawn_when_changed
def decay_maps(kappa_hat, eta_hat, fitted, accepted, linearised, path: Path) -> Path:
    """Fig 6: fitted B (accepted fits only) beside the linearised decay rate."""
    with plt.rc_context(STYLE):
        fig, (left, right) = plt.subplots(1, 2, figsize=(12.0, 4.8))
        plotting.decay_map(left, kappa_hat, eta_hat, fitted, accepted,
                           "eq-28 fit of $\\alpha(t)$, constant velocity, $C_{m_Q}=0$")
        plotting.decay_map(right, kappa_hat, eta_hat, linearised, None,
                           "linearised eigenvalue of the matching mode")
        return _save(fig, path)


@_redrawn_when_changed
def regime_maps(kappa_hat, eta_hat, maps: dict, path: Path) -> Path:
    """Fig 7a-c (or the gravity comparison): one regime map per entry of ``maps``."""
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, len(maps), figsize=(5.6 * len(maps), 4.8), squeeze=False)
        for ax, (title, regimes) in zip(axes[0], maps.items(), strict=True):
            plotting.regime_map(ax, kappa_hat, eta_hat, np.asarray(regimes), title)
        return _save(fig, path)
