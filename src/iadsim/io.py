"""Files: trajectories as CSV (one row per output time) or NetCDF, with their provenance.

A CSV starts with ``# iadsim-metadata: {json}`` comment lines (config, version, solver,
status); readers that skip ``#`` lines (numpy, pandas ``comment="#"``) see a plain table.
"""

import csv
import json
import tomllib
from pathlib import Path

import numpy as np
import xarray as xr

from iadsim import __version__
from iadsim.dynamics import STATE_NAMES
from iadsim.errors import InputError
from iadsim.trajectory import DERIVED, Trajectory

#: Leading CSV columns in this order (the contract of docs/user-guide.md); every other
#: series follows, each once.
CSV_COLUMNS = ("time_s", "alpha_deg", "alpha_iad_deg", "delta_theta_deg", "q_rate_deg_s",
               "q_rate_iad_deg_s", "mach", "altitude_m", "dynamic_pressure_pa")
METADATA_PREFIX = "# iadsim-metadata: "
STATE_UNITS = {"u_m_s": "m/s", "w_m_s": "m/s", "q_rad_s": "rad/s", "q_iad_rad_s": "rad/s",
               "theta_rad": "rad", "theta_iad_rad": "rad", "altitude_m": "m", "downrange_m": "m"}
SUFFIXES = (".csv", ".nc")


def trajectory_metadata(trajectory: Trajectory, config_toml: str = "") -> dict:
    return {
        "iadsim_version": __version__,
        "case": trajectory.case_name,
        "status": trajectory.status,
        "termination": trajectory.termination,
        "message": str(trajectory.message),
        "nfev": trajectory.nfev,
        "njev": trajectory.njev,
        "nlu": trajectory.nlu,
        "config_toml": config_toml,
    }


def _columns(trajectory: Trajectory) -> list[str]:
    rest = [name for name in DERIVED if name not in CSV_COLUMNS]
    states = [name for name in STATE_NAMES if name not in CSV_COLUMNS and name not in DERIVED]
    return list(CSV_COLUMNS) + rest + states  # each series once (downrange_m is both)


def trajectory_to_dataset(trajectory: Trajectory, config_toml: str = "") -> xr.Dataset:
    """Every series on a ``time_s`` dimension, with units and long names as attributes."""
    data = {}
    for name in _columns(trajectory)[1:]:
        units, long_name = DERIVED.get(name, (STATE_UNITS.get(name, ""), f"state {name}"))
        data[name] = ("time_s", np.asarray(trajectory[name]),
                      {"units": units, "long_name": long_name})
    coords = {"time_s": ("time_s", trajectory.time_s, {"units": "s", "long_name": "time"})}
    return xr.Dataset(data, coords=coords, attrs=trajectory_metadata(trajectory, config_toml))


def check_output_suffix(path: Path) -> None:
    if path.suffix not in SUFFIXES:
        raise InputError("output", f"end in {' or '.join(SUFFIXES)}", str(path))


def write_trajectory(trajectory: Trajectory, path: Path | str, config_toml: str = "") -> Path:
    """Write ``.csv`` or ``.nc`` by the file's suffix; parent folders are created."""
    path = Path(path)
    check_output_suffix(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".nc":
        trajectory_to_dataset(trajectory, config_toml).to_netcdf(path)
        return path
    columns = _columns(trajectory)
    table = np.column_stack([np.asarray(trajectory[name]) for name in columns]) \
        if trajectory.time_s.size else np.empty((0, len(columns)))
    with path.open("w", newline="") as handle:
        handle.write(METADATA_PREFIX + json.dumps(trajectory_metadata(trajectory, config_toml))
                     + "\n")
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in table:
            writer.writerow([repr(float(value)) for value in row])
    return path


def read_trajectory(path: Path | str) -> xr.Dataset:
    """Read a trajectory written by :func:`write_trajectory` (or any CSV with a header row
    containing ``time_s``) as a Dataset on the ``time_s`` dimension."""
    path = Path(path)
    check_output_suffix(path)
    if path.suffix == ".nc":
        try:
            return xr.load_dataset(path)
        except (OSError, ValueError) as error:
            raise InputError(str(path), "be a readable NetCDF file", str(error)) from None
    attrs, lines = {}, []
    with path.open(newline="") as handle:
        for line in handle:
            if line.startswith(METADATA_PREFIX):
                try:
                    attrs = json.loads(line[len(METADATA_PREFIX):])
                except json.JSONDecodeError as error:
                    raise InputError(str(path), "have valid metadata JSON", str(error)) from None
            elif not line.startswith("#"):
                lines.append(line)
    rows = list(csv.reader(lines))
    if not rows or "time_s" not in rows[0]:
        raise InputError(str(path), "have a header row with a time_s column",
                         rows[0] if rows else "empty file")
    header = rows[0]
    try:
        values = np.array([[float(x) for x in row] for row in rows[1:] if row], dtype=float)
    except ValueError as error:
        raise InputError(str(path), "contain only numbers below the header", str(error)) from None
    values = values.reshape(-1, len(header))
    time = values[:, header.index("time_s")]
    data = {name: ("time_s", values[:, i]) for i, name in enumerate(header) if name != "time_s"}
    return xr.Dataset(data, coords={"time_s": time}, attrs=attrs)


def recorded_config(path: Path | str) -> dict:
    """The config tables recorded in an iadsim output file (to rerun it)."""
    text = read_trajectory(path).attrs.get("config_toml", "")
    if not text:
        raise InputError(str(path), "carry an iadsim config (config_toml attribute)", "none")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(str(path), "carry a valid TOML config", str(error)) from None
