"""``iadsim report`` in a real browser (headless Chromium, tests/integration/conftest.py):
the page opens from a file URL with every other request blocked, a hovered cell's tooltip
holds the dataset's numbers, a clicked cell draws its stored history, the colour switch,
the B = 0 line and zoom work, and no JavaScript error is logged."""

import os

import numpy as np
import pytest

from iadsim.cli import main
from iadsim.sweep import dataset as sweep_dataset

#: A 4 x 3 constant-velocity sweep, 2 s per case, one explorer map, one compiled solver.
SWEEP = ["sweep", "--case", "constant-velocity", "--kappa-hat", "0.01:10:4",
         "--eta-hat", "0.1:3:3", "--log", "--set", "case.duration_s=2", "--solver", "tsit5",
         "--chunk-size", "2", "--workers", "1", "--no-progress", "--no-csv"]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    assert main([*SWEEP, "-o", str(root / "cv.nc")]) == 0
    assert main(["report", str(root / "cv.nc"), "-o", str(root / "html")]) == 0
    return root / "html" / "report.html", sweep_dataset.read(root / "cv.nc")


def test_report_is_one_offline_file(report):
    path, _ = report
    text = path.read_text()
    assert "<script src" not in text and "<link" not in text  # nothing loaded from elsewhere
    assert "Plotly" in text and path.stat().st_size < 15e6


def test_hover_and_click_a_cell(report, report_page, check_tooltip, check_history):
    path, dataset = report
    (explorer,) = report_page.open(path)
    # dataset dims (kappa_hat, eta_hat); the map draws eta_hat (rows) x kappa_hat (columns)
    for row, column in ((1, 2), (0, 0), (2, 3)):
        cell = dataset.isel({"interface.eta_hat": row, "interface.kappa_hat": column})
        check_tooltip(report_page.hover(explorer, row, column), cell)
        traces = report_page.click(explorer, row, column)
        check_history(traces, cell, float(np.nanmax(dataset["history_time_s"])))
    report_page.assert_clean()


def test_colour_switch_zero_line_and_zoom(report, report_page):
    path, dataset = report
    (explorer,) = report_page.open(path)
    page = report_page.page
    fitted = report_page.map_data(explorer)
    assert [t["type"] for t in fitted] == ["heatmap", "heatmap", "contour"]
    page.select_option(f"#{explorer} select.ex-colour", "b_linear")
    page.wait_for_timeout(200)
    linear = report_page.map_data(explorer)
    expected = dataset["linear_decay_per_s"].transpose("interface.eta_hat",
                                                       "interface.kappa_hat").values
    np.testing.assert_allclose(np.array(linear[1]["z"], dtype=float), expected, rtol=1e-4)
    page.uncheck(f"#{explorer} input.ex-zero")
    page.wait_for_timeout(200)
    assert [t["type"] for t in report_page.map_data(explorer)] == ["heatmap", "heatmap"]
    before = report_page.x_range(explorer)
    x0, y0 = report_page.centre(explorer, 0, 0)
    x1, y1 = report_page.centre(explorer, 2, 2)
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move(x1, y1, steps=5)
    page.mouse.up()
    page.wait_for_timeout(300)
    after = report_page.x_range(explorer)
    assert after[1] - after[0] < 0.8 * (before[1] - before[0])  # zoomed in
    report_page.assert_clean()


@pytest.mark.parametrize("name, message", [("missing.nc", "dataset: must be an existing file"),
                                           ("map.csv", "dataset: must end in .nc")])
def test_report_bad_input_is_one_line_and_exit_2(tmp_path, capsys, name, message):
    (tmp_path / "map.csv").write_text("not a sweep\n")
    assert main(["report", str(tmp_path / name), "-o", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err
    assert message in error and error.count("\n") == 1


def test_chromium_is_looked_up_on_path(tmp_path, monkeypatch, browser_lookup):
    # as `make chromium` does (command -v chromium), not at a fixed /usr/bin path
    chromium_path, _ = browser_lookup
    here, empty = tmp_path / "bin", tmp_path / "empty"
    here.mkdir()
    empty.mkdir()
    (here / "chromium").write_text("#!/bin/sh\n")
    (here / "chromium").chmod(0o755)
    monkeypatch.setenv("PATH", os.pathsep.join([str(empty), str(here)]))
    assert chromium_path() == here / "chromium"
    monkeypatch.setenv("PATH", str(empty))
    assert chromium_path() is None


@pytest.mark.parametrize("ci, fails", [("true", True), ("1", True), (None, False),
                                       ("", False), ("false", False)])
def test_missing_browser_fails_under_ci_and_skips_elsewhere(monkeypatch, browser_lookup, ci,
                                                            fails):
    _, unavailable = browser_lookup
    if ci is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", ci)
    expected = pytest.fail.Exception if fails else pytest.skip.Exception
    with pytest.raises(expected, match="no 'chromium' on PATH"):
        unavailable("no 'chromium' on PATH")
