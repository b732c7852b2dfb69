"""R, the machine's speed in this sitting: the seconds ``python /work/shared/bench/reference.py``
(a fixed SciPy workload) prints.  Benchmarks state their timings as ratios to it."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

REFERENCE = Path("/work/shared/bench/reference.py")


def reference_seconds() -> float:
    """R [s], or NaN where the reference script is not installed."""
    if not REFERENCE.is_file():
        return float("nan")
    out = subprocess.run([sys.executable, str(REFERENCE)], capture_output=True, text=True,
                         check=True).stdout
    return float(re.findall(r"([0-9.]+) seconds", out)[-1])
