#!/usr/bin/env python3
"""Do the reproduction's answers depend on the numeric kernels?  ``iadsim reproduce`` run
twice, under this machine's kernels and under others (``tools/other_kernels.py``: another
OpenBLAS core type and XLA's CPU code one instruction set lower), each with an empty program
cache, then compared: every claim's verdict, every map cell's regime and solver status, and
Fig 6's fitted and linearised B.

    python benchmarks/compare_kernels.py [--grid N] [-o out/compare-kernels]

Default: the quick grid.  Exits 1 when a verdict or a cell's regime differs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
MAPS = ("fig06_constant_velocity", "fig07a_free_flight_neutral", "fig07b_free_flight_stable",
        "fig07c_free_flight_unstable", "gravity_off_free_flight_neutral")


def reproduce(folder: Path, grid: str | None, other: bool) -> float:
    iadsim = str(Path(sys.executable).with_name("iadsim"))
    command = [iadsim, "reproduce", "-o", str(folder), "--no-progress"]
    command += ["--grid", grid] if grid else ["--quick"]
    if other:
        command = [sys.executable, str(ROOT / "tools" / "other_kernels.py"), "--", *command]
    environment = dict(os.environ, IADSIM_CACHE_DIR=tempfile.mkdtemp(prefix="iadsim-kernels-"),
                       OPENBLAS_NUM_THREADS="1")
    start = time.perf_counter()
    subprocess.run(command, env=environment, check=False)
    return time.perf_counter() - start


def compare(first: Path, second: Path) -> int:
    claims = [{c["name"]: c["verdict"] for c in json.loads(
        (folder / "data" / "claims.json").read_text())} for folder in (first, second)]
    differing = sorted(name for name in claims[0] if claims[0][name] != claims[1].get(name))
    print(f"claims: {len(claims[0])} compared, {len(differing)} verdicts differ "
          f"{differing or ''}")
    changed = 0
    for name in MAPS:
        a, b = (xr.open_dataset(folder / "data" / f"{name}.nc") for folder in (first, second))
        for variable in ("regime", "status", "termination"):
            cells = int(np.sum(a[variable].values != b[variable].values))
            changed += cells if variable != "termination" else 0
            print(f"{name}: {variable} differs at {cells} of {a[variable].size} cells")
        print(f"  kernels: {a.attrs.get('blas_kernels')} / {a.attrs.get('xla_cpu_isa')} "
              f"against {b.attrs.get('blas_kernels')} / {b.attrs.get('xla_cpu_isa')}")
        for variable in ("b_long_per_s", "linear_decay_per_s", "max_abs_alpha_deg"):
            x, y = a[variable].values, b[variable].values
            both = np.isfinite(x) & np.isfinite(y)
            if both.any():
                print(f"  {variable}: max |difference| {np.max(np.abs(x - y)[both]):.3g} over "
                      f"{int(both.sum())} cells; finite in one only: "
                      f"{int(np.sum(np.isfinite(x) != np.isfinite(y)))}")
        if "fit_accepted" in a and a["fit_accepted"].values.any():
            flips = int(np.sum(a["fit_accepted"].values != b["fit_accepted"].values))
            print(f"  fit_accepted differs at {flips} cells")
    return 1 if differing or changed else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", help="reproduce --grid (default: --quick)")
    parser.add_argument("-o", "--output", type=Path, default=ROOT / "out" / "compare-kernels")
    args = parser.parse_args()
    folders = (args.output / "default-kernels", args.output / "other-kernels")
    for folder, other in zip(folders, (False, True), strict=True):
        seconds = reproduce(folder, args.grid, other)
        print(f"{folder.name}: {seconds:.1f} s", flush=True)
    return compare(*folders)


if __name__ == "__main__":
    sys.exit(main())
