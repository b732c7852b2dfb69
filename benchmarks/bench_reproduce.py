"""Where the main job's time goes: ``iadsim reproduce`` split into compile, integration, fits,
I/O, figures and the single runs, against the machine-speed reference R.

Usage::

    python benchmarks/bench_reproduce.py [--quick] [--grid N] [--out DIR] [--json FILE]

It runs the reproduction in this process (``workers=1``, so every call can be timed;
``make run`` itself uses one worker per core) with timers wrapped around:

- ``solve_batch`` (batched integration): the first call of each compiled program counts as
  compile + one batch; its compile share is that call minus the mean of the program's later
  calls (its batches are alike: same chunk size, cases sorted by stiffness);
- the chunk's eq-28 fits;
- NetCDF / CSV writing;
- figure drawing (PNG);
- the SciPy runs (Table 2, validation, Figs 8-12) are the rest of the wall time, reported
  as "other".

Then it runs ``python ../shared/bench/reference.py`` (R) and prints each part as seconds and
as a multiple of R, and the ratio of the whole to the pure integration time.
"""

from __future__ import annotations

import argparse
import functools
import json
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT.parent / "shared" / "bench" / "reference.py"


def timed(module, name: str, bucket: str, totals: dict, calls: dict | None = None, key=None):
    """Replace ``module.name`` by a wrapper adding its wall time to ``totals[bucket]``."""
    original = getattr(module, name)

    @functools.wraps(original)
    def wrapper(*args, **kwargs):
        started = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            elapsed = time.perf_counter() - started
            totals[bucket] += elapsed
            if calls is not None:
                calls[key(*args, **kwargs)].append(elapsed)

    setattr(module, name, wrapper)
    return original


def reference_seconds() -> float:
    out = subprocess.run([sys.executable, str(REFERENCE)], capture_output=True, text=True,
                         check=True).stdout
    return float(out.split()[1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="the quick grid")
    parser.add_argument("--grid", type=int, help="N x N maps (default: reproduce's)")
    parser.add_argument("--out", type=Path, help="output folder (default: a temporary one)")
    parser.add_argument("--json", type=Path, help="write the numbers here")
    args = parser.parse_args()

    from iadsim import reproduce as reproduce_package
    from iadsim.analysis import fast_fit
    from iadsim.backends import jax_backend
    from iadsim.reproduce import figures, maps
    from iadsim.sweep import dataset as sweep_dataset

    totals: dict = defaultdict(float)
    calls: dict = defaultdict(list)
    timed(jax_backend, "solve_batch", "integration", totals, calls,
          key=lambda batch, options, solver: (batch.structure, solver, batch.size))
    timed(fast_fit, "fit_many", "fits", totals)  # imported by the chunk at call time
    for name in ("write_netcdf", "write_csv"):
        timed(sweep_dataset, name, "io", totals)
    for name in ("time_history", "moment_breakdown", "validation", "validation_curve",
                 "decay_maps", "regime_maps"):
        if hasattr(figures, name):
            timed(figures, name, "figures", totals)
    if args.grid:
        grid = maps.Grid(args.grid, args.grid)
        maps.FULL = grid
    out = args.out or Path(tempfile.mkdtemp(prefix="bench-reproduce-"))
    if out.exists() and args.out is None:
        shutil.rmtree(out)
    started = time.perf_counter()
    result = reproduce_package.reproduce(out, quick=args.quick, show_progress=False,
                                         workers=1)
    wall = time.perf_counter() - started
    compile_s = 0.0
    for durations in calls.values():
        if len(durations) > 1:
            steady = sum(durations[1:]) / (len(durations) - 1)
            compile_s += max(durations[0] - steady, 0.0)
        else:
            compile_s += durations[0] * 0.9  # one call: mostly compilation
    integration = totals["integration"] - compile_s
    parts = {"compile": compile_s, "integration": integration, "fits": totals["fits"],
             "io": totals["io"], "figures": totals["figures"]}
    parts["other (single runs, planning, report)"] = wall - sum(parts.values())
    r = reference_seconds()
    print(f"R (../shared/bench/reference.py, this sitting): {r:.2f} s")
    held = sum(claim.verdict == "reproduced" for claim in result.claims)
    print(f"reproduce{' --quick' if args.quick else ''}: {wall:.1f} s = {wall / r:.1f} R; "
          f"{held} of {len(result.claims)} claims reproduced")
    for name, seconds in parts.items():
        print(f"  {name:40s} {seconds:8.1f} s  {seconds / r:6.2f} R  "
              f"{100 * seconds / wall:5.1f} %")
    print(f"  whole / pure integration: {wall / max(integration, 1e-9):.2f}")
    if args.json:
        args.json.write_text(json.dumps({"reference_s": r, "wall_s": wall, **parts},
                                        indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
