"""``iadsim reproduce``: the paper's results, figures and report in one folder."""

import dataclasses
from pathlib import Path

from iadsim.backends import BackendOptions
from iadsim.errors import InputError


def register(commands) -> None:
    parser = commands.add_parser(
        "reproduce", help="regenerate every result of the paper",
        description="Regenerate Table 2, the validation, Figs 6-12, the gravity comparison and "
                    "the claims table into DIR, with report.html and report.md. Exits 1 "
                    "(naming them) when any claim is not reproduced or undetermined.")
    parser.add_argument("-o", "--output", type=Path, default=Path("out/reproduce"),
                        help="output folder (default out/reproduce)")
    parser.add_argument("--quick", action="store_true", help="coarse maps for a first look")
    parser.add_argument("--grid", metavar="N | NKxNE",
                        help="points of each map: N x N, or NK kappa_hat x NE eta_hat "
                             "(default 32; e.g. 64 for smoother contours, four times "
                             "the cases)")
    parser.add_argument("--fit", action="store_true",
                        help="also fit eq 28 to every free-flight cell (off by default: a "
                             "free flight is a chirp that eq 28 cannot represent)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.add_argument("--solver-option", action="append", default=[], metavar="NAME=VALUE",
                        help="a setting of the map sweeps' batched solver "
                             "(iadsim.backends.BackendOptions), e.g. max_steps=50000 "
                             "(repeatable)")
    parser.set_defaults(handler=run)


def grid_option(text: str):
    """The :class:`iadsim.reproduce.maps.Grid` of ``--grid`` N or NKxNE."""
    from iadsim.reproduce.maps import MAX_GRID_POINTS, Grid

    parts = text.lower().split("x")
    try:
        counts = [int(part) for part in parts]
    except ValueError:
        raise InputError("--grid", "be N or NKxNE with integer point counts", text) from None
    if len(counts) not in (1, 2):
        raise InputError("--grid", "be N or NKxNE with integer point counts", text)
    try:
        return Grid(counts[0], counts[-1])
    except InputError:
        raise InputError("--grid", f"be N or NKxNE with 3 to {MAX_GRID_POINTS} points an "
                         "axis", text) from None


def solver_options(items: list[str]):
    """:class:`iadsim.backends.BackendOptions` from NAME=VALUE items (None when empty)."""
    if not items:
        return None
    fields = {f.name: f for f in dataclasses.fields(BackendOptions)}
    settings = {}
    for item in items:
        name, _, text = item.partition("=")
        if name not in fields or not text:
            raise InputError("--solver-option", f"be NAME=VALUE with NAME one of "
                             f"{', '.join(fields)}", item)
        kind = type(fields[name].default)
        try:
            settings[name] = kind(text)
        except ValueError:
            raise InputError(f"--solver-option {name}",
                             {int: "be an integer", float: "be a number"}.get(kind, "be valid"),
                             text) from None
    return BackendOptions(**settings)


def run(args) -> int:
    from iadsim.reproduce import reproduce  # imports JAX: see iadsim.cli
    from iadsim.reproduce.claims import failing

    if args.quick and args.grid is not None:
        raise InputError("--grid", "be left out with --quick (the quick grid is 6 x 5)",
                         args.grid)
    result = reproduce(args.output, quick=args.quick, show_progress=not args.no_progress,
                       solver=solver_options(args.solver_option),
                       grid=None if args.grid is None else grid_option(args.grid),
                       free_flight_fit=args.fit)
    held = sum(c.reproduced for c in result.claims)
    print(f"{held} of {len(result.claims)} claims reproduced; wall time "
          f"{result.wall_time_s:.0f} s")
    for claim in failing(result.claims):
        print(f"  {claim.verdict}: {claim.name}: {claim.reason}")
    print(f"report: {result.html}  (and {result.markdown})")
    return 1 if failing(result.claims) else 0
