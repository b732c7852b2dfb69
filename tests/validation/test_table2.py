"""The paper's Table 2 from modified Newtonian theory on the preset geometries.

The geometries were fitted to seven of the eight entries (presets/paper_geometry.py,
TABLE2_FITS), so those comparisons check the fit; the IAD's C_mQ' is the one prediction.

Paper values (Table 2): aeroshell C_A,max 1.5498, C_N,alpha 0.2761, C_m,alpha -0.2007,
C_mQ -0.360; IAD 0.7675, 0.7786, -0.3881, -0.311 (per rad, about C, Table 1's S and d).
"""

import math
import time
from dataclasses import replace

import numpy as np
import pytest

from iadsim.aero.newtonian import newtonian_coefficients, pitot_cp_max, small_alpha_derivatives
from iadsim.presets.paper_geometry import (
    BODIES,
    TABLE2_FITS,
    TABLE2_GAMMA,
    TABLE2_MACH,
    TABLE2_PREDICTION,
    TABLE2_QUANTITIES,
    computed_table2,
    paper_geometry,
    table2_comparison,
    table2_fit_summary,
)
from iadsim.reproduce.cases import table2_section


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


# ------------------------------------------------ which parameter was fitted to which entry


def test_seven_entries_are_fitted_and_the_iad_pitch_damping_is_the_prediction(comparison):
    # presets/paper_geometry.py TABLE2_FITS: six parameters fitted to seven of eight entries
    for body in BODIES:
        for name in TABLE2_QUANTITIES:
            fitted = comparison[body][name]["fitted_by"]
            assert (not fitted) == ((body, name) == TABLE2_PREDICTION), (body, name, fitted)
    assert TABLE2_PREDICTION == ("iad", "cmq_per_rad")
    for fit in TABLE2_FITS:  # each fit names a real parameter of its body
        owner = {"cp_max": 0.0} if fit.body == "flow" else vars(paper_geometry(fit.body))
        assert fit.field in owner and fit.target_body in BODIES, fit


def _derivatives(geometry, cp_max):
    return small_alpha_derivatives(geometry.profile(400), cp_max)


def test_each_fitted_parameter_leaves_what_the_earlier_ones_fixed():
    # The fit is triangular, so each parameter is determined in turn (TABLE2_FITS order):
    # C_A(0) + C_N,alpha = C_p,max S_wet,projected / S (docs/theory.md D3) fixes C_p,max
    # (aeroshell) and the inner edge (IAD); the shoulder / tau then set the split without
    # changing the sum; the station of C then sets C_m,alpha without changing C_A or C_N,alpha.
    cp_max = float(pitot_cp_max(TABLE2_MACH, TABLE2_GAMMA))
    for body, split_field in (("aeroshell", "shoulder_radius_m"), ("iad", "tau")):
        base = paper_geometry(body)
        ref = _derivatives(base, cp_max)
        split = _derivatives(replace(base, **{split_field: 1.1 * getattr(base, split_field)}),
                             cp_max)
        assert split.ca_zero + split.cn_alpha_per_rad == pytest.approx(
            ref.ca_zero + ref.cn_alpha_per_rad, rel=1e-12)
        assert abs(split.ca_zero / ref.ca_zero - 1.0) > 1e-3  # it does move the split
        moved = _derivatives(replace(base, reference_station_m=base.reference_station_m + 0.1),
                             cp_max)
        assert moved.ca_zero == pytest.approx(ref.ca_zero, rel=1e-12)
        assert moved.cn_alpha_per_rad == pytest.approx(ref.cn_alpha_per_rad, rel=1e-12)
        assert abs(moved.cm_alpha_per_rad / ref.cm_alpha_per_rad - 1.0) > 1e-2
    # the inner edge moves the IAD's sum by C_p,max pi (r_old^2 - r_new^2) / S' exactly
    iad = paper_geometry("iad")
    ref, wider = (_derivatives(replace(iad, inner_radius_m=r), cp_max) for r in (2.872, 3.0))
    assert (ref.ca_zero + ref.cn_alpha_per_rad) - (wider.ca_zero + wider.cn_alpha_per_rad) \
        == pytest.approx(cp_max * math.pi * (3.0**2 - 2.872**2) / 65.5, rel=1e-9)


def test_outputs_say_the_comparison_is_a_fit(comparison):
    summary = " ".join(table2_fit_summary(comparison))
    assert "Fitted, not reproduced" in summary and "prediction" in summary
    for fit in TABLE2_FITS:
        assert fit.value in summary
    section = table2_section()
    text = " ".join(section.paragraphs)
    assert "consistency check" in text and "not a reproduction" in text
    header, rows = section.tables[0]
    assert header[-1] == "fitted to match it"
    by_entry = {(row[0], row[1]): row[-1] for row in rows}
    assert by_entry[TABLE2_PREDICTION] == "not tuned: the prediction"
    assert "tau 1.107" in by_entry[("iad", "ca_max")]
