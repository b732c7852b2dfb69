"""Sweeps end to end: dataset contents, resumption after an interruption, the CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from threadpoolctl import threadpool_info, threadpool_limits

from iadsim.cli import main
from iadsim.sweep import dataset as sweep_dataset
from iadsim.sweep.distributed import ThreadRunner
from iadsim.sweep.history import SAMPLES
from iadsim.sweep.run import kept_cases, run_sweep
from iadsim.sweep.spec import Axis, SweepSpec, from_json
from iadsim.sweep.store import ChunkStore

KAPPA, ETA = "interface.kappa_hat", "interface.eta_hat"


def blas_threads() -> int:
    return max(pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas")


def small_spec(**changes):
    """3 x 3 constant-velocity cases, 1 s long, all soft: 5 chunks of 2."""
    settings = dict(
                    axes=(Axis.log(KAPPA, 0.01, 1.0, 3), Axis(ETA, (0.5, 1.0, 2.0))),
                    fixed={"vehicle.cmq": "stable", "case.duration_s": 1.0},
                    chunk_size=2)
    settings.update(changes)
    return SweepSpec.of_preset("constant-velocity", **settings)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted serial run."""
    path = tmp_path_factory.mktemp("reference") / "ref.nc"
    dataset, summary = run_sweep(small_spec(), path, workers=1)
    return path, dataset, summary


def test_dataset_has_named_dimensions_units_and_the_config(reference):
    path, dataset, summary = reference
    assert summary.complete and summary.cases == 9 and summary.failures == 0
    assert dataset.sizes == {KAPPA: 3, ETA: 3, "sample": SAMPLES}
    for name in ("b1_per_s", "omega1_rad_s", "b2_per_s", "omega2_rad_s", "r2", "fit_accepted",
                 "linear_decay_per_s", "regime", "final_time_s", "termination", "status"):
        assert dataset[name].dims == (KAPPA, ETA)
        assert dataset[name].attrs["long_name"]
    assert dataset["b1_per_s"].attrs["units"] == "1/s"
    assert dataset["interface.kappa_nm_per_rad"].attrs["units"] == "N m/rad"
    assert dataset["interface.eta_nms_per_rad"].dims == (KAPPA, ETA)
    assert from_json(dataset.attrs["spec_json"]) == small_spec()
    base = json.loads(dataset.attrs["base_config_json"])
    assert base["config"]["vehicle"]["aeroshell"]["mass_kg"] == 2648.0
    assert dataset.attrs["iadsim_version"]
    # Physics, not just shapes: 1 s of a stable case runs to its duration, and kappa
    # scales with kappa_hat (eq 25).
    assert np.all(dataset["termination"] == "duration")
    np.testing.assert_allclose(dataset["final_time_s"], 1.0, rtol=0, atol=1e-12)
    kappa = dataset["interface.kappa_nm_per_rad"].isel({ETA: 0}).values
    np.testing.assert_allclose(kappa / kappa[0], dataset[KAPPA] / 0.01, rtol=1e-13)
    # The file holds the same thing.
    xr.testing.assert_identical(sweep_dataset.read(path), dataset)


def test_growth_variables_are_nan_with_their_reason_where_there_is_no_window(reference):
    """1 s of the pitch motion holds three zero crossings: no two-cycle window, so no
    growth rate and no limit cycle -- NaN, each case saying why."""
    _, dataset, _ = reference
    for name, unit in (("growth_rate_at_stop_per_s", "1/s"), ("growth_rate_min_per_s", "1/s"),
                       ("growth_rate_max_per_s", "1/s"), ("limit_cycle_amplitude_deg", "deg"),
                       ("settled_growth_per_cycle", "1"), ("growth_windows", "1")):
        assert dataset[name].dims == (KAPPA, ETA) and dataset[name].attrs["units"] == unit
    for name in ("growth_rate_at_stop_per_s", "growth_rate_min_per_s",
                 "growth_rate_max_per_s", "limit_cycle_amplitude_deg",
                 "settled_growth_per_cycle"):
        assert np.all(np.isnan(dataset[name])), name
    assert np.all(dataset["growth_windows"] == 0)
    reasons = set(dataset["growth_reason"].values.ravel())
    assert reasons and all(r.endswith("zero crossings: a two-cycle window needs 5")
                           for r in reasons)
    assert not np.any(dataset["regime"] == "limit-cycle")


