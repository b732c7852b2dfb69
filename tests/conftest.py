import os

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("JAX_ENABLE_X64", "1")


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", help="run the long studies")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-slow"):
        return
    skip = pytest.mark.skip(reason="slow study: use --run-slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
