"""Figures of a 3-D sweep in ``iadsim report``: the rosette and alpha_T(t) of a few
representative cases.

A sweep dataset keeps per case its summary numbers and a decimated alpha(t) (planar
:mod:`iadsim.sweep.history`), not the (beta_nr, alpha_nr) path a rosette needs, so each
representative case is simulated again with the reference integrator,
:func:`iadsim.simulate.simulate`, from the configuration the sweep recorded for it (its
spec and the case's swept values).  The representative cases are one per regime present
(the ``regime`` variable: divergent, stable, coning, dynamically-unstable, ...), the
successful case of that regime nearest the grid's centre; without a ``regime`` variable,
the centre case.  Each title gives the regime of the run simulated again
(:func:`iadsim.analysis.regime3d.classify_trajectory_3d`) beside the sweep's, so a case
whose reference run disagrees with its sweep run shows it.  The regime map over the
sweep axes is :func:`iadsim.plotting.regime_map` (``iadsim report``'s ``regimes.png``),
which knows the 3-D regime ``coning``.
"""

from pathlib import Path

import numpy as np

from iadsim import plotting, plotting3d
from iadsim.analysis.regime3d import classify_trajectory_3d
from iadsim.reproduce import figures
from iadsim.simulate import simulate
from iadsim.sweep import cases
from iadsim.sweep.spec import from_json

#: At most this many cases are simulated again for a report (each a full SciPy run).
MOST_CASES = 5


def sweep_spec(dataset):
    """The :class:`iadsim.sweep.SweepSpec` a sweep dataset recorded; None when it has none."""
    text = dataset.attrs.get("spec_json")
    return from_json(text) if text else None


#: The configuration path of the motion model (a table key, or a categorical sweep axis).
MOTION_PATH = "case.motion"


def has_three_d_cases(spec) -> bool:
    """Whether a sweep may hold 3-D cases: ``case.motion = "3d"`` in its configuration or a
    ``case.motion`` axis (the presets are planar), read without resolving the
    configuration."""
    return spec.tables.get("case", {}).get("motion") == "3d" or MOTION_PATH in spec.dims


def representative_cases(dataset, dims: tuple, most: int = MOST_CASES) -> list[tuple[str, int]]:
    """(label, flat C-order index over ``dims``) of the cases to draw: per regime present,
    in :data:`iadsim.plotting.REGIME_STYLE` order then any other name sorted, the
    successful case nearest the grid's centre (index distance, each axis scaled to [0, 1]);
    the centre case when there is no ``regime`` variable."""
    shape = tuple(dataset.sizes[d] for d in dims)
    size = int(np.prod(shape, dtype=np.int64))
    where = np.unravel_index(np.arange(size), shape) if shape else ()
    distance = np.zeros(size)
    for w, n in zip(where, shape, strict=True):
        distance += (w / max(n - 1, 1) - 0.5) ** 2
    if "regime" not in dataset:
        return [("centre", int(np.argmin(distance)))]
    regime = np.asarray(dataset["regime"].transpose(*dims).values).astype(str).ravel()
    ok = np.ones(size, bool) if "status" not in dataset else (
        np.asarray(dataset["status"].transpose(*dims).values).astype(str).ravel() == "success")
    if MOTION_PATH in dims:  # a motion axis: the 3-D cells only
        ok &= np.asarray(dataset[MOTION_PATH].broadcast_like(dataset["regime"]).transpose(
            *dims).values).astype(str).ravel() == "3d"
    present = set(regime[ok].tolist())
    order = [r for r in plotting.REGIME_STYLE if r in present] + sorted(
        present - set(plotting.REGIME_STYLE))
    out = []
    for name in order[:most]:
        candidates = np.flatnonzero(ok & (regime == name))
        out.append((name, int(candidates[np.argmin(distance[candidates])])))
    return out


def _label(values: dict) -> str:
    """'name value, ...' (the last part of each path) of a case's swept values."""
    return ", ".join(f"{path.rsplit('.', 1)[-1]} {float(value):.4g}"
                     for path, value in values.items())


def case_figures(dataset, output: Path, most: int = MOST_CASES) -> list[Path]:
    """``output/case-INDEX-LABEL.png`` (:func:`iadsim.reproduce.figures.motion_3d`) of each
    :func:`representative_cases` case of a 3-D sweep, simulated again; nothing for a planar
    sweep or a dataset without a spec."""
    spec = sweep_spec(dataset)
    if spec is None or not has_three_d_cases(spec):
        return []
    out = []
    for label, index in representative_cases(dataset, spec.dims, most):
        values = {path: np.asarray(v).item() for path, v in spec.values_at(index).items()}
        run = cases.run_config(spec, values)
        if run.case.motion != "3d":
            continue
        trajectory = simulate(run.vehicle, run.environment, run.case, run.solver)
        if not trajectory.time_s.size:
            continue
        swept = _label(values)
        title = (f"sweep case {index}{': ' + swept if swept else ''} ({label}), "
                 "simulated again\n" + plotting3d.title_3d(
                     trajectory, run.kappa_hat, run.eta_hat,
                     classify_trajectory_3d(trajectory).regime))
        out.append(figures.motion_3d(trajectory, title, run.case.max_abs_alpha_deg,
                                     output / f"case-{index}-{label}.png"))
    return out
