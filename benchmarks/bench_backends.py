"""Batched JAX backend against a plain loop of SciPy ``solve_ivp``, side by side.

The same sample of cases spanning the map (kappa_hat 1e-3..1e3 and eta_hat 0.05..5, both
log-uniform, seeded) is integrated

- by the SciPy reference path, one case after the other (``iadsim.simulate``: LSODA,
  right-hand side on Python floats, rtol 1e-8, atol 1e-10), and
- by the batched backend in this same process: cases grouped by stiffness as a sweep does
  (Tsit5 / Kvaerno4), one compiled call per group.

Reported per case kind: cases per second of each (integration only, after compilation for
the batched path), their ratio, the compile time separately, and the largest deviations
of alpha(t) (same 200 /s grid) and of the fitted B (eq 28, both fits accepted).

``--maps`` also times the issue's map targets with the CLI in fresh processes (compile
included): a 32 x 32 constant-velocity map with fits, the three 32 x 32 free-flight maps
(cmq all) and a 256 x 256 linearised map.

Usage::

    python benchmarks/bench_backends.py [--cases 32] [--json out.json] [--maps]

Not a test: numbers depend on the machine and its load (they are printed with the CPU
count and the load average).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

KAPPA, ETA = "interface.kappa_hat", "interface.eta_hat"


def sample(case: str, count: int, seed: int, cmq: str):
    """(kappa_hat, eta_hat) pairs, log-uniform over the map."""
    rng = np.random.default_rng([seed, 0 if case == "free-flight" else 1])
    kappa_hat = 10.0 ** rng.uniform(-3.0, 3.0, count)
    eta_hat = 10.0 ** rng.uniform(np.log10(0.05), np.log10(5.0), count)
    return list(zip(kappa_hat.tolist(), eta_hat.tolist(), [cmq] * count, strict=True))


def run_scipy(case: str, points):
    from iadsim import SolverOptions, presets, simulate

    options = SolverOptions(method="LSODA", rtol=1e-8, atol=1e-10)
    trajectories, seconds = [], []
    for kappa_hat, eta_hat, cmq in points:
        scenario = presets.paper_scenario(case, kappa_hat, eta_hat, cmq)
        start = time.perf_counter()
        trajectories.append(simulate(scenario.vehicle, scenario.environment, scenario.case,
                                     options))
        seconds.append(time.perf_counter() - start)
    return trajectories, seconds


def run_jax(case: str, points, chunk_size: int, threads: int):
    """Batched solves as a sweep runs them: solver by stiffness, cases sorted by spectral
    radius and cut into chunks of ``chunk_size`` (the last one padded), ``threads`` chunks
    at a time (JAX releases the GIL while a compiled call runs)."""
    from concurrent.futures import ThreadPoolExecutor

    from iadsim.backends import BackendOptions
    from iadsim.backends import jax_backend as jb
    from iadsim.sweep.chunks import build_batch
    from iadsim.sweep.spec import Axis, SweepSpec

    spec = SweepSpec.of_preset(case, points=(Axis(KAPPA, tuple(p[0] for p in points)),
                                        Axis(ETA, tuple(p[1] for p in points)),
                                        Axis("vehicle.cmq", tuple(p[2] for p in points))))
    options = BackendOptions()
    start = time.perf_counter()
    batch, _, _ = build_batch(spec, np.arange(spec.size))
    radius = jb.spectral_radius(batch)
    plan_s = time.perf_counter() - start
    solvers = np.array([options.solver_for(r) for r in radius])
    chunks = []
    for name in sorted(set(solvers.tolist())):
        rows = np.flatnonzero(solvers == name)
        rows = rows[np.argsort(radius[rows], kind="stable")]
        for first in range(0, rows.size, chunk_size):
            part = rows[first:first + chunk_size]
            padded = np.concatenate([part, np.full(chunk_size - part.size, part[-1])])
            chunks.append((name, part, batch.take(padded)))
    compile_s = {}
    for name in sorted(set(solvers.tolist())):
        first = next(chunk for chunk in chunks if chunk[0] == name)[2]
        start = time.perf_counter()
        jb.solve_batch(first, options, name)  # compiles (if not done yet) and runs
        with_compile = time.perf_counter() - start
        start = time.perf_counter()
        jb.solve_batch(first, options, name)  # runs
        compile_s[name] = with_compile - (time.perf_counter() - start)
    series = [None] * spec.size

    def solve(chunk):
        name, part, sub = chunk
        return chunk, jb.solve_batch(sub, options, name)

    start = time.perf_counter()
    with ThreadPoolExecutor(max_workers=threads) as pool:
        done = list(pool.map(solve, chunks))
    run_s = time.perf_counter() - start
    groups = {}
    for (name, part, _), result in done:
        group = groups.setdefault(name, {"cases": 0, "chunks": 0, "max_steps": 0})
        group["cases"] += int(part.size)
        group["chunks"] += 1
        group["max_steps"] = max(group["max_steps"], int(result.num_steps.max()))
        for j, row in enumerate(part):
            series[row] = (result, j)
    return series, run_s, compile_s, plan_s, groups, radius


def compare(points, trajectories, series):
    from iadsim.analysis.fit import fit_decay
    from iadsim.backends import TERMINATIONS

    worst_alpha, worst_b, fits, mismatched = 0.0, 0.0, 0, []
    per_case = []
    for index, reference in enumerate(trajectories):
        result, j = series[index]
        time_s, alpha = result.series(j)
        row = {"kappa_hat": points[index][0], "eta_hat": points[index][1],
               "solver": result.solver, "termination_scipy": reference.termination,
               "termination_jax": TERMINATIONS[int(result.termination[j])]}
        if not reference.ok or result.status[j] != 0:
            row["note"] = "a path failed"
            per_case.append(row)
            continue
        if time_s.size != reference.time_s.size or row["termination_scipy"] != \
                row["termination_jax"]:
            mismatched.append(index)
        count = min(time_s.size, reference.time_s.size)
        d_alpha = float(np.max(np.abs(alpha[:count] - reference["alpha_deg"][:count])))
        worst_alpha = max(worst_alpha, d_alpha)
        ours = fit_decay(time_s, alpha)
        theirs = fit_decay(reference.time_s, reference["alpha_deg"])
        row.update(max_abs_dalpha_deg=d_alpha, b_scipy=theirs.b_long_per_s,
                   b_jax=ours.b_long_per_s, accepted_scipy=theirs.accepted,
                   accepted_jax=ours.accepted)
        if ours.accepted and theirs.accepted:
            fits += 1
            d_b = abs(ours.b_long_per_s - theirs.b_long_per_s)
            worst_b = max(worst_b, d_b)
            row["abs_db_per_s"] = d_b
        per_case.append(row)
    return worst_alpha, worst_b, fits, mismatched, per_case


def bench_case(case: str, count: int, seed: int, cmq: str, chunk_size: int,
               threads: list[int]) -> dict:
    points = sample(case, count, seed, cmq)
    batched = {n: run_jax(case, points, chunk_size, n) for n in threads}
    trajectories, scipy_each = run_scipy(case, points)
    scipy_s = float(np.sum(scipy_each))
    series = batched[threads[0]][0]
    worst_alpha, worst_b, fits, mismatched, per_case = compare(points, trajectories, series)
    first = batched[threads[0]]
    return {
        "case": case, "cases": count, "cmq": cmq, "chunk_size": chunk_size,
        "scipy_seconds": scipy_s, "scipy_cases_per_s": count / scipy_s,
        "scipy_slowest_case_s": float(np.max(scipy_each)),
        "jax": {str(n): {"seconds": b[1], "cases_per_s": count / b[1],
                         "ratio": scipy_s / b[1], "groups": b[4]}
                for n, b in batched.items()},
        "compile_seconds": first[2], "plan_seconds_incl_jacobian_compile": first[3],
        "max_abs_dalpha_deg": worst_alpha, "max_abs_db_per_s": worst_b,
        "fits_compared": fits, "termination_or_length_mismatches": mismatched,
        "per_case": per_case,
    }


MAPS = {
    "constant_velocity_32x32_fits": ["--case", "constant-velocity", "--kappa-hat",
                                     "1e-3:1e3:32", "--eta-hat", "0.05:5:32", "--log",
                                     "--cmq", "stable"],
    "free_flight_3x32x32_fits": ["--case", "free-flight", "--kappa-hat", "1e-3:1e3:32",
                                 "--eta-hat", "0.05:5:32", "--log", "--cmq", "all"],
    "linearised_256x256": ["--case", "constant-velocity", "--kappa-hat", "1e-3:1e3:256",
                           "--eta-hat", "0.05:5:256", "--log", "--cmq", "stable",
                           "--linear-only"],
}


def time_maps(names) -> dict:
    """Wall time of ``iadsim sweep`` for each map, in a fresh process (compile included)."""
    out = {}
    for name in names:
        with tempfile.TemporaryDirectory() as directory:
            target = Path(directory) / f"{name}.nc"
            command = [sys.executable, "-m", "iadsim", "sweep", *MAPS[name], "-o", str(target),
                       "--no-progress"]
            start = time.perf_counter()
            done = subprocess.run(command, capture_output=True, text=True)
            wall = time.perf_counter() - start
            out[name] = {"wall_seconds": wall, "returncode": done.returncode,
                         "summary": done.stdout.strip().splitlines()[-1:] or done.stderr[-500:]}
            print(f"  {name}: {wall:.1f} s  {out[name]['summary']}", flush=True)
    return out


def machine() -> dict:
    import diffrax
    import jax
    import scipy

    from iadsim import __version__

    return {"platform": platform.platform(), "python": platform.python_version(),
            "cpus": os.cpu_count(), "load_average_1_5_15": os.getloadavg(),
            "iadsim": __version__, "jax": jax.__version__, "diffrax": diffrax.__version__,
            "scipy": scipy.__version__, "numpy": np.__version__}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=32, help="cases per case kind")
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--cmq", default="stable", choices=("stable", "neutral", "unstable"))
    parser.add_argument("--case", choices=("free-flight", "constant-velocity", "both"),
                        default="both")
    parser.add_argument("--maps", nargs="*", choices=sorted(MAPS), default=None,
                        help="also time these map targets with the CLI (default: all)")
    parser.add_argument("--chunk-size", type=int, default=16,
                        help="cases per compiled batch (sorted by stiffness)")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2],
                        help="chunks in flight at once in this process (one run each)")
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args(argv)
    kinds = ("free-flight", "constant-velocity") if args.case == "both" else (args.case,)
    report = {"machine": machine(), "results": []}
    print(f"{report['machine']['cpus']} CPUs, load {report['machine']['load_average_1_5_15']}")
    for case in kinds:
        result = bench_case(case, args.cases, args.seed, args.cmq, args.chunk_size,
                            args.threads)
        report["results"].append(result)
        compile_text = ", ".join(f"{k} {v:.1f} s" for k, v in result["compile_seconds"].items())
        plan = result["plan_seconds_incl_jacobian_compile"]
        slowest = result["scipy_slowest_case_s"]
        lines = [f"{case}: {result['cases']} cases (cmq {result['cmq']})",
                 f"  SciPy LSODA loop     : {result['scipy_cases_per_s']:8.2f} cases/s "
                 f"({result['scipy_seconds']:.1f} s, slowest case {slowest:.1f} s)"]
        for threads, jax_result in result["jax"].items():
            lines.append(f"  batched JAX, {threads} thr. : {jax_result['cases_per_s']:8.2f} "
                         f"cases/s ({jax_result['seconds']:.2f} s) -> ratio "
                         f"{jax_result['ratio']:.1f} x")
        lines += [f"  compile              : {compile_text} (+ plan {plan:.1f} s)",
                  f"  max |d alpha|        : {result['max_abs_dalpha_deg']:.2e} deg",
                  f"  max |d B|            : {result['max_abs_db_per_s']:.2e} 1/s over "
                  f"{result['fits_compared']} accepted fits; mismatches "
                  f"{result['termination_or_length_mismatches']}"]
        print("\n".join(lines), flush=True)
    if args.maps is not None:
        print("map targets (iadsim sweep, fresh process, compile included):")
        report["maps"] = time_maps(args.maps or sorted(MAPS))
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=float))
        print(f"-> {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
