"""The sweep's eq-28 fit (``iadsim.analysis.fast_fit.fit_many``: MINPACK's iteration on the
normal equations, all records of a chunk at once) against the fit sweeps used before it
(``fit_decay`` through MINPACK itself, at ``OLD_FIT_COMMIT``), on the same stored alpha(t).

1. The histories of a map (32 x 32) are computed once with the batched backend, chunk by
   chunk as a sweep plans them, and cached under out/fit_histories/
   (``benchmarks/fit_histories.py``; the free-flight neutral map is the timed one).
2. The old fit (``src/iadsim/analysis/fit.py`` at ``OLD_FIT_COMMIT``, read with ``git show``
   and imported as a module) of every ``--stride``-th cell is computed once and cached
   beside them (``<map>-<n>-fit-<commit>-<stride>.npz``): it is the fixed answer the new fit
   is compared with.
3. Timed in this sitting, single-threaded (BLAS one thread), on the same cells of the
   free-flight neutral map: the old fit (every ``--time-stride``-th cell), the new fit on
   those cells and on all cells, and the batched integration of that map's chunks
   (compilation excluded); ``/work/shared/bench/reference.py`` gives the machine's speed
   (R).
4. Same answers, on every map given: max |dB| (``b_long_per_s``) over the cells both
   accept, the cells whose ``fit_accepted`` changes, and every cell that changes (either
   way, or by more than ``--tolerance`` in B) with both fits' B, omega, R^2 and reasons.

Usage::

    python benchmarks/bench_fit.py [--stride 1] [--time-stride 4] [--no-integration]
                                   [--no-timing] [--maps ...]

Not a test: timings depend on the machine and its load (printed with them).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fit_histories  # noqa: E402

FIELDS = ("b1_per_s", "omega1_rad_s", "b2_per_s", "omega2_rad_s", "b_long_per_s", "r2")
REFERENCE_R = Path("/work/shared/bench/reference.py")
TIMED_MAP = "fig07a_free_flight_neutral"
ROOT = Path(__file__).resolve().parents[1]

#: The fit sweeps used before the normal-equation iteration (MINPACK through ``leastsq`` on
#: the shared-basis model): the answers the maps were made with until then.
OLD_FIT_COMMIT = "2e2bc0c"


def old_fit_module():
    """``iadsim.analysis.fit`` as it was at ``OLD_FIT_COMMIT`` (its own module object)."""
    source = subprocess.run(["git", "show", f"{OLD_FIT_COMMIT}:src/iadsim/analysis/fit.py"],
                            cwd=ROOT, capture_output=True, text=True, check=True).stdout
    spec = importlib.util.spec_from_loader("iadsim_old_fit", loader=None)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # (its dataclasses look their module up)
    exec(compile(source, f"fit.py@{OLD_FIT_COMMIT}", "exec"), module.__dict__)
    return module


def _tabulate(fits) -> dict[str, np.ndarray]:
    out = {name: np.array([np.nan if f is None else getattr(f, name) for f in fits])
           for name in FIELDS}
    out["accepted"] = np.array([f is not None and f.accepted for f in fits])
    out["reason"] = np.array(["not fitted" if f is None else f.reason for f in fits])
    return out


def old_results(name: str, n: int, stride: int, old) -> dict[str, np.ndarray]:
    """The old fit of every ``stride``-th cell of a map (cached); other cells NaN."""
    path = fit_histories.CACHE / f"{name}-{n}-fit-{OLD_FIT_COMMIT}-{stride}.npz"
    if path.exists():
        return dict(np.load(path))
    series = fit_histories.load(name, n)
    start = time.perf_counter()
    with threadpool_limits(1):
        fits = [None if s is None or row % stride else old.fit_decay(*s)
                for row, s in enumerate(series)]
    table = _tabulate(fits)
    table["fitted"] = np.array([f is not None for f in fits])
    table["seconds"] = np.array(time.perf_counter() - start)
    np.savez(path, **table)
    print(f"  cached the old fit of {name}: {int(table['fitted'].sum())} cells in "
          f"{float(table['seconds']):.0f} s", flush=True)
    return table


def new_results(series) -> tuple[dict[str, np.ndarray], float]:
    """The sweep's fit (``fit_many``) of every case that has a history, and its seconds."""
    from iadsim.analysis.fast_fit import fit_many

    rows = [i for i, s in enumerate(series) if s is not None]
    start = time.perf_counter()
    fitted = fit_many(series[i] for i in rows)
    seconds = time.perf_counter() - start
    fits = [None] * len(series)
    for row, fit in zip(rows, fitted, strict=True):
        fits[row] = fit
    return _tabulate(fits), seconds


def time_old(series, rows, old) -> float:
    start = time.perf_counter()
    with threadpool_limits(1):
        for row in rows:
            old.fit_decay(*series[row])
    return time.perf_counter() - start


def integration_rate(name: str, n: int) -> tuple[float, int]:
    """Cases/s of the batched integration of a map's chunks (each solver's first chunk,
    which compiles, is run twice and timed the second time)."""
    from iadsim.backends import jax_backend as jb
    from iadsim.reproduce.maps import Grid, sweep_spec
    from iadsim.sweep.chunks import build_batch, plan_chunks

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


