"""The SciPy reference path's right-hand side on Python floats (``EquationsOfMotion.one_state``,
:mod:`iadsim.scalar_math`) against the same functions on numpy 0-d values, side by side.

1. One evaluation of the vector field at random states of the paper's envelope: microseconds
   per call of each, and their ratio (the values are bit for bit the same:
   ``tests/unit/test_scalar_math.py``).
2. ``iadsim.simulate`` (LSODA, rtol 1e-8, atol 1e-10) of paper cases, once with
   ``one_state`` (as it runs) and once with it replaced by the numpy evaluation: seconds per
   run (best of ``--repeat``), their ratio, and whether the two trajectories are identical.

``/work/shared/bench/reference.py`` gives the machine's speed (R) before and after.

Usage::

    python benchmarks/bench_scipy_path.py [--repeat 3] [--calls 5000]

Not a test: timings depend on the machine and its load (printed with them).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from iadsim import presets, simulate
from iadsim.dynamics import EquationsOfMotion, equations_for

REFERENCE = Path("/work/shared/bench/reference.py")
CASES = [("free-flight", 3.0, 2.0, "neutral"), ("free-flight", 0.1, 0.5, "unstable"),
         ("constant-velocity", 3.0, 2.0, "neutral"), ("constant-velocity", 1e3, 2.0, "stable")]


def reference_seconds() -> str:
    if not REFERENCE.exists():
        return "n/a"
    out = subprocess.run([sys.executable, str(REFERENCE)], capture_output=True, text=True)
    return out.stdout.strip().split()[-2] + " s" if out.returncode == 0 else "n/a"


def per_call_us(function, states) -> float:
    start = time.perf_counter()
    for y in states:
        function(0.0, y)
    return (time.perf_counter() - start) / len(states) * 1e6


def _numpy_field(self, t, y):
    return self(t, y)


def best_runs(scenario, repeat: int):
    """(seconds, trajectory) of the best of ``repeat`` runs with Python floats and with the
    numpy evaluation, the two alternating (so that a change of the machine's speed hits
    both)."""
    scalar_field = EquationsOfMotion.one_state
    best = {"floats": (float("inf"), None), "numpy": (float("inf"), None)}
    for _ in range(repeat):
        for kind in best:
            EquationsOfMotion.one_state = scalar_field if kind == "floats" else _numpy_field
            try:
                start = time.perf_counter()
                trajectory = simulate(scenario.vehicle, scenario.environment, scenario.case)
                elapsed = time.perf_counter() - start
            finally:
                EquationsOfMotion.one_state = scalar_field
            if elapsed < best[kind][0]:
                best[kind] = (elapsed, trajectory)
    return best["floats"], best["numpy"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--calls", type=int, default=5000)
    args = parser.parse_args()
    print(f"R = {reference_seconds()} (before)")

    scenario = presets.paper_scenario("free-flight", 3.0, 2.0, "neutral")
    eom = equations_for(scenario.vehicle, scenario.environment, scenario.case)
    rng = np.random.default_rng(0)
    speed, alpha = rng.uniform(100.0, 4000.0, args.calls), rng.uniform(-0.5, 0.5, args.calls)
    states = np.column_stack([speed * np.cos(alpha), speed * np.sin(alpha),
                              rng.uniform(-1, 1, (args.calls, 4)),
                              rng.uniform(0, 40e3, args.calls), np.zeros(args.calls)])
    numpy_us, scalar_us = per_call_us(eom, states), per_call_us(eom.one_state, states)
    print(f"vector field, {args.calls} states: numpy {numpy_us:.1f} us, Python floats "
          f"{scalar_us:.1f} us per call, ratio {numpy_us / scalar_us:.2f}x")

    for case_name, kappa_hat, eta_hat, cmq in CASES:
        case = presets.paper_scenario(case_name, kappa_hat, eta_hat, cmq)
        (floats_s, floats), (numpy_s, numpy_run) = best_runs(case, args.repeat)
        same = np.array_equal(floats.states, numpy_run.states) and \
            np.array_equal(floats.time_s, numpy_run.time_s)
        print(f"{case_name:17s} k^={kappa_hat:g} e^={eta_hat:g} {cmq:8s} nfev {floats.nfev:6d}: "
              f"numpy {numpy_s:.3f} s, floats {floats_s:.3f} s, ratio {numpy_s / floats_s:.2f}x, "
              f"identical {same}")
    print(f"R = {reference_seconds()} (after)")


if __name__ == "__main__":
    main()
