"""Figures of a 3-D run (:mod:`iadsim.dynamics3d`): the alpha-beta rosette in the
non-rolling frame and the total angle of attack against time.  As in
:mod:`iadsim.plotting`, every function draws on the ``ax`` it is given and returns it.

Each curve carries a ``gid`` (:data:`GIDS`) so that a test or a caller can find it on the
Axes and compare its data with the trajectory's series.
"""

import numpy as np

from iadsim.constants import DEG

#: gid of each curve drawn here -> what it shows.
GIDS = {
    "rosette": "aeroshell (beta_nr, alpha_nr) [deg]",
    "rosette-iad": "IAD (beta', alpha') in the aeroshell's non-rolling frame [deg]",
    "rosette-start": "first sample of the aeroshell rosette",
    "rosette-end": "last sample of the aeroshell rosette",
    "stop-circle": "total angle of attack at which the case stops [deg]",
    "total-alpha": "aeroshell total angle of attack [deg]",
    "total-alpha-iad": "IAD total angle of attack [deg]",
    "stop-line": "the stop angle on the alpha_T(t) panel [deg]",
    "stop-note": "text naming a stop angle too large to draw (not a line)",
    "bend": "angle between the two bodies' axes [deg]",
    "twist": "relative twist [deg]",
}


def iad_non_rolling_deg(trajectory) -> tuple[np.ndarray, np.ndarray]:
    """(beta', alpha') of the IAD in the aeroshell's non-rolling frame [deg].

    Notes
    -----
    The IAD's velocity components (u', v', w') are rebuilt from its body angles,
    u' = V cos(beta') cos(alpha'), v' = V sin(beta'), w' = V cos(beta') sin(alpha'), and
    their transverse part (v', w') is rotated by phi_nr - phi_x (the non-rolling frame's
    roll angle less the hinge twist), the rotation :mod:`iadsim.outputs3d` applies to the
    aeroshell's (v, w) with phi_nr alone.  About a shared axis (no bend) this is exact,
    and the IAD's point then lies on the aeroshell's; with a bend the two points differ by
    the bend vector (Delta psi, Delta theta), to first order in the angles.
    """
    alpha = np.asarray(trajectory["alpha_iad_deg"]) * DEG
    beta = np.asarray(trajectory["beta_iad_deg"]) * DEG
    roll = np.asarray(trajectory["roll_nr_rad"]) - np.asarray(trajectory["twist_rad"])
    u = np.cos(beta) * np.cos(alpha)
    v, w = np.sin(beta), np.cos(beta) * np.sin(alpha)
    v_nr = v * np.cos(roll) - w * np.sin(roll)
    w_nr = v * np.sin(roll) + w * np.cos(roll)
    return np.arcsin(np.clip(v_nr, -1.0, 1.0)) / DEG, np.arctan2(w_nr, u) / DEG


#: A stop angle beyond this multiple of the largest plotted angle is named, not drawn (it
#: would shrink the motion to a dot).
STOP_DRAWN_WITHIN = 2.0


def _in_view(stop_angle_deg, angles_deg, ax) -> bool:
    """Whether to draw the stop angle; when it is far outside ``angles_deg``, a note on
    ``ax`` names it instead."""
    if stop_angle_deg is None:
        return False
    largest = float(np.max(np.abs(angles_deg))) if np.size(angles_deg) else 0.0
    if stop_angle_deg <= STOP_DRAWN_WITHIN * largest:
        return True
    ax.text(0.02, 0.02, f"stop angle {stop_angle_deg:g} deg (off scale)", fontsize="small",
            color="0.4", transform=ax.transAxes, gid="stop-note")
    return False


