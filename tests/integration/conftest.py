"""A real browser for the interactive reports: Debian's headless Chromium driven by
Playwright, every request that is not ``file:`` (or an inline ``data:`` URI) blocked and
recorded, every JavaScript console error recorded.

The browser is ``chromium`` on PATH, found as ``make chromium`` finds it
(``command -v chromium``).  Without it (or Playwright) the browser tests skip, except where
the environment variable CI is set (CI=true under CI; any value but "", "0" or "false"):
there ``make test`` installs Chromium, so a missing browser fails the tests.
"""

import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

#: The executable's name on PATH (Debian's package; the Makefile's ``chromium`` target).
CHROMIUM = "chromium"
#: Offline, quiet, sandbox-free (root) headless Chromium.
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]
#: How long a page may take to draw its explorers [ms].
READY_TIMEOUT_MS = 30_000


def chromium_path() -> Path | None:
    """The Chromium executable on PATH, or None."""
    found = shutil.which(CHROMIUM)
    return Path(found) if found else None


def _under_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false")


def _unavailable(reason: str):
    """Skip for want of a browser, or fail where CI is set (module docstring)."""
    if _under_ci():
        pytest.fail(f"{reason}: CI={os.environ['CI']!r} is set, so the browser tests must "
                    "run (make test installs chromium)")
    pytest.skip(reason)


@pytest.fixture
def browser_lookup():
    """The browser fixture's lookup and skip-or-fail rule, for their own tests."""
    return chromium_path, _unavailable


class ReportPage:
    """One page of a report in the browser, with the helpers the tests use."""

    def __init__(self, page):
        self.page = page
        self.blocked: list[str] = []
        self.errors: list[str] = []
        page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda error: self.errors.append(str(error)))
        page.route("**/*", self._route)

    def _route(self, route):
        url = route.request.url
        if url.startswith(("file:", "data:")):
            route.continue_()
        else:
            self.blocked.append(url)
            route.abort()

    def open(self, path: Path) -> list[str]:
        """Open ``path`` (file URL), wait until every explorer is drawn; their ids."""
        self.page.goto(path.resolve().as_uri())
        self.page.wait_for_function("document.body.dataset.explorers !== undefined",
                                    timeout=READY_TIMEOUT_MS)
        state = self.page.evaluate("document.body.dataset.explorers")
        assert state == "ready", (state, self.errors)
        return self.page.evaluate("Object.keys(window.iadsimExplorers)")

    def centre(self, explorer: str, row: int, column: int) -> tuple[float, float]:
        """Viewport pixel of a cell's centre (the map scrolled into view first)."""
        self.page.evaluate(f"document.querySelector('#{explorer} .ex-map')"
                           ".scrollIntoView({block: 'center'})")
        point = self.page.evaluate(
            f"window.iadsimExplorers[{explorer!r}].cellCentre({row}, {column})")
        return point["x"], point["y"]

    def hover(self, explorer: str, row: int, column: int) -> dict[str, str]:
        """Move the mouse onto a cell; the tooltip as {label: value}."""
        self.page.mouse.move(0, 0)
        x, y = self.centre(explorer, row, column)
        self.page.mouse.move(x, y)
        self.page.wait_for_selector(f"#{explorer} .hoverlayer .hovertext", timeout=5000)
        lines = self.page.evaluate(
            f"Array.from(document.querySelectorAll('#{explorer} .hoverlayer .hovertext "
            "tspan.line')).map(e => e.textContent)")
        return dict(line.split(": ", 1) for line in lines)

    def click(self, explorer: str, row: int, column: int) -> list[dict]:
        """Click a cell; the traces drawn beside the map (x, y, and the SVG path)."""
        x, y = self.centre(explorer, row, column)
        self.page.mouse.click(x, y)
        self.page.wait_for_function(
            f"document.getElementById({explorer!r}).dataset.selected === '{row},{column}'",
            timeout=5000)
        return self.page.evaluate(
            f"""(() => {{
                const div = document.querySelector('#{explorer} .ex-series');
                const traces = Array.from(div.querySelectorAll('.scatterlayer .trace'));
                return div.data.map((t, k) => {{
                    const line = traces[k] && traces[k].querySelector('path.js-line');
                    return {{x: Array.from(t.x), y: Array.from(t.y), name: t.name,
                             path: line ? line.getAttribute('d') : '',
                             markers: traces[k] ? traces[k].querySelectorAll(
                                 '.points path.point').length : 0}};
                }});
            }})()""")

    def map_data(self, explorer: str) -> list[dict]:
        return self.page.evaluate(
            f"document.querySelector('#{explorer} .ex-map').data.map(t => "
            "({type: t.type, z: t.z}))")

    def x_range(self, explorer: str) -> list[float]:
        return self.page.evaluate(
            f"document.querySelector('#{explorer} .ex-map')._fullLayout.xaxis.range.slice()")

    def assert_clean(self) -> None:
        assert self.blocked == [], f"requests that are not file: were attempted: {self.blocked}"
        assert self.errors == [], f"JavaScript console errors: {self.errors}"