def changed_cells(name: str, old: dict, new: dict, tolerance: float) -> list[str]:
    """One line per compared cell whose acceptance changes or whose B moves > tolerance."""
    from iadsim.reproduce.maps import Grid, sweep_spec

    spec = sweep_spec(name, Grid(*(int(math.isqrt(old["r2"].size)),) * 2))
    eta, kappa = (axis.values for axis in spec.axes)
    lines = []
    for row in np.flatnonzero(old["fitted"]):
        a, b = old["accepted"][row], new["accepted"][row]
        db = abs(old["b_long_per_s"][row] - new["b_long_per_s"][row])
        if a == b and not (a and db > tolerance):
            continue
        i, j = np.unravel_index(row, (len(eta), len(kappa)))
        lines.append(
            f"    cell {row} (eta_hat {eta[i]:.4g}, kappa_hat {kappa[j]:.4g}): accepted "
            f"{bool(a)} -> {bool(b)}, b_long {old['b_long_per_s'][row]:.6g} -> "
            f"{new['b_long_per_s'][row]:.6g}, R^2 {old['r2'][row]:.6f} -> "
            f"{new['r2'][row]:.6f}, omega {old['omega1_rad_s'][row]:.4g}/"
            f"{old['omega2_rad_s'][row]:.4g} -> {new['omega1_rad_s'][row]:.4g}/"
            f"{new['omega2_rad_s'][row]:.4g}; old: '{old['reason'][row]}', new: "
            f"'{new['reason'][row]}'")
    return lines


def timing(args, old) -> None:
    """Old and new fit (and the integration) on the timed map, in this sitting."""
    r_s = machine_reference()
    print(f"R = {r_s:.2f} s (python {REFERENCE_R}); load average {os.getloadavg()}",
          flush=True)
    series = fit_histories.load(TIMED_MAP, args.n)
    ok = [i for i, s in enumerate(series) if s is not None]
    subset = ok[::args.time_stride]
    from iadsim.analysis.fast_fit import fit_many

    fit_many([series[ok[0]]])  # imports, first-call costs
    old_s = time_old(series, subset, old)
    start = time.perf_counter()
    fit_many(series[i] for i in subset)
    new_subset_s = time.perf_counter() - start
    _, new_all_s = new_results(series)
    samples = np.mean([series[i][0].size for i in ok])
    print(f"{TIMED_MAP} {args.n}x{args.n}: {len(ok)} cells, {samples:.0f} samples on average")
    print(f"  old fit:     {len(subset) / old_s:8.2f} cases/s  ({len(subset)} cells, every "
          f"{args.time_stride}th)")
    print(f"  new fit:     {len(subset) / new_subset_s:8.2f} cases/s  (same cells)   "
          f"ratio {old_s / new_subset_s:.2f}x")
    print(f"  new fit:     {len(ok) / new_all_s:8.2f} cases/s  (all {len(ok)} cells)")
    if not args.no_integration:
        rate, cases = integration_rate(TIMED_MAP, args.n)
        print(f"  integration: {rate:8.2f} cases/s  (batched backend, {cases} cases, "
              f"compile excluded)   new fit / integration = {len(ok) / new_all_s / rate:.2f}")
    print(f"  load average now {os.getloadavg()}", flush=True)


def same_answers(args, old) -> None:
    print(f"same answers (new fit against the old one, |dB| target {args.tolerance:g} 1/s):")
    compared = changed_total = 0
    worst = 0.0
    for name in args.maps:
        before = old_results(name, args.n, args.stride, old)
        fitted = before["fitted"]
        after, seconds = new_results([s if fitted[row] else None for row, s in
                                      enumerate(fit_histories.load(name, args.n))])
        both = fitted & before["accepted"] & after["accepted"]
        db = np.abs(before["b_long_per_s"] - after["b_long_per_s"])[both]
        changed = int(np.sum((before["accepted"] != after["accepted"])[fitted]))
        compared += int(fitted.sum())
        changed_total += changed
        worst = max(worst, float(db.max()) if db.size else 0.0)
        print(f"  {name}: {int(fitted.sum())} cells compared (every {args.stride}th), "
              f"accepted {int(before['accepted'][fitted].sum())} -> "
              f"{int(after['accepted'][fitted].sum())}, both {int(both.sum())}, max |dB| "
              f"{db.max() if db.size else 0.0:.2e}, fit_accepted changed at {changed}; new "
              f"fit {int(fitted.sum())} cells in {seconds:.0f} s")
        for line in changed_cells(name, before, after, args.tolerance):
            print(line)
    print(f"  all maps: max |dB| {worst:.2e} 1/s; fit_accepted the same on "
          f"{100.0 * (1 - changed_total / max(compared, 1)):.2f} % of {compared} cells")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=32, help="grid per axis (32)")
    parser.add_argument("--stride", type=int, default=1,
                        help="compare answers on every STRIDE-th cell (1)")
    parser.add_argument("--time-stride", type=int, default=4,
                        help="time the old fit on every TIME_STRIDE-th cell (4)")
    parser.add_argument("--maps", nargs="*", default=[TIMED_MAP])
    parser.add_argument("--no-integration", action="store_true",
                        help="skip timing the batched integration")
    parser.add_argument("--no-timing", action="store_true",
                        help="only compare the answers (no timing of the fits)")
    parser.add_argument("--tolerance", type=float, default=1e-4, help="|dB| target [1/s]")
    args = parser.parse_args(argv)
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()}")
    old = old_fit_module()
    for name in args.maps:
        if not fit_histories.cache_path(name, args.n).exists():
            fit_histories.compute(name, args.n)
        old_results(name, args.n, args.stride, old)
    if not args.no_timing:
        timing(args, old)
    same_answers(args, old)


if __name__ == "__main__":
    main()
