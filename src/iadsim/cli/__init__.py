"""The ``iadsim`` command line.  Each sub-command lives in its own module with
``register(subparsers)``; a command only parses, calls the library and writes.

Start-up: the command modules import at the top what parsing and the light commands need.
The library parts that run sweeps (:mod:`iadsim.sweep.run`, :mod:`iadsim.reproduce`:
xarray, and JAX once something is computed) or draw with matplotlib
(:mod:`iadsim.design.figures`, :mod:`iadsim.explorer`) are imported in the handlers that run
them -- ``sweep``, ``rerun``, ``reproduce``, ``report``, ``design --figure`` -- so that
``iadsim --help``, ``simulate`` or ``presets`` do not pay those imports (JAX about 3 s,
matplotlib about 1 s on this machine).
"""

import argparse
import sys

from iadsim import __version__
from iadsim.cli import (
    aero_cmd,
    analysis_cmd,
    design_cmd,
    identify_cmd,
    montecarlo_cmd,
    presets_cmd,
    report_cmd,
    reproduce_cmd,
    rerun_cmd,
    simulate_cmd,
    sweep_cmd,
)
from iadsim.errors import IadsimError

#: Sub-command modules, in the order ``iadsim --help`` lists them.
COMMAND_MODULES = (simulate_cmd, presets_cmd, aero_cmd, analysis_cmd, sweep_cmd, montecarlo_cmd,
                   rerun_cmd, reproduce_cmd, design_cmd, identify_cmd, report_cmd)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's usage errors: exit 2, no traceback
        self.print_usage(sys.stderr)
        self.exit(2, f"iadsim: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="iadsim", description="Flight dynamics of an entry aeroshell with a "
                     "flexibly attached inflatable aerodynamic decelerator (planar, 4 DOF).")
    parser.add_argument("--version", action="version", version=f"iadsim {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in COMMAND_MODULES:
        module.register(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except IadsimError as error:
        print(f"iadsim: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"iadsim: error: {error.filename or ''}: {error.strerror or error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("iadsim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
