"""``iadsim reproduce --quick`` end to end: the report references only real PNG files,
every claim row carries evidence, a verdict and its reason, each claim comes out as expected
on the quick grid and the exit status follows the verdicts, every map of report.html is
interactive in a real browser, and a reproduction whose sweeps all fail leaves the map claims
undetermined."""

import json
import re

import numpy as np
import pytest

from iadsim.cli import main
from iadsim.errors import InputError
from iadsim.reproduce import maps, reproduce
from iadsim.reproduce.claims import VERDICTS
from iadsim.sweep import dataset as sweep_dataset
from iadsim.sweep import run_sweep
from iadsim.sweep.distributed import SerialRunner

#: How judge() words the reason of each verdict.
REASON_START = {"reproduced": "holds: ", "not reproduced": "fails: ",
                "undetermined": ("too few valid: ", "failed cells")}

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: The verdict of every claim on the quick grid (6 x 5; iadsim.reproduce.maps.QUICK).
QUICK_VERDICTS = {
    "stiff_constant_velocity": "reproduced",
    "stiff_free_flight": "reproduced",
    "stiff_bodies_move_together": "reproduced",
    "moderate_stable": "reproduced",
    # Undetermined on the quick grid: at the stiffness of Figs 9-10 (1 <= kappa_hat <= 10)
    # it has one column (3.98) and, with eta_hat <= 0.1, one row (0.05): 1 cell, fewer than
    # MIN_VALID_CELLS (3).  The default 32 x 32 grid has 25 there.
    "low_damping_destabilises": "undetermined",
    "soft_diverges_in_free_flight_only": "reproduced",
    "stable_cmq_removes_instability": "reproduced",
    "unstable_cmq_lowers_boundary": "reproduced",
    "divergence_boundary_unchanged": "reproduced",
    "gravity_negligible": "reproduced",
    "validation_identical": "reproduced",
}
#: What the quick grid's evidence says where it is small (the cells of both moderate
#: claims agree; it is their count that leaves low_damping_destabilises undetermined).
QUICK_EVIDENCE = {
    "moderate_stable": ("4 of 4 accepted constant-velocity cells have B < 0",
                        "4 of 4 free-flight cells are stable"),
    "low_damping_destabilises": ("kappa_hat 3, eta_hat 0.05: dynamically-unstable",
                                 "1 of 1 free-flight cells are dynamically unstable"),
}
QUICK_REASON = {
    "low_damping_destabilises": "too few valid: free-flight cells with 1 <= kappa_hat <= 10, "
                                "eta_hat <= 0.1: 1, fewer than the 3 needed",
}


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory, suite_stored_runs, share_stored_runs):
    """The quick reproduction, its single runs shared both ways with the suite's store (its
    Figs 8-11 runs are the paper runs of tests/integration/test_newtonian_flight.py)."""
    root = tmp_path_factory.mktemp("reproduce")
    share_stored_runs(suite_stored_runs, root / "data" / "runs")
    code = main(["reproduce", "--quick", "--no-progress", "-o", str(root)])
    share_stored_runs(root / "data" / "runs", suite_stored_runs)
    return root, code


@pytest.fixture(scope="module")
def reproduced(quick_run):
    return quick_run[0]


def test_every_referenced_figure_is_a_valid_png(reproduced):
    markdown = (reproduced / "report.md").read_text()
    referenced = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", markdown)
    expected = {"fig06.png", "fig07.png", "fig08.png", "fig09.png", "fig10.png", "fig11.png",
                "fig12a.png", "fig12b.png", "gravity.png", "validation.png",
                "validation_descent.png"}
    assert expected <= set(referenced)
    for name in referenced:
        data = (reproduced / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE), name
        width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        assert width > 300 and height > 200, name


def test_html_is_self_contained(reproduced):
    page = (reproduced / "report.html").read_text()
    assert page.count("data:image/png;base64,") >= 10
    assert "src='fig" not in page and 'src="fig' not in page  # nothing loaded from disk


