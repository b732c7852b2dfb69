"""``iadsim reproduce``: the paper's results, figures and report in one folder."""

from pathlib import Path


def register(commands) -> None:
    parser = commands.add_parser(
        "reproduce", help="regenerate every result of the paper",
        description="Regenerate Table 2, the validation, Figs 6-12, the gravity comparison and "
                    "the claims table into DIR, with report.html and report.md.")
    parser.add_argument("-o", "--output", type=Path, default=Path("out/reproduce"),
                        help="output folder (default out/reproduce)")
    parser.add_argument("--quick", action="store_true", help="coarse maps for a first look")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.set_defaults(handler=run)


def run(args) -> int:
    from iadsim.reproduce import reproduce

    result = reproduce(args.output, quick=args.quick, show_progress=not args.no_progress)
    held = sum(c.reproduced for c in result.claims)
    print(f"{held} of {len(result.claims)} claims reproduced; wall time "
          f"{result.wall_time_s:.0f} s")
    print(f"report: {result.html}  (and {result.markdown})")
    return 0
