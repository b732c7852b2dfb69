"""The package's import graph keeps its layers (the contracts in ``.importlinter``)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CHECK = ("import sys; from importlinter.cli import lint_imports; "
         "sys.exit(lint_imports(config_filename='.importlinter', no_cache=True, no_logo=True))")


def test_imports_run_down_the_layers_only():
    run = subprocess.run([sys.executable, "-c", CHECK], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "0 broken" in run.stdout and "2 kept" in run.stdout, run.stdout


def test_the_cli_and_a_rerun_import_no_integrator_or_optimiser():
    """What a rerun of finished work needs (the CLI, the reproduction's report side) starts
    without JAX, scipy.integrate (the SciPy path's, and ussa1976's) or scipy.optimize (the
    single fit's): each is imported where it is used."""
    code = ("import sys, iadsim, iadsim.cli, iadsim.reproduce, iadsim.sweep, iadsim.atmosphere; "
            "print(sorted(m for m in ('jax', 'scipy.integrate', 'scipy.optimize', 'ussa1976') "
            "if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert run.stdout.strip() == "[]"
    used = ("import sys, iadsim.atmosphere as a, iadsim.analysis.fit as f, numpy as np; "
            "a.us1976(); t = np.arange(400) / 50; "
            "r = f.fit_decay(t, np.exp(-0.1 * t) * np.cos(3 * t)); "
            "print(all(m in sys.modules for m in ('scipy.integrate', 'scipy.optimize')), "
            "round(r.b_long_per_s, 9), round(r.omega1_rad_s, 9))")
    run = subprocess.run([sys.executable, "-c", used], capture_output=True, text=True,
                         check=True, timeout=120)
    assert run.stdout.split() == ["True", "-0.1", "3.0"]
