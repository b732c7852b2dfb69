"""Batch programs are exported once and loaded by later processes, with the same results."""

import os
import subprocess
import sys

import numpy as np
import pytest

SCRIPT = """
import sys
from iadsim.sweep import Axis, SweepSpec, run_sweep
spec = SweepSpec.of_preset("constant-velocity",
                           {"vehicle.cmq": "stable", "case.duration_s": 0.5},
                           axes=(Axis("interface.kappa_hat", (0.1, 1.0)),
                                 Axis("interface.eta_hat", (0.5,))), chunk_size=2, fit=False)
dataset, _ = run_sweep(spec, sys.argv[1], workers=1)
print("IMPORTED", sorted(name for name in ("diffrax", "equinox", "optimistix", "lineax")
                         if name in sys.modules))
"""


def run_in_new_process(cache, output) -> str:
    """Run SCRIPT; which of diffrax and its libraries it imported (its IMPORTED line)."""
    env = {**os.environ, "IADSIM_CACHE_DIR": str(cache), "OPENBLAS_NUM_THREADS": "1",
           "JAX_PLATFORMS": "cpu"}
    stdout = subprocess.run([sys.executable, "-c", SCRIPT, str(output)], check=True, env=env,
                            capture_output=True, text=True).stdout
    return next(line for line in stdout.splitlines() if line.startswith("IMPORTED "))[9:]


def test_a_second_process_loads_the_exported_program_and_gets_the_same_bits(tmp_path):
    """... and without importing diffrax (0.45-0.65 s), which only tracing needs."""
    from iadsim.sweep import dataset as sweep_dataset

    cache = tmp_path / "cache"
    traced = run_in_new_process(cache, tmp_path / "first.nc")
    assert traced == "['diffrax', 'equinox', 'lineax', 'optimistix']"
    entries = sorted((cache / "programs").glob("*.bin"))
    # the batch program and the spectral radius's Jacobian program
    assert [e.name.split("-")[0] for e in entries] == ["_jacobians", "solve"]
    assert all(entry.stat().st_size > 10_000 for entry in entries)
    written = [entry.stat().st_mtime_ns for entry in entries]
    assert run_in_new_process(cache, tmp_path / "second.nc") == "[]"
    assert sorted((cache / "programs").glob("*.bin")) == entries  # loaded, not re-exported
    assert [entry.stat().st_mtime_ns for entry in entries] == written
    first = sweep_dataset.read(tmp_path / "first.nc")
    second = sweep_dataset.read(tmp_path / "second.nc")
    for name in ("final_alpha_deg", "max_abs_alpha_deg", "num_steps"):
        assert first[name].values.tobytes() == second[name].values.tobytes(), name
    assert np.all(first["status"].values == "success")


