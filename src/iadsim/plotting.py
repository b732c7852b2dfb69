"""Figures.  Every function draws on the ``ax`` it is given and returns it; nothing here
shows a window or writes a file."""

import numpy as np
from matplotlib import colors

#: Regime names and the colours of the regime maps (Fig 7).
REGIME_STYLE = {
    "stable": ("statically and dynamically stable", "#4c9a5b"),
    "limit-cycle": ("limit cycle (settled oscillation)", "#7b5ea7"),
    "coning": ("coning (settled total angle of attack, 3-D)", "#3a78b5"),
    "dynamically-unstable": ("statically stable, dynamically unstable", "#e0a030"),
    "divergent": ("divergent", "#b2413a"),
    "failed": ("not computed (solver failure)", "#9a9a9a"),
}


def _log_axes(ax, xlabel="non-dimensional stiffness $\\hat\\kappa$",
              ylabel="non-dimensional damping $\\hat\\eta$"):
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    return ax


def decay_map(ax, kappa_hat, eta_hat, decay_per_s, accepted=None, title="", levels=21):
    """Filled contours of B [1/s] over log kappa_hat x log eta_hat, the B = 0 line drawn and
    cells without an accepted fit masked (paper Fig 6).  ``decay_per_s`` is (eta, kappa)."""
    values = np.array(decay_per_s, dtype=float)
    if accepted is not None:
        values = np.where(np.asarray(accepted, dtype=bool), values, np.nan)
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        ax.text(0.5, 0.5, "no accepted fits", transform=ax.transAxes, ha="center")
        return _log_axes(ax)
    # Diverging colours centred on B = 0, each side stretched to its own extreme, so a small
    # positive (growing) region is as visible as the deeply damped one.
    low = min(float(finite.min()), -1e-9)
    high = max(float(finite.max()), 1e-9)
    norm = colors.TwoSlopeNorm(vmin=low, vcenter=0.0, vmax=high)
    steps = np.concatenate([np.linspace(low, 0.0, levels // 2 + 1)[:-1],
                            np.linspace(0.0, high, levels // 2 + 1)])
    grid_k, grid_e = np.meshgrid(kappa_hat, eta_hat)
    filled = ax.contourf(grid_k, grid_e, np.ma.masked_invalid(values), levels=steps,
                         cmap="RdBu_r", norm=norm)
    if finite.min() < 0.0 < finite.max():
        ax.contour(grid_k, grid_e, np.ma.masked_invalid(values), levels=[0.0], colors="k",
                   linewidths=1.5)
    colorbar = ax.figure.colorbar(filled, ax=ax, format="%.3g")
    colorbar.set_label("decay constant $B$ [1/s]  (B > 0 grows)")
    if accepted is not None and not np.all(accepted):
        masked = ~np.asarray(accepted, dtype=bool)
        ax.scatter(grid_k[masked], grid_e[masked], marker="x", s=12, c="0.4",
                   label="fit not accepted ($R^2 \\leq 0.99$)")
        ax.legend(loc="lower left", fontsize="small", framealpha=0.9)
    ax.set_title(title)
    return _log_axes(ax)


def regime_map(ax, kappa_hat, eta_hat, regimes, title=""):
    """Categorical map of free-flight regimes (paper Fig 7); ``regimes`` is (eta, kappa)."""
    names = list(REGIME_STYLE)
    codes = np.vectorize(lambda r: names.index(r) if r in names else names.index("failed"))(
        np.asarray(regimes, dtype=object))
    cmap = colors.ListedColormap([REGIME_STYLE[n][1] for n in names])
    edges_k, edges_e = _edges(np.asarray(kappa_hat)), _edges(np.asarray(eta_hat))
    ax.pcolormesh(edges_k, edges_e, codes, cmap=cmap, vmin=-0.5, vmax=len(names) - 0.5,
                  shading="flat")
    present = sorted(set(codes.ravel().tolist()))
    handles = [ax.fill_between([], [], color=REGIME_STYLE[names[c]][1],
                               label=REGIME_STYLE[names[c]][0]) for c in present]
    ax.legend(handles=handles, loc="upper left", fontsize="small", framealpha=0.9)
    ax.set_title(title)
    return _log_axes(ax)


def _edges(centres):
    """Cell edges for log-spaced centres."""
    if centres.size == 1:
        return np.array([centres[0] / 2, centres[0] * 2])
    logs = np.log10(centres)
    middle = (logs[1:] + logs[:-1]) / 2
    return 10 ** np.concatenate([[2 * logs[0] - middle[0]], middle, [2 * logs[-1] - middle[-1]]])


def angle_history(ax, trajectory, title=""):
    """alpha and alpha' of both bodies against time (paper Figs 8-11, upper panel)."""
    ax.plot(trajectory.time_s, trajectory["alpha_deg"], label="aeroshell $\\alpha$", lw=1.2)
    ax.plot(trajectory.time_s, trajectory["alpha_iad_deg"], label="IAD $\\alpha'$", lw=1.0,
            ls="--")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("angle of attack [deg]")
    ax.legend(fontsize="small")
    ax.set_title(title)
    return ax


def pitch_difference_history(ax, trajectory):
    """Delta theta = theta - theta' against time (paper Figs 8-11, lower panel)."""
    ax.plot(trajectory.time_s, trajectory["delta_theta_deg"], color="C2", lw=1.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("$\\Delta\\theta$ [deg]")
    return ax


MOMENT_TERMS = {
    "moment_aero_cm_nm": "aerodynamic (aeroshell)",
    "moment_interface_cm_nm": "interface $M_R$",
    "moment_iad_force_cm_nm": "IAD force through C",
}


def moment_components(ax, trajectory):
    """Moments about the aeroshell CM (paper Fig 12a)."""
    for name, label in MOMENT_TERMS.items():
        ax.plot(trajectory.time_s, trajectory[name] / 1e3, label=label, lw=1.1)
    if np.any(trajectory["moment_thrust_cm_nm"] != 0):
        ax.plot(trajectory.time_s, trajectory["moment_thrust_cm_nm"] / 1e3, label="thrust")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("moment about aeroshell CM [kN m]")
    ax.legend(fontsize="small")
    return ax


def moment_total(ax, trajectory):
    """Total moment about the aeroshell CM (paper Fig 12b)."""
    ax.plot(trajectory.time_s, trajectory["moment_total_cm_nm"] / 1e3, color="k", lw=1.2)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("total moment about aeroshell CM [kN m]")
    return ax
