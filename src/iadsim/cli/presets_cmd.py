"""``iadsim presets``: list the built-in presets, or print one as a TOML config."""

import tomli_w

from iadsim import config, paths, presets
from iadsim.aero.linear import CMQ_SETTINGS
from iadsim.case import MOTIONS

DESCRIPTIONS = {
    "vehicle paper": "Table 1 mass properties, Table 2 aerodynamics (cmq stable/neutral/unstable); "
                     "roll inertias for 3-D estimated: aeroshell 3400, IAD 588 kg m^2",
    "environment mars": "exponential Mars density (rho0 0.0216 kg/m^3, H 9.76 km), Glenn "
                        "temperature, g 3.71 m/s^2",
    "environment mars-constant-density": "density held at 2.78e-3 kg/m^3, speed of sound at "
                                         "20.0 km",
    "environment earth": "U.S. Standard Atmosphere 1976 (0-150 km, ussa1976 package), "
                         "g 9.80665 m/s^2",
    "case free-flight": "Table 4: Mach 5 at 20 km, alpha 5 deg, gravity; stop at Mach 2.5 or "
                        "|alpha| 30 deg; motion planar",
    "case constant-velocity": "Table 3: Mach 4.5, alpha 5 deg, virtual thrust cancels drag, no "
                              "gravity, 5 s; motion planar",
}


def register(commands) -> None:
    parser = commands.add_parser("presets", help="list presets or print one as TOML",
                                 description="List the built-in presets, or print a complete "
                                             "config (every value explicit) to start from.")
    parser.add_argument("--toml", action="store_true", help="print a full config as TOML")
    parser.add_argument("--case", choices=presets.CASES, default="free-flight")
    parser.add_argument("--cmq", choices=CMQ_SETTINGS, default="neutral")
    parser.add_argument("--kappa-hat", type=float, default=3.0)
    parser.add_argument("--eta-hat", type=float, default=2.0)
    parser.add_argument("--motion", choices=MOTIONS, default="planar",
                        help="case.motion of the printed config (default planar)")
    parser.set_defaults(handler=run)


def run(args) -> int:
    if args.toml:
        tables = paths.preset_tables(args.case, args.kappa_hat, args.eta_hat, args.cmq,
                                     args.motion)
        config.from_dict(tables)  # what we print must load
        print(tomli_w.dumps(tables), end="")
        return 0
    for name, text in DESCRIPTIONS.items():
        print(f"{name:36s} {text}")
    print("\nA config section without a preset uses the paper preset of that section "
          "(vehicle paper; the case's environment; case free-flight). "
          "`iadsim presets --toml` prints a complete config; `--motion 3d` one for the 3-D "
          "model (case.motion = \"3d\": sideslip, roll and yaw in [case.initial]).")
    return 0
