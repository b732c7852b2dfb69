"""The variable-projection eq-28 fit (``iadsim.analysis.fast_fit``, ``projection=True``)
against the reference (``iadsim.analysis.fit.fit_decay``, MINPACK on all parameters), on
the same stored alpha(t).

1. The histories of the five reproduce maps (32 x 32) are computed once with the batched
   backend, chunk by chunk as a sweep plans them, and cached under out/fit_histories/
   (``benchmarks/fit_histories.py``).
2. Today's fit (the reference) of every cell is computed once and cached beside them
   (``<map>-<n>-reference.npz``: it is the fixed answer the new fit is compared with).
3. Timed in this sitting, single-threaded (BLAS one thread): the reference and the new fit
   on the same cells of the free-flight neutral map (every ``--stride``-th cell for the
   slow reference, all cells for the new fit, and the new fit on the reference's cells),
   the batched integration of that map's chunks (compilation excluded), and R
   (``/work/shared/bench/reference.py``).
4. Same answers, on all five maps: max |dB| (``b_long_per_s``) over the cells both accept,
   the number of cells whose ``fit_accepted`` changes, and every changed cell with its
   reason.

Usage::

    python benchmarks/bench_fit.py [--stride 4] [--no-integration] [--maps ...]

Not a test: timings depend on the machine and its load (printed with them).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("XLA_FLAGS",
                      "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")

import argparse  # noqa: E402
import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fit_histories  # noqa: E402

FIELDS = ("b1_per_s", "omega1_rad_s", "b2_per_s", "omega2_rad_s", "b_long_per_s", "r2")
REFERENCE_R = Path("/work/shared/bench/reference.py")
TIMED_MAP = "fig07a_free_flight_neutral"


def _tabulate(fits) -> dict[str, np.ndarray]:
    out = {name: np.array([np.nan if f is None else getattr(f, name) for f in fits])
           for name in FIELDS}
    out["accepted"] = np.array([f is not None and f.accepted for f in fits])
    out["reason"] = np.array(["solver failed" if f is None else f.reason for f in fits])
    out["n_modes"] = np.array([0 if f is None else f.n_modes for f in fits])
    return out


def reference_results(name: str, n: int) -> dict[str, np.ndarray]:
    """Today's fit of every cell of a map (cached)."""
    from iadsim.analysis.fit import fit_decay

    path = fit_histories.CACHE / f"{name}-{n}-reference.npz"
    if path.exists():
        return dict(np.load(path))
    series = fit_histories.load(name, n)
    start = time.perf_counter()
    fits = [None if s is None else fit_decay(*s) for s in series]
    table = _tabulate(fits)
    table["seconds"] = np.array(time.perf_counter() - start)
    np.savez(path, **table)
    print(f"  cached today's fit of {name}: {len(series)} cells in {table['seconds']:.0f} s",
          flush=True)
    return table


def fast_results(series) -> tuple[dict[str, np.ndarray], float]:
    from iadsim.analysis.fast_fit import fit_many

    start = time.perf_counter()
    fits = [None] * len(series)
    rows = [i for i, s in enumerate(series) if s is not None]
    for row, fit in zip(rows, fit_many((series[i] for i in rows), projection=True), strict=True):
        fits[row] = fit
    return _tabulate(fits), time.perf_counter() - start


def time_reference(series, rows) -> float:
    from iadsim.analysis.fit import fit_decay

    start = time.perf_counter()
    for row in rows:
        fit_decay(*series[row])
    return time.perf_counter() - start


def integration_rate(name: str, n: int) -> tuple[float, int]:
    """Cases/s of the batched integration of a map's chunks (each solver's first chunk,
    which compiles, is run twice and timed the second time)."""
    from iadsim.backends import jax_backend as jb
    from iadsim.reproduce.maps import Grid, sweep_spec
    from iadsim.sweep.run import build_batch, plan_chunks

    spec = sweep_spec(name, Grid(n, n))
    chunks, _ = plan_chunks(spec)
    seen, seconds, cases = set(), 0.0, 0
    for chunk in chunks:
        rows = np.asarray(chunk.cases, dtype=np.int64)
        batch, _, _ = build_batch(spec, rows)
        padded = np.concatenate([np.arange(rows.size),
                                 np.full(spec.chunk_size - rows.size, rows.size - 1)])
        batch = batch.take(padded)
        if chunk.solver not in seen:
            jb.solve_batch(batch, spec.solver, chunk.solver)
            seen.add(chunk.solver)
        start = time.perf_counter()
        jb.solve_batch(batch, spec.solver, chunk.solver)
        seconds += time.perf_counter() - start
        cases += rows.size
    return cases / seconds, cases


def machine_reference() -> float:
    if not REFERENCE_R.exists():
        return math.nan
    text = subprocess.run([sys.executable, str(REFERENCE_R)], capture_output=True,
                          text=True, check=True).stdout
    return float(text.split(":")[1].split()[0])


