"""The numba decorators of the fit's compiled loops, and their on-disk cache kept honest.

numba caches a compiled function beside its module and checks that module's source only,
but a compiled caller carries its callees' machine code: after an edit of
``small_linalg.py`` alone, ``lmder``'s cached code would still run the old one.  Each
kernel module therefore ends with :func:`fresh_cache`, which empties its functions' caches
when the digest of all the kernel modules' sources (and numba's version) differs from the
one it recorded beside them.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numba
from numba import njit

#: The modules whose compiled code calls into one another, and this one (its options are
#: not part of numba's cache key).
KERNEL_MODULES = ("compiled.py", "small_linalg.py", "eq28_kernels.py", "lmder.py")

#: Reassociation only: sums may be vectorised (in an order fixed by the compiled code), NaN
#: and infinity keep their IEEE meaning.  Not ``contract``: with it, the fused multiply-adds
#: of a caller compiled in this process differed from those of the same caller loaded from
#: numba's cache (a sweep whose fits compiled the kernels gave other last bits, up to 1e-14
#: in B, than a later process that loaded them: a resumed sweep was not bit-identical).
FASTMATH = {"reassoc"}

#: ``nogil``: a kernel runs without Python's global lock, so the fits of chunks in two threads
#: (:class:`iadsim.sweep.distributed.ThreadRunner`) run at once (the same bits: a 64-case
#: free-flight map's fits were identical with and without it).
_OPTIONS = {"cache": True, "error_model": "numpy", "fastmath": FASTMATH, "nogil": True}
_REGISTERED: dict[str, list] = {}


def kernel(function):
    """Compile ``function`` (callable from Python too)."""
    return _register(njit(**_OPTIONS)(function))


def inner(function):
    """Compile ``function``, called only by other kernels (no Python entry point)."""
    return _register(njit(no_cpython_wrapper=True, **_OPTIONS)(function))


def _register(dispatcher):
    _REGISTERED.setdefault(dispatcher.py_func.__module__, []).append(dispatcher)
    return dispatcher


def _digest() -> str:
    here = Path(__file__).parent
    digest = hashlib.sha256(numba.__version__.encode())
    for name in KERNEL_MODULES:
        digest.update((here / name).read_bytes())
    return digest.hexdigest()


def fresh_cache(module: str) -> None:
    """Empty the caches of ``module``'s kernels unless they were compiled from the present
    sources of every kernel module (a read-only cache is left as it is)."""
    dispatchers = _REGISTERED.get(module, [])
    if not dispatchers:
        return
    stamp = Path(dispatchers[0]._cache.cache_path) / f"{module}.sources.sha256"
    digest = _digest()
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        for dispatcher in dispatchers:
            dispatcher._cache.flush()
        stamp.write_text(digest)
    except OSError:
        return


__all__ = ["FASTMATH", "KERNEL_MODULES", "fresh_cache", "inner", "kernel"]
