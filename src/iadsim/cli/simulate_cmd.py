"""``iadsim simulate``: one case, written to CSV or NetCDF with the envelope's growth rate
(in the NetCDF file, or ``NAME.growth.csv`` beside the CSV), and a one-line summary.

A 3-D run (``case.motion = "3d"``) writes its own series (:mod:`iadsim.io`) and no growth
rate (the envelope fit reads a planar alpha through zero), and adds a line with its final
total angle of attack, sideslip and roll rate."""

from pathlib import Path

import numpy as np

from iadsim import config, io
from iadsim.analysis.growth import envelope_growth
from iadsim.cli.common import add_run_arguments, run_config_from_args
from iadsim.errors import InputError
from iadsim.simulate import simulate


def register(commands) -> None:
    parser = commands.add_parser("simulate", help="simulate one case",
                                 description="Simulate one case and write its time series.")
    add_run_arguments(parser)
    parser.add_argument("--from", dest="from_output", type=Path, metavar="OUTPUT",
                        help="rerun the case recorded in an iadsim .csv/.nc output file")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="output file: .csv (one row per time; the growth rate per "
                        "two-cycle window in NAME.growth.csv beside it) or .nc (NetCDF, both)")
    parser.add_argument("--figure", type=Path, metavar="OUT.png",
                        help="also draw the run: alpha, alpha' and Delta theta against time "
                        "(planar); the alpha-beta rosette in the non-rolling frame, alpha_T "
                        "and the bend against time (3-D)")
    parser.set_defaults(handler=run)


def run(args) -> int:
    io.check_output_suffix(args.output)
    _check_figure_suffix(args.figure)
    if args.from_output is not None:
        if args.config is not None:
            raise InputError("--from", "not be combined with a CONFIG file", str(args.config))
        run_config = config.from_dict(io.recorded_config(args.from_output))
    else:
        run_config = run_config_from_args(args)
    trajectory = simulate(run_config.vehicle, run_config.environment, run_config.case,
                          run_config.solver)
    growth = envelope_growth(trajectory.time_s, trajectory["alpha_deg"]) \
        if trajectory.time_s.size >= 3 and not trajectory.three_d else None
    path = io.write_trajectory(trajectory, args.output, run_config.to_toml(), growth)
    print(f"{trajectory.summary()}  [kappa_hat {run_config.kappa_hat:.4g}, eta_hat "
          f"{run_config.eta_hat:.4g}] -> {path}")
    if trajectory.three_d and trajectory.time_s.size:
        print(f"  {_three_d_line(trajectory)}")
    if growth is not None:
        print(f"  {_growth_line(growth)}"
              + (f" -> {io.growth_csv_path(path)}" if path.suffix == ".csv" else ""))
    if args.figure is not None and trajectory.time_s.size:
        print(f"figure: {_draw(trajectory, run_config, args.figure)}")
    return 0 if trajectory.ok else 1


#: Figure formats of ``--figure`` (matplotlib's writers for them).
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def _check_figure_suffix(path) -> None:
    if path is not None and path.suffix not in FIGURE_SUFFIXES:
        raise InputError("--figure", f"end in {', '.join(FIGURE_SUFFIXES)}", str(path))


def _draw(trajectory, run_config, path: Path) -> Path:
    """The run's figure: :func:`iadsim.reproduce.figures.motion_3d` for a 3-D run,
    :func:`~iadsim.reproduce.figures.time_history` for a planar one."""
    from iadsim import plotting3d
    from iadsim.analysis.regime3d import classify_trajectory_3d
    from iadsim.reproduce import figures  # matplotlib: see iadsim.cli

    if not trajectory.three_d:
        return figures.time_history(trajectory, trajectory.case_name, path)
    title = plotting3d.title_3d(trajectory, run_config.kappa_hat, run_config.eta_hat,
                                classify_trajectory_3d(trajectory).regime)
    return figures.motion_3d(trajectory, title, run_config.case.max_abs_alpha_deg, path)


def _three_d_line(trajectory) -> str:
    """The end of a 3-D run in one line: total angle of attack, sideslip, rates, bend."""
    end = {name: float(trajectory[name][-1]) for name in (
        "total_alpha_deg", "beta_deg", "p_rate_deg_s", "bend_deg")}
    return (f"3-D at the end: total alpha {end['total_alpha_deg']:.3f} deg (largest "
            f"{float(np.max(trajectory['total_alpha_deg'])):.3f}), beta "
            f"{end['beta_deg']:+.3f} deg, roll rate {end['p_rate_deg_s']:+.3f} deg/s, bend "
            f"{end['bend_deg']:.3f} deg")


def _growth_line(growth) -> str:
    """The envelope's growth rate in one line."""
    if not growth.reasons:
        return f"envelope growth rate: no window ({growth.record_reason})"
    count = len(growth.reasons)
    line = (f"envelope growth rate: {count - growth.unfitted_count} of {count} two-cycle "
            f"windows fitted")
    if growth.stop_reason:
        return f"{line}; last window: {growth.stop_reason}"
    return (f"{line}; sigma {growth.at_stop_per_s:+.4g} 1/s at t = "
            f"{growth.window_time_s[-1]:.2f} s (range {growth.extreme(np.min):+.4g} .. "
            f"{growth.extreme(np.max):+.4g})")
