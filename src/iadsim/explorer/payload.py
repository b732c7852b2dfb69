"""A sweep dataset as the data of an interactive map: per-cell values for the tooltip, the
colour fields, and the decimated histories packed small.

Numbers keep :data:`DEFAULT_DIGITS` significant digits, text fields are category codes;
the map's own axes (``{"axis": "x"}``) and the fitted B of accepted fits only
(``b_fit_accepted``) are filled in on the page.

Histories (:mod:`iadsim.sweep.history`) are packed per map as three little-endian blocks,
compressed together with zlib and base64-encoded: time as uint16 steps between samples
(in 1/65535 of the map's longest run; summed on the page), alpha and Delta theta as int16
scaled per cell by its largest magnitude.
The resolution is 1/65535 of the longest run and 1/32767 of each cell's largest angle.
"""

from __future__ import annotations

import base64
import math
import zlib

import numpy as np

from iadsim.errors import InputError

#: Tooltip rows: (label, dataset variable or derived name, number format or None for text).
TOOLTIP = (
    ("kappa_hat", "interface.kappa_hat", ".4g"),
    ("eta_hat", "interface.eta_hat", ".4g"),
    ("kappa [N m/rad]", "interface.kappa_nm_per_rad", ".4g"),
    ("eta [N m s/rad]", "interface.eta_nms_per_rad", ".4g"),
    ("B fitted [1/s]", "b_long_per_s", ".4g"),
    ("B linearised [1/s]", "linear_decay_per_s", ".4g"),
    ("omega [rad/s]", "omega_long_rad_s", ".4g"),
    ("R^2", "r2", ".6f"),
    ("accepted", "fit_accepted", None),
    ("regime", "regime", None),
    ("limit cycle [deg]", "limit_cycle_amplitude_deg", ".4g"),
    ("sigma at the stop [1/s]", "growth_rate_at_stop_per_s", ".4g"),
    ("termination", "termination", None),
    ("solver status", "status", None),
)

#: Colour fields a map can show: key -> (label, variable).
COLOURS = {
    "b_fit": ("fitted B [1/s] (accepted fits)", "b_fit_accepted"),
    "b_linear": ("linearised B = Re(lambda) [1/s]", "linear_decay_per_s"),
    "regime": ("regime", "regime"),
}

#: The dimensions drawn as map axes, in order of preference (x first).
PREFERRED_AXES = ("interface.kappa_hat", "interface.eta_hat")
#: Most maps one dataset may make (one per combination of its other dimensions).
MAX_MAPS = 24


def _round(values, digits: int = 7) -> list:
    """Floats as JSON-able numbers (None for NaN) with ``digits`` significant digits."""
    out = []
    for value in np.asarray(values, dtype=float).ravel():
        out.append(None if not math.isfinite(value) else float(f"{value:.{digits}g}"))
    return out


def _axis(dataset, dim) -> dict:
    values = dataset[dim].values
    attrs = dataset[dim].attrs
    if values.dtype.kind in "US":
        return {"name": dim, "label": dim, "values": [str(v) for v in values],
                "position": list(range(values.size)), "log": False, "text": True}
    values = values.astype(float)
    log = attrs.get("scale") == "log" and bool(np.all(values > 0))
    label = attrs.get("long_name", dim)
    units = attrs.get("units")
    if units and units != "1":
        label += f" [{units}]"
    return {"name": dim, "label": label, "values": _round(values, 10),
            "position": _round(np.log10(values) if log else values, 10), "log": log,
            "text": False}


def map_dimensions(dataset) -> tuple[str | None, str, list[str]]:
    """(y dimension or None, x dimension, other dimensions) of a dataset's maps."""
    dims = [d for d in dataset["status"].dims] if "status" in dataset else \
        [d for d in dataset.dims if d not in ("sample", "mode")]
    chosen = [d for d in PREFERRED_AXES if d in dims]
    for dim in reversed(dims):
        if len(chosen) == 2:
            break
        if dim not in chosen:
            chosen.append(dim)
    if not chosen:
        raise InputError("dataset", "have at least one swept dimension", list(dataset.dims))
    x = chosen[0]
    y = chosen[1] if len(chosen) > 1 else None
    return y, x, [d for d in dims if d not in chosen]


def slices(dataset) -> list[tuple[str, dict]]:
    """(title suffix, isel selection) of each map of ``dataset``."""
    _, _, others = map_dimensions(dataset)
    selections = [("", {})]
    for dim in others:
        values = dataset[dim].values
        selections = [(f"{title}{', ' if title else ''}{dim} = {values[i]}",
                       {**sel, dim: i}) for title, sel in selections
                      for i in range(values.size)]
    if len(selections) > MAX_MAPS:
        raise InputError("dataset", f"make at most {MAX_MAPS} maps (one per combination of "
                         f"{', '.join(others)})", len(selections))
    return selections


