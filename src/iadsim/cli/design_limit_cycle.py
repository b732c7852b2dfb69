"""``iadsim design limit-cycle``: the amplitudes at which an amplitude-dependent pitch
damping balances (docs/design.md, "Limit cycles").

The interface is the run's (CONFIG's ``[interface]``, or ``--kappa-hat``/``--eta-hat`` and
the other run flags, as for ``iadsim simulate``).  Constant velocity: the trim.  Free
flight: frozen points along the simulated flight, with the energy method's amplitude and
the simulated envelope beside them.
"""

import json
import math
from pathlib import Path

import numpy as np

from iadsim.analysis.modes import trim_state
from iadsim.cli.common import add_run_arguments, run_config_from_args
from iadsim.design import output
from iadsim.design.references import is_trimmed
from iadsim.errors import InputError

# The defaults of design.limit_cycle, written here so that building the parser imports no
# SciPy optimiser or integrator (tests/unit/test_layers.py); a test checks they agree.
DEFAULT_MAX_AMPLITUDE_DEG = 45.0
DEFAULT_SCAN_POINTS = 180
DEFAULT_EVERY_S = 1.0

FORMATS = ("text", "json", "csv")
FLIGHT_COLUMNS = ("time_s", "mach", "linear_decay_per_s", "stable_amplitude_deg",
                  "unstable_amplitude_deg", "energy_amplitude_deg", "simulated_envelope_deg")


def register(queries) -> None:
    parser = queries.add_parser(
        "limit-cycle", help="amplitudes where a C_mQ(alpha) balances (limit cycles)",
        description="Limit cycles from the describing function of each body's C_mQ(alpha) "
                    "and the linearised motion: B(A) = 0 of the least-damped mode, stable "
                    "where dB/dA < 0, a threshold where dB/dA > 0.  A free flight is "
                    "frozen every --every seconds.")
    add_run_arguments(parser)
    parser.add_argument("--max-amplitude-deg", type=float, default=DEFAULT_MAX_AMPLITUDE_DEG,
                        help=f"largest aeroshell amplitude scanned [deg] (default "
                             f"{DEFAULT_MAX_AMPLITUDE_DEG:g})")
    parser.add_argument("--points", type=int, default=DEFAULT_SCAN_POINTS,
                        help=f"amplitudes in the scan (default {DEFAULT_SCAN_POINTS})")
    parser.add_argument("--every", type=float, default=DEFAULT_EVERY_S, metavar="S",
                        help=f"free flight: freeze every S seconds (default {DEFAULT_EVERY_S:g})")
    parser.add_argument("--map", type=Path, metavar="OUT",
                        help="constant velocity: also the predicted amplitude over kappa_hat "
                             "x eta_hat, no integration (.png figure, .nc or .csv data)")
    parser.add_argument("--grid", type=int, default=32, metavar="N",
                        help="--map: N x N cells (default 32)")
    parser.add_argument("--kappa-hat-range", type=float, nargs=2, metavar=("LO", "HI"),
                        default=(1e-3, 1e3), help="--map: kappa_hat range (default 1e-3 1e3)")
    parser.add_argument("--eta-hat-range", type=float, nargs=2, metavar=("LO", "HI"),
                        default=(0.05, 5.0), help="--map: eta_hat range (default 0.05 5)")
    parser.add_argument("--format", choices=FORMATS, default="text", help="output format")
    parser.add_argument("-o", "--output", type=Path, help="write here instead of stdout")
    parser.set_defaults(handler=run)


def _amplitudes(cycles, stable: bool) -> str:
    return " ".join(f"{c['amplitude_deg']:.4g}" for c in cycles if c["stable"] == stable)


def _flight_rows(points) -> list[dict]:
    rows = []
    for point in points:
        d = point.as_dict()
        rows.append({"time_s": d["time_s"], "mach": d["mach"],
                     "linear_decay_per_s": d["linear_decay_per_s"],
                     "stable_amplitude_deg": _amplitudes(d["limit_cycles"], True),
                     "unstable_amplitude_deg": _amplitudes(d["limit_cycles"], False),
                     "energy_amplitude_deg": d["energy_amplitude_deg"],
                     "simulated_envelope_deg": d["simulated_envelope_deg"]})
    return rows


def _trim_text(document: dict) -> str:
    lines = [document["message"]]
    for cycle in document["limit_cycles"]:
        lines.append(f"  {'stable  ' if cycle['stable'] else 'unstable'} A = "
                     f"{cycle['amplitude_deg']:.5g} deg (IAD {cycle['iad_amplitude_deg']:.5g} "
                     f"deg), omega = {cycle['frequency_rad_s']:.5g} rad/s, dB/dA = "
                     f"{cycle['decay_slope_per_s_per_deg']:.4g} 1/s per deg")
    return "\n".join(lines)


