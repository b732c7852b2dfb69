"""The paper's Table 2 from modified Newtonian theory on the preset geometries.

Paper values (Table 2): aeroshell C_A,max 1.5498, C_N,alpha 0.2761, C_m,alpha -0.2007,
C_mQ -0.360; IAD 0.7675, 0.7786, -0.3881, -0.311 (per rad, about C, Table 1's S and d).
"""

import time

import numpy as np
import pytest

from iadsim.aero.newtonian import newtonian_coefficients, pitot_cp_max
from iadsim.presets.paper_geometry import (
    TABLE2_GAMMA,
    TABLE2_MACH,
    computed_table2,
    paper_geometry,
    table2_comparison,
)


@pytest.fixture(scope="module")
def comparison():
    return table2_comparison()


@pytest.mark.parametrize("quantity", ["ca_max", "cn_alpha_per_rad", "cm_alpha_per_rad",
                                      "cmq_per_rad"])
def test_aeroshell_within_one_percent(comparison, quantity):
    row = comparison["aeroshell"][quantity]
    assert abs(row["relative_difference"]) < 0.01, row


@pytest.mark.parametrize("quantity", ["ca_max", "cn_alpha_per_rad"])
def test_iad_axial_and_normal_within_one_percent(comparison, quantity):
    row = comparison["iad"][quantity]
    assert abs(row["relative_difference"]) < 0.01, row


def test_iad_moment_slope_reported(comparison, record_property):
    row = comparison["iad"]["cm_alpha_per_rad"]
    record_property("iad_cm_alpha_relative_difference", row["relative_difference"])
    # the preset places C to reproduce it (docs/aerodynamics.md)
    assert abs(row["relative_difference"]) < 0.01, row


def test_iad_pitch_damping_cannot_match_table2(comparison, record_property):
    # docs/theory.md D3: C_mQ(C) = C_mQ(cp) - 2 C_m,alpha^2 / C_N,alpha with C_mQ(cp) <= 0, so
    # Table 2's own slopes bound C_mQ' <= -0.387, and Table 2's -0.311 violates the bound.
    iad = comparison["iad"]
    record_property("iad_cmq_relative_difference", iad["cmq_per_rad"]["relative_difference"])
    bound = iad["paper_cmq_newtonian_bound_per_rad"]
    assert bound == pytest.approx(-2 * 0.3881**2 / 0.7786, rel=1e-12)
    assert iad["cmq_per_rad"]["paper"] > bound  # Table 2's value is out of reach
    computed = iad["cmq_per_rad"]["computed"]
    own_bound = -2 * iad["cm_alpha_per_rad"]["computed"] ** 2 / \
        iad["cn_alpha_per_rad"]["computed"]
    assert computed <= own_bound  # the Newtonian value respects it
    assert iad["cmq_at_center_of_pressure_per_rad"] <= 0.0
    assert iad["cmq_per_rad"]["relative_difference"] == pytest.approx(0.3555, abs=0.005)
    # the aeroshell's Table 2 value respects its bound
    shell = comparison["aeroshell"]
    assert shell["cmq_per_rad"]["paper"] <= shell["paper_cmq_newtonian_bound_per_rad"]


def test_table2_is_converged_in_panel_count():
    coarse = {body: computed_table2(body, panels=400) for body in ("aeroshell", "iad")}
    fine = {body: computed_table2(body, panels=3200) for body in ("aeroshell", "iad")}
    for body in coarse:
        for name in ("ca_max", "cn_alpha_per_rad", "cm_alpha_per_rad", "cmq_per_rad"):
            assert coarse[body][name] == pytest.approx(fine[body][name], rel=1e-4)


def test_table2_is_fast():
    start = time.perf_counter()
    table2_comparison()
    assert time.perf_counter() - start < 1.0


def test_flow_condition_matches_table2_total():
    # C_A + C_N,alpha = C_p,max for the aeroshell (fully wetted, S = base disc): 1.8259
    cp_max = float(pitot_cp_max(TABLE2_MACH, TABLE2_GAMMA))
    assert cp_max == pytest.approx(1.5498 + 0.2761, rel=1e-3)


@pytest.mark.parametrize("body", ["aeroshell", "iad"])
def test_axial_force_is_largest_at_zero_alpha(body):
    # Table 2 lists "Max C_A": the Newtonian C_A(alpha) of both bodies peaks at alpha = 0
    cp_max = float(pitot_cp_max(TABLE2_MACH, TABLE2_GAMMA))
    r = newtonian_coefficients(paper_geometry(body).profile(400), np.radians(np.arange(91.0)),
                               cp_max)
    assert np.all(r.ca[1:] < r.ca[0])
    assert np.all(r.cn[1:31] > 0.0) and np.all(r.cm[1:31] < 0.0)  # statically stable to 30