def _cells(cut, name, y, x):
    """Variable ``name`` of a 2-D (or 1-D) cut as a (ny, nx) array, or None if absent."""
    if name == "omega_long_rad_s":
        if not {"b_long_per_s", "b1_per_s", "omega1_rad_s"} <= set(cut.variables):
            return None
        b = _cells(cut, "b_long_per_s", y, x)
        first = _cells(cut, "b1_per_s", y, x) == b
        second = _cells(cut, "b2_per_s", y, x) == b
        return np.where(first, _cells(cut, "omega1_rad_s", y, x),
                        np.where(second, _cells(cut, "omega2_rad_s", y, x), np.nan))
    if name == "b_fit_accepted":
        if "b_long_per_s" not in cut.variables:
            return None
        accepted = _cells(cut, "fit_accepted", y, x)
        b = _cells(cut, "b_long_per_s", y, x)
        return np.where(accepted.astype(bool), b, np.nan) if accepted is not None else b
    if name not in cut.variables:
        return None
    order = [d for d in (y, x) if d is not None]
    reference = next(v for v in cut.data_vars.values() if set(v.dims) == set(order))
    values = np.asarray(cut[name].broadcast_like(reference).transpose(*order).values)
    return values.reshape(1, -1) if y is None else values


#: Significant digits kept of each numeric field (the tooltip shows 4; R^2 six decimals).
DIGITS = {"r2": 8}
DEFAULT_DIGITS = 6


def _field(name, values):
    """A field as numbers (None for NaN), or text as {categories, codes} (compact)."""
    if values is None:
        return None
    if values.dtype.kind in "bUSO":
        text = np.where(values, "yes", "no") if values.dtype.kind == "b" else values
        categories, codes = np.unique(np.asarray(text).astype(str).ravel(),
                                      return_inverse=True)
        return {"categories": categories.tolist(), "codes": codes.tolist()}
    return _round(values, DIGITS.get(name, DEFAULT_DIGITS))


def pack_histories(cut, y, x) -> dict | None:
    """The decimated histories of a cut, packed (module docstring); None if it has none."""
    if "history_time_s" not in cut.variables:
        return None
    order = [d for d in (y, x) if d is not None] + ["sample"]
    time = np.asarray(cut["history_time_s"].transpose(*order).values, dtype=float)
    alpha = np.asarray(cut["history_alpha_deg"].transpose(*order).values, dtype=float)
    delta = np.asarray(cut["history_delta_theta_deg"].transpose(*order).values, dtype=float)
    time, alpha, delta = (a.reshape(-1, a.shape[-1]) for a in (time, alpha, delta))
    valid = np.isfinite(time) & np.isfinite(alpha) & np.isfinite(delta)
    counts = valid.sum(axis=1)
    t_max = float(np.nanmax(time)) if valid.any() else 1.0
    t_max = t_max if t_max > 0 else 1.0
    scale_alpha = np.array([np.abs(a[v]).max() if v.any() else 0.0
                            for a, v in zip(alpha, valid, strict=True)])
    scale_delta = np.array([np.abs(d[v]).max() if v.any() else 0.0
                            for d, v in zip(delta, valid, strict=True)])

    def quantise(values, scale):
        safe = np.where(scale > 0, scale, 1.0)[:, None]
        return np.round(values / safe * 32767).astype("<i2")[valid]

    ticks = np.round(np.where(valid, time, 0.0) / t_max * 65535).astype(np.int64)
    steps = np.diff(ticks, axis=1, prepend=0)  # time as steps: small, repeating numbers
    blocks = [steps.astype("<u2")[valid].tobytes(),
              quantise(np.where(valid, alpha, 0.0), scale_alpha).tobytes(),
              quantise(np.where(valid, delta, 0.0), scale_delta).tobytes()]
    return {"count": [int(c) for c in counts], "t_max": t_max,
            "scale_alpha": _round(scale_alpha / 32767, 8),
            "scale_delta": _round(scale_delta / 32767, 8),
            "data": base64.b64encode(zlib.compress(b"".join(blocks), 9)).decode("ascii")}


def map_payload(dataset, title: str, selection: dict | None = None) -> dict:
    """Everything the page needs to draw one map of ``dataset`` (a cut by ``selection``)."""
    y, x, _ = map_dimensions(dataset)
    cut = dataset.isel(selection or {})
    fields = {name: {"axis": "x" if name == x else "y"} if name in (x, y)
              else _field(name, _cells(cut, name, y, x)) for _, name, _ in TOOLTIP}
    available = {name: fields.get(name) is not None or _cells(cut, name, y, x) is not None
                 for _, name in COLOURS.values()}
    colours = [key for key, (_, name) in COLOURS.items() if available[name]]
    if not colours:
        raise InputError("dataset", "hold B or regime results to map", sorted(cut.data_vars))
    return {
        "title": title,
        "x": _axis(cut, x),
        "y": _axis(cut, y) if y else {"name": "", "label": "", "values": [0],
                                      "position": [0], "log": False, "text": True},
        "fields": fields,
        "tooltip": [[label, name, fmt] for label, name, fmt in TOOLTIP
                    if fields[name] is not None],
        "colours": {key: COLOURS[key] for key in colours},
        "history": pack_histories(cut, y, x),
    }
