"""What the package ships and registers matches what exists."""

import tomllib
from pathlib import Path

from iadsim import cli

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "iadsim"


def test_package_data_globs_name_exactly_the_data_files():
    globs = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"]["iadsim"]
    matched = {path for pattern in globs for path in PACKAGE.glob(pattern)}
    assert all(any(PACKAGE.glob(pattern)) for pattern in globs), globs
    data = {path for path in PACKAGE.rglob("*") if path.is_file()
            and path.suffix not in (".py", ".pyc") and "__pycache__" not in path.parts}
    assert data == matched, sorted(map(str, data ^ matched))


def test_every_command_module_is_registered():
    modules = {path.stem for path in (PACKAGE / "cli").glob("*_cmd.py")}
    assert {module.__name__.rsplit(".", 1)[1] for module in cli.COMMAND_MODULES} == modules
    commands = cli.build_parser()._subparsers._group_actions[0].choices
    assert {"simulate", "sweep", "reproduce", "design", "report", "rerun"} <= set(commands)
