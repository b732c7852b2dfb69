"""The README's limit-cycle figures from examples/limit-cycle.toml (illustrative vehicle).

    python examples/limit_cycle_figures.py [OUT_DIR]    (default examples/)

Writes limit-cycle-map.png (the predicted settled amplitude over kappa_hat x eta_hat, no
integration, the example's interface marked) and limit-cycle-history.png (the simulated
alpha(t) of the example, from 1 deg, with the predicted amplitude).
"""

import math
import sys
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from iadsim import config
from iadsim.analysis.modes import trim_state
from iadsim.design.figures import plot_amplitude
from iadsim.design.limit_cycle import aero_of, damping_affine, limit_cycles
from iadsim.design.limit_cycle_map import predicted_map
from iadsim.simulate import simulate

HERE = Path(__file__).resolve().parent


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    run = config.load(HERE / "limit-cycle.toml")
    state = trim_state(run.environment, run.case)
    kappa = np.logspace(-3, 3, 48)
    eta = np.logspace(np.log10(0.05), np.log10(5.0), 48)
    amplitudes = predicted_map(run.vehicle, run.environment, run.case, state, kappa, eta)
    answer = limit_cycles(damping_affine(run.vehicle, run.environment, run.case, state),
                          aero_of(run.vehicle))
    figure = Figure(figsize=(6.4, 4.8))
    FigureCanvasAgg(figure)
    ax = plot_amplitude(figure.add_subplot(1, 1, 1), kappa, eta,
                        amplitudes.settled_amplitude_deg,
                        "illustrative capsule C_mQ(alpha): predicted limit-cycle amplitude")
    ax.plot([run.kappa_hat], [run.eta_hat], "r+", ms=12, mew=2)
    figure.tight_layout()
    figure.savefig(out / "limit-cycle-map.png", dpi=110)

    trajectory = simulate(run.vehicle, run.environment, run.case, run.solver)
    alpha = np.degrees(np.arctan2(trajectory.states[1], trajectory.states[0]))
    figure = Figure(figsize=(7.0, 3.2))
    FigureCanvasAgg(figure)
    ax = figure.add_subplot(1, 1, 1)
    ax.plot(trajectory.time_s, alpha, lw=0.6, color="tab:blue", label="simulated alpha")
    stable = [c for c in answer.cycles if c.stable][0]
    amplitude = math.degrees(stable.amplitude_rad)
    for sign in (1.0, -1.0):
        ax.axhline(sign * amplitude, color="tab:red", ls="--", lw=1.0,
                   label=f"predicted amplitude {amplitude:.2f} deg" if sign > 0 else None)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\alpha$ [deg]")
    ax.set_title(f"kappa_hat {run.kappa_hat:g}, eta_hat {run.eta_hat:g}: from 1 deg to the "
                 "limit cycle", fontsize=9)
    ax.legend(loc="lower right", fontsize=8)
    figure.tight_layout()
    figure.savefig(out / "limit-cycle-history.png", dpi=110)
    peaks = np.abs(alpha[trajectory.time_s > trajectory.time_s[-1] - 20.0]).max()
    print(f"predicted {amplitude:.3f} deg, simulated max |alpha| over the last 20 s "
          f"{peaks:.3f} deg -> {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
