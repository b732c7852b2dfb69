"""``iadsim report OUT.nc -o DIR``: a sweep dataset as interactive maps in one HTML file."""

from pathlib import Path

from iadsim.errors import InputError


def register(commands) -> None:
    parser = commands.add_parser(
        "report", help="interactive maps of a sweep dataset (one self-contained HTML file)",
        description="Write DIR/report.html: every map of the sweep in OUT.nc, hover a cell "
                    "for its values, click it for its decimated alpha(t) and Delta theta(t). "
                    "Opens offline (Plotly embedded).")
    parser.add_argument("dataset", type=Path, help="sweep dataset (.nc) from 'iadsim sweep'")
    parser.add_argument("-o", "--output", type=Path, default=None,
                        help="output folder (default: DATASET without .nc, plus '-report')")
    parser.set_defaults(handler=run)


def run(args) -> int:
    from iadsim.explorer import write_dataset_report

    if args.dataset.suffix != ".nc":
        raise InputError("dataset", "end in .nc (NetCDF)", str(args.dataset))
    if not args.dataset.is_file():
        raise InputError("dataset", "be an existing file", str(args.dataset))
    output = args.output or args.dataset.with_name(args.dataset.stem + "-report")
    path = write_dataset_report(args.dataset, output)
    print(f"report: {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0
