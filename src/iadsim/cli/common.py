"""Argument helpers shared by sub-commands: run flags that overlay a config file."""

import argparse
from pathlib import Path

from iadsim import config, presets
from iadsim.aero.linear import CMQ_SETTINGS
from iadsim.simulate import METHODS

#: What an absent config section means (documented in ``iadsim presets``).
SECTION_PRESETS = {"vehicle": {"preset": "paper"}, "case": {"preset": "free-flight"}}


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """CONFIG and the flags that override it (flags win over the file)."""
    parser.add_argument("config", nargs="?", type=Path,
                        help="TOML run description (default: the paper presets)")
    parser.add_argument("--case", choices=presets.CASES,
                        help="paper case preset (default: free-flight)")
    parser.add_argument("--kappa-hat", type=float, help="non-dimensional stiffness, eq (25)")
    parser.add_argument("--eta-hat", type=float, help="non-dimensional damping, eqs (26)-(27)")
    parser.add_argument("--kappa", type=float, help="interface stiffness [N m/rad]")
    parser.add_argument("--eta", type=float, help="interface damping [N m s/rad]")
    parser.add_argument("--cmq", choices=CMQ_SETTINGS, help="pitch damping setting")
    parser.add_argument("--no-gravity", action="store_true", help="switch gravity off")
    parser.add_argument("--rigid", action="store_true", help="lock the hinge (one rigid body)")
    parser.add_argument("--method", choices=METHODS, help="solve_ivp method (default LSODA)")
    parser.add_argument("--rtol", type=float, help="relative tolerance (default 1e-8)")
    parser.add_argument("--atol", type=float, help="absolute tolerance (default 1e-10)")
    parser.add_argument("--samples-per-s", type=float, help="output rate (default 200 /s)")


def overlay_from_args(args: argparse.Namespace) -> dict:
    """The flags as TOML tables to merge over the config file."""
    overlay: dict = {}
    if args.case:
        overlay["case"] = {"preset": args.case}
        overlay["environment"] = {"preset": presets.case_environment(args.case)}
    hats = {"kappa_hat": args.kappa_hat, "eta_hat": args.eta_hat}
    dims = {"kappa_nm_per_rad": args.kappa, "eta_nms_per_rad": args.eta}
    given = {k: v for k, v in {**hats, **dims}.items() if v is not None}
    if given:
        overlay["interface"] = {"preset": None, **given}  # flags replace the file's interface
    if args.cmq:
        overlay.setdefault("vehicle", {})["cmq"] = args.cmq
    if args.rigid:
        overlay.setdefault("vehicle", {})["rigid"] = True
    if args.no_gravity:
        overlay.setdefault("case", {})["gravity"] = False
    solver = {"method": args.method, "rtol": args.rtol, "atol": args.atol,
              "samples_per_s": args.samples_per_s}
    solver = {k: v for k, v in solver.items() if v is not None}
    if solver:
        overlay["solver"] = solver
    return overlay


def run_config_from_args(args: argparse.Namespace) -> config.RunConfig:
    overlay = overlay_from_args(args)
    if "interface" in overlay:
        overlay["interface"].pop("preset")
    tables = config.read_toml(args.config) if args.config else {}
    for section, default in SECTION_PRESETS.items():
        tables.setdefault(section, dict(default))  # an absent section is the paper preset
    if "interface" in overlay:  # the flags replace the bending spring-damper, not the twist
        own = tables.pop("interface", None)
        if isinstance(own, dict):
            overlay["interface"].update({k: v for k, v in own.items()
                                         if k in config.TWIST_KEYS})
    base_dir = args.config.resolve().parent if args.config else Path.cwd()
    return config.from_dict(config.merge(tables, overlay), base_dir)