def rosette(ax, trajectory, stop_angle_deg=None, iad=False, title=""):
    """alpha_nr against beta_nr of the aeroshell (the epicyclic rosette), equal axes, the
    start (circle) and end (square) marked; a light circle at ``stop_angle_deg`` (the
    case's total-alpha stop, None: none) and, with ``iad``, the IAD's angles in the same
    frame (:func:`iad_non_rolling_deg`)."""
    beta, alpha = trajectory["beta_nr_deg"], trajectory["alpha_nr_deg"]
    radius = np.hypot(beta, alpha)
    if iad:
        beta_iad, alpha_iad = iad_non_rolling_deg(trajectory)
        ax.plot(beta_iad, alpha_iad, color="C1", lw=0.8, ls="--", alpha=0.8,
                label="IAD", gid="rosette-iad")
        radius = np.concatenate([radius, np.hypot(beta_iad, alpha_iad)])
    ax.plot(beta, alpha, color="C0", lw=1.0, label="aeroshell", gid="rosette")
    if beta.size:
        ax.plot(beta[:1], alpha[:1], "o", color="C2", ms=6, label="start",
                gid="rosette-start")
        ax.plot(beta[-1:], alpha[-1:], "s", color="C3", ms=6, label="end",
                gid="rosette-end")
    if _in_view(stop_angle_deg, radius, ax):
        angle = np.linspace(0.0, 2.0 * np.pi, 361)
        ax.plot(stop_angle_deg * np.cos(angle), stop_angle_deg * np.sin(angle), color="0.75",
                lw=0.8, ls=":", label=f"stop at {stop_angle_deg:g} deg", gid="stop-circle")
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.axvline(0.0, color="0.6", lw=0.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("sideslip $\\beta_{nr}$ [deg]")
    ax.set_ylabel("angle of attack $\\alpha_{nr}$ [deg]")
    ax.legend(fontsize="small", loc="best")
    ax.set_title(title)
    return ax


def total_alpha_history(ax, trajectory, stop_angle_deg=None, title=""):
    """The total angle of attack of the aeroshell (solid) and the IAD (dashed) against time,
    with the stop angle as a light line (None: none)."""
    ax.plot(trajectory.time_s, trajectory["total_alpha_deg"], lw=1.2,
            label="aeroshell $\\alpha_T$", gid="total-alpha")
    ax.plot(trajectory.time_s, trajectory["total_alpha_iad_deg"], lw=1.0, ls="--",
            label="IAD $\\alpha_T'$", gid="total-alpha-iad")
    both = np.concatenate([trajectory["total_alpha_deg"], trajectory["total_alpha_iad_deg"]])
    if _in_view(stop_angle_deg, both, ax):
        ax.axhline(stop_angle_deg, color="0.75", lw=0.8, ls=":",
                   label=f"stop at {stop_angle_deg:g} deg", gid="stop-line")
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("total angle of attack [deg]")
    ax.legend(fontsize="small")
    ax.set_title(title)
    return ax


def bend_history(ax, trajectory):
    """The bend (angle between the bodies' axes) against time, and the twist when it is
    not identically zero (a free twist)."""
    ax.plot(trajectory.time_s, trajectory["bend_deg"], color="C2", lw=1.0, label="bend",
            gid="bend")
    twist = trajectory["twist_deg"]
    if np.any(twist != 0.0):
        ax.plot(trajectory.time_s, twist, color="C4", lw=0.9, ls="--", label="twist",
                gid="twist")
        ax.legend(fontsize="small")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("bend [deg]")
    return ax


def title_3d(trajectory, kappa_hat=None, eta_hat=None, regime=None) -> str:
    """'NAME, kappa_hat K, eta_hat E, p0 P deg/s, REGIME' (the hats and the regime where
    known)."""
    parts = [trajectory.case_name]
    if kappa_hat is not None and eta_hat is not None:
        parts.append(f"$\\hat\\kappa$ {kappa_hat:.4g}, $\\hat\\eta$ {eta_hat:.4g}")
    if trajectory.time_s.size:
        parts.append(f"$p_0$ {float(trajectory['p_rate_deg_s'][0]):.4g} deg/s")
    if regime:
        parts.append(regime)
    return ", ".join(parts)


def curve(ax, gid: str):
    """The line with ``gid`` on ``ax`` (its x and y data as arrays); None when absent."""
    for line in ax.get_lines():
        if line.get_gid() == gid:
            return np.asarray(line.get_xdata(), dtype=float), np.asarray(
                line.get_ydata(), dtype=float)
    return None
