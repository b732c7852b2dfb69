"""Compute and cache alpha(t) of the five reproduce maps (for benchmarks/bench_fit.py).

Each map (``iadsim.reproduce.maps.SWEEPS`` at 32 x 32 unless ``--n``) is planned and
integrated chunk by chunk exactly as a sweep does (``plan_chunks``, ``build_batch``,
``solve_batch``), in this process, and its histories are written to
``out/fit_histories/<name>-<n>.npz``: ``alpha_deg`` (cases, samples) NaN-padded, ``time_s``
(the shared grid), ``final_time_s`` / ``final_alpha_deg`` (the stopping point appended when
it is not a grid point, as ``BatchResult.series``), ``ok`` and the integration wall time.

Usage::

    python benchmarks/fit_histories.py [--n 32] [--maps fig07a_free_flight_neutral ...]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

CACHE = Path(__file__).resolve().parents[1] / "out" / "fit_histories"


def cache_path(name: str, n: int) -> Path:
    return CACHE / f"{name}-{n}.npz"


def compute(name: str, n: int) -> Path:
    from iadsim.backends import jax_backend as jb
    from iadsim.reproduce.maps import Grid, sweep_spec
    from iadsim.sweep.chunks import build_batch, plan_chunks

    spec = sweep_spec(name, Grid(n, n))
    chunks, _ = plan_chunks(spec)
    rows, results, solve_s, first = [], [], 0.0, {}
    for chunk in chunks:
        cases = np.asarray(chunk.cases, dtype=np.int64)
        batch, _, _ = build_batch(spec, cases)
        padded = np.concatenate([np.arange(cases.size),
                                 np.full(spec.chunk_size - cases.size, cases.size - 1)])
        start = time.perf_counter()
        result = jb.solve_batch(batch.take(padded), spec.solver, chunk.solver)
        elapsed = time.perf_counter() - start
        if chunk.solver not in first:  # the first call of a solver compiles: not counted
            first[chunk.solver] = elapsed
        else:
            solve_s += elapsed
        rows.append(cases)
        results.append(result)
    width = max(r.alpha_deg.shape[1] for r in results)
    grid = max((r.time_s for r in results), key=len)
    alpha = np.full((spec.size, width), np.nan)
    final_time = np.full(spec.size, np.nan)
    final_alpha = np.full(spec.size, np.nan)
    saved = np.zeros(spec.size, dtype=np.int64)
    ok = np.zeros(spec.size, dtype=bool)
    timed_cases = 0
    for chunk, cases, result in zip(chunks, rows, results, strict=True):
        if first.get(chunk.solver) is None or chunk is not next(
                c for c in chunks if c.solver == chunk.solver):
            timed_cases += cases.size
        for row, case in enumerate(cases):
            ok[case] = result.status[row] == 0
            time_s, alpha_deg = result.series(row)
            count = int(result.n_saved[row])
            saved[case] = count
            alpha[case, :count] = alpha_deg[:count]
            if time_s.size > count:
                final_time[case], final_alpha[case] = time_s[-1], alpha_deg[-1]
    path = cache_path(name, n)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, alpha_deg=alpha, time_s=grid, n_saved=saved, final_time_s=final_time,
             final_alpha_deg=final_alpha, ok=ok, solve_s=solve_s, timed_cases=timed_cases,
             case=spec.case_name)
    print(f"{name}: {spec.size} cases, {len(chunks)} chunks, integration "
          f"{timed_cases / solve_s if solve_s else math.nan:.1f} cases/s (compiling chunks "
          f"excluded: {first})", flush=True)
    return path


def load(name: str, n: int = 32) -> list[tuple[np.ndarray, np.ndarray] | None]:
    """Per case (time [s], alpha [deg]) as ``BatchResult.series`` gives it (None: failed)."""
    with np.load(cache_path(name, n)) as stored:  # (an NpzFile reads on every access)
        data = {key: stored[key] for key in stored.files}
    grid = data["time_s"]
    out = []
    for case in range(data["alpha_deg"].shape[0]):
        if not data["ok"][case]:
            out.append(None)
            continue
        count = int(data["n_saved"][case])
        time_s, alpha = grid[:count], data["alpha_deg"][case, :count]
        if math.isfinite(data["final_time_s"][case]):
            time_s = np.append(time_s, data["final_time_s"][case])
            alpha = np.append(alpha, data["final_alpha_deg"][case])
        out.append((time_s, alpha))
    return out


def main(argv=None) -> None:
    from iadsim.reproduce.maps import SWEEPS

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=32)
    parser.add_argument("--maps", nargs="*", default=list(SWEEPS))
    args = parser.parse_args(argv)
    for name in args.maps:
        if not cache_path(name, args.n).exists():
            compute(name, args.n)


if __name__ == "__main__":
    main()
