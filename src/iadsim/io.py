"""Files: trajectories as CSV (one row per output time) or NetCDF, with their provenance.

A CSV starts with ``# iadsim-metadata: {json}`` comment lines (config, version, solver,
status); readers that skip ``#`` lines (numpy, pandas ``comment="#"``) see a plain table.

A 3-D run (``case.motion = "3d"``) has its own series: :data:`CSV_COLUMNS_3D` first, then
the rest of :data:`iadsim.outputs3d.DERIVED_3D` and the 20 states
(:data:`STATE_UNITS_3D`), each with its units in a NetCDF file.  It has no growth rate: the
envelope fit reads a planar oscillation of alpha through zero, which a 3-D motion (an
epicycle of alpha and beta, whose total angle stays positive) is not.

The envelope's growth rate (:class:`iadsim.analysis.growth.EnvelopeGrowth`, one row per
two-cycle window), when given, goes into a NetCDF file on its own dimension
``window_time_s`` (:data:`GROWTH_VARIABLES`), or beside a CSV file into ``NAME.growth.csv``
(:func:`growth_csv_path`), one row per window with the same metadata line.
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
from iadsim.trajectory import DERIVED, Trajectory, derived_units

#: Leading CSV columns in this order (the contract of docs/user-guide.md); every other
#: series follows, each once.
CSV_COLUMNS = ("time_s", "alpha_deg", "alpha_iad_deg", "delta_theta_deg", "q_rate_deg_s",
               "q_rate_iad_deg_s", "mach", "altitude_m", "dynamic_pressure_pa")
METADATA_PREFIX = "# iadsim-metadata: "
STATE_UNITS = {"u_m_s": "m/s", "w_m_s": "m/s", "q_rad_s": "rad/s", "q_iad_rad_s": "rad/s",
               "theta_rad": "rad", "theta_iad_rad": "rad", "altitude_m": "m", "downrange_m": "m"}
SUFFIXES = (".csv", ".nc")
#: Leading CSV columns of a 3-D run, in this order (docs/user-guide.md).
CSV_COLUMNS_3D = ("time_s", "alpha_deg", "beta_deg", "total_alpha_deg", "alpha_iad_deg",
                  "delta_theta_deg", "delta_psi_deg", "p_rate_deg_s", "q_rate_deg_s",
                  "r_rate_deg_s", "mach", "altitude_m", "dynamic_pressure_pa")
#: The states of a 3-D run (:data:`iadsim.dynamics3d.STATE_NAMES_3D`): units, long name.
STATE_UNITS_3D = {
    "u_m_s": ("m/s", "velocity of C along the aeroshell x axis"),
    "v_m_s": ("m/s", "velocity of C along the aeroshell y axis"),
    "w_m_s": ("m/s", "velocity of C along the aeroshell z axis"),
    "p_rad_s": ("rad/s", "aeroshell roll rate"),
    "q_rad_s": ("rad/s", "aeroshell pitch rate"),
    "r_rad_s": ("rad/s", "aeroshell yaw rate"),
    "twist_rate_rad_s": ("rad/s", "rate of the hinge rotation vector, twist (x) component"),
    "delta_theta_rate_rad_s": ("rad/s", "rate of the hinge rotation vector, pitch (y) "
                               "component"),
    "delta_psi_rate_rad_s": ("rad/s", "rate of the hinge rotation vector, yaw (z) component"),
    "quat_0": ("1", "attitude quaternion body to inertial, scalar part"),
    "quat_1": ("1", "attitude quaternion body to inertial, x part"),
    "quat_2": ("1", "attitude quaternion body to inertial, y part"),
    "quat_3": ("1", "attitude quaternion body to inertial, z part"),
    "twist_rad": ("rad", "hinge rotation vector, twist (x) component"),
    "delta_theta_rad": ("rad", "hinge rotation vector, pitch (y) component"),
    "delta_psi_rad": ("rad", "hinge rotation vector, yaw (z) component"),
    "downrange_m": ("m", "downrange distance"),
    "crossrange_m": ("m", "crossrange distance"),
    "altitude_m": ("m", "altitude"),
    "roll_nr_rad": ("rad", "roll angle of the body from the non-rolling frame"),
}

#: The growth-rate series: name -> (EnvelopeGrowth attribute, units, long name), on the
#: dimension (and CSV first column) ``window_time_s``, the window's centre.
GROWTH_VARIABLES = {
    "growth_rate_per_s": ("growth_rate_per_s", "1/s", "local growth rate sigma = d ln A / dt "
                          "of the alpha envelope (> 0 grows; NaN: growth_reason)"),
    "growth_per_cycle": ("growth_per_cycle", "1", "sigma 2 pi / omega: change of ln A over "
                         "one period"),
    "envelope_amplitude_deg": ("amplitude_deg", "deg", "envelope amplitude A of alpha at the "
                               "window's centre"),
    "envelope_omega_rad_s": ("omega_rad_s", "rad/s", "local angular frequency of alpha"),
    "envelope_chirp_rad_s2": ("chirp_rad_s2", "rad/s^2", "rate of change of that frequency"),
    "envelope_offset_deg": ("offset_deg", "deg", "fitted constant of the window"),
    "growth_window_start_s": ("window_start_s", "s", "first zero crossing of the window"),
    "growth_window_end_s": ("window_end_s", "s", "last zero crossing of the window (two "
                            "cycles later)"),
    "growth_fit_r2": ("r2", "1", "R^2 of the window's fit"),
}
GROWTH_REASON = "growth_reason"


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
    if trajectory.three_d:
        leading, derived, state_names = CSV_COLUMNS_3D, derived_units(
            trajectory.state_names), trajectory.state_names
    else:
        leading, derived, state_names = CSV_COLUMNS, DERIVED, STATE_NAMES
    rest = [name for name in derived if name not in leading]
    states = [name for name in state_names if name not in leading and name not in derived]
    return list(leading) + rest + states  # each series once (downrange_m is both)


def _units(trajectory: Trajectory, name: str) -> tuple[str, str]:
    """(units, long name) of a series of ``trajectory``."""
    if trajectory.three_d:
        return derived_units(trajectory.state_names).get(name) or STATE_UNITS_3D.get(
            name, ("", f"state {name}"))
    return DERIVED.get(name, (STATE_UNITS.get(name, ""), f"state {name}"))


def trajectory_to_dataset(trajectory: Trajectory, config_toml: str = "",
                          growth=None) -> xr.Dataset:
    """Every series on a ``time_s`` dimension, with units and long names as attributes
    (a 3-D run's own series: :data:`STATE_UNITS_3D`); with ``growth`` (an
    :class:`iadsim.analysis.growth.EnvelopeGrowth`, read by the attribute names of
    :data:`GROWTH_VARIABLES`: files sit below the analysis), its windows on a
    ``window_time_s`` dimension."""
    data = {}
    for name in _columns(trajectory)[1:]:
        units, long_name = _units(trajectory, name)
        data[name] = ("time_s", np.asarray(trajectory[name]),
                      {"units": units, "long_name": long_name})
    coords = {"time_s": ("time_s", trajectory.time_s, {"units": "s", "long_name": "time"})}
    attrs = trajectory_metadata(trajectory, config_toml)
    if growth is not None:
        for name, (attribute, units, long_name) in GROWTH_VARIABLES.items():
            data[name] = ("window_time_s", np.asarray(getattr(growth, attribute), dtype=float),
                          {"units": units, "long_name": long_name})
        data[GROWTH_REASON] = ("window_time_s", np.asarray(growth.reasons, dtype=str),
                               {"long_name": "why the window was not fitted ('' when it was)"})
        coords["window_time_s"] = ("window_time_s", growth.window_time_s,
                                   {"units": "s", "long_name": "centre of the two-cycle "
                                    "window of the growth rate"})
        attrs["growth_record_reason"] = growth.record_reason
    return xr.Dataset(data, coords=coords, attrs=attrs)


def growth_csv_path(path: Path | str) -> Path:
    """``NAME.growth.csv`` beside a trajectory file ``NAME.csv``."""
    path = Path(path)
    return path.with_name(f"{path.stem}.growth.csv")


def _write_growth_csv(growth, path: Path, metadata: dict) -> Path:
    columns = ["window_time_s", *GROWTH_VARIABLES, GROWTH_REASON]
    series = [growth.window_time_s] + [getattr(growth, attribute)
                                       for attribute, _, _ in GROWTH_VARIABLES.values()]
    with path.open("w", newline="") as handle:
        handle.write(METADATA_PREFIX + json.dumps(
            {**metadata, "growth_record_reason": growth.record_reason}) + "\n")
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row, reason in enumerate(growth.reasons):
            writer.writerow([repr(float(values[row])) for values in series] + [reason])
    return path


def check_output_suffix(path: Path) -> None:
    if path.suffix not in SUFFIXES:
        raise InputError("output", f"end in {' or '.join(SUFFIXES)}", str(path))


def write_trajectory(trajectory: Trajectory, path: Path | str, config_toml: str = "",
                     growth=None) -> Path:
    """Write ``.csv`` or ``.nc`` by the file's suffix; parent folders are created.  With
    ``growth``, its windows go into the NetCDF file or beside the CSV file
    (:func:`growth_csv_path`)."""
    path = Path(path)
    check_output_suffix(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".nc":
        trajectory_to_dataset(trajectory, config_toml, growth).to_netcdf(path)
        return path
    if growth is not None:
        _write_growth_csv(growth, growth_csv_path(path),
                          trajectory_metadata(trajectory, config_toml))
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