def test_durations_share_one_program_and_integrate_alike():
    """The segment table is an input: a 1 s and a 2 s run of the same case use one program
    (one export, one compile) and take the same steps over their common segments."""
    from iadsim.backends import BackendOptions, segments
    from iadsim.sweep.chunks import build_batch
    from iadsim.sweep.spec import Axis, SweepSpec

    def solve(duration_s):
        spec = SweepSpec.of_preset("constant-velocity", {"case.duration_s": duration_s,
                                                         "interface.eta_hat": 0.5},
                                   points=(Axis("interface.kappa_hat", (0.3, 3.0)),))
        batch, _, _ = build_batch(spec, np.arange(spec.size))
        return segments.solve_batch(batch, BackendOptions(), "tsit5")

    programs = segments._flat_program.cache_info().currsize
    short, long = solve(1.0), solve(2.0)
    assert segments._flat_program.cache_info().currsize - programs <= 1
    assert segments.segment_capacity(-(-200 // segments.SEGMENT_POINTS)) == \
        segments.segment_capacity(-(-400 // segments.SEGMENT_POINTS))
    # Three whole 64-point segments (0.96 s) before the short run's last, clipped one.
    common = 1 + 3 * segments.SEGMENT_POINTS
    assert short.alpha_deg.shape[1] == 201 and long.alpha_deg.shape[1] == 401
    assert short.alpha_deg[:, :common].tobytes() == long.alpha_deg[:, :common].tobytes()
    assert np.all(short.status == 0) and np.all(long.status == 0)


@pytest.mark.parametrize("capacity", [16, 4])
def test_a_run_longer_than_a_window_goes_on_from_the_carried_state(monkeypatch, capacity):
    """Windows of segments, one program call each, take the steps one long loop takes: the
    same free flight (6 s: 19 segments of 0.32 s) in one window of 32 and in windows of 16
    (two) or 4 (five) gives the same bits, with a case stopped by its angle limit (carried
    as done through the windows after its own) and one flying on to the end."""
    from iadsim.backends import BackendOptions, segments
    from iadsim.sweep.chunks import build_batch
    from iadsim.sweep.spec import Axis, SweepSpec

    spec = SweepSpec.of_preset("free-flight", {"case.duration_s": 6.0,
                                               "interface.eta_hat": 2.0},
                               points=(Axis("interface.kappa_hat", (0.001, 3.0)),))
    batch, _, _ = build_batch(spec, np.arange(spec.size))
    whole = segments.solve_batch(batch, BackendOptions(), "tsit5")
    monkeypatch.setattr(segments, "MAX_SEGMENT_CAPACITY", capacity)
    assert segments.segment_capacity(19) == capacity
    windows = segments.solve_batch(batch, BackendOptions(), "tsit5")
    assert [whole.termination_name(row) for row in range(2)] == ["alpha", "duration"]
    last_window_s = (18 // capacity) * capacity * segments.SEGMENT_POINTS / 200.0
    assert whole.final_time_s[0] < last_window_s  # (stopped before the last window)
    for name in ("alpha_deg", "delta_theta_deg", "final_time_s", "final_state", "num_steps",
                 "num_rejected", "termination", "status"):
        assert getattr(whole, name).tobytes() == getattr(windows, name).tobytes(), name


def test_options_that_do_not_shape_a_program_share_it():
    from iadsim.backends import BackendOptions, segments

    chosen = segments.program_options(BackendOptions(solver="tsit5", samples_per_s=50.0,
                                                     stiff_radius_per_s=10.0), "tsit5")
    assert chosen == segments.program_options(BackendOptions(), "tsit5")
    assert segments.program_options(BackendOptions(rtol=1e-8, min_step_s=1e-6),
                                    "tsit5") == chosen  # inputs: segments.tolerances
    assert segments.program_options(BackendOptions(rtol=1e-8), "kvaerno5") != \
        segments.program_options(BackendOptions(), "kvaerno5")  # Newton iterates to rtol
    assert segments.program_options(BackendOptions(max_steps=10), "tsit5") != chosen
    gains = BackendOptions(implicit_pcoeff=0.2)
    assert segments.program_options(gains, "tsit5") == chosen  # no PI gains in Tsit5
    assert segments.program_options(gains, "kvaerno5") != \
        segments.program_options(BackendOptions(), "kvaerno5")


def test_tolerances_and_the_minimum_step_are_inputs_of_one_program():
    """One program runs every rtol, atol and minimum step: a tighter tolerance takes more
    steps and lands closer to a much tighter run, and a minimum step no step can meet fails
    every case at once."""
    from iadsim.backends import TERMINATIONS, BackendOptions, segments
    from iadsim.sweep.chunks import build_batch
    from iadsim.sweep.spec import Axis, SweepSpec

    spec = SweepSpec.of_preset("constant-velocity", {"case.duration_s": 1.0,
                                                     "interface.eta_hat": 0.5},
                               points=(Axis("interface.kappa_hat", (0.3, 3.0)),))
    batch, _, _ = build_batch(spec, np.arange(spec.size))
    programs = segments._flat_program.cache_info().currsize

    def solve(**options):
        return segments.solve_batch(batch, BackendOptions(solver="tsit5", **options), "tsit5")

    fine = {"atol_angle_rad": 1e-12, "atol_rate_rad_s": 1e-11}
    truth = solve(rtol=1e-12, atol_angle_rad=1e-15, atol_rate_rad_s=1e-14)
    loose, tight_rtol, tight = solve(rtol=1e-4), solve(rtol=1e-8), solve(rtol=1e-8, **fine)
    collapsed = solve(min_step_s=1.0)
    assert segments._flat_program.cache_info().currsize - programs <= 1
    assert np.all(loose.num_steps < tight_rtol.num_steps)
    assert np.all(tight_rtol.num_steps < tight.num_steps)
    assert np.all(tight.num_steps < truth.num_steps)

    def error(result):
        return np.max(np.abs(result.alpha_deg - truth.alpha_deg))
    # rtol 1e-8 alone stops at the default atol's error (1e-7 rad ~ 6e-6 deg); atol too
    # goes further: both reach the program at run time.
    assert error(tight_rtol) < error(loose) / 10, (error(loose), error(tight_rtol))
    assert error(tight) < error(tight_rtol) / 100, (error(tight_rtol), error(tight))
    assert np.all(collapsed.status == 1)
    assert {TERMINATIONS[t] for t in collapsed.termination} == {"solver-failure"}
    assert all("step size" in m or "dt" in m for m in collapsed.message), collapsed.message
