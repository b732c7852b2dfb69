"""Compiled programs kept across processes: ``jax.export`` plus JAX's compilation cache.

Tracing diffrax's loops costs most of a batch program's first call, and every new process
(a sweep worker, a second ``iadsim sweep``) would pay it again.  A program is therefore
exported once (``jax.export``: the traced StableHLO, serialised) into the cache folder,
keyed by everything that shapes it -- the package version and a hash of its source files,
the JAX and diffrax versions, the function's name and static settings, the pytree layout
and the shapes and dtypes of its inputs -- and a
later process deserialises it instead of tracing.  JAX's persistent compilation cache (same
folder) then turns the XLA compilation of the deserialised module into a cache hit.

Both need programs without host callbacks: equinox's runtime checks (``eqx.error_if``,
used inside diffrax) are host callbacks unless ``EQX_ON_ERROR=nan``, which
:mod:`iadsim.backends` sets before anything imports diffrax (a failed check then yields
NaN, which the backend reports as a failed case; with ``throw=False`` diffrax raises
nothing anyway).  A program that still cannot be exported is compiled in-process as before.

The folder is ``$IADSIM_CACHE_DIR`` or ``~/.cache/iadsim``; ``IADSIM_CACHE_DIR=off`` turns
both caches off.  Entries are written atomically (temporary file, then ``os.replace``), and
one process at a time exports and compiles a given program (an advisory ``flock`` on a
lock file beside the entry): sweep workers that start together compile it once, the others
load it.  :func:`enable` (called by the backend) configures JAX's cache.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from contextlib import contextmanager
from importlib.metadata import version
from pathlib import Path

import jax
import numpy as np
from jax import export

from iadsim import __version__
from iadsim.provenance import source_digest

try:
    import fcntl
except ImportError:  # not POSIX (Windows): no lock; workers starting together compile twice
    fcntl = None

#: Environment variable naming the cache folder ("off": no cache).
ENVIRONMENT_VARIABLE = "IADSIM_CACHE_DIR"


def directory() -> Path | None:
    """The cache folder, or None when caching is off."""
    value = os.environ.get(ENVIRONMENT_VARIABLE, "")
    if value.lower() == "off":
        return None
    return Path(value) if value else Path.home() / ".cache" / "iadsim"


def enable() -> None:
    """Point JAX's persistent compilation cache at the folder (every program, any size)."""
    folder = directory()
    if folder is None:
        return
    folder.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(folder / "xla"))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def key(*parts) -> str:
    """A file name from the reprs of ``parts``, the versions and the package source that
    shape a program."""
    text = repr((__version__, source_digest(), jax.__version__, version("diffrax"), *parts))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def signature(arrays) -> tuple:
    """The ((shape, dtype), ...) of ``arrays``: hashable, the key of a program's inputs."""
    return tuple((tuple(a.shape), a.dtype.str) for a in arrays)


def specs(signature: tuple) -> list:
    """``jax.ShapeDtypeStruct`` of each input of :func:`signature`, for :func:`exported`."""
    return [jax.ShapeDtypeStruct(shape, np.dtype(dtype)) for shape, dtype in signature]


def exported(name: str, build, specs, *settings):
    """The function ``build()`` returns (a flat function of arrays) traced once and kept as
    an exported program.

    Parameters
    ----------
    name
        What the program is (part of the key).
    build
        Makes the function, a pure function of arrays (no pytrees of custom classes):
        called only when the program is not in the cache, so what it needs (diffrax, for a
        batch program) is imported only then.
    specs
        ``jax.ShapeDtypeStruct`` of each argument.
    settings
        Everything else that shapes the program (part of the key; ``repr`` must be stable).

    Returns
    -------
    A callable with the function's signature: the deserialised program compiled for
    ``specs``, or the function jitted when the cache is off or the program cannot be
    exported.
    """
    folder = directory()
    if folder is None:
        return jax.jit(build())
    specs = tuple(specs)
    path = folder / "programs" / f"{name}-{key(name, settings, specs)}.bin"
    path.parent.mkdir(parents=True, exist_ok=True)
    # One process at a time exports and compiles a program: the others wait, then load the
    # exported program and XLA's cached compilation instead of compiling it again at once.
    with _locked(path.with_suffix(".lock")):
        program = _load(path)
        if program is None:
            function = build()
            program = _export(path, function, specs)
            if program is None:  # cannot be exported: compiled in this process
                return jax.jit(function)
        return jax.jit(program.call).lower(*specs).compile()


@contextmanager
def _locked(path: Path):
    """An exclusive advisory lock on ``path`` (created if missing) while the block runs."""
    if fcntl is None:
        yield
        return
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _load(path: Path):
    """The exported program stored at ``path``, or None (missing, damaged or foreign)."""
    if not path.exists():
        return None
    try:
        return export.deserialize(bytearray(path.read_bytes()))
    except Exception:  # noqa: BLE001 -- a damaged or foreign entry: export it again
        path.unlink(missing_ok=True)
        return None


def _export(path: Path, function, specs):
    """``function`` exported and stored at ``path``; None if it cannot be exported."""
    try:
        program = export.export(jax.jit(function))(*specs)
    except NotImplementedError:  # e.g. host callbacks
        return None
    _write_atomic(path, program.serialize())
    return program


def _write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.replace(temp, path)
    finally:
        if os.path.exists(temp):
            os.unlink(temp)
