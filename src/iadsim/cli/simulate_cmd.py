"""``iadsim simulate``: one case, written to CSV or NetCDF, with a one-line summary."""

from pathlib import Path

from iadsim import config, io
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
                        help="output file: .csv (one row per time) or .nc (NetCDF)")
    parser.set_defaults(handler=run)


def run(args) -> int:
    io.check_output_suffix(args.output)
    if args.from_output is not None:
        if args.config is not None:
            raise InputError("--from", "not be combined with a CONFIG file", str(args.config))
        run_config = config.from_dict(io.recorded_config(args.from_output))
    else:
        run_config = run_config_from_args(args)
    trajectory = simulate(run_config.vehicle, run_config.environment, run_config.case,
                          run_config.solver)
    path = io.write_trajectory(trajectory, args.output, run_config.to_toml())
    print(f"{trajectory.summary()}  [kappa_hat {run_config.kappa_hat:.4g}, eta_hat "
          f"{run_config.eta_hat:.4g}] -> {path}")
    return 0 if trajectory.ok else 1
