"""Reproducibility and provenance of sweeps.

- The same spec gives the same NetCDF file, byte for byte, run after run and whether the
  chunks run in this process, in local worker processes or on a dask cluster.
- The file records the spec (grid, fixed values, solver settings, chunk size), its content
  hash, the package version and the resolved first case.
- ``iadsim rerun FILE`` recomputes the sweep from the file alone and reproduces it; its
  ``--compare`` notices a changed value and a tampered spec is refused.

The grid mixes runs stopped by the alpha limit (an event inside a batch) with runs to the
end of the duration, two cases a batch: the case where batch composition could matter.
"""

import dataclasses
import json
import shutil
import tomllib

import numpy as np
import pytest

import iadsim
from iadsim.backends import BackendOptions
from iadsim.cli import main
from iadsim.sweep import Axis, SweepSpec, run_sweep
from iadsim.sweep import dataset as sweep_dataset
from iadsim.sweep.spec import from_dict, from_json

KAPPA, ETA, RATE = "interface.kappa_hat", "interface.eta_hat", "case.initial.q_deg_s"


def sweep_spec():
    return SweepSpec.of_preset(
        "constant-velocity",
        axes=(Axis(KAPPA, (0.1, 1.0, 10.0)), Axis(RATE, (0.0, 20.0, 40.0))),
        fixed={"vehicle.cmq": "stable", ETA: 0.5, "case.duration_s": 1.0,
              "case.max_abs_alpha_deg": 6.0},
        solver=BackendOptions(solver="tsit5"), chunk_size=2)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """(spec, dataset, path) of a serial run."""
    spec = sweep_spec()
    path = tmp_path_factory.mktemp("serial") / "sweep.nc"
    dataset, summary = run_sweep(spec, path, workers=1)
    assert summary.runner == "serial" and summary.complete and summary.chunks == 5
    # Both kinds of ending are in the grid (else the event path is not exercised).
    assert set(dataset["termination"].values.ravel()) == {"alpha", "duration"}
    return spec, dataset, path


def test_a_second_serial_run_writes_the_same_bytes(serial, tmp_path):
    spec, _, first = serial
    again = tmp_path / "sweep.nc"
    run_sweep(spec, again, workers=1)
    assert again.read_bytes() == first.read_bytes()


@pytest.mark.parametrize("where", [{"workers": 2}, {"cluster_workers": 2}],
                         ids=["processes", "dask"])
def test_parallel_and_distributed_runs_write_the_same_bytes(serial, tmp_path, where):
    spec, _, first = serial
    path = tmp_path / "sweep.nc"
    _, summary = run_sweep(spec, path, **where)
    assert summary.runner == ("processes" if "workers" in where else "dask")
    assert summary.computed_cases == spec.size
    assert path.read_bytes() == first.read_bytes()


def test_the_file_records_spec_version_and_solver_settings(serial):
    spec, _, path = serial
    attrs = sweep_dataset.read(path).attrs
    assert attrs["iadsim_version"] == iadsim.__version__
    assert attrs["spec_hash"] == spec.content_hash()
    assert from_json(attrs["spec_json"]) == spec
    assert from_dict(tomllib.loads(attrs["spec_toml"])) == spec
    recorded = json.loads(attrs["spec_json"])["sweep"]
    assert recorded["solver"] == dataclasses.asdict(spec.solver)
    assert recorded["chunk_size"] == spec.chunk_size
    import diffrax
    import jax

    assert f"JAX {jax.__version__}" in attrs["source"]
    assert f"diffrax {diffrax.__version__}" in attrs["source"]
    base = json.loads(attrs["base_config_json"])
    assert base["config"]["case"]["max_abs_alpha_deg"] == 6.0 and base["eta_hat"] == 0.5
    assert base["config"]["vehicle"]["aeroshell"]["mass_kg"] > 0
    assert base["config"]["environment"]["gravity_m_s2"] is not None


def test_rerun_from_the_file_alone_reproduces_it(serial, tmp_path, capsys):
    _, _, first = serial
    alone = tmp_path / "elsewhere" / "recorded.nc"  # no chunk store next to it
    alone.parent.mkdir()
    shutil.copy(first, alone)
    again = tmp_path / "again.nc"
    assert main(["rerun", str(alone), "-o", str(again), "--workers", "1", "--compare"]) == 0
    out = capsys.readouterr().out
    assert "9 computed, 0 resumed" in out and "identical to" in out
    assert again.read_bytes() == first.read_bytes()


def test_rerun_compare_reports_a_changed_value(serial, tmp_path, capsys):
    _, dataset, _ = serial
    altered = dataset.copy(deep=True)
    values = altered["final_alpha_deg"].values
    values[0, 0] = np.nextafter(values[0, 0], np.inf)  # one bit
    recorded = tmp_path / "altered.nc"
    sweep_dataset.write_netcdf(altered, recorded)
    assert main(["rerun", str(recorded), "-o", str(tmp_path / "again.nc"), "--workers", "1",
                 "--compare"]) == 1
    out = capsys.readouterr().out
    assert "differs" in out and "final_alpha_deg" in out
    assert "in 1: final_alpha_deg" in out  # that variable and no other


def test_rerun_refuses_a_spec_that_does_not_match_its_hash(serial, tmp_path, capsys):
    _, dataset, _ = serial
    tampered = dataset.copy()
    spec = json.loads(tampered.attrs["spec_json"])
    spec["interface"]["eta_hat"] = 0.6
    tampered.attrs = {**tampered.attrs, "spec_json": json.dumps(spec)}
    recorded = tmp_path / "tampered.nc"
    sweep_dataset.write_netcdf(tampered, recorded)
    output = tmp_path / "again.nc"
    assert main(["rerun", str(recorded), "-o", str(output)]) == 2
    assert "spec_hash" in capsys.readouterr().err
    assert not output.exists()
