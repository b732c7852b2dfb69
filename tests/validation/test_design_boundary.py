"""The continued B = 0 line against maps computed independently by the sweep machinery.

1. A 256 x 256 linear-only map (JAX forward-mode Jacobians, ``iadsim sweep --linear-only``):
   in every row, each sign change of the least-damped oscillatory mode's Re(lambda)
   (from the map's per-mode arrays) lies within one cell of a crossing of the curve.
   (``linear_decay_per_s``, the *lowest-frequency* oscillatory mode, is not used: near
   kappa_hat ~ 20, eta_hat ~ 1.3 the overdamped relative mode's frequency falls below the
   pitch mode's just before it turns aperiodic, and that variable jumps from +0.01 to
   -140 1/s, a sign change that is no stability boundary.)
2. The fitted Fig 6 map (eq-28 fits of simulated alpha(t), 32 x 32 grid): a full map costs
   ~20 min on this 2-core machine (128 cases took 160 s), so the test computes a
   documented subset -- the grid's first row, eta_hat = 0.05, which the curve crosses
   twice, and in it the four grid cells around each crossing (8 cases) -- and requires the
   fitted B to change sign between the two cells that bracket the curve, and nowhere else
   in the window, wherever the fits are accepted.  (Run by hand on rows eta_hat = 0.05,
   0.221, 1.13 and 5 of the 32-row grid, all 128 cells: every crossing of the curve lay
   between the fitted sign changes.)
"""

import math

import numpy as np
import pytest

from iadsim import presets
from iadsim.design import trace_boundaries, trim_reference
from iadsim.reproduce.design_section import curve_crossings, row_sign_changes
from iadsim.sweep import Axis, SweepSpec, run_sweep

BOX = ((1e-3, 1e3), (0.05, 5.0))
KAPPA, ETA = "interface.kappa_hat", "interface.eta_hat"


@pytest.fixture(scope="module")
def boundary():
    s = presets.paper_scenario("constant-velocity", 1.0, 1.0, "neutral")
    return trace_boundaries(trim_reference(s.vehicle, s.environment, s.case))


def test_points_are_refined_and_fill_the_box(boundary):
    points = boundary.of_kind("dynamic")
    assert len(points) >= 200
    assert max(abs(p.decay_per_s) for p in points) <= 1e-9
    assert {b.ends for b in boundary.branches} == {("box edge", "box edge")}


def test_curve_meets_every_row_of_a_256_linear_map(boundary):
    spec = SweepSpec.of_preset("constant-velocity", {"vehicle.cmq": "neutral"},
                               axes=(Axis.log(ETA, *BOX[1], 256), Axis.log(KAPPA, *BOX[0], 256)),
                               linear_only=True)
    dataset, _ = run_sweep(spec)
    decay = np.asarray(dataset["mode_decay_per_s"].transpose(ETA, KAPPA, "mode"))
    omega = np.asarray(dataset["mode_omega_rad_s"].transpose(ETA, KAPPA, "mode"))
    least_damped = np.where(omega > 0, decay, -np.inf).max(axis=2)
    log_k = np.log10(dataset[KAPPA].values)
    cell = float(np.mean(np.diff(log_k)))
    compared = 0
    for i, eta in enumerate(dataset[ETA].values):
        crossings = curve_crossings(boundary.points, float(eta))
        changes = row_sign_changes(log_k, least_damped[i], np.isfinite(least_damped[i]))
        assert changes, f"row {i}: the map has no sign change"
        assert len(crossings) == len(changes), (i, changes, crossings)
        for _, x in changes:
            assert min(abs(c - x) for c in crossings) <= cell, (i, eta, x, crossings)
            compared += 1
    assert compared >= 256


def test_curve_lies_between_the_fitted_map_sign_changes(boundary):
    kappa = np.asarray(Axis.log(KAPPA, *BOX[0], 32).values)
    eta = np.asarray(Axis.log(ETA, *BOX[1], 32).values)
    checked = 0
    for row in (0,):
        crossings = curve_crossings(boundary.points, float(eta[row]))
        windows = []
        for c in crossings:
            j = int(np.searchsorted(np.log10(kappa), c))  # kappa[j-1] < curve < kappa[j]
            windows.append(range(j - 2, j + 2))
        cells = sorted({j for w in windows for j in w if 0 <= j < 32})
        spec = SweepSpec.of_preset(
            "constant-velocity", {"vehicle.cmq": "neutral"},
            axes=(Axis(ETA, (float(eta[row]),), "list"),
                  Axis(KAPPA, tuple(float(kappa[j]) for j in cells), "list")))
        dataset, _ = run_sweep(spec, workers=1)
        b = dict(zip(cells, np.ravel(dataset["b_long_per_s"].values), strict=True))
        accepted = dict(zip(cells, np.ravel(dataset["fit_accepted"].values), strict=True))
        for c, window in zip(crossings, windows, strict=True):
            j = int(np.searchsorted(np.log10(kappa), c))
            inside = [k for k in window if 0 <= k < 32 and accepted[k]]
            if j - 1 not in inside or j not in inside:
                continue
            assert b[j - 1] * b[j] < 0, (row, c, b[j - 1], b[j])
            for k in inside:  # the same side of the curve, the same sign
                assert math.copysign(1, b[k]) == math.copysign(1, b[j if k >= j else j - 1])
            checked += 1
    assert checked == 2
