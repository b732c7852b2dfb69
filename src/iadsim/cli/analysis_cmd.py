"""``iadsim fit``, ``modes``, ``regime``, ``validate``: the stability analysis commands.

Each one parses, calls :mod:`iadsim.analysis` and writes text or JSON (``--format``).
"""

import json
import math
from pathlib import Path

import numpy as np

from iadsim import io
from iadsim.aero.linear import CMQ_SETTINGS
from iadsim.analysis.fit import PAPER_R2_THRESHOLD, fit_decay
from iadsim.analysis.modes import frozen_modes_along, linear_modes
from iadsim.analysis.modes3d import frozen_modes_along_3d, linear_modes_3d
from iadsim.analysis.regime import SETTLED_GROWTH_PER_CYCLE, classify_regime
from iadsim.cli.common import add_run_arguments, run_config_from_args
from iadsim.errors import InputError
from iadsim.simulate import simulate
from iadsim.stop_rules import COMPLETED
from iadsim.validation import (
    LINEAR_LIMIT_DEG,
    VALIDATION_ALPHA_DEG,
    ValidationSettings,
    validation_table,
)

FORMATS = ("text", "json")


def register(commands) -> None:
    fit = commands.add_parser(
        "fit", help="eq-28 two-mode fit of a trajectory's aeroshell alpha",
        description="Fit alpha(t) = A1 e^{B1 t} cos(w1 t + p1) + A2 e^{B2 t} cos(w2 t + p2) "
                    "(paper eq 28) and report B of the lower-frequency mode.")
    fit.add_argument("trajectory", type=Path, help="trajectory file (.csv or .nc)")
    fit.add_argument("--r2-threshold", type=float, default=PAPER_R2_THRESHOLD,
                     help="accept only with R^2 above this (default %(default)s, the paper's)")
    fit.add_argument("--offset", action="store_true", help="also fit a constant term")
    _add_format(fit)
    fit.set_defaults(handler=run_fit)

    modes = commands.add_parser(
        "modes", help="eigenvalues of the linearised motion at the trim",
        description="Linearise the equations of motion at the case's trim (alpha = 0, "
                    "Q = Q' = 0, Delta theta = 0, u = V0) and list its modes.  For free "
                    "flight the point is frozen (not an equilibrium); --along S lists frozen "
                    "modes every S seconds of the simulated flight.  A 3-D case (case.motion "
                    "= \"3d\") spins at its initial roll rate p: its pitch-yaw modes are "
                    "circular ones of xi = beta_nr + i alpha_nr in the non-rolling frame, "
                    "each listed once with its sense (+: turning as a positive p), the "
                    "faster of a pair labelled nutation, the slower precession.")
    add_run_arguments(modes)
    modes.add_argument("--along", type=float, metavar="S",
                       help="simulate the case and give frozen modes every S seconds")
    _add_format(modes)
    modes.set_defaults(handler=run_modes)

    regime = commands.add_parser(
        "regime", help="free-flight stability regime of a trajectory",
        description="Classify a run as divergent, stable, limit-cycle or dynamically-unstable "
                    "from the amplitude of alpha over its first and last cycle and the "
                    "envelope's growth rate over its last ten cycles (docs/analysis.md).")
    regime.add_argument("trajectory", type=Path, help="trajectory file (.csv or .nc)")
    regime.add_argument("--termination", choices=COMPLETED,
                        help="stop reason, when the file does not record it")
    _add_format(regime)
    regime.set_defaults(handler=run_regime)

    validate = commands.add_parser(
        "validate", help="rigid-body closed forms vs simulation (Sec. III.A)",
        description="Compare the locked-hinge vehicle's simulated angle of attack with the "
                    "rigid-body closed forms; exit status 1 if any row is out of tolerance.")
    validate.add_argument("--cmq", choices=CMQ_SETTINGS, default="neutral")
    validate.add_argument("--alpha-deg", type=float, default=VALIDATION_ALPHA_DEG,
                          help="initial angle of attack [deg] (default %(default)s)")
    validate.add_argument("--limit-deg", type=float, default=LINEAR_LIMIT_DEG,
                          help="stop each run at this |alpha| [deg] (default %(default)s)")
    _add_format(validate)
    validate.set_defaults(handler=run_validate)


def _add_format(parser) -> None:
    parser.add_argument("--format", choices=FORMATS, default="text",
                        help="output format (default text)")


def _json(value) -> str:
    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [clean(v) for v in x]
        return x
    return json.dumps(clean(value), indent=2)


def _series(dataset, name: str, path: Path) -> np.ndarray:
    if name == "time_s":
        return np.asarray(dataset["time_s"].values, dtype=float)
    if name not in dataset:
        raise InputError(str(path), f"contain a {name} series", sorted(dataset.data_vars))
    return np.asarray(dataset[name].values, dtype=float)


# ----------------------------------------------------------------------------- handlers


