"""Chunks on a real dask.distributed LocalCluster give the serial result, bit for bit."""

import numpy as np
import pytest
import xarray as xr

from iadsim.sweep.history import SAMPLES
from iadsim.sweep.run import run_sweep
from iadsim.sweep.spec import Axis, SweepSpec

KAPPA, ETA = "interface.kappa_hat", "interface.eta_hat"


def spec():
    return SweepSpec.of_preset("constant-velocity",
                     axes=(Axis.log(KAPPA, 0.01, 1.0, 3), Axis(ETA, (0.5, 2.0))),
                     fixed={"vehicle.cmq": "unstable", "case.duration_s": 1.0}, chunk_size=2)


def test_local_cluster_matches_serial(tmp_path):
    serial, _ = run_sweep(spec(), tmp_path / "serial.nc", workers=1)
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        on_cluster, summary = run_sweep(spec(), tmp_path / "dask.nc", client=client)
        workers = client.scheduler_info()["workers"]
    assert summary.runner == "dask" and len(workers) == 2
    xr.testing.assert_identical(on_cluster, serial)
    for name in serial.data_vars:
        np.testing.assert_array_equal(on_cluster[name].values, serial[name].values)


def test_local_cluster_option_starts_and_stops_its_own_cluster(tmp_path):
    dataset, summary = run_sweep(spec(), tmp_path / "own.nc", cluster_workers=2)
    assert summary.runner == "dask" and summary.complete and summary.failures == 0
    assert dataset.sizes == {KAPPA: 3, ETA: 2, "sample": SAMPLES}


@pytest.mark.parametrize("address, cause", [("no port here", "ValueError"),
                                            ("tcp://127.0.0.1:1", "OSError")])
def test_unreachable_scheduler_is_an_input_error(address, cause):
    import dask

    from iadsim.errors import InputError

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}), \
            pytest.raises(InputError) as caught:
        run_sweep(spec(), scheduler=address)
    assert caught.value.field == "scheduler" and cause in str(caught.value)
    assert address in str(caught.value)
    # and dask is left as it was: no distributed scheduler without a client
    assert dask.config.get("scheduler", None) is None
