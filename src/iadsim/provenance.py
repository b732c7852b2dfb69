"""What produced a stored result: the package version, a hash of its source files, and a
content digest of the inputs.  Keys of the program cache and of stored single runs."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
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


__all__ = ["inputs_digest", "source_digest"]
