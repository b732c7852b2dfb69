"""``iadsim sweep``: a grid of cases with the batched backend, to NetCDF (+ flat CSV).

The command parses a spec (a TOML file and/or flags), calls
:func:`iadsim.sweep.run.run_sweep`, shows a progress bar and prints a summary.  Rerunning
the same command after an interruption computes only the missing chunks.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from iadsim import config, paths, presets
from iadsim.aero.linear import CMQ_SETTINGS
from iadsim.backends import SOLVERS, BackendOptions
from iadsim.errors import InputError
from iadsim.sweep import dataset as sweep_dataset
from iadsim.sweep import spec as sweep_spec
from iadsim.sweep.store import default_directory

LOG_CHOICES = ("both", "kappa-hat", "eta-hat")


def register(commands) -> None:
    parser = commands.add_parser(
        "sweep", help="sweep a run configuration over any of its values (batched backend)",
        description="Compute a grid of cases of a run configuration (the TOML file 'iadsim "
                    "simulate' reads, with an optional [sweep] table; default: the paper "
                    "presets) over any of its values -- interface.kappa_hat, vehicle.iad."
                    "mass_kg, a geometry field, environment.scale_height_m, vehicle.cmq, ... "
                    "-- with the batched compiled backend; write an xarray dataset to NetCDF "
                    "and a flat CSV.  Rerun the same command to resume an interrupted sweep. "
                    "See docs/sweeps.md.")
    parser.add_argument("spec", nargs="?", type=Path, metavar="CONFIG",
                        help="run configuration TOML, optionally with [sweep] axes (flags "
                             "below override it)")
    parser.add_argument("--case", choices=presets.CASES,
                        help="paper case preset (with its environment) instead of the "
                             "config's case")
    parser.add_argument("--axis", action="append", default=[],
                        metavar="PATH=LO:HI:N[:log] | PATH=V1,V2,...",
                        help="an axis over a configuration path, e.g. "
                             "case.initial.alpha_deg=1:10:4 or vehicle.cmq=stable,neutral "
                             "(repeatable)")
    parser.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                        help="set a configuration value, e.g. vehicle.aeroshell.mass_kg=2500 "
                             "(repeatable)")
    parser.add_argument("--kappa-hat", metavar="LO:HI:N",
                        help="shorthand for --axis interface.kappa_hat=LO:HI:N")
    parser.add_argument("--eta-hat", metavar="LO:HI:N",
                        help="shorthand for --axis interface.eta_hat=LO:HI:N")
    parser.add_argument("--log", nargs="?", const="both", choices=LOG_CHOICES,
                        help="log-spaced hat axes (both unless one is named)")
    parser.add_argument("--cmq", choices=CMQ_SETTINGS + ("all",),
                        help="vehicle.cmq; 'all' sweeps the three settings")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="output NetCDF file (.nc); chunks are kept in OUTPUT.chunks/")
    parser.add_argument("--csv", type=Path,
                        help="flat CSV export (default: the output with .csv)")
    parser.add_argument("--no-csv", action="store_true", help="do not write the CSV")
    add_runner_arguments(parser)
    solver = parser.add_argument_group("solver")
    solver.add_argument("--solver", choices=SOLVERS, help="diffrax solver (default auto)")
    solver.add_argument("--rtol", type=float, help="relative tolerance (default 1e-6)")
    solver.add_argument("--samples-per-s", type=float, help="output rate (default 200 /s)")
    solver.add_argument("--chunk-size", type=int, help="cases per compiled batch (default 64)")
    parser.add_argument("--linear-only", action="store_true",
                        help="only the linearised modes at the trim (no integration)")
    parser.add_argument("--no-fit", action="store_true",
                        help="skip the eq-28 fits (regimes and linear modes are kept)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(handler=run)


def spec_from_args(args: argparse.Namespace):
    """The spec of a command line: the config file (if any) with the flags over it."""
    tables = config.read_toml(args.spec) if args.spec is not None else {}
    run_tables, sweep_table = sweep_spec.split_tables(tables)
    if args.spec is not None:
        run_tables = sweep_spec.absolute_files(run_tables, args.spec.resolve().parent)
    options = sweep_spec.options_from_table(sweep_table)
    if args.case:
        run_tables = config.merge(run_tables, {
            "case": {"preset": args.case},
            "environment": {"preset": presets.case_environment(args.case)}})
    axes = list(options["axes"])

    def put_axis(axis):
        axes[:] = [old for old in axes if old.path != axis.path] + [axis]

    log = args.log or ""
    for path, text, log_this in (
            ("interface.kappa_hat", args.kappa_hat, log in ("both", "kappa-hat")),
            ("interface.eta_hat", args.eta_hat, log in ("both", "eta-hat"))):
        if text is not None:
            put_axis(sweep_spec.parse_range(path, text, log_this,
                                            where=f"--{path.split('.')[1].replace('_', '-')}"))
    for text in args.axis:
        put_axis(sweep_spec.parse_axis(text))
    fixed = {}
    if args.cmq == "all":
        put_axis(sweep_spec.Axis("vehicle.cmq", CMQ_SETTINGS))
    elif args.cmq is not None:
        fixed["vehicle.cmq"] = args.cmq
    for item in args.set:
        path, sep, text = item.partition("=")
        if not sep or not path.strip():
            raise InputError("--set", "be PATH=VALUE", item)
        fixed[path.strip()] = sweep_spec.parse_value(text)
    known = paths.catalogue(paths.explicit_tables(run_tables))
    for path in fixed:
        paths.check_path(path, known, "--set")
    axes = [axis for axis in axes if axis.path not in fixed]
    swept = {axis.path for axis in axes}
    for axis_kind, other in ((paths.HAT_PATHS, paths.DIMENSIONAL_PATHS),
                             (paths.DIMENSIONAL_PATHS, paths.HAT_PATHS)):
        if swept & set(axis_kind) and "interface" in run_tables:  # axes override the file
            run_tables["interface"] = {key: value for key, value in
                                       run_tables["interface"].items()
                                       if f"interface.{key}" not in other}
    run_tables = config.merge(run_tables, paths.overlay(fixed))
    solver = dict(vars(options["solver"]))
    for key, value in (("solver", args.solver), ("rtol", args.rtol),
                       ("samples_per_s", args.samples_per_s)):
        if value is not None:
            solver[key] = value
    try:
        backend = BackendOptions(**solver)
    except InputError as error:
        raise error.within("solver") from None
    return sweep_spec.SweepSpec(
        config=run_tables, axes=tuple(axes), points=options["points"], solver=backend,
        chunk_size=args.chunk_size or options["chunk_size"],
        fit=(not args.no_fit) and options["fit"],
        linear_only=args.linear_only or options["linear_only"])


class _Progress:
    """tqdm bar over cases (done / total, rate, ETA), created at the first report."""

    def __init__(self, enabled: bool, unit: str = "case", desc: str = "sweep") -> None:
        self.enabled = enabled
        self.unit = unit
        self.desc = desc
        self.bar = None
        self.last = 0

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            self.bar = tqdm(total=total, initial=done, unit=self.unit, desc=self.desc,
                            file=sys.stderr, dynamic_ncols=True, smoothing=0.1)
            self.last = done
            return
        self.bar.update(done - self.last)
        self.last = done

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def add_runner_arguments(parser: argparse.ArgumentParser) -> None:
    """--workers, --scheduler, --local-cluster: where the chunks run (sweep and montecarlo;
    checked by :func:`check_output_and_runner`)."""
    where = parser.add_argument_group("where the chunks run")
    where.add_argument("--workers", type=int,
                       help="local worker processes (default: threads of this process for "
                       "up to one chunk per core, else one process per core)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="dask.distributed scheduler address, e.g. tcp://host:8786")
    where.add_argument("--local-cluster", type=int, metavar="N",
                       help="start a dask LocalCluster of N worker processes")


def check_output_and_runner(args: argparse.Namespace) -> None:
    """The checks of ``-o`` (NetCDF) and of where chunks run (``--workers``,
    ``--scheduler``, ``--local-cluster``), shared by ``sweep`` and ``montecarlo``."""
    if args.output.suffix != ".nc":
        raise InputError("--output", "end in .nc (NetCDF)", str(args.output))
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", "be >= 1", args.workers)
    if args.local_cluster is not None and args.local_cluster < 1:
        raise InputError("--local-cluster", "be >= 1", args.local_cluster)
    if args.scheduler and args.local_cluster:
        raise InputError("--scheduler", "not be combined with --local-cluster", args.scheduler)


def runner_description(args: argparse.Namespace) -> str:
    """Where the chunks run, in words (for the start-up line)."""
    return (f"dask scheduler {args.scheduler}" if args.scheduler else
            f"dask LocalCluster of {args.local_cluster}" if args.local_cluster else
            f"{args.workers} local process(es)" if args.workers else
            "threads of this process for up to one chunk per core, else local processes")


def run(args) -> int:
    from iadsim.sweep.run import kept_cases, run_sweep  # xarray (JAX to compute): see iadsim.cli

    check_output_and_runner(args)
    spec = spec_from_args(args)
    progress = _Progress(enabled=not args.no_progress)
    where = runner_description(args)
    print(f"sweep: {spec.size} {spec.case_name} cases over {', '.join(spec.dims) or 'one point'} "
          f"({where}; spec {spec.content_hash()})", file=sys.stderr)
    try:
        dataset, summary = run_sweep(spec, args.output, workers=args.workers,
                                     scheduler=args.scheduler,
                                     cluster_workers=args.local_cluster, progress=progress)
    except KeyboardInterrupt:
        progress.close()
        # counted on disk: a chunk stored just before Ctrl-C may not have been reported yet
        print(f"sweep: interrupted; {kept_cases(spec, args.output)} of {spec.size} cases "
              f"are kept in {default_directory(args.output)}: rerun the same command to "
              "compute the rest", file=sys.stderr)
        raise
    finally:
        progress.close()
    written = [str(args.output)]
    if not args.no_csv:
        csv_path = args.csv or args.output.with_suffix(".csv")
        sweep_dataset.write_csv(dataset, csv_path)
        written.append(str(csv_path))
    resumed = f", {summary.resumed_cases} resumed" if summary.resumed_cases else ""
    print(f"sweep: {summary.cases} cases ({summary.computed_cases} computed{resumed}), "
          f"{summary.failures} failed, wall time {summary.wall_time_s:.1f} s -> "
          f"{' + '.join(written)}")
    return 0
