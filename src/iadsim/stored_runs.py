"""Finished single runs kept on disk, so a rerun of the same inputs reads them back.

Inside ``with stored_runs(folder):`` every :func:`iadsim.simulate.simulate` call first looks
for its inputs' entry in ``folder`` and, when absent, integrates and stores the result.  The
key is a SHA-256 of the inputs (vehicle, environment, case, solver options: every field of
every dataclass, :func:`iadsim.provenance.inputs_digest`), the package version and a hash
of the package's source files, so an entry is only ever read by
the code that wrote it for the same inputs; a miss costs one integration.  Entries are
written atomically (temporary file, then ``os.replace``).  ``iadsim reproduce`` keeps its
named runs and rigid-body validation runs here, as its sweeps keep their chunks.
"""

from __future__ import annotations

import contextlib
import contextvars
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from iadsim.dynamics import STATE_NAMES
from iadsim.provenance import inputs_digest
from iadsim.trajectory import Trajectory

_FOLDER: contextvars.ContextVar[Path | None] = contextvars.ContextVar("iadsim_stored_runs",
                                                                      default=None)
_FIELDS = ("case_name", "status", "termination", "message", "nfev", "njev", "nlu")


@contextlib.contextmanager
def stored_runs(folder: Path | str):
    """Keep and reuse the single runs made inside the block in ``folder`` (created)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    token = _FOLDER.set(folder)
    try:
        yield folder
    finally:
        _FOLDER.reset(token)


def active_folder() -> Path | None:
    """The folder of the enclosing :func:`stored_runs` block, or None."""
    return _FOLDER.get()


def entry(folder: Path, *inputs) -> Path | None:
    """The file of the run of ``inputs`` in ``folder`` (None: inputs holding something that
    cannot be digested, e.g. a user's callable, are not stored)."""
    try:
        digest = inputs_digest(*inputs)
    except TypeError:
        return None
    return folder / f"run-{digest[:32]}.npz"


def load(path: Path) -> Trajectory | None:
    """The stored trajectory, or None when there is none (or it cannot be read)."""
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            derived = {name[len("derived."):]: data[name] for name in data.files
                       if name.startswith("derived.")}
            return Trajectory(time_s=data["time_s"], states=data["states"], derived=derived,
                              state_names=tuple(meta.get("state_names", STATE_NAMES)),
                              **{name: meta[name] for name in _FIELDS})
    except (OSError, ValueError, KeyError):  # a damaged entry: integrate again
        return None


def save(path: Path, trajectory: Trajectory) -> None:
    meta = json.dumps({**{name: getattr(trajectory, name) for name in _FIELDS},
                       "state_names": list(trajectory.state_names)})  # the motion model
    arrays = {"time_s": trajectory.time_s, "states": trajectory.states, "meta": np.array(meta),
              **{f"derived.{name}": np.asarray(values)
                 for name, values in trajectory.derived.items()}}
    handle, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            np.savez(stream, **arrays)
        os.replace(temp, path)
    finally:
        if os.path.exists(temp):
            os.unlink(temp)


__all__ = ["active_folder", "entry", "load", "save", "stored_runs"]
