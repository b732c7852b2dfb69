#!/usr/bin/env python3
"""Run a command under numeric kernels that are not this machine's defaults.

    python tools/other_kernels.py [--blas] [--xla] -- COMMAND [ARG ...]

OpenBLAS and XLA pick their kernels by CPU, and the kernels round differently, so a test
that passes only under one machine's kernels passes by luck.  This sets, for COMMAND:

- ``--blas``: ``OPENBLAS_CORETYPE`` to a core type other than the one OpenBLAS runs here
  now (its own pick, or the ``OPENBLAS_CORETYPE`` this environment already sets, as CI
  machines often do): Haswell where that is an AVX-512 core (SkylakeX, Cooperlake,
  SapphireRapids), SkylakeX where it is not and the CPU has AVX-512, and on a CPU with AVX2
  but no AVX-512 (where the SkylakeX kernels stop the process with an illegal instruction)
  Sandybridge (AVX without FMA), or Haswell where Sandybridge is the one running;
- ``--xla``: ``XLA_FLAGS=--xla_cpu_max_isa=`` the instruction set one below the CPU's best
  (AVX2 on an AVX-512 CPU, AVX on an AVX2 one: code without FMA);
- neither flag: both.

It prints the settings it chose on standard error, then replaces itself with COMMAND.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
from iadsim.provenance import XLA_ISAS, cpu_flags, xla_isa  # noqa: E402

#: OpenBLAS core types whose kernels use AVX-512.
AVX512_CORES = ("skylakex", "cooperlake", "sapphirerapids")


def blas_core(environment: dict) -> str:
    """The core type OpenBLAS runs under ``environment`` (asked in a child process)."""
    probe = ("import numpy.linalg\nfrom threadpoolctl import threadpool_info\n"
             "print(next((p.get('architecture') or '' for p in threadpool_info() "
             "if p.get('user_api') == 'blas'), ''))")
    answer = subprocess.run([sys.executable, "-c", probe], env=environment, check=True,
                            capture_output=True, text=True)
    return answer.stdout.strip()


def other_blas_core(current: str, flags: frozenset) -> str:
    """A core type whose kernels differ from ``current``'s and that this CPU can run."""
    if "avx512f" in flags:
        return "Haswell" if current.lower() in AVX512_CORES else "SkylakeX"
    if "avx2" in flags:
        return "Haswell" if current.lower() == "sandybridge" else "Sandybridge"
    return "Nehalem"


def other_xla_isa(flags: frozenset) -> str:
    names = [name for name, _ in XLA_ISAS]
    best = names.index(xla_isa(flags)) if xla_isa(flags) in names else 0
    return names[max(best - 1, 0)]


def main(argv: list[str]) -> None:
    if "--" not in argv or argv.index("--") == len(argv) - 1:
        sys.exit("usage: other_kernels.py [--blas] [--xla] -- COMMAND [ARG ...]")
    split = argv.index("--")
    options, command = set(argv[:split]), argv[split + 1:]
    unknown = options - {"--blas", "--xla"}
    if unknown:
        sys.exit(f"other_kernels.py: unknown option {sorted(unknown)[0]}")
    both = not options
    flags = cpu_flags()
    environment = dict(os.environ)
    chosen = []
    if both or "--blas" in options:
        current = blas_core(environment)
        own = blas_core({k: v for k, v in environment.items() if k != "OPENBLAS_CORETYPE"})
        environment["OPENBLAS_CORETYPE"] = other_blas_core(current, flags)
        set_here = os.environ.get("OPENBLAS_CORETYPE")
        chosen.append(f"OPENBLAS_CORETYPE={environment['OPENBLAS_CORETYPE']} (running here: "
                      f"{current or 'unknown'}"
                      + (f", set by OPENBLAS_CORETYPE={set_here}; OpenBLAS's own pick: "
                         f"{own or 'unknown'})" if set_here else ")"))
    if both or "--xla" in options:
        isa = other_xla_isa(flags)
        kept = environment.get("XLA_FLAGS", "")
        environment["XLA_FLAGS"] = f"{kept} --xla_cpu_max_isa={isa}".strip()
        chosen.append(f"XLA_FLAGS={environment['XLA_FLAGS']} (CPU's best: {xla_isa(flags)})")
    print("other kernels: " + "; ".join(chosen), file=sys.stderr, flush=True)
    os.execvpe(command[0], command, environment)


if __name__ == "__main__":
    main(sys.argv[1:])
