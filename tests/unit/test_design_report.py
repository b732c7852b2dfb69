"""The reproduce report's design section: row sign changes, curve crossings, distances."""

from types import SimpleNamespace

import numpy as np

from iadsim import presets
from iadsim.design import Margin, trim_reference
from iadsim.design.spectrum import spectrum
from iadsim.reproduce import design_section
from iadsim.reproduce.design_section import curve_crossings, fig6_section, row_sign_changes


def test_row_sign_change_is_interpolated_in_log_kappa():
    log_k = np.array([0.0, 1.0, 2.0])
    changes = row_sign_changes(log_k, np.array([-1.0, -1.0, 3.0]), np.ones(3, dtype=bool))
    assert changes == [(1, 1.25)]
    assert row_sign_changes(log_k, np.array([-1.0, np.nan, 3.0]), np.ones(3, bool)) == []
    assert row_sign_changes(log_k, np.array([-1.0, 1.0, 3.0]),
                            np.array([True, False, True])) == []


def test_curve_crossing_of_a_row():
    points = [SimpleNamespace(kappa_hat=10.0 ** x, eta_hat=10.0 ** y, branch=0)
              for x, y in ((0.0, -1.0), (1.0, 0.0), (2.0, 1.0))]
    assert np.allclose(curve_crossings(points, 10.0 ** 0.5), [1.5])
    assert curve_crossings(points, 100.0) == []


def test_section_on_an_eigenvalue_map(tmp_path):
    """On a map of the least-damped Re(lambda) itself, the line is within a cell."""
    s = presets.paper_scenario("constant-velocity", 1.0, 1.0, "neutral")
    trim = trim_reference(s.vehicle, s.environment, s.case)
    kappa, eta = np.geomspace(1e-3, 1e3, 16), np.geomspace(0.05, 5.0, 6)
    values = np.empty((eta.size, kappa.size))
    for i, e in enumerate(eta):
        for j, k in enumerate(kappa):
            point = spectrum(trim, k, e)
            values[i, j] = point.values[point.least_damped(Margin())].real
    maps = SimpleNamespace(kappa_hat=kappa, eta_hat=eta, cv_fit_b=values,
                           cv_accepted=np.ones(values.shape, dtype=bool))
    section = fig6_section(tmp_path, maps)
    assert (tmp_path / "design_fig06.png").read_bytes()[:4] == b"\x89PNG"
    text = section.paragraphs[0]
    distance = float(text.split("the largest distance is ")[1].split(" ")[0])
    assert distance < 1.0 and "284 points on 2 branch(es)" in text


def test_section_is_read_back_until_the_map_changes(tmp_path, monkeypatch):
    """A rerun on the same map reads the paragraph and figure back (no continuation); a
    changed cell traces the line again."""
    kappa, eta = np.geomspace(1e-3, 1e3, 8), np.geomspace(0.05, 5.0, 3)
    values = np.outer(np.ones(eta.size), np.log10(kappa) - 1.17)  # B = 0 near kappa_hat 15
    maps = SimpleNamespace(kappa_hat=kappa, eta_hat=eta, cv_fit_b=values,
                           cv_accepted=np.ones(values.shape, dtype=bool))
    first = fig6_section(tmp_path, maps)
    drawn = (tmp_path / "design_fig06.png").read_bytes()
    traced = []
    real = design_section.trace_boundaries
    monkeypatch.setattr(design_section, "trace_boundaries",
                        lambda *a, **k: traced.append(1) or real(*a, **k))
    again = fig6_section(tmp_path, SimpleNamespace(**{**vars(maps), "cv_fit_b": values.copy()}))
    assert traced == [] and again == first
    assert (tmp_path / "design_fig06.png").read_bytes() == drawn
    changed = values.copy()
    changed[1, 0] = 0.5  # one more sign change
    third = fig6_section(tmp_path, SimpleNamespace(**{**vars(maps), "cv_fit_b": changed}))
    assert traced == [1] and third.paragraphs != first.paragraphs