@pytest.fixture(scope="module")
def browser():
    """A headless Chromium for the module (skips or fails as the module docstring says)."""
    executable = chromium_path()
    if executable is None:
        _unavailable(f"no {CHROMIUM!r} on PATH (make chromium, or apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("playwright is not installed (pip install playwright)")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(executable),
                                             args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@pytest.fixture
def report_page(browser):
    """A fresh page with requests blocked and errors recorded."""
    context = browser.new_context(viewport={"width": 1300, "height": 1000})
    page = ReportPage(context.new_page())
    yield page
    context.close()


def number(text: str) -> float:
    """A tooltip number ('n/a' is NaN)."""
    return float("nan") if text == "n/a" else float(re.sub(r"[^0-9eE+\-.]", "", text))


def assert_tooltip_matches(tooltip: dict, cell) -> None:
    """The tooltip of a map cell against the dataset's values of that cell (4 significant
    digits, R^2 to 6 decimals)."""
    expected = {
        "kappa_hat": cell["interface.kappa_hat"], "eta_hat": cell["interface.eta_hat"],
        "kappa [N m/rad]": cell["interface.kappa_nm_per_rad"],
        "eta [N m s/rad]": cell["interface.eta_nms_per_rad"],
        "B fitted [1/s]": cell["b_long_per_s"], "B linearised [1/s]": cell["linear_decay_per_s"],
    }
    for label, value in expected.items():
        value = float(value)
        assert number(tooltip[label]) == pytest.approx(value, rel=6e-4, nan_ok=True), label
    b = float(cell["b_long_per_s"])
    # omega of the mode B belongs to (none when no B was fitted)
    omega = float("nan") if np.isnan(b) else float(
        cell["omega1_rad_s"] if float(cell["b1_per_s"]) == b else cell["omega2_rad_s"])
    assert number(tooltip["omega [rad/s]"]) == pytest.approx(omega, rel=6e-4, nan_ok=True)
    assert number(tooltip["R^2"]) == pytest.approx(float(cell["r2"]), abs=1e-6, nan_ok=True)
    assert tooltip["accepted"] == ("yes" if bool(cell["fit_accepted"]) else "no")
    for label, name in (("regime", "regime"), ("termination", "termination"),
                        ("solver status", "status")):
        assert tooltip[label] == str(cell[name].values), label


def assert_history_drawn(traces: list[dict], cell, t_max: float) -> None:
    """alpha(t) and Delta theta(t) of a cell drawn with every stored sample (``t_max``: the
    map's longest run, the scale of the page's packed times)."""
    valid = np.isfinite(cell["history_time_s"].values)
    count = int(valid.sum())
    assert count > 2
    assert [t["name"] for t in traces] == ["alpha", "Delta theta"]
    time = cell["history_time_s"].values[valid]
    for trace, name in zip(traces, ("history_alpha_deg", "history_delta_theta_deg"),
                           strict=True):
        assert len(trace["x"]) == len(trace["y"]) == count
        values = cell[name].values[valid]
        # the page's packing: uint16 time over the map's longest run, int16 angles per cell
        np.testing.assert_allclose(trace["x"], time, atol=t_max / 60000)
        np.testing.assert_allclose(trace["y"], values, atol=np.abs(values).max() / 16000)
        assert trace["markers"] == count  # every point drawn
        assert trace["path"].count("L") == count - 1  # and the line through each


@pytest.fixture
def check_tooltip():
    """``check_tooltip(tooltip, cell)``: :func:`assert_tooltip_matches`."""
    return assert_tooltip_matches


@pytest.fixture
def check_history():
    """``check_history(traces, cell, t_max)``: :func:`assert_history_drawn`."""
    return assert_history_drawn