def changed_cells(name: str, reference: dict, fast: dict, tolerance: float) -> list[str]:
    from iadsim.reproduce.maps import Grid, sweep_spec

    spec = sweep_spec(name, Grid(*(int(math.isqrt(reference["r2"].size)),) * 2))
    eta, kappa = (axis.values for axis in spec.axes)
    lines = []
    for row in range(reference["r2"].size):
        a, b = reference["accepted"][row], fast["accepted"][row]
        db = abs(reference["b_long_per_s"][row] - fast["b_long_per_s"][row])
        if a == b and not (a and db > tolerance):
            continue
        i, j = np.unravel_index(row, (len(eta), len(kappa)))
        lines.append(
            f"    cell {row} (eta_hat {eta[i]:.4g}, kappa_hat {kappa[j]:.4g}): accepted "
            f"{bool(a)} -> {bool(b)}, b_long {reference['b_long_per_s'][row]:.6g} -> "
            f"{fast['b_long_per_s'][row]:.6g}, R^2 {reference['r2'][row]:.6f} -> "
            f"{fast['r2'][row]:.6f}, omega {reference['omega1_rad_s'][row]:.4g}/"
            f"{reference['omega2_rad_s'][row]:.4g} -> {fast['omega1_rad_s'][row]:.4g}/"
            f"{fast['omega2_rad_s'][row]:.4g}; today: '{reference['reason'][row]}', new: "
            f"'{fast['reason'][row]}'")
    return lines


def main(argv=None) -> None:
    from iadsim.reproduce.maps import SWEEPS

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=32, help="grid per axis (32)")
    parser.add_argument("--stride", type=int, default=4,
                        help="time today's fit on every STRIDE-th cell (4)")
    parser.add_argument("--maps", nargs="*", default=list(SWEEPS))
    parser.add_argument("--no-integration", action="store_true",
                        help="skip timing the batched integration")
    parser.add_argument("--only-cached", action="store_true",
                        help="compare only maps whose reference fits are cached")
    parser.add_argument("--tolerance", type=float, default=1e-4, help="|dB| target [1/s]")
    args = parser.parse_args(argv)
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()}")
    for name in args.maps:
        if not fit_histories.cache_path(name, args.n).exists():
            fit_histories.compute(name, args.n)
        if not args.only_cached:
            reference_results(name, args.n)

    # ---- timing, this sitting
    r_s = machine_reference()
    print(f"R = {r_s:.2f} s (python {REFERENCE_R})", flush=True)
    series = fit_histories.load(TIMED_MAP, args.n)
    ok = [i for i, s in enumerate(series) if s is not None]
    subset = ok[::args.stride]
    from iadsim.analysis.fast_fit import fit_many

    fit_many([series[ok[0]]], projection=True)  # imports, first-call costs
    ref_s = time_reference(series, subset)
    start = time.perf_counter()
    fit_many((series[i] for i in subset), projection=True)
    fast_subset_s = time.perf_counter() - start
    _, fast_all_s = fast_results(series)
    samples = np.mean([series[i][0].size for i in ok])
    print(f"{TIMED_MAP} {args.n}x{args.n}: {len(ok)} cells, {samples:.0f} samples on average")
    print(f"  today's fit: {len(subset) / ref_s:8.2f} cases/s  ({len(subset)} cells, every "
          f"{args.stride}th)")
    print(f"  new fit:     {len(subset) / fast_subset_s:8.2f} cases/s  (same cells)   "
          f"ratio {ref_s / fast_subset_s:.1f}x")
    print(f"  new fit:     {len(ok) / fast_all_s:8.2f} cases/s  (all {len(ok)} cells)")
    if not args.no_integration:
        rate, cases = integration_rate(TIMED_MAP, args.n)
        print(f"  integration: {rate:8.2f} cases/s  (batched backend, {cases} cases, "
              f"compile excluded)   new fit / integration = {len(ok) / fast_all_s / rate:.2f}")
    print(f"  load average now {os.getloadavg()}", flush=True)

    # ---- same answers
    print(f"same answers (new fit against today's, |dB| target {args.tolerance:g} 1/s):")
    total_cells = total_changed = 0
    worst = 0.0
    for name in args.maps:
        if args.only_cached and not (fit_histories.CACHE / f"{name}-{args.n}-reference.npz"
                                     ).exists():
            print(f"  {name}: today's fit not cached, skipped")
            continue
        reference = reference_results(name, args.n)
        fast, seconds = fast_results(fit_histories.load(name, args.n))
        both = reference["accepted"] & fast["accepted"]
        db = np.abs(reference["b_long_per_s"] - fast["b_long_per_s"])[both]
        changed = int(np.sum(reference["accepted"] != fast["accepted"]))
        lines = changed_cells(name, reference, fast, args.tolerance)
        total_cells += reference["r2"].size
        total_changed += changed
        worst = max(worst, float(db.max()) if db.size else 0.0)
        print(f"  {name}: accepted {int(reference['accepted'].sum())} -> "
              f"{int(fast['accepted'].sum())}, both {int(both.sum())}, max |dB| "
              f"{db.max() if db.size else 0.0:.2e}, fit_accepted changed at {changed}; new "
              f"fit {reference['r2'].size / seconds:.1f} cases/s, today's "
              f"{reference['r2'].size / float(reference['seconds']):.1f} (when cached)")
        for line in lines:
            print(line)
    print(f"  all maps: max |dB| {worst:.2e} 1/s; fit_accepted the same on "
          f"{100.0 * (1 - total_changed / total_cells):.2f} % of {total_cells} cells")


if __name__ == "__main__":
    main()
