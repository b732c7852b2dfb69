"""Where a small sweep's chunks run: this process, threads of it, or worker processes, side by
side on the same warm sweep.

The sweep is the 64-case free-flight map of issue 13 (kappa_hat 0.01-100 x eta_hat 0.1-3,
8 x 8, C_mQ neutral, fits on, the default chunk size: one chunk per solver).  A first run
warms the program cache; then each runner computes the sweep ``--repeat`` times,
alternating, without a store (nothing is resumed).  Printed: seconds of each run, the best
of each runner, its ratio to the serial run, and whether every variable of its dataset
equals the serial one bit for bit.

``/work/shared/bench/reference.py`` gives the machine's speed (R) before and after.

Usage::

    python benchmarks/bench_runners.py [--repeat 3] [--no-processes]

Not a test: timings depend on the machine and its load (printed with them).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from iadsim.sweep import Axis, SweepSpec, run_sweep
from iadsim.sweep.distributed import ProcessRunner, SerialRunner, ThreadRunner, default_workers

REFERENCE = Path("/work/shared/bench/reference.py")
SPEC = SweepSpec.of_preset(
    "free-flight", {"vehicle.cmq": "neutral"},
    axes=(Axis.log("interface.kappa_hat", 0.01, 100.0, 8),
          Axis.log("interface.eta_hat", 0.1, 3.0, 8)))


def reference_seconds() -> str:
    if not REFERENCE.exists():
        return "n/a"
    out = subprocess.run([sys.executable, str(REFERENCE)], capture_output=True, text=True,
                         check=True).stdout
    return out.split()[1] + " s"


def identical(expected, actual) -> bool:
    """Every variable equal bit for bit (NaN where NaN)."""
    for name in expected.variables:
        want, got = expected[name].values, actual[name].values
        if want.dtype.kind == "f":
            if not (np.array_equal(np.isnan(want), np.isnan(got))
                    and want[~np.isnan(want)].tobytes() == got[~np.isnan(got)].tobytes()):
                return False
        elif not np.array_equal(want, got):
            return False
    return True


def timed(make_runner):
    """(seconds, dataset, chunks) of one run of the sweep on a new runner (its start
    included)."""
    started = time.perf_counter()
    runner = make_runner()
    try:
        dataset, summary = run_sweep(SPEC, runner=runner)
    finally:
        runner.close()
    return time.perf_counter() - started, dataset, summary.chunks


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each runner")
    parser.add_argument("--no-processes", action="store_true",
                        help="leave out the worker processes")
    args = parser.parse_args()
    workers = max(2, default_workers())
    runners = {"serial": SerialRunner, f"threads ({workers})": lambda: ThreadRunner(workers)}
    if not args.no_processes:
        runners[f"processes ({workers})"] = lambda: ProcessRunner(workers)

    print(f"R before: {reference_seconds()}")
    _, serial, chunks = timed(SerialRunner)  # warms the program and kernel caches
    seconds = {name: [] for name in runners}
    same = dict.fromkeys(runners, True)
    for _ in range(args.repeat):
        for name, make in runners.items():
            elapsed, dataset, _ = timed(make)
            seconds[name].append(elapsed)
            same[name] &= identical(serial, dataset)
    best_serial = min(seconds["serial"])
    print(f"{SPEC.size}-case free-flight sweep, {chunks} chunks, warm; seconds per run:")
    for name, runs in seconds.items():
        print(f"  {name:15s} {' '.join(f'{s:6.2f}' for s in runs)}   best {min(runs):6.2f}   "
              f"serial / this {best_serial / min(runs):4.2f}   "
              f"bits {'identical' if same[name] else 'DIFFER'}")
    print(f"R after: {reference_seconds()}")
    return 0 if all(same.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
