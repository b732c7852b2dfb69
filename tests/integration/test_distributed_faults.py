"""A dask worker killed mid-sweep: the sweep completes with every case, identical to serial.

A real ``LocalCluster`` of two worker processes (each under a nanny that restarts it).  When
the first chunk comes back, the worker process that is busy with a chunk is sent SIGKILL;
the scheduler hands its chunks to the surviving (or restarted) worker.  Chunks are pure
functions of the spec, so the recomputed ones are the same numbers.
"""

import os
import signal

import numpy as np
import pytest

from iadsim.backends import BackendOptions
from iadsim.sweep import Axis, SweepSpec, run_sweep

KAPPA, ETA = "interface.kappa_hat", "interface.eta_hat"

#: Four soft cases (milliseconds each) and three stiff ones (~1e4 Tsit5 steps, 0.3-0.6 s
#: each), which keep the workers busy when the kill comes.
KAPPA_HATS = (0.1, 1.0, 10.0, 100.0, 1e6, 2e6, 4e6)


def sweep_spec():
    return SweepSpec.of_preset("constant-velocity", axes=(Axis(KAPPA, KAPPA_HATS),),
                     fixed={ETA: 0.5, "vehicle.cmq": "stable", "case.duration_s": 1.0},
                     solver=BackendOptions(solver="tsit5"), chunk_size=1)


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    from iadsim.sweep.distributed import worker_environment

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None, env=worker_environment())
    client = Client(cluster)
    yield client
    client.close()
    cluster.close()


def test_killed_worker_loses_no_case(client, tmp_path, assert_datasets_identical):
    spec = sweep_spec()
    pids = client.run(os.getpid)  # worker address -> process id
    assert len(pids) == 2
    killed = []

    def kill_a_busy_worker(done, total):
        if killed or done == 0:
            return
        busy = [(address, keys) for address, keys in client.processing().items()
                if keys and address in pids]
        if busy:
            address, keys = busy[0]
            os.kill(pids[address], signal.SIGKILL)
            killed.append((address, pids[address], done, len(keys)))

    dataset, summary = run_sweep(spec, tmp_path / "dask.nc", client=client,
                                 progress=kill_a_busy_worker)
    assert killed, "no worker was busy when a chunk came back: nothing was killed"
    address, pid, done_at_kill, chunks_lost = killed[0]
    print(f"killed worker {address} (pid {pid}) holding {chunks_lost} chunk(s) after "
          f"{done_at_kill} of {spec.size} cases")
    # The kill came mid-sweep, and took chunks with it that had to be computed again.
    assert done_at_kill < spec.size and chunks_lost >= 1
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)  # that process is gone
    assert summary.runner == "dask" and summary.complete
    assert summary.computed_cases == spec.size and summary.failures == 0
    np.testing.assert_array_equal(dataset["status"].values, ["success"] * spec.size)
    assert np.all(np.isfinite(dataset["final_alpha_deg"].values))

    reference, _ = run_sweep(spec, workers=1)
    assert_datasets_identical(reference, dataset)
