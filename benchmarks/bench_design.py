"""``iadsim design boundary`` against R and against a simulated-and-fitted grid.

1. R: the time printed by ``python /work/shared/bench/reference.py`` (a fixed SciPy
   workload) in this sitting.
2. The full constant-velocity boundary (C_mQ = 0, default box, >= 200 points, every point
   Newton-refined to |B| <= 1e-9 1/s), timed as the CLI in a fresh process:
   ``python -m iadsim design boundary --case constant-velocity --cmq neutral --format json``
   (start-up, imports and the one central-difference Jacobian included; no JAX).
3. The grid alternative: a sample of constant-velocity cases simulated (SciPy LSODA, the
   reference integrator) and fitted (eq 28) gives seconds per case, t_case.  A grid
   locates the line by the sign change between cells, linearly interpolated in log10
   kappa_hat; its error in each row is measured here on eigenvalue maps of the same
   line (the fitted B has the same zero set to within the fit's own error, so this is
   the most favourable case for the grid) for 32, 64 and 128 cells per row.  The error
   falls as h^2, which gives the cells per row N_k needed for a target accuracy; with one
   row per continued point on the line (N_e = the number of boundary points) the grid
   costs N_e * N_k * t_case.  Ratios are printed for the paper's coarse 32 x 32 grid
   (which is far less accurate than the continuation) and for a 1e-4-decade target.

Usage::

    python benchmarks/bench_design.py [--sample 6]

Not a test: the numbers depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from reference_time import reference_seconds

ROOT = Path(__file__).resolve().parents[1]




def boundary_wall() -> tuple[float, int]:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    started = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "iadsim", "design", "boundary", "--case",
                          "constant-velocity", "--cmq", "neutral", "--format", "json"],
                         capture_output=True, text=True, check=True, env=env).stdout
    wall = time.perf_counter() - started
    return wall, len(json.loads(out)["points"])


def seconds_per_fitted_case(sample: int) -> float:
    from iadsim import presets
    from iadsim.analysis.fit import fit_decay
    from iadsim.simulate import simulate

    rng = np.random.default_rng(11)
    started = time.perf_counter()
    for _ in range(sample):
        kappa_hat = 10.0 ** rng.uniform(-3, 3)
        eta_hat = 10.0 ** rng.uniform(math.log10(0.05), math.log10(5.0))
        s = presets.paper_scenario("constant-velocity", kappa_hat, eta_hat, "neutral")
        trajectory = simulate(s.vehicle, s.environment, s.case)
        fit_decay(trajectory.time_s, np.degrees(np.arctan2(trajectory.states[1],
                                                           trajectory.states[0])))
    return (time.perf_counter() - started) / sample


def interpolation_error(cells: int, rows: int = 24) -> float:
    """Largest |log10 kappa_hat| error of the linearly interpolated row sign change."""
    from iadsim import presets
    from iadsim.design import Margin, min_stiffness, trim_reference
    from iadsim.design.spectrum import spectrum

    s = presets.paper_scenario("constant-velocity", 1.0, 1.0, "neutral")
    trim = trim_reference(s.vehicle, s.environment, s.case)
    log_k = np.linspace(-3, 3, cells)
    worst = 0.0
    for eta in np.geomspace(0.05, 5.0, rows):
        exact = [math.log10(c.kappa_hat) for c in min_stiffness(trim, float(eta)).crossings]
        b = []
        for x in log_k:
            point = spectrum(trim, 10.0 ** x, float(eta))
            b.append(point.values[point.least_damped(Margin())].real)
        for j in range(cells - 1):
            if b[j] * b[j + 1] < 0:
                x = log_k[j] + (log_k[j + 1] - log_k[j]) * b[j] / (b[j] - b[j + 1])
                worst = max(worst, min(abs(x - e) for e in exact))
    return worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sample", type=int, default=6, help="simulated cases to time")
    args = parser.parse_args()
    print(f"cpus {os.cpu_count()}, load average {os.getloadavg()}")
    r = reference_seconds()
    wall, points = boundary_wall()
    print(f"R = {r:.2f} s (reference.py)")
    print(f"boundary: {points} points, {wall:.2f} s wall in a fresh process = {wall / r:.3f} R")
    t_case = seconds_per_fitted_case(args.sample)
    print(f"simulate + fit: {t_case:.3f} s per case (sample of {args.sample})")
    errors = {n: interpolation_error(n) for n in (32, 64, 128)}
    for n, e in errors.items():
        print(f"grid of {n} cells per row: worst interpolated crossing error {e:.2e} decades")
    # error ~ C h^2: fit C on the finest grid
    c = errors[128] * (6.0 / 127) ** -2
    target = 1e-4
    cells = int(math.ceil(6.0 / math.sqrt(target / c))) + 1
    coarse = 32 * 32 * t_case
    accurate = points * cells * t_case
    print(f"32 x 32 fitted grid (paper): {coarse:.0f} s = {coarse / wall:.0f} x the boundary "
          f"(and only ~{errors[32]:.1e}-decade accurate)")
    print(f"{target:g}-decade grid: {cells} cells per row x {points} rows = "
          f"{accurate:.3g} s = {accurate / wall:.3g} x the boundary")


if __name__ == "__main__":
    main()