def test_interrupted_then_resumed_equals_uninterrupted(tmp_path, reference):
    _, uninterrupted, _ = reference
    spec = small_spec()
    path = tmp_path / "resumed.nc"
    partial, summary = run_sweep(spec, path, workers=1, stop_after_chunks=2)
    assert partial is None and not summary.complete and summary.computed_cases == 4
    store = ChunkStore(tmp_path / "resumed.nc.chunks", spec.content_hash())
    assert store.completed() == {0, 1}
    # A killed writer leaves at most a temporary file; another spec's chunks are not ours.
    ours = store.directory / f".{store.path(2).name}.x1y2.tmp"
    ours.write_bytes(b"garbage")
    theirs = store.directory / f".chunk-{'0' * 16}-00001.npz.x1y2.tmp"
    theirs.write_bytes(b"garbage")
    ChunkStore(store.directory, "0" * 16).write(3, {"case_index": np.array([0])})
    assert kept_cases(spec, path) == 4  # 2 chunks of 2; another spec's chunk 3 is not ours
    assert kept_cases(small_spec(chunk_size=3), path) == 0  # another spec: no manifest
    dataset, summary = run_sweep(spec, path, workers=1)
    assert summary.resumed_cases == 4 and summary.computed_cases == 5 and summary.complete
    assert not ours.exists() and theirs.exists()  # our leftover swept, another spec's kept
    xr.testing.assert_identical(dataset, uninterrupted)
    for name in dataset.data_vars:  # bit for bit, NaNs included
        np.testing.assert_array_equal(dataset[name].values, uninterrupted[name].values)
    # Rerunning a finished sweep computes nothing, and reads back the output it assembled.
    again, summary = run_sweep(spec, path, workers=1)
    assert summary.computed_cases == 0 and kept_cases(spec, path) == 9
    xr.testing.assert_identical(again, uninterrupted)


def test_a_finished_sweep_reads_its_output_back_until_a_chunk_or_the_output_changes(
        tmp_path, reference, monkeypatch):
    _, uninterrupted, _ = reference
    spec = small_spec()
    path = tmp_path / "finished.nc"
    run_sweep(spec, path, workers=1)
    store = ChunkStore(tmp_path / "finished.nc.chunks", spec.content_hash())
    reads = []
    real_read = ChunkStore.read
    monkeypatch.setattr(ChunkStore, "read", lambda self, i: reads.append(i) or real_read(self, i))
    again, summary = run_sweep(spec, path, workers=1)
    assert summary.computed_cases == 0 and reads == []  # not reassembled from the chunks
    xr.testing.assert_identical(again, uninterrupted)
    for name in again.data_vars:  # bit for bit, NaNs included, dtypes kept
        assert again[name].dtype == uninterrupted[name].dtype, name
        np.testing.assert_array_equal(again[name].values, uninterrupted[name].values)
    # A chunk rewritten since (same name, new time) or an output edited since: reassembled.
    chunk = store.path(3)
    chunk.write_bytes(chunk.read_bytes())
    run_sweep(spec, path, workers=1)
    assert sorted(reads) == list(range(5))
    reads.clear()
    sweep_dataset.write_netcdf(uninterrupted.isel({KAPPA: [0]}), path)
    again, _ = run_sweep(spec, path, workers=1)
    assert sorted(reads) == list(range(5))
    xr.testing.assert_identical(again, uninterrupted)
    reads.clear()
    run_sweep(spec, path, workers=1)
    assert reads == []


