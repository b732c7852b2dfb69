"""The batched backend on 3-D free flights: against the SciPy loop, and 10,000 dispersed
runs against R.

Measured, in this order:

1. R: ``python /work/shared/bench/reference.py`` in this sitting
   (:func:`reference_time.reference_seconds`);
2. (a) one chunk of ``--chunk`` dispersed 3-D free flights (soft hinges: Tsit5) solved by
   :func:`iadsim.backends.jax_backend.solve_batch`, compiled first, then timed warm;
   the SciPy loop (``iadsim.simulate``, LSODA) over the first ``--sample`` of the same
   cases; the throughput ratio (issue target >= 50x), both in one process;
3. (b) ``-n`` dispersed 3-D free flights (sideslip, roll rate, kappa_hat, eta_hat, a lateral
   c.m. offset) as a Monte Carlo run (:func:`iadsim.montecarlo.run`, no fits) on
   ``--workers`` processes with a fresh program cache (compilation included): wall time in
   units of R (issue target <= 120 R).

Usage::

    python benchmarks/bench_3d.py [-n 10000] [--chunk 256] [--sample 4] [--workers 2]

Not a test: numbers depend on the machine and its load (printed with the load average).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from reference_time import reference_seconds

ROOT = Path(__file__).resolve().parents[1]

#: The paper preset's roll inertias (estimates, docs/user-guide.md) [kg m^2].
ROLL_INERTIAS = {"aeroshell": {"roll_inertia_kg_m2": 3400.0},
                 "iad": {"roll_inertia_kg_m2": 588.0}}
DISPERSIONS = [
    {"path": "case.initial.beta_deg", "distribution": "uniform", "low": 0.0, "high": 5.0},
    {"path": "case.initial.p_deg_s", "distribution": "uniform", "low": 0.0, "high": 90.0},
    {"path": "interface.kappa_hat", "distribution": "lognormal", "median": 10.0,
     "sigma": 0.5},
    {"path": "interface.eta_hat", "distribution": "uniform", "low": 0.5, "high": 2.0},
    {"path": "vehicle.aeroshell.y_cm_m", "distribution": "normal", "mean": 0.0,
     "sigma": 0.005},
]


def tables(n: int, chunk: int) -> dict:
    return {"case": {"preset": "free-flight", "motion": "3d"},
            "vehicle": {"preset": "paper", "cmq": "stable", **ROLL_INERTIAS},
            "interface": {"kappa_hat": 10.0, "eta_hat": 1.0},
            "montecarlo": {"seed": 2026, "sampler": "lhs", "n": n, "chunk_size": chunk,
                           "fit": False, "dispersion": DISPERSIONS}}


def batched_vs_scipy(chunk: int, sample: int) -> None:
    from iadsim import montecarlo as mc
    from iadsim.backends import BackendOptions
    from iadsim.backends import jax_backend as jb
    from iadsim.montecarlo import sampling
    from iadsim.simulate import simulate
    from iadsim.sweep import cases as sweep_cases
    from iadsim.sweep.chunks import build_batch

    spec = mc.from_dict(tables(chunk, chunk))
    sweep = spec.sweep_spec(sampling.sample_values(spec, chunk))
    batch, _, _ = build_batch(sweep, np.arange(chunk))
    options = BackendOptions()
    radius = jb.spectral_radius(batch)
    picked = [options.solver_for(r, "3d") for r in radius]
    print(f"(a) {chunk} cases, spectral radius {radius.min():.0f}..{radius.max():.0f} 1/s "
          f"('auto' would pick {', '.join(f'{n} x {picked.count(n)}' for n in sorted(set(picked)))}"
          "; all solved with tsit5 here)")
    started = time.perf_counter()
    jb.solve_batch(batch, options, "tsit5")
    print(f"    first call (trace + compile + run): {time.perf_counter() - started:.1f} s")
    started = time.perf_counter()
    result = jb.solve_batch(batch, options, "tsit5")
    warm = time.perf_counter() - started
    print(f"    warm: {warm:.2f} s = {chunk / warm:.1f} runs/s; mean steps "
          f"{result.num_steps.mean():.0f}; terminations "
          f"{sorted({result.termination_name(i) for i in range(chunk)})}")
    started = time.perf_counter()
    for index in range(sample):
        run = sweep_cases.run_config(sweep, {path: values[0] for path, values in
                                             sweep.values_at([index]).items()})
        simulate(run.vehicle, run.environment, run.case)
    loop = (time.perf_counter() - started) / sample
    print(f"    SciPy loop: {loop:.2f} s per run ({sample} runs)")
    print(f"    batched / SciPy throughput (one process each, warm): {loop * chunk / warm:.1f}x"
          " (target >= 50x)")


def dispersed_runs(n: int, chunk: int, workers: int, r_s: float) -> None:
    env_before = os.environ.get("IADSIM_CACHE_DIR")
    with tempfile.TemporaryDirectory() as folder:
        os.environ["IADSIM_CACHE_DIR"] = str(Path(folder) / "cache")  # fresh: compile included
        code = (f"import sys, time; sys.path.insert(0, {str(ROOT / 'benchmarks')!r});"
                "from bench_3d import tables; from iadsim import montecarlo as mc;"
                "from iadsim.montecarlo import statistics; t = time.perf_counter();"
                f"d = mc.run(mc.from_dict(tables({n}, {chunk})), workers={workers});"
                "print(statistics.text(statistics.summarise(d)));"
                "print('WALL', time.perf_counter() - t)")
        import subprocess

        started = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              env={**os.environ, "PYTHONPATH": os.pathsep.join(
                                  [str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])},
                              check=False)
        wall = time.perf_counter() - started
    if env_before is None:
        os.environ.pop("IADSIM_CACHE_DIR", None)
    else:
        os.environ["IADSIM_CACHE_DIR"] = env_before
    if done.returncode != 0:
        raise SystemExit(done.stderr[-3000:])
    print(done.stdout.rstrip())
    print(f"(b) {n} dispersed 3-D free flights on {workers} processes, chunks of {chunk}: "
          f"{wall:.1f} s wall (fresh process and cache: compilation included) = "
          f"{wall / r_s:.1f} R (target <= 120 R); {n / wall:.1f} runs/s")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=10_000)
    parser.add_argument("--chunk", type=int, default=256)
    parser.add_argument("--sample", type=int, default=4, help="runs of the SciPy loop")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--skip-a", action="store_true")
    parser.add_argument("--skip-b", action="store_true")
    args = parser.parse_args(argv)
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()}")
    r_s = reference_seconds()
    print(f"R = {r_s:.2f} s")
    if not args.skip_a:
        batched_vs_scipy(min(args.chunk, 64), args.sample)
    if not args.skip_b:
        dispersed_runs(args.n, args.chunk, args.workers, r_s)
    print(f"R after = {reference_seconds():.2f} s; load average {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
