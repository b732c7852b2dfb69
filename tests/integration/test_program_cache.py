"""Batch programs are exported once and loaded by later processes, with the same results."""

import os
import subprocess
import sys

import numpy as np

SCRIPT = """
import sys
from iadsim.sweep import Axis, SweepSpec, run_sweep
spec = SweepSpec.of_preset("constant-velocity",
                           {"vehicle.cmq": "stable", "case.duration_s": 0.5},
                           axes=(Axis("interface.kappa_hat", (0.1, 1.0)),
                                 Axis("interface.eta_hat", (0.5,))), chunk_size=2, fit=False)
dataset, _ = run_sweep(spec, sys.argv[1], workers=1)
"""


def run_in_new_process(cache, output):
    env = {**os.environ, "IADSIM_CACHE_DIR": str(cache), "OPENBLAS_NUM_THREADS": "1",
           "JAX_PLATFORMS": "cpu"}
    subprocess.run([sys.executable, "-c", SCRIPT, str(output)], check=True, env=env,
                   capture_output=True, text=True)


def test_a_second_process_loads_the_exported_program_and_gets_the_same_bits(tmp_path):
    from iadsim.sweep import dataset as sweep_dataset

    cache = tmp_path / "cache"
    run_in_new_process(cache, tmp_path / "first.nc")
    entries = sorted((cache / "programs").glob("solve-batch-*.bin"))
    assert len(entries) == 1 and entries[0].stat().st_size > 10_000
    written = entries[0].stat().st_mtime_ns
    run_in_new_process(cache, tmp_path / "second.nc")
    assert sorted((cache / "programs").glob("*.bin")) == entries  # loaded, not re-exported
    assert entries[0].stat().st_mtime_ns == written
    first = sweep_dataset.read(tmp_path / "first.nc")
    second = sweep_dataset.read(tmp_path / "second.nc")
    for name in ("final_alpha_deg", "max_abs_alpha_deg", "num_steps"):
        assert first[name].values.tobytes() == second[name].values.tobytes(), name
    assert np.all(first["status"].values == "success")


def test_durations_share_one_program_and_integrate_alike():
    """The segment table is an input: a 1 s and a 2 s run of the same case use one program
    (one export, one compile) and take the same steps over their common segments."""
    from iadsim.backends import BackendOptions, segments
    from iadsim.sweep.run import build_batch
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


def test_options_that_do_not_shape_a_program_share_it():
    from iadsim.backends import BackendOptions, segments

    chosen = segments.program_options(BackendOptions(solver="tsit5", samples_per_s=50.0,
                                                     stiff_radius_per_s=10.0), "tsit5")
    assert chosen == segments.program_options(BackendOptions(), "tsit5")
    assert segments.program_options(BackendOptions(rtol=1e-8), "tsit5") != chosen
    gains = BackendOptions(implicit_pcoeff=0.2)
    assert segments.program_options(gains, "tsit5") == chosen  # no PI gains in Tsit5
    assert segments.program_options(gains, "kvaerno5") != \
        segments.program_options(BackendOptions(), "kvaerno5")
