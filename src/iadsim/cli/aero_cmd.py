"""``iadsim aero``: modified Newtonian coefficients.

``iadsim aero --preset paper [--format json|table]`` compares the Newtonian Table 2 of the
preset geometries with the paper's and says which preset parameter was fitted to which entry
(seven of the eight were fitted; the IAD's C_mQ' is the one prediction);
``iadsim aero GEOMETRY.toml --mach M [M ...] (--gamma G | --cp-max C) [-o table.csv]`` writes
a coefficient table (CSV columns alpha_deg, mach, ca, cn, cm, cmq; readable back with
``model = "table"``).
"""

import json
import sys
import tomllib
from pathlib import Path

from iadsim.aero.geometry import DEFAULT_PANELS
from iadsim.aero.newtonian import alpha_grid_deg, coefficient_table
from iadsim.aero.tabulated import aero_table_csv_text
from iadsim.config.aero import geometry_from_table
from iadsim.errors import InputError
from iadsim.presets import paper_geometry

PRESETS = ("paper",)
LABELS = paper_geometry.TABLE2_LABELS


def register(commands) -> None:
    parser = commands.add_parser(
        "aero", help="modified Newtonian coefficients (Table 2, or a geometry's table)",
        description="Compare the Newtonian Table 2 of the preset geometries, which were "
                    "fitted to seven of its eight entries, with the paper (--preset paper), "
                    "or write the coefficient table of a geometry file.")
    parser.add_argument("geometry", nargs="?", type=Path,
                        help="TOML geometry (shape = sphere-cone | isotensoid | profile)")
    parser.add_argument("--preset", choices=PRESETS, help="compare a preset with Table 2")
    parser.add_argument("--format", choices=("json", "table"), default="table",
                        help="output of --preset (default: table)")
    parser.add_argument("--mach", type=float, nargs="+",
                        help=f"Mach number(s) (--preset default {paper_geometry.TABLE2_MACH})")
    parser.add_argument("--gamma", type=float, help="ratio of specific heats for C_p,max "
                        f"(--preset default {paper_geometry.TABLE2_GAMMA})")
    parser.add_argument("--cp-max", type=float, help="user C_p,max instead of the pitot value")
    parser.add_argument("--alpha-max-deg", type=float, default=90.0,
                        help="largest angle of attack of the table (default 90)")
    parser.add_argument("--alpha-step-deg", type=float, default=1.0,
                        help="angle step of the table (default 1)")
    parser.add_argument("--panels", type=int, default=DEFAULT_PANELS,
                        help=f"panels on curved shapes (default {DEFAULT_PANELS})")
    parser.add_argument("-o", "--output", type=Path, help="CSV file to write (default: stdout)")
    parser.set_defaults(handler=run)


def run(args) -> int:
    if (args.preset is None) == (args.geometry is None):
        raise InputError("aero", "take either --preset paper or a GEOMETRY.toml file",
                         {"preset": args.preset, "geometry": str(args.geometry or "")})
    if args.preset:
        return _compare(args)
    return _write_table(args)


def _compare(args) -> int:
    if args.cp_max is not None or args.output is not None:
        raise InputError("aero --preset", "not take --cp-max or -o (Table 2 uses the pitot "
                         "C_p,max; write a table from a GEOMETRY.toml)", "given")
    mach = args.mach or [paper_geometry.TABLE2_MACH]
    if len(mach) != 1:
        raise InputError("--mach", "be one number with --preset", mach)
    gamma = args.gamma if args.gamma is not None else paper_geometry.TABLE2_GAMMA
    result = paper_geometry.table2_comparison(mach[0], gamma, args.panels)
    if args.format == "json":
        print(json.dumps(result, indent=2))
    else:
        print(format_comparison(result), end="")
    return 0


def format_comparison(result: dict) -> str:
    """The Table 2 comparison as text for a person: each entry marked fitted or predicted,
    then which preset parameter was fitted to which entry."""
    flow = result["flow"]
    lines = [f"Table 2 by modified Newtonian theory: Mach {flow['mach']:g}, gamma "
             f"{flow['gamma']:g}, C_p,max {flow['cp_max']:.4f} ({flow['panels']} panels)", "",
             f"{'body':<10} {'quantity':<18} {'computed':>10} {'paper':>10} {'rel. diff':>10}"
             "  entry"]
    for body in paper_geometry.BODIES:
        for name in paper_geometry.TABLE2_QUANTITIES:
            row = result[body][name]
            basis = "fitted" if row["fitted_by"] else "PREDICTED"
            lines.append(f"{body:<10} {LABELS[name]:<18} {row['computed']:>10.4f} "
                         f"{row['paper']:>10.4f} {100 * row['relative_difference']:>+9.2f}%"
                         f"  {basis}")
    lines += ["", *paper_geometry.table2_fit_summary(result), ""]
    for body in paper_geometry.BODIES:
        bound = result[body]["paper_cmq_newtonian_bound_per_rad"]
        paper_cmq = result[body]["cmq_per_rad"]["paper"]
        verdict = "satisfies" if paper_cmq <= bound else "violates"
        lines.append(f"{body}: Newtonian bound C_mQ <= -2 C_m,alpha^2 / C_N,alpha = {bound:.4f} "
                     f"with Table 2's slopes; Table 2's C_mQ {paper_cmq:.3f} {verdict} it.")
    return "\n".join(lines) + "\n"


def _read_geometry(path: Path):
    try:
        with path.open("rb") as handle:
            tables = tomllib.load(handle)
    except tomllib.TOMLDecodeError as error:
        raise InputError(str(path), "be valid TOML", str(error)) from None
    except UnicodeDecodeError:
        raise InputError(str(path), "be UTF-8 text", "binary data") from None
    if set(tables) == {"geometry"} and isinstance(tables["geometry"], dict):
        tables = tables["geometry"]
    return geometry_from_table(tables, path.resolve().parent, prefix=str(path))


def _write_table(args) -> int:
    if args.mach is None:
        raise InputError("--mach", "be given with a GEOMETRY.toml (one or more values)",
                         "missing")
    if (args.gamma is None) == (args.cp_max is None):
        raise InputError("--gamma", "be given, or --cp-max instead (exactly one of the two)",
                         {"gamma": args.gamma, "cp_max": args.cp_max})
    geometry = _read_geometry(args.geometry)
    table = coefficient_table(geometry, alpha_grid_deg(args.alpha_max_deg, args.alpha_step_deg),
                              sorted(args.mach), gamma=args.gamma, cp_max=args.cp_max,
                              panels=args.panels)
    text = aero_table_csv_text(table.alpha_deg, table.mach, table.ca, table.cn, table.cm,
                               table.cmq)
    if args.output is None:
        sys.stdout.write(text)
    else:
        args.output.write_text(text, encoding="utf-8")
        rows = table.alpha_deg.size * table.mach.size
        print(f"wrote {rows} rows (alpha 0..{table.alpha_deg[-1]:g} deg x "
              f"{table.mach.size} Mach) to {args.output}", file=sys.stderr)
    return 0
