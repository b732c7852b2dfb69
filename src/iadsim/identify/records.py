"""Measured histories: one record per data file (``iadsim identify --data``)."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

from iadsim import checks, io
from iadsim.dynamics import STATE_NAMES
from iadsim.errors import InputError
from iadsim.trajectory import DERIVED

#: Columns a record may hold (besides ``time_s`` and ``sigma_<column>``): functions of the
#: state that the identification simulates (:mod:`iadsim.identify.outputs`).
OUTPUT_COLUMNS = ("alpha_deg", "alpha_iad_deg", "delta_theta_deg", "q_rate_deg_s",
                  "q_rate_iad_deg_s", "theta_deg", "theta_iad_deg")


@dataclass(frozen=True)
class Record:
    """A measured history.

    Attributes
    ----------
    name
        Where it came from (the file's path, or a label).
    time_s
        Sample times, strictly increasing, finite [s].
    columns
        {column in :data:`OUTPUT_COLUMNS`: values at ``time_s``}.
    sigma
        {column: measurement noise (1-sigma), scalar or per sample}; a column without one
        has its noise estimated from the fit's residuals.
    """

    name: str
    time_s: np.ndarray
    columns: dict
    sigma: dict = field(default_factory=dict)


# ----------------------------------------------------------------------------- reading

#: Fewest samples a record may hold (a short record gives the fit nothing to fit).
MIN_SAMPLES = 10
#: Prefix of a column giving the noise (1-sigma) of the measured column it names.
SIGMA_PREFIX = "sigma_"
#: Suffixes read as NetCDF; every other file is read as CSV text.
NETCDF_SUFFIXES = (".nc", ".nc4", ".cdf")
#: Columns of an ``iadsim simulate`` output that a record ignores: every series it writes
#: (:mod:`iadsim.io`) that is not a measured column.
IGNORED_COLUMNS = frozenset(
    (*io.CSV_COLUMNS, *DERIVED, *STATE_NAMES, *io.GROWTH_VARIABLES, io.GROWTH_REASON,
     "window_time_s")) - {"time_s", *OUTPUT_COLUMNS}


#: A column only the output of a 3-D run has (:data:`iadsim.io.CSV_COLUMNS_3D`).
THREE_D_MARK = "total_alpha_deg"


def read_record(path: Path | str, *, columns=None) -> Record:
    """A measured history from a data file (``iadsim identify --data``).

    Parameters
    ----------
    path
        A CSV file with a header row (``#`` lines skipped: an ``iadsim simulate`` CSV reads
        as it is), or a NetCDF file (suffix ``.nc``) with the same names as variables over
        the dimension of ``time_s``.
    columns
        The measured columns to keep (default: every column of :data:`OUTPUT_COLUMNS` in
        the file); each must be in the file.

    Returns
    -------
    Record
        Named ``str(path)``; a ``sigma_<column>`` that is constant gives a scalar noise.

    Raises
    ------
    InputError
        Naming the file and the column: no ``time_s``; times not finite or not strictly
        increasing; a non-finite value in a measured column; a column that is neither
        measured, ``sigma_<column>`` nor an iadsim output (:data:`IGNORED_COLUMNS`); a
        ``sigma_<column>`` without its column or with a value <= 0; fewer than
        :data:`MIN_SAMPLES` samples; no measured column.

    Notes
    -----
    Column rules: docs/identify.md, "Data files".
    """
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise InputError(where, "be an existing data file", "no such file")
    reader = _netcdf_columns if path.suffix.lower() in NETCDF_SUFFIXES else _csv_columns
    header, values_of = reader(path)
    measured, sigma_columns = _classify(header, where, columns)
    time_s = values_of("time_s")
    _check_times(time_s, where)
    measured_values = {}
    for column in measured:
        values = values_of(column)
        _check_finite(values, time_s, f"{where}: {column}")
        measured_values[column] = values
    sigma = {column: _sigma(values_of(name), time_s, f"{where}: {name}")
             for column, name in sigma_columns.items()}
    return Record(name=where, time_s=time_s, columns=measured_values, sigma=sigma)


def _classify(header: list, where: str, wanted) -> tuple[list, dict]:
    """The measured columns and {measured column: its sigma_ column} of a header."""
    duplicated = sorted({name for name in header if header.count(name) > 1})
    if duplicated:
        raise InputError(f"{where}: {duplicated[0]}", "appear once in the header", header)
    if "time_s" not in header:
        raise InputError(f"{where}: time_s", "be a column (sample times [s])", header)
    if THREE_D_MARK in header:
        raise InputError(where, "be a planar record: identify fits the planar model, and "
                         "this is the output of a 3-D run (case.motion = \"3d\")",
                         f"a {THREE_D_MARK} column")
    for name in header:
        if name == "time_s" or name in OUTPUT_COLUMNS or name in IGNORED_COLUMNS:
            continue
        if not name.startswith(SIGMA_PREFIX):
            raise InputError(f"{where}: {name}", "be a measured column "
                             f"({', '.join(OUTPUT_COLUMNS)}), sigma_<column>, or an iadsim "
                             "output", name)
        of = name[len(SIGMA_PREFIX):]
        if of not in OUTPUT_COLUMNS or of not in header:
            raise InputError(f"{where}: {name}", "name a measured column of the file", of)
    present = [name for name in OUTPUT_COLUMNS if name in header]
    if wanted is None:
        measured = present
    else:
        measured = []
        for name in wanted:
            if name not in present:
                raise InputError(f"{where}: {name}", "be a measured column of the file "
                                 f"({', '.join(present) or 'none'})", name)
            measured.append(name)
    if not measured:
        raise InputError(where, f"hold a measured column ({', '.join(OUTPUT_COLUMNS)})",
                         header)
    sigma = {name: SIGMA_PREFIX + name for name in measured if SIGMA_PREFIX + name in header}
    return measured, sigma


def _check_times(time_s: np.ndarray, where: str) -> None:
    field = f"{where}: time_s"
    bad = np.flatnonzero(~np.isfinite(time_s))
    if bad.size:
        raise InputError(field, "be finite", f"{time_s[bad[0]]} at sample {bad[0]}")
    if time_s.size < MIN_SAMPLES:
        raise InputError(where, f"hold at least {MIN_SAMPLES} samples", int(time_s.size))
    steps = np.flatnonzero(np.diff(time_s) <= 0.0)
    if steps.size:
        k = int(steps[0])
        raise InputError(field, "increase strictly",
                         f"{time_s[k]:g} then {time_s[k + 1]:g} at samples {k}, {k + 1}")


def _check_finite(values: np.ndarray, time_s: np.ndarray, field: str) -> None:
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        k = int(bad[0])
        raise InputError(field, "be finite", f"{values[k]} at sample {k} (t = {time_s[k]:g} s)")


def _sigma(values: np.ndarray, time_s: np.ndarray, field: str):
    """A noise column: a float when constant, else the per-sample values."""
    _check_finite(values, time_s, field)
    bad = np.flatnonzero(values <= 0.0)
    if bad.size:
        k = int(bad[0])
        raise InputError(field, "be > 0", f"{values[k]} at sample {k} (t = {time_s[k]:g} s)")
    return float(values[0]) if np.all(values == values[0]) else values


def _csv_columns(path: Path):
    """The header of a CSV file and a reader of one column's numbers."""
    where = str(path)
    _, header, rows = checks.csv_header_and_rows(path, "time_s and measured columns")
    cells = []
    for number, line in rows:
        row = [cell.strip() for cell in next(csv.reader([line]))]
        if len(row) != len(header):
            raise InputError(f"{where}:{number}", f"have {len(header)} values (the header's)",
                             line)
        cells.append((number, row))

    def values_of(name: str) -> np.ndarray:
        k = header.index(name)
        out = np.empty(len(cells))
        for i, (number, row) in enumerate(cells):
            try:
                out[i] = float(row[k])
            except ValueError:
                raise InputError(f"{where}: {name}", f"be a number (line {number})",
                                 row[k]) from None
        return out

    return header, values_of


def _netcdf_columns(path: Path):
    """The variable names of a NetCDF file and a reader of one variable over time."""
    where = str(path)
    try:
        dataset = xr.load_dataset(path, decode_times=False, decode_timedelta=False)
    except (OSError, ValueError) as error:
        raise InputError(where, "be a readable NetCDF file", str(error)) from None
    header = [str(name) for name in dataset.variables]
    dims = dataset["time_s"].dims if "time_s" in dataset.variables else ()

    def values_of(name: str) -> np.ndarray:
        variable = dataset[name]
        if variable.dims != dims or len(dims) != 1:
            raise InputError(f"{where}: {name}", "be one-dimensional over the dimension of "
                             f"time_s {dims}", variable.dims)
        try:
            return np.asarray(variable.values, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{where}: {name}", "hold numbers", str(variable.dtype)) from None

    return header, values_of


# ----------------------------------------------------------------------------- records made here


def record_from_trajectory(trajectory, columns, name: str = "trajectory") -> Record:
    """A noise-free record of ``columns`` of an iadsim
    :class:`~iadsim.trajectory.Trajectory` (for tests and examples), checked as a data
    file is."""
    columns = tuple(columns)
    for column in columns:
        checks.one_of(f"{name}: columns", column, OUTPUT_COLUMNS)
    if not columns:
        raise InputError(f"{name}: columns", f"name a measured column "
                         f"({', '.join(OUTPUT_COLUMNS)})", columns)
    time_s = np.array(trajectory.time_s, dtype=float)
    _check_times(time_s, name)
    values = {}
    for column in columns:
        values[column] = np.array(trajectory[column], dtype=float)
        _check_finite(values[column], time_s, f"{name}: {column}")
    return Record(name=name, time_s=time_s, columns=values)


def synthetic_record(trajectory, columns, noise: dict, seed: int = 0,
                     name: str = "synthetic") -> Record:
    """A record of ``columns`` of a trajectory with seeded Gaussian noise added.

    Parameters
    ----------
    trajectory
        An iadsim :class:`~iadsim.trajectory.Trajectory`.
    columns
        Measured columns (:data:`OUTPUT_COLUMNS`).
    noise
        {column: 1-sigma noise, > 0, in the column's units}: added and recorded as the
        record's ``sigma``; a column of ``columns`` without one stays noise-free (and its
        noise is left to the fit to estimate).
    seed
        Seed of :func:`numpy.random.default_rng`; the draws go column by column in the
        order of ``columns``, so a seed gives the same record every time.
    name
        The record's name.
    """
    clean = record_from_trajectory(trajectory, columns, name)
    for column in noise:
        if column not in clean.columns:
            raise InputError(f"{name}: noise.{column}", "name one of the columns",
                             sorted(clean.columns))
    rng = np.random.default_rng(seed)
    values, sigma = {}, {}
    for column, exact in clean.columns.items():
        if column not in noise:
            values[column] = exact
            continue
        level = np.broadcast_to(np.asarray(noise[column], dtype=float), exact.shape)
        if not np.all(np.isfinite(level) & (level > 0.0)):
            raise InputError(f"{name}: noise.{column}", "be finite and > 0", noise[column])
        values[column] = exact + rng.normal(0.0, 1.0, exact.size) * level
        sigma[column] = float(level[0]) if np.ndim(noise[column]) == 0 else level.copy()
    return Record(name=name, time_s=clean.time_s, columns=values, sigma=sigma)