def run_fit(args) -> int:
    dataset = io.read_trajectory(args.trajectory)
    result = fit_decay(_series(dataset, "time_s", args.trajectory),
                       _series(dataset, "alpha_deg", args.trajectory),
                       r2_threshold=args.r2_threshold, offset=args.offset)
    if args.format == "json":
        print(_json(result.as_dict()))
        return 0
    print(f"{args.trajectory}: {result.n_modes}-mode fit, R^2 = {result.r2:.6f}, "
          f"{'accepted' if result.accepted else 'NOT accepted: ' + result.reason}")
    for index, (b, omega, a) in enumerate(((result.b1_per_s, result.omega1_rad_s, result.a1),
                                           (result.b2_per_s, result.omega2_rad_s, result.a2)),
                                          start=1):
        if math.isfinite(b):
            print(f"  mode {index}: B = {b:+.6g} 1/s, omega = {omega:.6g} rad/s, "
                  f"A = {a:.4g} deg")
    print(f"  B (lower-frequency oscillatory mode) = {result.b_long_per_s:+.6g} 1/s")
    return 0


def _mode_lines(modes) -> list[str]:
    return [_mode_line(m) for m in modes]


def _mode_line(m) -> str:
    if not hasattr(m, "sense"):
        return (f"  {m.kind:16s} decay {m.decay_per_s:+12.6g} 1/s  omega {m.omega_rad_s:10.5g} "
                f"rad/s  {m.description}")
    zeta = "" if math.isnan(m.damping_ratio) else f"zeta {m.damping_ratio:+.4g}  "
    # a circular mode's rate is signed by its sense; an axial or a body-axis one has none
    omega = f"{m.sense * m.omega_rad_s:+11.5g}" if m.sense else f"{m.omega_rad_s:11.5g}"
    return (f"  {m.kind:16s} {m.branch or '-':10s} decay {m.decay_per_s:+12.6g} 1/s  omega "
            f"{omega} rad/s ({m.omega_rad_s / (2 * math.pi):.4g} Hz)  {zeta}{m.description}")


def run_modes(args) -> int:
    run_config = run_config_from_args(args)
    vehicle, environment, case = run_config.vehicle, run_config.environment, run_config.case
    three_d = case.motion == "3d"
    if args.along is not None:
        trajectory = simulate(vehicle, environment, case, run_config.solver)
        along = frozen_modes_along_3d if three_d else frozen_modes_along
        points = along(trajectory, vehicle, environment, case, every_s=args.along)
        if args.format == "json":
            print(_json([{"time_s": p.time_s, "mach": p.mach, "altitude_m": p.altitude_m,
                          "modes": [m.as_dict() for m in p.modes]} for p in points]))
            return 0
        for point in points:
            print(f"t = {point.time_s:.3f} s, Mach {point.mach:.3f}, h = "
                  f"{point.altitude_m:.0f} m (frozen)")
            print("\n".join(_mode_lines(point.modes)))
        return 0
    modes = (linear_modes_3d if three_d else linear_modes)(vehicle, environment, case)
    if args.format == "json":
        print(_json([m.as_dict() for m in modes]))
        return 0
    trim = "trim" if case.virtual_thrust and not case.gravity else "frozen initial point"
    spin = (f", 3-D, spin p = {case.initial.p_deg_s:g} deg/s, circular modes of beta_nr + i "
            "alpha_nr (+: turning as a positive p)") if three_d else ""
    print(f"{case.name} at kappa_hat {run_config.kappa_hat:.4g}, eta_hat "
          f"{run_config.eta_hat:.4g} ({trim}{spin}); decay > 0 grows")
    print("\n".join(_mode_lines(modes)))
    return 0


def run_regime(args) -> int:
    dataset = io.read_trajectory(args.trajectory)
    termination = args.termination or dataset.attrs.get("termination")
    if termination is None:
        raise InputError("termination", "be recorded in the file or given with --termination",
                         None)
    result = classify_regime(_series(dataset, "time_s", args.trajectory),
                             _series(dataset, "alpha_deg", args.trajectory), termination)
    if args.format == "json":
        print(_json(result.as_dict()))
        return 0
    print(f"{args.trajectory}: {result.regime} (stop: {result.termination})")
    print(f"  start amplitude {result.start_amplitude_deg:.4g} deg over t = "
          f"{result.start_window_s[0]:.3f}..{result.start_window_s[1]:.3f} s, end amplitude "
          f"{result.end_amplitude_deg:.4g} deg over t = {result.end_window_s[0]:.3f}.."
          f"{result.end_window_s[1]:.3f} s, {result.zero_crossings} zero crossings")
    if math.isfinite(result.settled_growth_per_cycle):
        print(f"  envelope over the last ten cycles: |sigma| T up to "
              f"{result.settled_growth_per_cycle:.3g} per cycle (settled at <= "
              f"{SETTLED_GROWTH_PER_CYCLE:g})")
    print(f"  {result.explanation}")
    return 0


def run_validate(args) -> int:
    settings = ValidationSettings(cmq=args.cmq, alpha_deg=args.alpha_deg,
                                  limit_deg=args.limit_deg)
    rows = validation_table(settings)
    if args.format == "json":
        print(_json([row.as_dict() for row in rows]))
    else:
        print(f"Rigid-body validation, locked hinge, C_mQ {args.cmq}, alpha0 "
              f"{args.alpha_deg:g} deg")
        print(f"{'quantity':86s} {'closed form':>12s} {'simulated':>12s} {'rel. diff':>10s} "
              f"{'tolerance':>9s}  pass")
        for row in rows:
            print(f"{row.quantity:86s} {row.closed_form:12.6g} {row.simulated:12.6g} "
                  f"{row.relative_difference:+10.2e} {row.tolerance:9.2g}  "
                  f"{'yes' if row.passed else 'NO'}")
    return 0 if all(row.passed for row in rows) else 1
