import os
import shutil
import tempfile
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
os.environ.setdefault("JAX_ENABLE_X64", "1")
# As iadsim.backends.jax_backend sets it, but before any test module imports equinox (via
# diffrax or optimistix) ahead of the backend: batch programs can then be exported.
os.environ.setdefault("EQX_ON_ERROR", "nan")

#: The suite's own program cache: made by the first pytest process (the xdist controller),
#: inherited by its workers and by every ``iadsim`` subprocess a test starts, removed at
#: the end.  Compiled batch programs are shared across the suite's processes (the same
#: programs recur in dozens of tests), but never with the user's ~/.cache/iadsim or another
#: run (tests/integration/test_program_cache.py gives its subprocesses a cache of their own).
SUITE_CACHE = "IADSIM_SUITE_CACHE_DIR"
_OWNS_CACHE = SUITE_CACHE not in os.environ
if _OWNS_CACHE:
    os.environ[SUITE_CACHE] = tempfile.mkdtemp(prefix="iadsim-suite-cache-")
os.environ["IADSIM_CACHE_DIR"] = os.environ[SUITE_CACHE]

from iadsim.stored_runs import stored_runs  # noqa: E402 -- after the environment (no JAX)


@pytest.fixture(scope="module")
def suite_stored_runs():
    """SciPy single runs shared across the suite's physics tests (``iadsim.stored_runs``, in
    the suite's cache folder): a run of the same inputs and package source is integrated by
    the first test module that makes it and read back by the others.  Not for tests that
    patch the integrator (a stored run would bypass the patch)."""
    with stored_runs(Path(os.environ[SUITE_CACHE]) / "runs") as folder:
        yield folder


def _share_stored_runs(source: Path, target: Path) -> None:
    """Copy the stored runs of ``source`` that ``target`` lacks (each atomically)."""
    target.mkdir(parents=True, exist_ok=True)
    for entry in source.glob("run-*.npz"):
        if not (target / entry.name).exists():
            temporary = target / f".{entry.name}.{os.getpid()}.tmp"
            shutil.copyfile(entry, temporary)
            os.replace(temporary, target / entry.name)


@pytest.fixture(scope="session")
def share_stored_runs():
    """``share_stored_runs(source, target)``: the runs stored in ``source`` that ``target``
    lacks are copied there (the key is the inputs' digest, so a copy is the same run)."""
    return _share_stored_runs


def pytest_unconfigure(config):
    if _OWNS_CACHE and not hasattr(config, "workerinput"):
        shutil.rmtree(os.environ[SUITE_CACHE], ignore_errors=True)


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", help="run the long studies")


#: The longest files (measured with ``--durations``), first in collection order.  xdist 3.9
#: hands out whole files (``--dist loadfile``) sorted by their number of tests, so this order
#: only decides among files of equal count.  (With ``--no-loadscope-reorder`` it decides all,
#: but the long process-spawning files then ran at once: 983 s against 713 s with xdist's
#: own order, measured.)
LONGEST_FIRST = (
    "integration/test_reproduce.py", "validation/test_jax_vs_scipy.py",
    "integration/test_interruption.py", "integration/test_sweep.py",
    "integration/test_any_vehicle_sweeps.py", "validation/test_conservation.py",
    "integration/test_cli_simulate.py", "integration/test_reproducibility.py",
    "integration/test_sweep_dask.py", "integration/test_fault_sweeps.py",
    "integration/test_distributed_faults.py", "validation/test_paper_stability_claims.py",
    "integration/test_program_cache.py", "integration/test_newtonian_flight.py",
    "validation/test_modes_vs_fit.py", "integration/test_montecarlo.py",
)


def _rank(item) -> int:
    path = item.path.as_posix()
    return next((i for i, name in enumerate(LONGEST_FIRST) if path.endswith(name)),
                len(LONGEST_FIRST))


def pytest_collection_modifyitems(config, items):
    items.sort(key=_rank)  # stable: the order within a file and among the rest is kept
    if config.getoption("--run-slow"):
        return
    skip = pytest.mark.skip(reason="slow study: use --run-slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


def _assert_datasets_identical(expected, actual):
    """Same variables, dimensions and attributes; every value equal bit for bit (NaN where
    NaN)."""
    assert expected.attrs == actual.attrs
    assert set(expected.variables) == set(actual.variables)
    for name in expected.variables:
        want, got = expected[name], actual[name]
        assert want.dims == got.dims, name
        assert want.attrs == got.attrs, name
        want, got = want.values, got.values
        assert want.dtype == got.dtype and want.shape == got.shape, name
        if want.dtype.kind == "f":
            nan = np.isnan(want)
            assert np.array_equal(nan, np.isnan(got)), name
            assert want[~nan].tobytes() == got[~nan].tobytes(), name
        else:
            np.testing.assert_array_equal(got, want, err_msg=name)


@pytest.fixture
def assert_datasets_identical():
    """``assert_datasets_identical(expected, actual)``: xarray datasets equal bit for bit."""
    return _assert_datasets_identical
