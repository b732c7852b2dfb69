"""``iadsim identify``: estimate values of a run configuration from measured motion.

The command reads CONFIG (as ``iadsim simulate`` does, run flags over it) and each data
file (:func:`iadsim.identify.records.read_record`), checks every ``--estimate`` and
``--per-shot`` path against the configuration's numeric paths, calls
:func:`iadsim.identify.fit` and writes the result (text or JSON), the fitted histories and
a figure.  The fit (SciPy's integrators and optimisers) and matplotlib are imported in the
handler, so building the parser stays light.  See docs/identify.md.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from iadsim import checks, paths
from iadsim.cli.common import add_run_arguments, run_config_from_args
from iadsim.errors import InputError

FORMATS = ("text", "json")
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
#: ``--per-shot none``: estimate no per-shot value (the fit's default decides otherwise).
NO_PER_SHOT = "none"


def register(commands) -> None:
    parser = commands.add_parser(
        "identify", help="estimate configuration values from measured motion",
        description="Fit values of a run configuration (any numeric path: "
                    "interface.kappa_hat, vehicle.aeroshell.aero.cmq_per_rad, ...) to "
                    "measured histories (CSV or NetCDF: time_s and columns such as "
                    "alpha_deg, optionally sigma_<column>), with standard errors, 95 % "
                    "intervals and identifiability.  See docs/identify.md.")
    add_run_arguments(parser)
    parser.add_argument("--data", action="append", type=Path, required=True,
                        metavar="RUN.csv|RUN.nc", help="a measured record (repeatable)")
    parser.add_argument("--estimate", action="append", required=True, metavar="PATH",
                        help="a numeric configuration path to estimate, e.g. "
                             "interface.eta_hat (repeatable)")
    parser.add_argument("--per-shot", action="append", metavar="PATH",
                        help="a path estimated once per data file, e.g. "
                             "case.initial.alpha_deg (repeatable; 'none' for none; "
                             "default: the fit decides)")
    parser.add_argument("--starts", type=int, default=1,
                        help="fits from this many starting points (default 1)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the extra starting points (default 0)")
    parser.add_argument("--format", choices=FORMATS, default="text", help="output format")
    parser.add_argument("-o", "--output", type=Path, help="write here instead of stdout")
    parser.add_argument("--fitted", type=Path, metavar="OUT.nc|OUT.csv",
                        help="write the measured and fitted histories and the residuals")
    parser.add_argument("--figure", type=Path, metavar="OUT.png",
                        help="draw measured vs fitted histories and the residuals")
    parser.set_defaults(handler=run)


def checked_paths(given: list, known: dict, flag: str) -> tuple[str, ...]:
    """``given`` configuration paths, each once, each numeric in ``known``."""
    seen = []
    for path in given:
        paths.check_path(path, known, flag)
        if known[path] != "number":
            raise InputError(flag, "name a numeric path (a number of the configuration)",
                             path, f"{path} holds a {known[path]}")
        if path in seen:
            raise InputError(flag, "name each path once", path)
        seen.append(path)
    return tuple(seen)


def _per_shot(given, known: dict):
    if given is None:
        return None
    if given == [NO_PER_SHOT]:
        return ()
    return checked_paths(given, known, "--per-shot")


def _check_outputs(args) -> None:
    """Output file suffixes, before anything is computed."""
    from iadsim.identify.output import check_fitted_suffix

    if args.fitted is not None:
        check_fitted_suffix(args.fitted)
    if args.figure is not None and args.figure.suffix not in FIGURE_SUFFIXES:
        raise InputError("--figure", f"end in {', '.join(FIGURE_SUFFIXES)}", str(args.figure))


def _read_records(data: list) -> list:
    from iadsim.identify.records import read_record

    seen = set()
    for path in data:
        if path.resolve() in seen:
            raise InputError("--data", "name each file once", str(path))
        seen.add(path.resolve())
    return [read_record(path) for path in data]


def run(args) -> int:
    checks.integer_at_least("--starts", args.starts, 1)
    checks.integer_at_least("--seed", args.seed, 0)
    _check_outputs(args)
    run_config = run_config_from_args(args)
    known = paths.catalogue(paths.explicit_tables(run_config.source))
    estimate_paths = checked_paths(args.estimate, known, "--estimate")
    per_shot = _per_shot(args.per_shot, known)
    records = _read_records(args.data)

    from iadsim import identify
    from iadsim.identify import output

    result = identify.fit(run_config, records, estimate_paths, seed=args.seed,
                          starts=args.starts, per_shot=per_shot)
    inputs = {"config": None if args.config is None else str(args.config),
              "data": [str(path) for path in args.data], "estimate": list(estimate_paths),
              "per_shot": None if per_shot is None else list(per_shot),
              "starts": args.starts, "seed": args.seed}
    written = {}
    if args.fitted is not None:
        written["fitted"] = str(output.write_fitted(result, args.fitted))
    if args.figure is not None:
        from iadsim.identify.figures import save_fit_figure

        written["figure"] = str(save_fit_figure(args.figure, result))
    if args.format == "json":
        text = json.dumps({**output.document(result, inputs), "written": written},
                          indent=2, allow_nan=False) + "\n"
    else:
        text = output.text_report(result, inputs) + "".join(
            f"{kind} -> {path}\n" for kind, path in written.items())
    if args.output is None:
        sys.stdout.write(text)
    else:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(text)
        print(f"identify: {result.message} -> {args.output}")
    return 0
