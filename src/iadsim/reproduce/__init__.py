"""``iadsim reproduce``: every result of the paper regenerated, side by side, in one folder.

Writes figures (PNG), data (NetCDF sweeps and CSV time histories) and ``report.md`` /
``report.html`` to DIR.  Sweeps resume from their stores, so a rerun reuses finished maps.
"""

import contextvars
import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from iadsim import __version__, provenance
from iadsim.errors import InputError
from iadsim.explorer import page as explorer_page
from iadsim.reproduce import cases, claims, maps, report
from iadsim.reproduce.design_section import fig6_section
from iadsim.stored_runs import stored_runs


@dataclass(frozen=True)
class Reproduction:
    markdown: Path
    html: Path
    claims: list
    wall_time_s: float


class _Started:
    """``function`` running in a thread of its own, in the starting thread's context (the
    stored-runs folder).

    The reproduction's SciPy runs (the validation, the named runs: ~4.4 s of Python on a
    fresh folder, and their figures) go on while the maps are planned and their programs
    load or compile, where the workers leave a core idle; an error in them is raised when
    the maps are done (:meth:`result`).  A daemon thread: an interrupted reproduction exits
    without waiting for it (its finished runs are stored, each file written whole)."""

    def __init__(self, function) -> None:
        self._outcome: dict = {}
        context = contextvars.copy_context()

        def target():
            try:
                self._outcome["value"] = context.run(function)
            except BaseException as error:  # (raised by result())
                self._outcome["error"] = error

        self._thread = threading.Thread(target=target, name="iadsim-single-runs",
                                        daemon=True)
        self._thread.start()

    def join(self) -> None:
        """Wait for the thread to end (its value or error kept for :meth:`result`)."""
        self._thread.join()

    def result(self):
        """The function's value, once it has returned; its error if it raised."""
        self.join()
        if "error" in self._outcome:
            raise self._outcome["error"]
        return self._outcome["value"]


def _single_run_sections(root: Path) -> tuple:
    """(validation section, validation table, named runs, their time-history and moment
    sections): everything the SciPy runs give, figures drawn (no other thread draws until
    the maps are computed)."""
    validation, table = cases.validation_section(root)
    runs = cases.named_runs(root)
    return (validation, table, runs, cases.time_history_section(root, runs),
            cases.moment_section(root, runs))


def _claims_section(verdicts) -> report.Section:
    return report.Section(
        "Claims of the paper",
        ["Each qualitative statement of the abstract, results and conclusions, the evidence "
         "measured here, and its verdict: reproduced, not reproduced, or undetermined (too "
         "few valid cells, or failed cells that decide it). Rules and thresholds in "
         "iadsim/reproduce/claims.py.", claims.summary(verdicts)],
        [(["claim", "where", "evidence", "verdict", "why"], [c.row() for c in verdicts])])


def _kernels_paragraph(results: dict) -> str:
    """The numeric kernels of this process and of each map (a map read back from an
    earlier run carries that run's)."""
    here = (provenance.blas_kernels(), provenance.xla_isa())
    text = (f"Numeric kernels: BLAS {here[0]}; XLA CPU code up to {here[1]} (a result's last "
            "bits depend on them; docs/sweeps.md says which numbers can differ between "
            "machines).")
    other = {name: (dataset.attrs.get("blas_kernels", "unknown"),
                    dataset.attrs.get("xla_cpu_isa", "unknown"))
             for name, (dataset, _) in results.items()}
    other = {name: kernels for name, kernels in other.items() if kernels != here}
    for name, (blas, isa) in other.items():
        text += f" The map {name} was computed earlier under BLAS {blas}, XLA up to {isa}."
    return text


def _about_section(grid: maps.Grid, grid_name: str, wall_s: float,
                   results: dict) -> report.Section:
    return report.Section(
        "About this run",
        [f"iadsim {__version__}; {grid_name} grid "
         f"({grid.n_kappa} x {grid.n_eta} per map); wall time {wall_s:.0f} s. Data files are "
         "under data/: the sweeps as NetCDF (with their resumable chunk stores, and a "
         "decimated alpha(t) and Delta theta(t) per cell), the named runs as CSV. In "
         "report.html every map is interactive: hover a cell for its values, click it for "
         "its time history, switch the colour between fitted B, linearised B and regime, "
         "zoom and pan; the static PNG figures follow each map, folded.",
         _kernels_paragraph(results)])


def reproduce(root: Path | str = "out/reproduce", quick: bool = False,
              show_progress: bool = True, solver=None,
              workers: int | None = None, grid: maps.Grid | None = None,
              free_flight_fit: bool = False) -> Reproduction:
    """Regenerate the paper's results into ``root``.

    Parameters
    ----------
    root
        Output folder (created).
    quick
        Coarse maps (:data:`iadsim.reproduce.maps.QUICK`) for a first look; default
        :data:`iadsim.reproduce.maps.FULL` (32 x 32 per map).
    show_progress
        Progress bars on standard error.
    solver
        :class:`iadsim.backends.BackendOptions` of the map sweeps (default: the backend's
        defaults); a different setting is a different spec, stored beside the default's.
    workers
        Worker processes of the one pool all maps run in (default: one per core; the quick
        grid: one thread of this process per core, where compilation dominates).
    grid
        The maps' points (:class:`iadsim.reproduce.maps.Grid`) instead of ``quick``'s or
        the full grid, e.g. ``Grid(64, 64)`` for smoother contours (four times the cases).
    free_flight_fit
        Also run the eq-28 fit in the free-flight maps (:func:`iadsim.reproduce.maps.sweep_spec`
        says why they do not by default).
    """
    started = time.perf_counter()
    if grid is not None and quick:
        raise InputError("grid", "be left out with quick (the quick grid is its own)", grid)
    grid = grid if grid is not None else maps.QUICK if quick else maps.FULL
    root = Path(root)
    (root / "data").mkdir(parents=True, exist_ok=True)
    table2 = cases.table2_section()
    with stored_runs(root / "data" / "runs"):  # a rerun reads its single runs back
        single_runs = _Started(lambda: _single_run_sections(root))
    try:
        results = maps.compute(root, grid, show_progress, workers=workers, threads=quick,
                               solver=solver, free_flight_fit=free_flight_fit)
    except KeyboardInterrupt:
        raise
    except BaseException:
        single_runs.join()  # (nothing of this call still draws or writes when it raises)
        raise
    validation, validation_table, runs, time_histories, moments = single_runs.result()
    map_data = maps.as_maps(results)
    map_sections = maps.sections(root, results, map_data)
    verdicts = claims.evaluate(map_data, runs, validation_table)
    wall = time.perf_counter() - started
    name = "quick" if quick else "full" if grid == maps.FULL else "custom"
    sections = [_about_section(grid, name, wall, results), _claims_section(verdicts), table2,
                validation, *map_sections[:2], time_histories, moments, map_sections[2],
                fig6_section(root, map_data)]
    markdown, page = report.write(root, "iadsim: reproduction of the aeroshell-IAD paper",
                                  sections, explorer_page.scripts(maps.payloads(results)))
    (root / "data" / "claims.json").write_text(json.dumps(
        [c.__dict__ for c in verdicts], indent=2))
    return Reproduction(markdown, page, verdicts, wall)
