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
