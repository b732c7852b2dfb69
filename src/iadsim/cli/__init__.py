"""The ``iadsim`` command line.  Each sub-command lives in its own module with
``register(subparsers)``; a command only parses, calls the library and writes."""

import argparse
import importlib
import sys

from iadsim import __version__
from iadsim.errors import IadsimError

#: Sub-command modules, in the order ``iadsim --help`` lists them.
COMMAND_MODULES = (
    "iadsim.cli.simulate_cmd",
    "iadsim.cli.presets_cmd",
    "iadsim.cli.aero_cmd",
    "iadsim.cli.analysis_cmd",
    "iadsim.cli.sweep_cmd",
    "iadsim.cli.montecarlo_cmd",
    "iadsim.cli.rerun_cmd",
    "iadsim.cli.reproduce_cmd",
    "iadsim.cli.design_cmd",
    "iadsim.cli.report_cmd",
)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's usage errors: exit 2, no traceback
        self.print_usage(sys.stderr)
        self.exit(2, f"iadsim: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="iadsim", description="Flight dynamics of an entry aeroshell with a "
                     "flexibly attached inflatable aerodynamic decelerator (planar, 4 DOF).")
    parser.add_argument("--version", action="version", version=f"iadsim {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as missing:
            if missing.name == name:
                continue  # not built yet
            raise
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
