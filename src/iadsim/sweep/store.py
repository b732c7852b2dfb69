"""Chunked, resumable storage of a sweep's results.

A store is a directory (by default next to the output file: ``OUT.nc.chunks/``) holding

- ``manifest-<hash>.json``: the spec and the chunk plan (which cases, which solver), written
  before any chunk is computed, so a resumed run reuses exactly the same batches;
- ``chunk-<hash>-<index>.npz``: one per computed chunk, the per-case result arrays;
- ``assembled-<hash>.json``: which chunk files (name, size, modification time) the output
  file was last assembled from, by which package source, and that file's own size and
  time, so that a rerun of a finished sweep reads the output back instead of assembling
  and writing it again (:meth:`ChunkStore.assembled_output`).

``<hash>`` is :meth:`iadsim.sweep.spec.SweepSpec.content_hash`: chunks of another spec (or
another package version) are never mixed in.  Every file is written to a temporary name in
the same directory and moved into place with ``os.replace`` (atomic on POSIX), so an
interrupted or killed run leaves either a complete chunk or none.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

try:
    import fcntl
except ImportError:  # not POSIX: no lock
    fcntl = None

from iadsim.errors import InputError
from iadsim.provenance import source_digest


@dataclass(frozen=True)
class Chunk:
    """One compiled batch of a sweep's plan (its manifest): which cases, with which
    solver."""

    index: int
    solver: str
    cases: tuple

    def to_dict(self) -> dict:
        return {"index": self.index, "solver": self.solver, "cases": list(self.cases)}

    @classmethod
    def from_dict(cls, table: dict) -> Chunk:
        return cls(int(table["index"]), str(table["solver"]), tuple(int(c) for c in table["cases"]))


class ChunkStore:
    """The chunk files of one spec in ``directory``."""

    def __init__(self, directory: Path | str, spec_hash: str) -> None:
        self.directory = Path(directory)
        self.spec_hash = spec_hash

    def path(self, index: int) -> Path:
        return self.directory / f"chunk-{self.spec_hash}-{index:05d}.npz"

    @property
    def manifest_path(self) -> Path:
        return self.directory / f"manifest-{self.spec_hash}.json"

    def _write_atomic(self, path: Path, write) -> None:
        self.directory.mkdir(parents=True, exist_ok=True)
        handle, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp",
                                        dir=self.directory)
        try:
            mask = os.umask(0)
            os.umask(mask)
            os.chmod(temp, 0o666 & ~mask)
            with os.fdopen(handle, "wb") as stream:
                write(stream)
                stream.flush()
                os.fsync(stream.fileno())
            os.replace(temp, path)
        finally:
            if os.path.exists(temp):
                os.unlink(temp)

    # -- manifest

    def read_manifest(self) -> dict | None:
        if not self.manifest_path.exists():
            return None
        try:
            manifest = json.loads(self.manifest_path.read_text())
        except (OSError, json.JSONDecodeError) as error:
            raise InputError(str(self.manifest_path), "be a readable sweep manifest",
                             str(error)) from None
        if manifest.get("spec_hash") != self.spec_hash:
            raise InputError(str(self.manifest_path), f"belong to spec {self.spec_hash}",
                             manifest.get("spec_hash"))
        return manifest

    def write_manifest(self, manifest: dict) -> None:
        text = json.dumps({**manifest, "spec_hash": self.spec_hash}, sort_keys=True,
                          indent=1).encode()
        self._write_atomic(self.manifest_path, lambda stream: stream.write(text))

    # -- chunks

    def completed(self) -> set[int]:
        """Indices of the chunks on disk."""
        if not self.directory.exists():
            return set()
        prefix = f"chunk-{self.spec_hash}-"
        return {int(p.stem[len(prefix):]) for p in self.directory.glob(f"{prefix}*.npz")}

    def write(self, index: int, arrays: dict[str, np.ndarray]) -> Path:
        """Store one chunk's arrays (strings as fixed-width unicode: no pickling)."""
        plain = {}
        for name, values in arrays.items():
            values = np.asarray(values)
            plain[name] = values.astype(str) if values.dtype == object else values
        path = self.path(index)
        self._write_atomic(path, lambda stream: np.savez(stream, **plain))
        return path

    def read(self, index: int) -> dict[str, np.ndarray]:
        with np.load(self.path(index), allow_pickle=False) as data:
            return {name: data[name] for name in data.files}

    # -- the assembled output

    @property
    def assembled_path(self) -> Path:
        return self.directory / f"assembled-{self.spec_hash}.json"

    def _stamp(self, output: Path) -> dict:
        """What the output assembled now would be made of: every chunk file's name, size
        and modification time, the package source, and the output file's size and time."""
        chunks = [self.path(index) for index in sorted(self.completed())]
        return {"chunks": [[p.name, *_size_and_time(p)] for p in chunks],
                "source": source_digest(), "output": str(output.resolve()),
                "output_file": _size_and_time(output) if output.exists() else None}

    def record_assembled(self, output: Path | str) -> None:
        """Note that ``output`` (just written) holds the assembly of the chunks on disk."""
        text = json.dumps(self._stamp(Path(output))).encode()
        self._write_atomic(self.assembled_path, lambda stream: stream.write(text))

    def assembled_output(self, output: Path | str) -> bool:
        """Whether ``output`` is still the assembly of exactly the chunks on disk, written
        by this package source and not touched since (:meth:`record_assembled`)."""
        try:
            recorded = json.loads(self.assembled_path.read_text())
        except (OSError, json.JSONDecodeError):
            return False
        return recorded == self._stamp(Path(output))

    @property
    def lock_path(self) -> Path:
        return self.directory / f"lock-{self.spec_hash}"

    @contextlib.contextmanager
    def locked(self):
        """Hold the store for one run of its spec and sweep a killed run's leftovers.

        A second run of the same spec on the same store while this one runs is refused
        (an exclusive ``flock``, released by the kernel when the holder exits, killed or
        not; not taken where ``fcntl`` is missing).
        """
        self.directory.mkdir(parents=True, exist_ok=True)
        with open(self.lock_path, "a") as handle:
            if fcntl is not None:
                try:
                    fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    raise InputError("output", "not be computed by another running sweep "
                                     f"(its store {self.directory} is locked)",
                                     str(self.lock_path)) from None
            self.discard_partial()
            yield self

    def discard_partial(self) -> int:
        """Delete this spec's half-written temporary files (a killed run's); their count.

        Only the process holding :meth:`locked` writes to the store, so any temporary
        file of the same spec is then a leftover.
        """
        if not self.directory.exists():
            return 0
        partial = [*self.directory.glob(f".chunk-{self.spec_hash}-*.tmp"),
                   *self.directory.glob(f".{self.manifest_path.name}.*.tmp")]
        for path in partial:
            path.unlink(missing_ok=True)
        return len(partial)

    def remove(self) -> None:
        """Delete this spec's manifest and chunks (and the directory if it is empty)."""
        self.discard_partial()
        for index in self.completed():
            self.path(index).unlink(missing_ok=True)
        self.manifest_path.unlink(missing_ok=True)
        self.assembled_path.unlink(missing_ok=True)
        self.lock_path.unlink(missing_ok=True)
        try:
            self.directory.rmdir()
        except OSError:
            pass


def _size_and_time(path: Path) -> list[int]:
    status = path.stat()
    return [status.st_size, status.st_mtime_ns]


def default_directory(output: Path | str) -> Path:
    """The store next to an output file: ``OUT.nc`` -> ``OUT.nc.chunks``."""
    output = Path(output)
    return output.with_name(output.name + ".chunks")
