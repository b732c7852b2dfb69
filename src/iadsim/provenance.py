"""What produced a stored result: the package version, a hash of its source files, and a
content digest of the inputs (keys of the program cache and of stored single runs), and the
numeric kernels that rounded it (:func:`numeric_kernels`: OpenBLAS's core type, XLA's CPU
instruction set), which a report names so that a difference between machines can be
explained."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
import os
import re
from pathlib import Path

import numpy as np

from iadsim import __version__


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """Hash of the package's own source files: a result made by other code (an edited
    checkout with the same version number) never matches an entry."""
    package = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _feed(digest, value) -> None:
    """Feed ``value`` into ``digest``, walking dataclasses (every field, whatever its
    ``repr``), containers and arrays; TypeError for anything else."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        digest.update(f"<{type(value).__module__}.{type(value).__qualname__}".encode())
        for field in dataclasses.fields(value):
            digest.update(field.name.encode())
            _feed(digest, getattr(value, field.name))
        digest.update(b">")
    elif isinstance(value, np.ndarray | np.generic):
        array = np.ascontiguousarray(value)
        digest.update(f"array{array.dtype.str}{array.shape}".encode())
        if array.dtype == object:  # (its bytes are pointers): element by element
            for item in array.ravel().tolist():
                _feed(digest, item)
        else:
            digest.update(array.tobytes())
    elif isinstance(value, float):
        digest.update(b"nan" if math.isnan(value) else float.hex(value).encode())
    elif value is None or isinstance(value, bool | int | str):
        digest.update(f"{type(value).__name__}:{value!r}".encode())
    elif isinstance(value, tuple | list):
        digest.update(f"{type(value).__name__}[{len(value)}".encode())
        for item in value:
            _feed(digest, item)
        digest.update(b"]")
    elif isinstance(value, dict):
        digest.update(f"dict[{len(value)}".encode())
        for key in sorted(value, key=repr):
            _feed(digest, key)
            _feed(digest, value[key])
        digest.update(b"]")
    else:
        raise TypeError(f"cannot digest a {type(value).__name__}")


def inputs_digest(*inputs) -> str:
    """SHA-256 of the version, the source and ``inputs`` (dataclasses, arrays, numbers,
    strings and containers of them); TypeError for other objects."""
    digest = hashlib.sha256(f"iadsim {__version__} {source_digest()}".encode())
    _feed(digest, inputs)
    return digest.hexdigest()


#: XLA's CPU instruction sets, lowest first, as ``--xla_cpu_max_isa`` names them, each with
#: the /proc/cpuinfo flag that a CPU needs for it (XLA's own cpu_info.cc).
XLA_ISAS = (("SSE4_2", "sse4_2"), ("AVX", "avx"), ("AVX2", "avx2"), ("AVX512", "avx512f"))


def cpu_flags() -> frozenset:
    """The CPU's feature flags (Linux /proc/cpuinfo; empty elsewhere)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return frozenset()
    match = re.search(r"^flags\s*:(.*)$", text, re.MULTILINE)
    return frozenset(match.group(1).split()) if match else frozenset()


def xla_isa(flags: frozenset | None = None) -> str:
    """The instruction set XLA's CPU code may use here: the CPU's best, lowered by
    ``--xla_cpu_max_isa`` in ``XLA_FLAGS`` ("unknown" without /proc/cpuinfo)."""
    flags = cpu_flags() if flags is None else flags
    names = [name for name, flag in XLA_ISAS]
    best = max((i for i, (_, flag) in enumerate(XLA_ISAS) if flag in flags), default=None)
    if best is None:
        return "unknown"
    limit = re.search(r"--xla_cpu_max_isa=(\w+)", os.environ.get("XLA_FLAGS", ""))
    if limit and limit.group(1).upper() in names:
        best = min(best, names.index(limit.group(1).upper()))
    return names[best]


def _blas_owner(filepath: str) -> str:
    """The package that ships a BLAS library ("numpy", "scipy", else the file's name)."""
    parts = Path(filepath).parts
    for package in ("numpy", "scipy"):
        if any(part in (package, f"{package}.libs", f".{package}.libs") for part in parts):
            return package
    return Path(filepath).name


def blas_kernels() -> str:
    """Each BLAS library numpy and scipy run, its version and core type ("OpenBLAS 0.3.31
    (numpy), Haswell kernels; OpenBLAS 0.3.30 (scipy), Haswell kernels"), from
    threadpoolctl.

    Both are loaded first and listed in a fixed order, so the answer does not depend on
    what the process happened to import before (numpy's and scipy's wheels each ship their
    own OpenBLAS).
    """
    import numpy.linalg  # noqa: F401 -- loads the BLAS libraries threadpoolctl reports
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    blas = [pool for pool in threadpool_info() if pool.get("user_api") == "blas"]
    if not blas:
        return "unknown"
    forced = " (forced by OPENBLAS_CORETYPE)" if os.environ.get("OPENBLAS_CORETYPE") else ""
    described = []
    for pool in blas:
        name = {"openblas": "OpenBLAS", "mkl": "MKL", "blis": "BLIS"}.get(
            pool.get("internal_api", ""), pool.get("internal_api", "BLAS"))
        core = pool.get("architecture")
        described.append(f"{name} {pool.get('version', '')} "
                         f"({_blas_owner(pool.get('filepath', ''))})"
                         + (f", {core} kernels{forced}" if core else ""))
    return "; ".join(sorted(set(described)))


def numeric_kernels() -> dict:
    """{"blas": ..., "xla_cpu_isa": ...}: the kernels whose rounding a result carries."""
    return {"blas": blas_kernels(), "xla_cpu_isa": xla_isa()}


__all__ = ["blas_kernels", "cpu_flags", "inputs_digest", "numeric_kernels", "source_digest",
           "xla_isa"]
