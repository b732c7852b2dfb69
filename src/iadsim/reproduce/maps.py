"""The stability maps of the reproduction (Figs 6, 7a-c and the gravity comparison), computed
with :func:`iadsim.sweep.run_sweep` into resumable stores under DIR/data."""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from iadsim import checks
from iadsim.analysis.fit import PAPER_R2_THRESHOLD
from iadsim.errors import InputError
from iadsim.explorer import map_payload
from iadsim.explorer.page import explorer
from iadsim.reproduce import figures
from iadsim.reproduce.claims import Maps
from iadsim.reproduce.report import Section
from iadsim.sweep import Axis, SweepSpec, run_sweep
from iadsim.sweep.distributed import SerialRunner, ThreadRunner, default_workers, make_runner

#: The paper's map ranges (Figs 6-7): kappa_hat 1e-3 ... 1e3, eta_hat 0.05 ... 5.
KAPPA_HAT_RANGE = (1e-3, 1e3)
ETA_HAT_RANGE = (0.05, 5.0)


#: Most points a map axis may have (512 x 512 is 262,144 cases a map).
MAX_GRID_POINTS = 512


@dataclass(frozen=True)
class Grid:
    """Points of each map along kappa_hat (columns) and eta_hat (rows), at least 3 each."""

    n_kappa: int
    n_eta: int

    def __post_init__(self) -> None:
        for name in ("n_kappa", "n_eta"):
            if isinstance(getattr(self, name), np.integer):  # (a count from numpy)
                object.__setattr__(self, name, int(getattr(self, name)))
            value = checks.integer_at_least(f"grid.{name}", getattr(self, name), 3)
            if value > MAX_GRID_POINTS:
                raise InputError(f"grid.{name}", f"be at most {MAX_GRID_POINTS}", value)


FULL = Grid(32, 32)
QUICK = Grid(6, 5)

#: name -> (case preset, configuration values) of each sweep: the paper vehicle's run
#: configuration, swept over kappa_hat x eta_hat like any other configuration.
SWEEPS = {
    "fig06_constant_velocity": ("constant-velocity", {"vehicle.cmq": "neutral"}),
    "fig07a_free_flight_neutral": ("free-flight", {"vehicle.cmq": "neutral"}),
    "fig07b_free_flight_stable": ("free-flight", {"vehicle.cmq": "stable"}),
    "fig07c_free_flight_unstable": ("free-flight", {"vehicle.cmq": "unstable"}),
    "gravity_off_free_flight_neutral": ("free-flight", {"vehicle.cmq": "neutral",
                                                        "case.gravity": False}),
}
#: The map dimensions (eta_hat rows, kappa_hat columns).
ROWS, COLUMNS = "interface.eta_hat", "interface.kappa_hat"


def sweep_spec(name: str, grid: Grid, solver=None, free_flight_fit: bool = False):
    """The spec of sweep ``name``; ``solver``: :class:`iadsim.backends.BackendOptions`
    (default: the backend's defaults).

    Only Fig 6 (constant velocity) runs the eq-28 fit, the paper's method there, where
    rounding moves no cell (``benchmarks/bench_fit_sensitivity.py``).  A free flight is a
    chirp that eq 28's constant-coefficient modes cannot represent: the whole-record fit was
    accepted at 22-52 % of the free-flight cells, and rounding alone decided it at 2.7-5.7 %
    of them, so the free-flight maps classify regimes from the amplitude measure only, unless
    ``free_flight_fit`` (``iadsim reproduce --fit``)."""
    case, fixed = SWEEPS[name]
    axes = (Axis.log(ROWS, *ETA_HAT_RANGE, grid.n_eta),
            Axis.log(COLUMNS, *KAPPA_HAT_RANGE, grid.n_kappa))
    options = {"axes": axes, "fit": case == "constant-velocity" or free_flight_fit}
    if solver is not None:
        options["solver"] = solver
    return SweepSpec.of_preset(case, fixed, **options)


#: Maps in flight at once on a pool: while one map's last chunks run, the next map is
#: planned (its spectral radii: a Jacobian program to compile on the first map of a case)
#: and its chunks queue behind them, and a finished map is assembled and written while the
#: workers go on with the next.
MAPS_IN_FLIGHT = 2


