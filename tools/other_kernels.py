#!/usr/bin/env python3
"""Run a command under numeric kernels that are not this machine's defaults.

    python tools/other_kernels.py [--blas] [--xla] -- COMMAND [ARG ...]

OpenBLAS and XLA pick their kernels by CPU, and the kernels round differently, so a test
that passes only under one machine's kernels passes by luck.  This sets, for COMMAND:

- ``--blas``: ``OPENBLAS_CORETYPE`` to a core type other than the one OpenBLAS picks here:
  Haswell where it picks an AVX-512 core (SkylakeX, Cooperlake, SapphireRapids), SkylakeX on
  another CPU with AVX-512, and Sandybridge (AVX without FMA) on a CPU with AVX2 but no
  AVX-512, where the SkylakeX kernels stop the process with an illegal instruction;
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


def default_blas_core() -> str:
    """The core type OpenBLAS picks on this machine (asked in a clean child process)."""
    environment = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    probe = ("import numpy.linalg\nfrom threadpoolctl import threadpool_info\n"
             "print(next((p.get('architecture') or '' for p in threadpool_info() "
             "if p.get('user_api') == 'blas'), ''))")
    answer = subprocess.run([sys.executable, "-c", probe], env=environment, check=True,
                            capture_output=True, text=True)
    return answer.stdout.strip()


def other_blas_core(default: str, flags: frozenset) -> str:
    if "avx512f" in flags:
        return "Haswell" if default.lower() in AVX512_CORES else "SkylakeX"
    if "avx2" in flags:
        return "Sandybridge"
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
        default = default_blas_core()
        environment["OPENBLAS_CORETYPE"] = other_blas_core(default, flags)
        chosen.append(f"OPENBLAS_CORETYPE={environment['OPENBLAS_CORETYPE']} "
                      f"(default here: {default or 'unknown'})")
    if both or "--xla" in options:
        isa = other_xla_isa(flags)
        kept = environment.get("XLA_FLAGS", "")
        environment["XLA_FLAGS"] = f"{kept} --xla_cpu_max_isa={isa}".strip()
        chosen.append(f"XLA_FLAGS={environment['XLA_FLAGS']} (CPU's best: {xla_isa(flags)})")
    print("other kernels: " + "; ".join(chosen), file=sys.stderr, flush=True)
    os.execvpe(command[0], command, environment)


if __name__ == "__main__":
    main(sys.argv[1:])