def test_every_claim_has_evidence_a_verdict_and_a_reason(quick_run, capsys):
    reproduced, exit_code = quick_run
    claims = json.loads((reproduced / "data" / "claims.json").read_text())
    assert len(claims) >= 10
    markdown = (reproduced / "report.md").read_text()
    for claim in claims:
        assert claim["statement"] and claim["source"] and claim["evidence"]
        assert claim["verdict"] in VERDICTS
        assert claim["reason"].startswith(REASON_START[claim["verdict"]]), claim
        row = next(line for line in markdown.splitlines()
                   if line.startswith(f"| {claim['statement']} |"))
        assert f"| {claim['verdict']} |" in row
    # the exit code says whether every claim reproduced
    failing = [c["name"] for c in claims if c["verdict"] != "reproduced"]
    assert exit_code == (1 if failing else 0)


def test_every_claim_has_its_quick_grid_verdict(quick_run):
    reproduced, exit_code = quick_run
    claims = {c["name"]: c for c in
              json.loads((reproduced / "data" / "claims.json").read_text())}
    assert {name: c["verdict"] for name, c in claims.items()} == QUICK_VERDICTS, {
        name: c["reason"] for name, c in claims.items()
        if c["verdict"] != QUICK_VERDICTS.get(name)}
    for name, phrases in QUICK_EVIDENCE.items():
        for phrase in phrases:
            assert phrase in claims[name]["evidence"], claims[name]
    for name, reason in QUICK_REASON.items():
        assert claims[name]["reason"] == reason
    assert exit_code == 1  # (low_damping_destabilises is undetermined)


def test_rerun_reuses_finished_sweeps(quick_run, capsys):
    reproduced, exit_code = quick_run
    stores = sorted(p.name for p in (reproduced / "data").glob("*.nc"))
    assert len(stores) == 5
    before = {p: p.stat().st_mtime_ns for p in (reproduced / "data").rglob("*.npz")}
    drawn = {p: p.stat().st_mtime_ns for p in reproduced.glob("*.png")
             if not p.name.startswith("design_")}  # (the design section draws its own)
    assert main(["reproduce", "--quick", "--no-progress", "-o", str(reproduced)]) == exit_code
    after = {p: p.stat().st_mtime_ns for p in (reproduced / "data").rglob("*.npz")}
    assert before and before == after  # no chunk recomputed
    # nor a paper figure redrawn: each PNG holds the digest of the data it shows
    assert len(drawn) == 11 and drawn == {p: p.stat().st_mtime_ns for p in drawn}


@pytest.mark.parametrize("name", ["fig06_constant_velocity", "gravity_off_free_flight_neutral"])
def test_maps_run_two_at_a_time_equal_each_map_run_alone(reproduced, name):
    """The reproduction runs two maps at once in threads sharing one pool
    (iadsim.reproduce.maps.MAPS_IN_FLIGHT); each map must be the one a sweep of its spec
    computes alone, in this process, every variable bit for bit."""
    alone, _ = run_sweep(maps.sweep_spec(name, maps.QUICK), runner=SerialRunner())
    together = sweep_dataset.read(reproduced / "data" / f"{name}.nc")
    for variable in together.data_vars:
        assert alone[variable].equals(together[variable]), variable


#: The report's interactive maps: explorer id -> sweep.
EXPLORERS = {
    "explore-fig06": "fig06_constant_velocity",
    "explore-fig07a": "fig07a_free_flight_neutral",
    "explore-fig07b": "fig07b_free_flight_stable",
    "explore-fig07c": "fig07c_free_flight_unstable",
    "explore-gravity-on": "fig07a_free_flight_neutral",
    "explore-gravity-off": "gravity_off_free_flight_neutral",
}
#: Report size limit [bytes] (the ~15 MB budget of the default report).
MAX_REPORT_BYTES = 15e6


def test_every_map_is_interactive_in_a_browser(reproduced, report_page, check_tooltip,
                                               check_history):
    page = reproduced / "report.html"
    assert page.stat().st_size < MAX_REPORT_BYTES
    assert set(report_page.open(page)) == set(EXPLORERS)
    for explorer, (row, column) in (("explore-fig06", (2, 4)), ("explore-fig07a", (1, 3)),
                                    ("explore-gravity-off", (4, 0))):
        dataset = sweep_dataset.read(reproduced / "data" / f"{EXPLORERS[explorer]}.nc")
        cell = dataset.isel({"interface.eta_hat": row, "interface.kappa_hat": column})
        check_tooltip(report_page.hover(explorer, row, column), cell)
        check_history(report_page.click(explorer, row, column), cell,
                      float(np.nanmax(dataset["history_time_s"])))
    report_page.assert_clean()


