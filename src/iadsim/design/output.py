"""Design answers as JSON, CSV (units in the header) and text; the figures are
:mod:`iadsim.design.figures`."""

import csv
import io
import json
import math

import numpy as np

from iadsim.errors import InputError

BOUNDARY_COLUMNS = (("reference", None), ("branch", None), ("kind", None),
                    ("kappa_hat", "1"), ("eta_hat", "1"), ("kappa_nm_per_rad", "N m/rad"),
                    ("eta_nms_per_rad", "N m s/rad"), ("decay_per_s", "1/s"),
                    ("omega_rad_s", "rad/s"), ("damping_ratio", "1"), ("residual", None))
POINT_UNITS = {"kappa_hat": "1", "eta_hat": "1", "kappa_nm_per_rad": "N m/rad",
               "eta_nms_per_rad": "N m s/rad", "decay_per_s": "1/s", "omega_rad_s": "rad/s",
               "damping_ratio": "1", "residual": "1/s (decay margin) or 1 (damping ratio)"}


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        return _clean(value.item())
    return value


def boundary_rows(boundaries: list) -> list[dict]:
    """One dict per boundary point (every reference), with the dimensional interface."""
    rows = []
    for boundary, affine in boundaries:
        for point in boundary.points:
            kappa, eta = affine.interface(point.kappa_hat, point.eta_hat)
            rows.append({"reference": boundary.reference, **point.as_dict(),
                         "kappa_nm_per_rad": float(kappa), "eta_nms_per_rad": float(eta)})
    return rows


def boundary_document(boundaries: list, wall_time_s: float | None = None) -> dict:
    """The JSON object of ``iadsim design boundary``: ``points`` plus branches and units."""
    first = boundaries[0][0]
    branches = [{"reference": b.reference, "kind": br.kind, "points": len(br.points),
                 "on_boundary": sum(p.on_boundary for p in br.points), "ends": list(br.ends),
                 "closed": br.closed} for b, _ in boundaries for br in b.branches]
    document = {
        "query": "boundary",
        "margin": {"kind": first.margin.kind, "value": first.margin.value,
                   "label": first.margin.label},
        "box": {"kappa_hat": list(first.box.kappa_hat), "eta_hat": list(first.box.eta_hat)},
        "references": [b.reference for b, _ in boundaries],
        "points": boundary_rows(boundaries),
        "branches": branches,
        "failed_seeds": [{"reference": b.reference, "kind": kind, "kappa_hat": 10.0 ** k,
                          "eta_hat": 10.0 ** e, "reason": why}
                         for b, _ in boundaries for kind, k, e, why in b.failed_seeds],
        "units": POINT_UNITS,
        "message": boundary_message(boundaries),
    }
    if wall_time_s is not None:
        document["wall_time_s"] = wall_time_s
    return _clean(document)


def boundary_message(boundaries: list) -> str:
    parts = []
    for boundary, _ in boundaries:
        dynamic, static = len(boundary.of_kind("dynamic")), len(boundary.of_kind("static"))
        text = (f"{boundary.reference}: {len(boundary.branches)} branch(es), {dynamic} dynamic "
                f"({boundary.margin.label}) and {static} static points in "
                f"{boundary.box.describe()}")
        if not boundary.points:
            text = (f"{boundary.reference}: no boundary in {boundary.box.describe()} (the "
                    f"margin {boundary.margin.label} is met everywhere or nowhere)")
        if boundary.failed_seeds:
            text += (f"; {len(boundary.failed_seeds)} seed(s) whose Newton correction failed "
                     "(listed in failed_seeds)")
        parts.append(text)
    return "; ".join(parts)


def to_json(document: dict) -> str:
    return json.dumps(_clean(document), indent=2)


def to_csv(rows: list[dict], columns=None) -> str:
    """CSV with a units row folded into the header: ``name [unit]``."""
    if columns is None:
        columns = [(name, None) for name in (rows[0].keys() if rows else ())]
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow([f"{name} [{unit}]" if unit else name for name, unit in columns])
    for row in rows:
        writer.writerow(["" if row.get(name) is None else row.get(name)
                         for name, _ in columns])
    return buffer.getvalue()


def boundary_text(document: dict) -> str:
    lines = [document["message"]]
    lines.append(f"{'reference':>28} {'kind':>8} {'kappa_hat':>12} {'eta_hat':>10} "
                 f"{'B [1/s]':>11} {'omega [rad/s]':>13}")
    for row in document["points"]:
        lines.append(f"{row['reference'][:28]:>28} {row['kind']:>8} {row['kappa_hat']:12.6g} "
                     f"{row['eta_hat']:10.5g} {row['decay_per_s']:11.3e} "
                     f"{row['omega_rad_s']:13.5g}")
    return "\n".join(lines)


def answer_text(document: dict) -> str:
    return document["message"]


def sensitivity_rows(sensitivities) -> list[dict]:
    return [_clean(s.as_dict()) for s in sensitivities]


SENSITIVITY_COLUMNS = (("parameter", None), ("value", "unit of p"), ("unit", None),
                       ("dkappa_hat_dp", "1/unit"), ("dkappa_nm_per_rad_dp", "N m/rad/unit"),
                       ("elasticity", "1"), ("scale", "unit"), ("scale_note", None),
                       ("finite_difference", "1/unit"), ("finite_difference_note", None))


def sensitivity_text(header: str, sensitivities) -> str:
    lines = [header, f"{'rank':>4} {'parameter':<28} {'value':>10} {'unit':<7} "
             f"{'dkappa_hat/dp':>14} {'dkappa/dp [N m/rad per unit]':>28} {'elasticity':>10} "
             f"{'FD check':>14}"]
    for rank, s in enumerate(sensitivities, start=1):
        fd = (f"(none: {s.finite_difference_note})" if s.finite_difference is None else
              f"{s.finite_difference:14.6g}")
        lines.append(f"{rank:>4} {s.parameter:<28} {s.value:10.4g} {s.unit:<7} "
                     f"{s.dkappa_hat_dp:14.6g} {s.dkappa_nm_per_rad_dp:28.6g} "
                     f"{s.elasticity:10.4g} {fd}")
    lines.append("elasticity = (scale / kappa_hat) d kappa_hat / dp, scale = |p| (or the "
                 "stated scale where p = 0); ranked by |elasticity|.")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- maps


#: The dimensions of a sweep map over the hats (its axes' configuration paths).
MAP_ROWS, MAP_COLUMNS = "interface.eta_hat", "interface.kappa_hat"


def map_values(dataset):
    """(kappa_hat, eta_hat, values, name) of a sweep dataset: fitted B, else linear B."""
    for name in ("b_long_per_s", "linear_decay_per_s"):
        if name in dataset and {MAP_ROWS, MAP_COLUMNS} <= set(dataset[name].dims):
            values = np.asarray(dataset[name].transpose(MAP_ROWS, MAP_COLUMNS).values,
                                dtype=float)
            return (np.asarray(dataset[MAP_COLUMNS].values),
                    np.asarray(dataset[MAP_ROWS].values), values, name)
    raise InputError("map", f"hold b_long_per_s or linear_decay_per_s over {MAP_ROWS}, "
                     f"{MAP_COLUMNS} (an iadsim sweep dataset)", sorted(dataset.data_vars))
