"""``iadsim simulate``: one case, written to CSV or NetCDF, with a one-line summary."""

from pathlib import Path

from iadsim import io
from iadsim.cli.common import add_run_arguments, run_config_from_args
from iadsim.simulate import simulate


def register(commands) -> None:
    parser = commands.add_parser("simulate", help="simulate one case",
                                 description="Simulate one case and write its time series.")
    add_run_arguments(parser)
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="output file: .csv (one row per time) or .nc (NetCDF)")
    parser.set_defaults(handler=run)


def run(args) -> int:
    io._check_suffix(args.output)
    run_config = run_config_from_args(args)
    trajectory = simulate(run_config.vehicle, run_config.environment, run_config.case,
                          run_config.solver)
    path = io.write_trajectory(trajectory, args.output, run_config.to_toml())
    print(f"{trajectory.summary()}  [kappa_hat {run_config.kappa_hat:.4g}, eta_hat "
          f"{run_config.eta_hat:.4g}] -> {path}")
    return 0 if trajectory.ok else 1