def test_a_finished_sweep_is_read_back_without_importing_jax(reference):
    """The rerun of a finished sweep needs no backend: JAX (about 3 s to import) is not
    loaded, and the summary says nothing was computed."""
    path, _, _ = reference
    script = ("import sys; from iadsim.sweep import dataset, run, spec; "
              f"s = spec.from_json(dataset.read({str(path)!r}).attrs['spec_json']); "
              f"_, summary = run.run_sweep(s, {str(path)!r}, workers=1); "
              "print(summary.computed_cases, summary.resumed_cases, 'jax' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.split() == ["0", "9", "False"], done.stderr


def test_local_processes_give_the_serial_result(tmp_path, reference):
    _, serial, _ = reference
    dataset, summary = run_sweep(small_spec(), tmp_path / "p.nc", workers=2)
    assert summary.runner == "processes"
    xr.testing.assert_identical(dataset, serial)


def test_threads_give_the_serial_result_bit_for_bit(tmp_path, reference,
                                                    assert_datasets_identical):
    """Chunks integrated and fitted side by side in two threads of this process (what a
    sweep of up to one chunk per core runs on by default), BLAS at two threads outside
    them (a user's shell): the runner holds it to one for both, and restores it."""
    _, serial, _ = reference
    with threadpool_limits(2, user_api="blas"):
        runner = ThreadRunner(2)
        try:
            dataset, summary = run_sweep(small_spec(), tmp_path / "t.nc", runner=runner)
            assert blas_threads() == 1
        finally:
            runner.close()
        assert blas_threads() == 2
    assert summary.runner == "threads" and summary.computed_cases == 9
    assert_datasets_identical(serial, dataset)


def test_list_dimension_and_other_parameters(tmp_path):
    spec = small_spec(axes=(), fixed={"vehicle.cmq": "neutral", "case.duration_s": 0.5,
                                      ETA: 1.0},
                      points=(Axis(KAPPA, (0.1, 1.0)), Axis("case.initial.alpha_deg", (2.0, 6.0))),
                      fit=False)
    dataset, _ = run_sweep(spec, workers=1)
    assert dataset.sizes == {"point": 2, "sample": SAMPLES}
    assert dataset["case.initial.alpha_deg"].dims == ("point",)
    assert dataset["case.initial.alpha_deg"].attrs["units"] == "deg"
    # Each case starts at its own alpha and, neutral C_mQ, moves away from it in 0.5 s.
    assert np.all(dataset["termination"] == "duration")
    assert np.all(np.isnan(dataset["b1_per_s"]))  # fits off
    np.testing.assert_array_equal(dataset["history_alpha_deg"].isel(sample=0), [2.0, 6.0])
    assert np.all(np.abs(dataset["final_alpha_deg"] - [2.0, 6.0]) > 1e-3)


def test_linear_only_map(tmp_path):
    spec = SweepSpec.of_preset("constant-velocity", fixed={"vehicle.cmq": "stable"},
                               linear_only=True,
                     axes=(Axis.log(KAPPA, 1e-3, 1e3, 5), Axis.log(ETA, 0.05, 5.0, 4)))
    dataset, summary = run_sweep(spec, tmp_path / "lin.nc")
    assert summary.complete and dataset["mode_decay_per_s"].dims[-1] == "mode"
    # Stable C_mQ: every oscillatory mode of the trim decays.
    assert np.all(dataset["linear_decay_per_s"] < 0)
    # A stiff hinge makes one rigid body: the pitch mode tends to the locked vehicle's.
    from iadsim import presets
    from iadsim.analysis.modes import linear_modes

    rigid = presets.paper_scenario("constant-velocity", 1.0, 1.0, "stable", rigid=True)
    (pitch,) = [m for m in linear_modes(rigid.vehicle, rigid.environment, rigid.case)
                if m.oscillatory]
    stiff = dataset["linear_omega_rad_s"].sel({KAPPA: 1e3}).values
    np.testing.assert_allclose(stiff, pitch.omega_rad_s, rtol=0.01)


# ----------------------------------------------------------------------------- CLI


ARGS = ["sweep", "--case", "constant-velocity", "--kappa-hat", "0.01:1:3", "--eta-hat",
        "0.5:2:2", "--log", "kappa-hat", "--cmq", "stable", "--set", "case.duration_s=1",
        "--chunk-size", "2", "--workers", "1"]


def test_cli_writes_netcdf_and_csv_with_a_summary(tmp_path, capsys):
    out = tmp_path / "map.nc"
    assert main([*ARGS, "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert "6 cases (6 computed), 0 failed, wall time" in captured.out
    assert "case" in captured.err  # the progress bar counts cases
    dataset = sweep_dataset.read(out)
    assert dataset.sizes == {KAPPA: 3, ETA: 2, "sample": SAMPLES}
    frame = __import__("pandas").read_csv(out.with_suffix(".csv"))
    assert len(frame) == 6 and {KAPPA, ETA, "b_long_per_s",
                                "interface.kappa_nm_per_rad"} <= set(frame.columns)
    np.testing.assert_allclose(np.sort(frame["b_long_per_s"]),
                               np.sort(dataset["b_long_per_s"].values.ravel()))
    assert main([*ARGS, "-o", str(out), "--no-progress"]) == 0
    assert "6 resumed" in capsys.readouterr().out


@pytest.mark.parametrize(("extra", "field"), [
    (["--kappa-hat", "1:0.1:3"], "interface.kappa_hat.lo"),
    (["--set", "vehicle.aeroshell.mas_kg=3"], "--set"),
    (["--rtol", "2"], "solver.rtol"),
])
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys, extra, field):
    argv = [*ARGS, *extra, "-o", str(tmp_path / "bad.nc")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("iadsim: error: ") and field in err
    assert not (tmp_path / "bad.nc").exists()


def test_overdamped_pitch_is_not_fitted_and_reports_its_slowest_root():
    # Fig 6's top-left cell (kappa_hat 0.035, eta_hat 5): both pitch roots are real and the
    # fitted 5.2 rad/s pole decays 100-fold in 0.5 s, before half a cycle.  The fit is not
    # accepted; the linearised column holds the least-damped pitch root.
    from iadsim import presets
    from iadsim.analysis.modes import linear_modes

    kappa_hat = 10.0 ** (-3.0 + 6.0 * 8 / 31)
    spec = SweepSpec.of_preset("constant-velocity", fixed={"vehicle.cmq": "neutral", ETA: 5.0},
                     axes=(Axis(KAPPA, (kappa_hat,)),), chunk_size=1)
    dataset, _ = run_sweep(spec, workers=1)
    case = dataset.isel({KAPPA: 0})
    assert not bool(case["fit_accepted"]) and "half a cycle" in str(case["fit_reason"].values)
    scenario = presets.paper_scenario("constant-velocity", kappa_hat, 5.0, "neutral")
    pitch = [m for m in linear_modes(scenario.vehicle, scenario.environment, scenario.case)
             if m.kind == "aeroshell-pitch"]
    assert pitch and not any(m.oscillatory for m in pitch)
    assert str(case["linear_mode_kind"].values) == "aeroshell-pitch"
    assert float(case["linear_omega_rad_s"]) == 0.0
    assert float(case["linear_decay_per_s"]) == max(m.decay_per_s for m in pitch)


def test_a_store_in_use_is_refused_and_then_free(tmp_path):
    # Two runs of one spec on one store would delete each other's half-written files.
    from iadsim.errors import InputError

    spec = small_spec()
    path = tmp_path / "busy.nc"
    store = ChunkStore(tmp_path / "busy.nc.chunks", spec.content_hash())
    with store.locked():
        with pytest.raises(InputError) as caught:
            run_sweep(spec, path, workers=1)
        assert caught.value.field == "output" and "locked" in str(caught.value)
        assert not path.exists()
    # released: the run goes ahead (a killed holder's lock goes with its process: see
    # tests/integration/test_interruption.py, whose rerun follows a SIGKILL)
    dataset, summary = run_sweep(spec, path, workers=1)
    assert summary.complete and path.exists()