def compute(root: Path, grid: Grid, show_progress: bool = True,
            workers: int | None = None, solver=None, threads: bool = False,
            free_flight_fit: bool = False) -> dict:
    """Run (or resume) every sweep; returns name -> (dataset, summary).

    All sweeps run in one pool of worker processes (``workers``; default one per core;
    1: this process), so each worker traces and compiles each program once for the whole
    reproduction, not once per map; with ``threads`` (and no ``workers``) in one thread of
    this process per core instead, which saves the workers' start and their loads of every
    program (the quick grid, warm: 31.4-33.9 s against 37.9-40.6 s in one thread).  On a
    pool, :data:`MAPS_IN_FLIGHT` maps are run at once (a thread of this process each), so
    the workers never wait for a map to be planned or written; in this process (``workers``
    1) one after the other.  ``solver`` overrides the sweeps'
    :class:`iadsim.backends.BackendOptions`; ``free_flight_fit``: see :func:`sweep_spec`."""
    runner = (ThreadRunner(default_workers()) if threads and workers is None else
              make_runner(workers))
    bars = {name: tqdm(total=0, desc=name, unit="case", disable=not show_progress,
                       leave=True, position=index) for index, name in enumerate(SWEEPS)}

    def one_map(name):
        bar = bars[name]
        bar.reset()  # its clock starts with the map, not with the reproduction

        def progress(done, total):
            bar.total = total
            bar.n = done
            bar.refresh()

        try:
            return run_sweep(sweep_spec(name, grid, solver, free_flight_fit),
                             root / "data" / f"{name}.nc",
                             progress=progress, runner=runner)
        finally:
            bar.close()

    in_flight = 1 if isinstance(runner, SerialRunner) else MAPS_IN_FLIGHT
    maps_pool = ThreadPoolExecutor(in_flight, thread_name_prefix="iadsim-map")
    try:
        futures = {name: maps_pool.submit(one_map, name) for name in SWEEPS}
        out = {name: future.result() for name, future in futures.items()}
    except BaseException:
        # The maps not started are dropped, the chunks not started cancelled: a running
        # map's thread then ends with its next chunk (its finished ones are stored).
        maps_pool.shutdown(wait=False, cancel_futures=True)
        runner.close(cancel=True)
        for bar in bars.values():  # (the maps' own close theirs; the others never started)
            bar.close()
        raise
    maps_pool.shutdown()
    runner.close()
    return out


def _array(dataset, name):
    return np.asarray(dataset[name].transpose(ROWS, COLUMNS).values)


def _regimes(dataset) -> np.ndarray:
    """Regime per cell, 'failed' where the solver failed."""
    regimes = _array(dataset, "regime").astype(object)
    regimes[_array(dataset, "status") != "success"] = "failed"
    return regimes


def as_maps(results: dict) -> Maps:
    cv = results["fig06_constant_velocity"][0]
    regimes = {setting: _regimes(results[f"fig07{letter}_free_flight_{setting}"][0])
               for letter, setting in (("a", "neutral"), ("b", "stable"), ("c", "unstable"))}
    return Maps(
        kappa_hat=np.asarray(cv[COLUMNS].values),
        eta_hat=np.asarray(cv[ROWS].values),
        cv_fit_b=_array(cv, "b_long_per_s"),
        cv_accepted=_array(cv, "fit_accepted").astype(bool),
        cv_linear_b=_array(cv, "linear_decay_per_s"),
        cv_max_abs_alpha_deg=_array(cv, "max_abs_alpha_deg"),
        ff_regime=regimes,
        ff_regime_no_gravity=_regimes(results["gravity_off_free_flight_neutral"][0]),
        cv_status=_array(cv, "status").astype(str),
    )


#: name -> title of each sweep's interactive map.
TITLES = {
    "fig06_constant_velocity": "Fig 6: constant velocity, C_mQ = 0",
    "fig07a_free_flight_neutral": "Fig 7a: free flight, C_mQ = 0",
    "fig07b_free_flight_stable": "Fig 7b: free flight, C_mQ < 0 (stable)",
    "fig07c_free_flight_unstable": "Fig 7c: free flight, C_mQ > 0 (unstable)",
    "gravity_off_free_flight_neutral": "free flight without gravity, C_mQ = 0",
}


def payloads(results: dict) -> dict:
    """name -> the interactive map data (:func:`iadsim.explorer.map_payload`) of each sweep."""
    return {name: map_payload(results[name][0], TITLES[name]) for name in SWEEPS}


def _counts(regimes) -> str:
    names, counts = np.unique(np.asarray(regimes), return_counts=True)
    return ", ".join(f"{n} {c}" for n, c in zip(names, counts, strict=True))


