"""``iadsim sweep``: a grid of cases with the batched backend, to NetCDF (+ flat CSV).

The command parses a spec (a TOML file and/or flags), calls
:func:`iadsim.sweep.run.run_sweep`, shows a progress bar and prints a summary.  Rerunning
the same command after an interruption computes only the missing chunks.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from iadsim import presets
from iadsim.aero.linear import CMQ_SETTINGS
from iadsim.backends import SOLVERS
from iadsim.errors import InputError

LOG_CHOICES = ("both", "kappa-hat", "eta-hat")


def register(commands) -> None:
    parser = commands.add_parser(
        "sweep", help="sweep a grid of cases (batched JAX backend) to NetCDF",
        description="Compute a grid of cases over kappa_hat, eta_hat, the C_mQ setting or any "
                    "numeric parameter, with the batched compiled backend; write an xarray "
                    "dataset to NetCDF and a flat CSV.  Rerun the same command to resume an "
                    "interrupted sweep.  See docs/sweeps.md.")
    parser.add_argument("spec", nargs="?", type=Path,
                        help="sweep spec TOML (flags below override it)")
    parser.add_argument("--case", choices=presets.CASES,
                        help="paper case preset (required unless the spec names it)")
    parser.add_argument("--kappa-hat", metavar="LO:HI:N", help="kappa_hat axis")
    parser.add_argument("--eta-hat", metavar="LO:HI:N", help="eta_hat axis")
    parser.add_argument("--log", nargs="?", const="both", choices=LOG_CHOICES,
                        help="log-spaced hat axes (both unless one is named)")
    parser.add_argument("--cmq", choices=CMQ_SETTINGS + ("all",),
                        help="C_mQ setting; 'all' sweeps the three (default: the spec's, "
                             "else neutral)")
    parser.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                        help="fix a parameter, e.g. aeroshell.mass_kg=2500 (repeatable)")
    parser.add_argument("--axis", action="append", default=[], metavar="PATH=LO:HI:N[:log]",
                        help="another axis, e.g. initial.alpha_deg=1:10:4 (repeatable)")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="output NetCDF file (.nc); chunks are kept in OUTPUT.chunks/")
    parser.add_argument("--csv", type=Path,
                        help="flat CSV export (default: the output with .csv)")
    parser.add_argument("--no-csv", action="store_true", help="do not write the CSV")
    where = parser.add_argument_group("where the chunks run")
    where.add_argument("--workers", type=int,
                       help="local worker processes (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="dask.distributed scheduler address, e.g. tcp://host:8786")
    where.add_argument("--local-cluster", type=int, metavar="N",
                       help="start a dask LocalCluster of N worker processes")
    solver = parser.add_argument_group("solver")
    solver.add_argument("--solver", choices=SOLVERS, help="diffrax solver (default auto)")
    solver.add_argument("--rtol", type=float, help="relative tolerance (default 1e-6)")
    solver.add_argument("--samples-per-s", type=float, help="output rate (default 200 /s)")
    solver.add_argument("--chunk-size", type=int, help="cases per compiled batch (default 64)")
    parser.add_argument("--linear-only", action="store_true",
                        help="only the linearised modes at the trim (no integration)")
    parser.add_argument("--no-fit", action="store_true",
                        help="skip the eq-28 fits, regimes and linear modes")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(handler=run)


def _parse_value(text: str):
    lowered = text.strip().lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    try:
        return float(text)
    except ValueError:
        return text.strip()


def spec_from_args(args: argparse.Namespace):
    """The spec of a command line: the TOML file (if any) with the flags over it."""
    from iadsim.sweep import spec as sweep_spec

    tables = {}
    if args.spec is not None:
        import tomllib

        try:
            with args.spec.open("rb") as handle:
                tables = tomllib.load(handle)
        except tomllib.TOMLDecodeError as error:
            raise InputError(str(args.spec), "be valid TOML", str(error)) from None
    base_spec = sweep_spec.from_dict(tables) if tables else None
    case = args.case or (base_spec.case if base_spec else None)
    if case is None:
        raise InputError("--case", f"be given ({', '.join(presets.CASES)}) or named in the "
                         "spec", "missing")
    axes = list(base_spec.axes) if base_spec else []
    base = dict(base_spec.base) if base_spec else {}
    points = tuple(base_spec.points) if base_spec else ()
    replaced: list = []

    def put_axis(axis):
        replaced.append(axis.name)
        for i, old in enumerate(axes):
            if old.name == axis.name:
                axes[i] = axis
                break
        else:
            axes.append(axis)
        base.pop(axis.name, None)

    log = args.log or ""
    for name, text, log_this in (("kappa_hat", args.kappa_hat, log in ("both", "kappa-hat")),
                                 ("eta_hat", args.eta_hat, log in ("both", "eta-hat"))):
        if text is not None:
            put_axis(sweep_spec.parse_range(name, text, log_this))
    if args.cmq == "all":
        put_axis(sweep_spec.Axis("cmq", CMQ_SETTINGS))
    elif args.cmq is not None:
        axes[:] = [axis for axis in axes if axis.name != "cmq"]
        base["cmq"] = args.cmq
    elif not any(axis.name == "cmq" for axis in axes + list(points)) and "cmq" not in base:
        base["cmq"] = "neutral"
    for item in args.axis:
        path, sep, text = item.partition("=")
        if not sep:
            raise InputError("--axis", "be PATH=LO:HI:N[:log]", item)
        parts = text.split(":")
        is_log = len(parts) == 4 and parts[3].lower() == "log"
        if len(parts) == 4 and not is_log:
            raise InputError("--axis", "end in ':log' when it has four parts", item)
        put_axis(sweep_spec.parse_range(path.strip(), ":".join(parts[:3]), is_log))
    for item in args.set:
        path, sep, text = item.partition("=")
        if not sep:
            raise InputError("--set", "be PATH=VALUE", item)
        path = path.strip()
        axes[:] = [axis for axis in axes if axis.name != path]
        base[path] = _parse_value(text)
    solver = dict(vars(base_spec.solver)) if base_spec else {}
    for key, value in (("solver", args.solver), ("rtol", args.rtol),
                       ("samples_per_s", args.samples_per_s)):
        if value is not None:
            solver[key] = value
    from iadsim.backends import BackendOptions

    try:
        options = BackendOptions(**solver)
    except InputError as error:
        raise error.within("solver") from None
    chunk_size = args.chunk_size or (base_spec.chunk_size if base_spec else
                                     sweep_spec.DEFAULT_CHUNK_SIZE)
    return sweep_spec.SweepSpec(
        case=case, axes=tuple(axes), base=base, points=points, solver=options,
        chunk_size=chunk_size,
        fit=(not args.no_fit) and (base_spec.fit if base_spec else True),
        linear_only=args.linear_only or (base_spec.linear_only if base_spec else False))


class _Progress:
    """tqdm bar over cases (done / total, rate, ETA), created at the first report."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.bar = None
        self.last = 0
        self.total = 0

    def __call__(self, done: int, total: int) -> None:
        self.total = total
        if not self.enabled:
            self.last = done
            return
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, unit="case", desc="sweep",
                            file=sys.stderr, dynamic_ncols=True, smoothing=0.1)
            self.last = done
            return
        self.bar.update(done - self.last)
        self.last = done

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run(args) -> int:
    from iadsim.sweep import dataset as sweep_dataset
    from iadsim.sweep.run import run_sweep
    from iadsim.sweep.store import default_directory

    if args.output.suffix != ".nc":
        raise InputError("--output", "end in .nc (NetCDF)", str(args.output))
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", "be >= 1", args.workers)
    if args.local_cluster is not None and args.local_cluster < 1:
        raise InputError("--local-cluster", "be >= 1", args.local_cluster)
    if args.scheduler and args.local_cluster:
        raise InputError("--scheduler", "not be combined with --local-cluster", args.scheduler)
    spec = spec_from_args(args)
    progress = _Progress(enabled=not args.no_progress)
    where = (f"dask scheduler {args.scheduler}" if args.scheduler else
             f"dask LocalCluster of {args.local_cluster}" if args.local_cluster else
             f"{args.workers} local process(es)" if args.workers else "local processes")
    print(f"sweep: {spec.size} {spec.case} cases over {', '.join(spec.dims) or 'one point'} "
          f"({where}; spec {spec.content_hash()})", file=sys.stderr)
    try:
        dataset, summary = run_sweep(spec, args.output, workers=args.workers,
                                     scheduler=args.scheduler,
                                     cluster_workers=args.local_cluster, progress=progress)
    except KeyboardInterrupt:
        progress.close()
        print(f"sweep: interrupted; {progress.last} of {progress.total or spec.size} cases "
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
