"""A resumed sweep is the uninterrupted one, bit for bit, fits included (issue 13, item 3).

The procedure: a constant-velocity map (the paper's 5 s record, 1001 samples
per case) is run whole with ``workers=2``, so its chunks are computed in spawned worker
processes (one BLAS thread each, :func:`iadsim.sweep.distributed.worker_environment`).
Then, for each chunk in turn, the store is copied with that one chunk file removed (what a
SIGKILL leaves) and the same call completes it.  With one chunk missing the run computes
it in this process (``make_runner`` uses no pool for a single chunk), whose history
differs from the workers': other programs compiled and run before, other allocations, and
BLAS with two threads instead of one (held so here, whatever OPENBLAS_NUM_THREADS the
suite runs with: a two-thread OpenBLAS sums the pencil's Gram matrix in another order,
which is what changed b1/omega1/b2/b_long by up to 6e-11 at 18-64 cells of a
16 x 16 map).  Every variable must come back identical, NaN where NaN.
"""

import shutil

import pytest
from threadpoolctl import threadpool_limits

from iadsim.backends import BackendOptions
from iadsim.sweep import Axis, SweepSpec, run_sweep
from iadsim.sweep.store import default_directory

CHUNK_SIZE = 2

SPEC = SweepSpec.of_preset(
    "constant-velocity", {"vehicle.cmq": "neutral"},
    axes=(Axis.log("interface.kappa_hat", 0.01, 10.0, 4),
          Axis.log("interface.eta_hat", 0.1, 3.0, 4)),
    solver=BackendOptions(solver="tsit5"), chunk_size=CHUNK_SIZE)


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    path = tmp_path_factory.mktemp("whole") / "map.nc"
    dataset, summary = run_sweep(SPEC, path, workers=2)
    assert summary.complete and summary.runner == "processes"
    assert summary.failures == 0
    return path, dataset


def test_the_map_has_fits_to_compare(whole):
    # The comparison below is only as strong as the fits it compares: most cells fitted.
    _, dataset = whole
    assert int(dataset["fit_accepted"].sum()) >= SPEC.size // 2


def test_each_dropped_chunk_is_recomputed_bit_for_bit(whole, tmp_path,
                                                      assert_datasets_identical):
    path, dataset = whole
    store = default_directory(path)
    chunk_files = sorted(store.glob("chunk-*.npz"))
    assert len(chunk_files) == SPEC.size // CHUNK_SIZE
    for dropped in chunk_files:
        copy = tmp_path / dropped.stem / path.name
        shutil.copytree(store, default_directory(copy))
        (default_directory(copy) / dropped.name).unlink()
        with threadpool_limits(2, user_api="blas"):
            again, summary = run_sweep(SPEC, copy, workers=2)
        assert summary.computed_cases == CHUNK_SIZE and summary.runner == "serial"
        assert_datasets_identical(dataset, again)