def sections(root: Path, results: dict, maps: Maps) -> list[Section]:
    k, e = maps.kappa_hat, maps.eta_hat
    figures.decay_maps(k, e, maps.cv_fit_b, maps.cv_accepted, maps.cv_linear_b,
                       root / "fig06.png")
    cv_summary = results["fig06_constant_velocity"][1]
    accepted = int(maps.cv_accepted.sum())
    both = maps.cv_accepted & np.isfinite(maps.cv_linear_b)
    gap = float(np.nanmax(np.abs(maps.cv_fit_b - maps.cv_linear_b)[both])) if both.any() \
        else float("nan")
    fig6 = Section(
        "Fig 6: constant-velocity decay constant B (C_mQ = 0)",
        [f"{len(k)} x {len(e)} cells, kappa_hat {k[0]:g}-{k[-1]:g}, eta_hat {e[0]:g}-"
         f"{e[-1]:g} (log). {accepted} of {maps.cv_fit_b.size} eq-28 fits accepted "
         f"(R^2 > {PAPER_R2_THRESHOLD:g}); the rest are masked (x). Largest "
         f"|B_fit - Re(lambda)| over accepted cells: {gap:.2g} 1/s. Sweep wall time "
         f"{cv_summary.wall_time_s:.1f} s, "
         f"{cv_summary.failures} solver failures.",
         "A fitted B carries the last bits of the BLAS and XLA kernels that computed it "
         "(named in 'About this run'). On the 32 x 32 map a perturbation of alpha(t) at "
         "rounding level moved no cell's B by more than 1e-4 1/s and flipped no cell's "
         "acceptance (benchmarks/bench_fit_sensitivity.py, docs/analysis.md), and "
         "benchmarks/compare_kernels.py finds the same regime in every cell under other "
         "kernels: the digits shown hold to that level, not to the last bit."],
        [], [("fig06.png", "Left: fitted B of the lower-frequency mode (eq 28) with the "
              "B = 0 line. Right: real part of the matching linearised eigenvalue.")],
        [explorer("explore-fig06", "fig06_constant_velocity", "b_fit")])
    regime_sets = {
        "a: $C_{m_Q}$ = 0": maps.ff_regime["neutral"],
        "b: $C_{m_Q}$ < 0 (stable)": maps.ff_regime["stable"],
        "c: $C_{m_Q}$ > 0 (unstable)": maps.ff_regime["unstable"],
    }
    figures.regime_maps(k, e, {f"Fig 7{t}": r for t, r in regime_sets.items()},
                        root / "fig07.png")
    rows = [[title.replace("$C_{m_Q}$", "C_mQ"), _counts(regimes)]
            for title, regimes in regime_sets.items()]
    fig7 = Section(
        "Fig 7a-c: free-flight stability regimes",
        ["Regimes from the amplitude measure of docs/analysis.md; 'failed' cells (solver "
         "failure) are shown grey and listed.  No eq-28 fit is shown here: a free flight "
         "decelerates, so its frequency and damping drift, and one constant-coefficient fit "
         "of the whole record was accepted at only 22-52 % of these cells, with rounding "
         "alone deciding B or acceptance at 2.7-5.7 % of them (docs/analysis.md); "
         "'iadsim reproduce --fit' runs it anyway."], [(["map", "cells per regime"], rows)],
        [("fig07.png", "Free-flight regimes over kappa_hat x eta_hat for neutral, stable and "
          "unstable pitch damping.")],
        [explorer(f"explore-fig07{letter}", name, "regime") for letter, name in (
            ("a", "fig07a_free_flight_neutral"), ("b", "fig07b_free_flight_stable"),
            ("c", "fig07c_free_flight_unstable"))])
    figures.regime_maps(k, e, {"gravity on": maps.ff_regime["neutral"],
                               "gravity off": maps.ff_regime_no_gravity},
                        root / "gravity.png")
    changed = int(np.sum(maps.ff_regime["neutral"] != maps.ff_regime_no_gravity))
    gravity = Section(
        "Gravity: free-flight regimes with and without gravity (C_mQ = 0)",
        [f"{changed} of {maps.ff_regime_no_gravity.size} cells change regime when gravity is "
         "switched off."], [],
        [("gravity.png", "Free-flight regime maps with gravity (left) and without (right).")],
        [explorer("explore-gravity-on", "fig07a_free_flight_neutral", "regime",
                  "free flight with gravity, C_mQ = 0 (the data of Fig 7a)"),
         explorer("explore-gravity-off", "gravity_off_free_flight_neutral", "regime")])
    return [fig6, fig7, gravity]
