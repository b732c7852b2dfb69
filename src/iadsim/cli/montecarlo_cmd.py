"""``iadsim montecarlo SPEC.toml -n N -o mc.nc``: dispersed runs on the batched backend, their
statistics, and optionally the report.

The command parses the spec (a run configuration plus ``[montecarlo]``), calls
:func:`iadsim.montecarlo.compute.run_with_summary`, shows a progress bar, prints the
probabilities and percentiles, and writes the NetCDF dataset (and ``--report DIR``).
Rerunning the same command after an interruption computes only the missing chunks.

:mod:`iadsim.montecarlo` (scipy.stats, SALib and xarray: about 1.5 s) is imported by the
handler, as the other commands' library parts are (:mod:`iadsim.cli`): every ``iadsim``
command registers this one at start-up.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from iadsim.cli.sweep_cmd import (
    _Progress,
    add_runner_arguments,
    check_output_and_runner,
    runner_description,
)
from iadsim.errors import InputError
from iadsim.sweep.store import default_directory

#: What ``--sampler`` may name (``iadsim.montecarlo.spec.SAMPLERS``, checked by the handler).
SAMPLER_HELP = "override the spec's sampler: random, lhs, sobol or saltelli"


def register(commands) -> None:
    parser = commands.add_parser(
        "montecarlo", help="Monte Carlo dispersions and global sensitivity (batched backend)",
        description="Sample the [[montecarlo.dispersion]] entries of SPEC (a run "
                    "configuration plus a [montecarlo] table), run every sample with the "
                    "batched compiled backend (chunked, resumable, local processes or dask), "
                    "write an xarray dataset over 'run' to NetCDF and print the outcome "
                    "probabilities with 95 % intervals and the peak |alpha| percentiles. "
                    "See docs/montecarlo.md.")
    parser.add_argument("spec", type=Path, metavar="SPEC.toml",
                        help="run configuration with a [montecarlo] table")
    parser.add_argument("-n", type=int, dest="n",
                        help="runs (default: the spec's n; saltelli: the base size N)")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="output NetCDF file (.nc); chunks are kept in OUTPUT.chunks/")
    parser.add_argument("--sampler", help=SAMPLER_HELP)
    parser.add_argument("--seed", type=int, help="override the spec's seed")
    parser.add_argument("--fit", action="store_true", help="also compute the eq-28 fits")
    parser.add_argument("--report", type=Path, metavar="DIR",
                        help="write DIR/report.html, DIR/report.md and the figures")
    parser.add_argument("--csv", type=Path, help="also write a flat CSV of the runs")
    add_runner_arguments(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(handler=run)


def spec_from_args(args: argparse.Namespace):
    from iadsim.montecarlo import spec as mc_spec  # scipy.stats: see the module docstring

    if args.sampler is not None and args.sampler not in mc_spec.SAMPLERS:
        raise InputError("--sampler", f"be one of {', '.join(mc_spec.SAMPLERS)}", args.sampler)
    if not args.spec.is_file():
        raise InputError("spec", "be an existing TOML file", str(args.spec))
    if args.n is not None and args.n < 1:
        raise InputError("-n", "be >= 1 (runs)", args.n)
    return mc_spec.load(args.spec, seed=args.seed, sampler=args.sampler, n=args.n,
                        fit=True if args.fit else None)


def run(args) -> int:
    from iadsim.montecarlo import statistics
    from iadsim.montecarlo.compute import run_with_summary  # imports JAX: only when run
    from iadsim.sweep import dataset as sweep_dataset

    check_output_and_runner(args)
    spec = spec_from_args(args)
    total = spec.runs()
    where = runner_description(args)
    print(f"montecarlo: {total} runs over {', '.join(spec.paths)} ({spec.sampler}, seed "
          f"{spec.seed}; {where}; spec {spec.content_hash()})", file=sys.stderr)
    progress = _Progress(enabled=not args.no_progress, unit="run", desc="montecarlo")
    try:
        dataset, summary = run_with_summary(spec, output=args.output, workers=args.workers,
                                            scheduler=args.scheduler,
                                            cluster_workers=args.local_cluster,
                                            progress=progress)
    except KeyboardInterrupt:
        progress.close()
        print(f"montecarlo: interrupted; the finished chunks are kept in "
              f"{default_directory(args.output)}: rerun the same command to compute the "
              "rest", file=sys.stderr)
        raise
    finally:
        progress.close()
    summary_stats = statistics.summarise(dataset)
    print(statistics.text(summary_stats))
    if summary.stop_message:
        print(f"montecarlo: {summary.stop_message}")
    written = [str(args.output)]
    if args.csv:
        sweep_dataset.write_csv(dataset, args.csv)
        written.append(str(args.csv))
    if args.report:
        from iadsim.montecarlo.report import write_report  # matplotlib: only for a report

        markdown, page = write_report(dataset, args.report, summary_stats)
        written += [str(markdown), str(page)]
    resumed = f", {summary.resumed_runs} resumed" if summary.resumed_runs else ""
    print(f"montecarlo: {summary.runs} runs ({summary.computed_runs} computed{resumed}), "
          f"{summary.failures} failed, wall time {summary.wall_time_s:.1f} s -> "
          f"{' + '.join(written)}")
    return 0