def _flight_text(rows) -> str:
    header = (f"{'t [s]':>8} {'Mach':>6} {'B(0) [1/s]':>11} {'stable A [deg]':>15} "
              f"{'threshold [deg]':>16} {'energy A [deg]':>15} {'simulated [deg]':>16}")
    lines = [header]
    for r in rows:
        lines.append(f"{r['time_s']:8.3f} {r['mach']:6.3f} {r['linear_decay_per_s']:11.4g} "
                     f"{r['stable_amplitude_deg'] or '-':>15} "
                     f"{r['unstable_amplitude_deg'] or '-':>16} "
                     f"{r['energy_amplitude_deg']:15.4g} {r['simulated_envelope_deg']:16.4g}")
    return "\n".join(lines)


def _write(args, text: str) -> None:
    if args.output:
        args.output.write_text(text if text.endswith("\n") else text + "\n")
    else:
        print(text)


MAP_SUFFIXES = (".png", ".nc", ".csv")


def _write_map(args, vehicle, environment, case) -> None:
    if args.map.suffix not in MAP_SUFFIXES:
        raise InputError("--map", f"end in one of {', '.join(MAP_SUFFIXES)}", str(args.map))
    if not is_trimmed(case):
        raise InputError("--map", "apply to the constant-velocity case (the map is of its "
                         "trim)", case.name)
    if vehicle.rigid:
        raise InputError("--map", "apply to a free hinge (a locked one has no kappa_hat, "
                         "eta_hat)", "rigid")
    if args.grid < 2:
        raise InputError("--grid", "be >= 2", args.grid)
    for name in ("kappa_hat_range", "eta_hat_range"):
        low, high = getattr(args, name)
        if not 0.0 < low < high:
            raise InputError(f"--{name.replace('_', '-')}", "be 0 < LO < HI", [low, high])
    from iadsim.design.limit_cycle_map import map_dataset, predicted_map

    kappa = np.logspace(*np.log10(args.kappa_hat_range), args.grid)
    eta = np.logspace(*np.log10(args.eta_hat_range), args.grid)
    amplitudes = predicted_map(vehicle, environment, case, trim_state(environment, case),
                               kappa, eta, args.max_amplitude_deg)
    if args.map.suffix == ".png":
        from iadsim.design import figures  # matplotlib: see iadsim.cli

        figures.save_amplitude_maps(args.map, {"predicted settled amplitude (describing "
                                               "function)": (kappa, eta,
                                                             amplitudes.settled_amplitude_deg)})
    else:
        data = map_dataset(amplitudes)
        if args.map.suffix == ".nc":
            data.to_netcdf(args.map)
        else:
            data.to_dataframe().to_csv(args.map)


def run(args) -> int:
    if args.points < 2:
        raise InputError("--points", "be >= 2", args.points)
    if not 0.0 < args.max_amplitude_deg <= 90.0:
        raise InputError("--max-amplitude-deg", "be in (0, 90]", args.max_amplitude_deg)
    from iadsim.design.limit_cycle import aero_of, damping_affine, limit_cycles
    from iadsim.design.limit_cycle_flight import along_flight

    run_config = run_config_from_args(args)
    vehicle, environment, case = run_config.vehicle, run_config.environment, run_config.case
    if args.map is not None:
        _write_map(args, vehicle, environment, case)
    if is_trimmed(case):
        affine = damping_affine(vehicle, environment, case, trim_state(environment, case))
        document = limit_cycles(affine, aero_of(vehicle), args.max_amplitude_deg,
                                args.points).as_dict()
        if args.format == "json":
            _write(args, json.dumps(document, indent=2))
        elif args.format == "csv":
            rows = [{k: v for k, v in c.items() if k != "effective_cmq"}
                    for c in document["limit_cycles"]]
            _write(args, output.to_csv(rows or [{"amplitude_deg": math.nan}]))
        else:
            _write(args, _trim_text(document))
        return 0
    points = along_flight(vehicle, environment, case, run_config.solver, args.every,
                          args.max_amplitude_deg, args.points)
    rows = _flight_rows(points)
    if args.format == "json":
        _write(args, json.dumps({"query": "limit-cycle", "reference": "free flight",
                                 "points": [p.as_dict() for p in points]}, indent=2))
    elif args.format == "csv":
        _write(args, output.to_csv(rows, [(name, None) for name in FLIGHT_COLUMNS]))
    else:
        _write(args, _flight_text(rows))
    return 0