#: A minimum step of 1 s: every case of the paper's maps fails on its first step, in the
#: quick run's own programs (tolerances and the minimum step are inputs of a program).
FAILING = ["--solver-option", "min_step_s=1.0"]
#: The claims measured on the maps (the others use single runs and the validation table).
MAP_CLAIMS = {"stiff_constant_velocity", "stiff_free_flight", "moderate_stable",
              "low_damping_destabilises", "soft_diverges_in_free_flight_only",
              "stable_cmq_removes_instability", "unstable_cmq_lowers_boundary",
              "divergence_boundary_unchanged", "gravity_negligible"}


def test_failed_sweeps_leave_the_map_claims_undetermined(quick_run, tmp_path, capsys,
                                                         share_stored_runs):
    """A reproduction whose sweeps all fail (a minimum step no case can meet): the map
    claims are undetermined, say why, and ``iadsim reproduce`` exits 1 naming them.  Its
    single runs (SciPy, not the sweeps' solver) are read back from the quick run's store."""
    share_stored_runs(quick_run[0] / "data" / "runs", tmp_path / "data" / "runs")
    code = main(["reproduce", "--quick", "--no-progress", *FAILING, "-o", str(tmp_path)])
    printed = capsys.readouterr().out
    assert code == 1
    for path in (tmp_path / "data").glob("*.nc"):
        status = sweep_dataset.read(path)["status"].values
        assert np.all(status == "failed"), path.name
    claims = {c["name"]: c for c in json.loads((tmp_path / "data" / "claims.json").read_text())}
    markdown = (tmp_path / "report.md").read_text()
    for name in MAP_CLAIMS:
        claim = claims[name]
        assert claim["verdict"] == "undetermined", claim
        assert claim["reason"].startswith("too few valid: "), claim
        assert "failed" in claim["reason"]
        assert f"undetermined: {name}: too few valid" in printed
        assert f"{name} is undetermined (too few valid" in markdown
    # the single runs do not use the sweeps' solver: their claims are still decided
    for name in set(claims) - MAP_CLAIMS:
        assert claims[name]["verdict"] != "undetermined", claims[name]


@pytest.mark.parametrize("grid,needle", [
    ("2x40", "--grid: must be N or NKxNE with 3 to 512 points an axis; got '2x40'"),
    ("600", "--grid: must be N or NKxNE with 3 to 512 points an axis; got '600'"),
    ("4x4x4", "--grid: must be N or NKxNE with integer point counts; got '4x4x4'"),
    ("64x", "--grid: must be N or NKxNE with integer point counts; got '64x'"),
])
def test_a_bad_grid_is_refused_before_anything_runs(tmp_path, capsys, grid, needle):
    code = main(["reproduce", "--grid", grid, "--no-progress", "-o", str(tmp_path / "out")])
    assert code == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_grid_with_quick_is_refused_naming_both(tmp_path, capsys):
    code = main(["reproduce", "--quick", "--grid", "8", "--no-progress",
                 "-o", str(tmp_path / "out")])
    assert code == 2
    assert ("--grid: must be left out with --quick (the quick grid is 6 x 5); got '8'"
            in capsys.readouterr().err)
    assert not (tmp_path / "out").exists()


def test_the_grid_option_sets_the_points_of_every_map(tmp_path):
    from iadsim.cli.reproduce_cmd import grid_option

    assert grid_option("64") == maps.Grid(64, 64)
    assert grid_option("40X20") == maps.Grid(40, 20)
    assert maps.Grid(np.int64(7), 4) == maps.Grid(7, 4)
    for name in maps.SWEEPS:
        spec = maps.sweep_spec(name, grid_option("7x4"))
        points = {axis.path: np.asarray(axis.values) for axis in spec.axes}
        assert points[maps.COLUMNS].size == 7 and points[maps.ROWS].size == 4
        assert points[maps.COLUMNS][[0, -1]] == pytest.approx(maps.KAPPA_HAT_RANGE)
        assert points[maps.ROWS][[0, -1]] == pytest.approx(maps.ETA_HAT_RANGE)
    with pytest.raises(InputError, match="grid: must be left out with quick"):
        reproduce(tmp_path / "out", quick=True, grid=maps.Grid(8, 8))
    assert not (tmp_path / "out").exists()
