"""10,000 dispersed free flights of the paper vehicle with statistics, against R and a SciPy
loop.

Measured, in this order:

1. R: the wall time of ``python /work/shared/bench/reference.py`` (or ``--reference``), in
   this sitting;
2. ``iadsim montecarlo examples/montecarlo-free-flight.toml -n N`` in a fresh process with
   the program cache off (so compilation is included), no fits, statistics printed: its
   wall time, in units of R, and its throughput (runs/s);
3. a SciPy loop (``iadsim.simulate``, LSODA) over the first ``--sample`` runs of that
   dataset, each from its own run configuration (:func:`iadsim.montecarlo.run_configuration`):
   runs/s, and the ratio of the batched throughput to it.

Usage::

    python benchmarks/bench_montecarlo.py [-n 10000] [--sample 20] [--workers 2]

Not a test: numbers depend on the machine and its load (printed with the load average).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "examples" / "montecarlo-free-flight.toml"
REFERENCE = Path("/work/shared/bench/reference.py")


def timed(command, env=None) -> tuple[float, str]:
    started = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, env=env, check=False)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, command))} failed:\n{done.stderr[-3000:]}")
    return wall, done.stdout


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=10_000, help="runs (default 10,000)")
    parser.add_argument("--sample", type=int, default=20, help="runs of the SciPy loop")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--reference", type=Path, default=REFERENCE)
    parser.add_argument("--spec", type=Path, default=SPEC)
    args = parser.parse_args(argv)
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()}")
    r_s = float("nan")
    if args.reference.is_file():
        r_s, _ = timed([sys.executable, str(args.reference)])
        print(f"R (python {args.reference}): {r_s:.2f} s")
    else:
        print(f"R: {args.reference} not found")
    env = {**os.environ, "IADSIM_CACHE_DIR": "off",
           "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    with tempfile.TemporaryDirectory() as folder:
        output = Path(folder) / "mc.nc"
        wall, printed = timed([sys.executable, "-m", "iadsim.cli", "montecarlo", str(args.spec),
                               "-n", str(args.n), "-o", str(output), "--workers",
                               str(args.workers), "--no-progress"], env=env)
        print(printed.rstrip())
        print(f"batched: {args.n} runs in {wall:.1f} s wall (compilation and statistics "
              f"included) = {wall / r_s:.1f} R; {args.n / wall:.1f} runs/s")
        from iadsim import config, montecarlo
        from iadsim.simulate import simulate
        from iadsim.sweep import dataset as sweep_dataset

        dataset = sweep_dataset.read(output)
        started = time.perf_counter()
        for index in range(min(args.sample, args.n)):
            run = config.from_dict(montecarlo.run_configuration(dataset, index))
            simulate(run.vehicle, run.environment, run.case)
        loop = time.perf_counter() - started
        rate = min(args.sample, args.n) / loop
        print(f"SciPy loop: {min(args.sample, args.n)} runs in {loop:.1f} s = {rate:.2f} "
              f"runs/s; batched / SciPy throughput = {args.n / wall / rate:.1f}x "
              "(batched including compilation)")
    print(f"load average after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
