"""``iadsim design limit-cycle`` against R: one query and a 32 x 32 predicted amplitude map.

1. R: the time printed by ``python /work/shared/bench/reference.py`` (a fixed SciPy
   workload), in this sitting, before and after.
2. One query as the CLI in a fresh process (start-up and imports included):
   ``python -m iadsim design limit-cycle examples/limit-cycle.toml --format json``.
3. The same query in this process (three linearisations and a 180-amplitude scan).
4. The 32 x 32 predicted map over kappa_hat x eta_hat (no integration), in this process.

The issue's targets: a query <= 1 R, the map <= 5 R.

Usage::

    python benchmarks/bench_limit_cycle.py [--repeat 3]

Not a test: the numbers depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from reference_time import reference_seconds

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "limit-cycle.toml"




def best_of(repeat: int, function) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from iadsim import config
    from iadsim.analysis.modes import trim_state
    from iadsim.design.limit_cycle import aero_of, damping_affine, limit_cycles
    from iadsim.design.limit_cycle_map import predicted_map

    r_before = reference_seconds()
    command = [sys.executable, "-m", "iadsim", "design", "limit-cycle", str(EXAMPLE),
               "--format", "json"]
    cli = best_of(args.repeat, lambda: subprocess.run(command, capture_output=True,
                                                      check=True))
    run = config.load(EXAMPLE)
    state = trim_state(run.environment, run.case)

    def query():
        affine = damping_affine(run.vehicle, run.environment, run.case, state)
        return limit_cycles(affine, aero_of(run.vehicle))

    answer = query()
    in_process = best_of(args.repeat, query)
    kappa = np.logspace(-3, 3, 32)
    eta = np.logspace(np.log10(0.05), np.log10(5.0), 32)
    amplitudes = predicted_map(run.vehicle, run.environment, run.case, state, kappa, eta)
    mapped = best_of(args.repeat, lambda: predicted_map(run.vehicle, run.environment,
                                                        run.case, state, kappa, eta))
    r_after = reference_seconds()
    r = 0.5 * (r_before + r_after)
    cells = amplitudes.settled_amplitude_deg
    decays = int((cells == 0).sum())
    cycles = int(np.isfinite(cells).sum()) - decays
    print(f"R = {r_before:.2f} s before, {r_after:.2f} s after")
    print(f"query: {answer.message}")
    print(f"query, CLI in a fresh process: {cli:.3f} s = {cli / r:.2f} R (target <= 1 R)")
    print(f"query, in process:             {in_process:.4f} s = {in_process / r:.3f} R")
    print(f"32 x 32 predicted map:         {mapped:.3f} s = {mapped / r:.2f} R (target <= 5 R);"
          f" {decays} cells decay, {cycles} settle on a limit cycle, "
          f"{int(np.isposinf(cells).sum())} grow beyond the scan")


if __name__ == "__main__":
    main()
