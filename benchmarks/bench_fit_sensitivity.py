"""How much of the sweep's eq-28 fit is decided by rounding: the fit of each map's stored
alpha(t) against the fit of the same records perturbed by a few ulp.

For each map (its 32 x 32 histories, cached by ``benchmarks/fit_histories.py``), the sweep's
fit (``iadsim.analysis.fast_fit.fit_many``) of alpha(t) and of alpha(t) (1 + eps z), z
standard normal, one seed after another.  A cell whose ``fit_accepted`` flips, or whose
``b_long_per_s`` moves by more than ``--tolerance``, under a perturbation of eps = 1e-15
(about 4 ulp typically, a few tens at most over 4,000 samples) has an answer that
rounding decides: any change of the fit's or the integration's arithmetic, however
exact, may move it as much.  So this is the floor of
what a comparison of two fits (``bench_fit.py``'s "same answers") can resolve.  Each changed
cell is also counted by whether the pencil's guesses (``iadsim.analysis.fit.prepare``)
changed in number, the pencil's discrete choice.

Usage::

    python benchmarks/bench_fit_sensitivity.py [--eps 1e-15] [--seeds 2] [--maps ...]

Not a test: the counts are facts of these maps, this machine and its BLAS.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fit_histories  # noqa: E402


def fitted(series):
    """(b_long_per_s, accepted, pencil guesses) per record (None rows: NaN, False, 0)."""
    from threadpoolctl import threadpool_limits

    from iadsim.analysis import fit as reference
    from iadsim.analysis.fast_fit import fit_many

    rows = [i for i, s in enumerate(series) if s is not None]
    b = np.full(len(series), np.nan)
    accepted = np.zeros(len(series), dtype=bool)
    guesses = np.zeros(len(series), dtype=np.int64)
    for row, result in zip(rows, fit_many(series[i] for i in rows), strict=True):
        b[row], accepted[row] = result.b_long_per_s, result.accepted
    with threadpool_limits(1), np.errstate(all="ignore"):  # as fit_many's own pencil
        for row in rows:
            prepared = reference.prepare(*series[row])
            guesses[row] = len(getattr(prepared, "guesses", ()))
    return b, accepted, guesses


def perturbed(series, eps: float, seed: int):
    rng = np.random.default_rng(seed)
    return [None if s is None else (s[0], s[1] * (1.0 + eps * rng.standard_normal(s[1].size)))
            for s in series]


def changed(base, other, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """(cells whose fit_accepted flips, cells whose B moves > tolerance or turns NaN)."""
    (b0, a0, _), (b1, a1, _) = base, other
    flips = a0 != a1
    nan_changed = np.isnan(b0) != np.isnan(b1)
    with np.errstate(invalid="ignore"):
        moved = nan_changed | (np.abs(b0 - b1) > tolerance)
    return flips, moved


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=32, help="grid per axis (32)")
    parser.add_argument("--eps", type=float, default=1e-15, help="relative perturbation")
    parser.add_argument("--seeds", type=int, default=2, help="perturbations per map (2)")
    parser.add_argument("--tolerance", type=float, default=1e-4, help="|dB| bound [1/s]")
    parser.add_argument("--maps", nargs="*", help="the maps (default: all of reproduce's)")
    args = parser.parse_args(argv)
    if not args.maps:
        from iadsim.reproduce.maps import SWEEPS

        args.maps = list(SWEEPS)
    from iadsim.analysis.fast_fit import compile_kernels

    compile_kernels()
    print(f"eps {args.eps:g}, {args.seeds} seeds, |dB| bound {args.tolerance:g} 1/s")
    for name in args.maps:
        if not fit_histories.cache_path(name, args.n).exists():
            fit_histories.compute(name, args.n)
        series = fit_histories.load(name, args.n)
        cells = sum(s is not None for s in series)
        base = fitted(series)
        any_flip = np.zeros(len(series), dtype=bool)
        any_moved = np.zeros(len(series), dtype=bool)
        for seed in range(args.seeds):
            other = fitted(perturbed(series, args.eps, seed))
            flips, moved = changed(base, other, args.tolerance)
            pencil = (base[2] != other[2]) & (flips | moved)
            print(f"  {name} seed {seed}: fit_accepted flips at {int(flips.sum())}, B moves at "
                  f"{int(moved.sum())} of {cells} cells; {int(pencil.sum())} of them with "
                  f"another number of pencil guesses")
            any_flip |= flips
            any_moved |= moved
        either = any_flip | any_moved
        print(f"  {name}, any seed: flips {int(any_flip.sum())} "
              f"({100.0 * any_flip.sum() / cells:.2f} %), flips or B moved "
              f"{int(either.sum())} ({100.0 * either.sum() / cells:.2f} %)", flush=True)


if __name__ == "__main__":
    main()
