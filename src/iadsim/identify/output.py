"""What ``iadsim identify`` writes: the fitted histories (NetCDF or long CSV), the result as
JSON-safe values and as a text table.

NetCDF: one dataset over ``(record, sample)``, shorter records padded with NaN; per measured
column ``measured_<column>``, ``fitted_<column>``, ``residual_<column>`` (measured - fitted)
and ``sigma_<column>`` (the noise the fit used), with units; ``time_s`` and
``sample_count`` per record; the whole result as JSON in the attribute ``identification``.
CSV: one row per record, sample and column (:data:`CSV_HEADER`), after a
``# iadsim-metadata:`` line.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import xarray as xr

from iadsim import __version__
from iadsim.errors import InputError
from iadsim.identify.records import OUTPUT_COLUMNS
from iadsim.io import METADATA_PREFIX
from iadsim.trajectory import DERIVED

FITTED_SUFFIXES = (".nc", ".csv")
CSV_HEADER = ("record", "time_s", "column", "measured", "fitted", "residual", "sigma")
#: The per-column variables of the NetCDF file: prefix -> long name.
VARIABLES = {"measured": "measured", "fitted": "fitted model's", "residual":
             "residual (measured - fitted) of", "sigma": "noise (1-sigma) the fit used for"}


def json_safe(value):
    """``value`` with NaN and infinities as None and numpy values as Python ones (strict
    JSON)."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_safe(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def document(result, inputs: dict) -> dict:
    """The JSON document of ``iadsim identify --format json``: ``result.as_dict()`` and the
    command's ``inputs``."""
    return json_safe({**result.as_dict(), "inputs": inputs})


def measured_columns(result) -> list[str]:
    """The columns measured in any record, in :data:`OUTPUT_COLUMNS` order."""
    seen = {column for record in result.records for column in record.measured}
    return [column for column in OUTPUT_COLUMNS if column in seen]


def units(column: str) -> str:
    return DERIVED[column][0]


def check_fitted_suffix(path: Path) -> None:
    if path.suffix not in FITTED_SUFFIXES:
        raise InputError("--fitted", f"end in {' or '.join(FITTED_SUFFIXES)}", str(path))


def _per_sample(values, size: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(values, dtype=float), (size,))


def fitted_dataset(result) -> xr.Dataset:
    """The fitted histories over ``(record, sample)`` (module docstring)."""
    records = result.records
    length = max((r.time_s.size for r in records), default=0)

    def padded(series_of) -> np.ndarray:
        out = np.full((len(records), length), np.nan)
        for i, record in enumerate(records):
            values = series_of(record)
            if values is not None:
                out[i, :record.time_s.size] = _per_sample(values, record.time_s.size)
        return out

    dims = ("record", "sample")
    data = {"time_s": (dims, padded(lambda r: r.time_s), {"units": "s", "long_name": "time"}),
            "sample_count": ("record", np.array([r.time_s.size for r in records]),
                             {"long_name": "samples of the record (the rest is NaN padding)"})}
    for column in measured_columns(result):
        series = {"measured": lambda r, c=column: r.measured.get(c),
                  "fitted": lambda r, c=column: r.fitted.get(c),
                  "residual": lambda r, c=column: r.residual(c) if c in r.measured else None,
                  "sigma": lambda r, c=column: r.sigma.get(c) if c in r.measured else None}
        for prefix, long_name in VARIABLES.items():
            data[f"{prefix}_{column}"] = (dims, padded(series[prefix]), {
                "units": units(column), "long_name": f"{long_name} {DERIVED[column][1]}"})
    coords = {"record": ("record", np.array([r.name for r in records], dtype=str),
                         {"long_name": "data file"})}
    attrs = {"iadsim_version": __version__, "query": "identify",
             "identification": json.dumps(json_safe(result.as_dict()))}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def fitted_rows(result):
    """The long table of :data:`CSV_HEADER`: one row per record, sample and column."""
    for record in result.records:
        size = record.time_s.size
        for column in OUTPUT_COLUMNS:
            if column not in record.measured:
                continue
            sigma = _per_sample(record.sigma.get(column, np.nan), size)
            for k, (t, m, f) in enumerate(zip(record.time_s, record.measured[column],
                                              record.fitted[column], strict=True)):
                yield record.name, float(t), column, float(m), float(f), float(m - f), \
                    float(sigma[k])


def write_fitted(result, path: Path | str) -> Path:
    """Write the fitted histories to ``.nc`` or ``.csv`` (by the suffix); parent folders
    are created."""
    path = Path(path)
    check_fitted_suffix(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".nc":
        fitted_dataset(result).to_netcdf(path)
        return path
    units_row = {column: units(column) for column in measured_columns(result)}
    with path.open("w", newline="") as handle:
        handle.write(METADATA_PREFIX + json.dumps(
            {"iadsim_version": __version__, "query": "identify", "units": units_row,
             "parameters": [e.label for e in result.estimates]}) + "\n")
        writer = csv.writer(handle)
        writer.writerow(CSV_HEADER)
        for name, time_s, column, *values in fitted_rows(result):
            writer.writerow([name, repr(time_s), column, *(repr(v) for v in values)])
    return path


# ----------------------------------------------------------------------------- text


def _number(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:.6g}"


def estimates_table(result) -> list[str]:
    """One line per estimate: value, standard error, 95 % interval, identifiability."""
    rows = [("parameter", "value", "std error", "95 % interval", "identifiable")]
    for estimate in result.estimates:
        low, high = (float(v) for v in estimate.interval)
        interval = "n/a" if not (math.isfinite(low) and math.isfinite(high)) else \
            f"[{low:.6g}, {high:.6g}]" + (" (profile)" if estimate.profile else "")
        verdict = "yes" if estimate.identifiable else f"no: {estimate.reason}"
        if estimate.identifiable and estimate.reason:
            verdict += f" ({estimate.reason})"
        rows.append((estimate.label, _number(estimate.value), _number(estimate.std_error),
                     interval, verdict))
    widths = [max(len(row[k]) for row in rows) for k in range(4)]
    return ["  ".join(cell.ljust(width) for cell, width in zip(row[:4], widths, strict=True))
            + "  " + row[4] for row in rows]


def residual_table(result) -> list[str]:
    """The residual RMS per data file and column, with the noise the fit used."""
    lines = []
    for record in result.records:
        lines.append(f"  {record.name}  ({record.time_s.size} samples)")
        for column, rms in record.rms().items():
            sigma = np.asarray(record.sigma.get(column, np.nan), dtype=float)
            noise = _number(float(np.sqrt(np.mean(sigma ** 2))))
            lines.append(f"    {column:<18} rms {_number(rms):>10} {units(column):<6} "
                         f"(noise used {noise})")
    return lines


def text_report(result, inputs: dict) -> str:
    """The text of ``iadsim identify``: estimates, correlations, residuals, cost."""
    lines = [f"identify: {result.message}",
             f"  data: {', '.join(inputs['data'])}",
             "", *estimates_table(result)]
    if len(result.estimates) > 1:
        lines += ["", "correlation:"]
        labels = [e.label for e in result.estimates]
        for label, row in zip(labels, np.asarray(result.correlation, dtype=float),
                              strict=True):
            lines.append(f"  {' '.join(f'{v:+7.3f}' for v in row)}  {label}")
    lines += ["", "residual rms per file and column:", *residual_table(result), "",
              f"integrations {result.integrations}, iterations {result.iterations}, "
              f"starts {result.starts}, cost {_number(result.cost)}"
              + (", noise estimated from the residuals" if result.noise_estimated else "")]
    return "\n".join(lines) + "\n"
