"""Modified Newtonian integration: closed forms, published values, identities, convergence."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from iadsim.aero.geometry import Profile, SphereCone
from iadsim.aero.newtonian import (
    newtonian_coefficients,
    pitot_cp_max,
    pitot_pressure_ratio,
    small_alpha_derivatives,
    surface_pressure,
    transfer_moment,
    transfer_rate_derivatives,
    transfer_small_alpha,
)
from iadsim.errors import InputError

CP_MAX = 1.83  # any positive value: every coefficient is proportional to it


def sharp_cone(half_angle_deg: float, length_m: float = 1.0, panels: int = 1,
               reference_station_m: float = 0.0) -> Profile:
    """Sharp cone, apex at station 0; S = base disc, d = base diameter."""
    base = length_m * math.tan(math.radians(half_angle_deg))
    station = np.linspace(0.0, length_m, panels + 1)
    return Profile(station, station * base / length_m, math.pi * base**2, 2.0 * base,
                   reference_station_m)


def sphere(panels: int, radius: float = 1.0) -> Profile:
    """Whole sphere, nose at station 0, reference point at its centre."""
    angle = np.linspace(0.0, math.pi, panels + 1)
    return Profile(radius * (1.0 - np.cos(angle)), radius * np.sin(angle),
                   math.pi * radius**2, 2.0 * radius, radius)


def disc(radius: float = 1.0) -> Profile:
    """Flat disc facing the flow (one panel), reference point at its centre."""
    return Profile(np.array([0.0, 0.0]), np.array([0.0, radius]), math.pi * radius**2,
                   2.0 * radius, 0.0)


# ----------------------------------------------------------------------------- C_p,max


# NACA Report 1135 (Ames Research Staff, 1953), Table II (normal shock, gamma = 1.4): the
# ratio of pitot pressure to free-stream static pressure p_t2 / p_1 = 1 / (p_1 / p_t2).
NACA_1135_PITOT = {1.5: 3.413, 2.0: 5.640, 3.0: 12.06, 5.0: 32.65, 10.0: 129.2}


@pytest.mark.parametrize("mach", sorted(NACA_1135_PITOT))
def test_rayleigh_pitot_ratio_matches_naca_1135(mach):
    assert float(pitot_pressure_ratio(mach, 1.4)) == pytest.approx(NACA_1135_PITOT[mach],
                                                                   rel=5e-4)


def test_subsonic_branch_is_isentropic_stagnation():
    # NACA Report 1135, Table I (gamma = 1.4): p / p_t = 0.8430 at M = 0.5.
    assert 1.0 / float(pitot_pressure_ratio(0.5, 1.4)) == pytest.approx(0.8430, rel=5e-4)
    # the two branches meet at M = 1
    below, above = pitot_pressure_ratio(np.array([1.0 - 1e-9, 1.0 + 1e-9]), 1.4)
    assert below == pytest.approx(above, rel=1e-7)


def test_cp_max_hypersonic_limit():
    # Anderson, Hypersonic and High-Temperature Gas Dynamics, sec. 3.3: C_p,max -> 1.839
    # for gamma = 1.4 as M -> infinity; the limit is 4/(g+1) [(g+1)^2/(4g)]^(g/(g-1)).
    for gamma in (1.4, 1.33, 1.2):
        limit = 4.0 / (gamma + 1.0) * ((gamma + 1.0) ** 2 / (4.0 * gamma)) ** (
            gamma / (gamma - 1.0))
        assert float(pitot_cp_max(1e5, gamma)) == pytest.approx(limit, rel=1e-8)
    assert float(pitot_cp_max(1e5, 1.4)) == pytest.approx(1.839, abs=5e-4)


def test_cp_max_rejects_bad_flow():
    with pytest.raises(InputError, match="gamma"):
        pitot_cp_max(5.0, 1.0)
    with pytest.raises(InputError, match="mach"):
        pitot_cp_max(-1.0, 1.4)


# ----------------------------------------------------------------------------- closed forms


@pytest.mark.parametrize("half_angle_deg", [10.0, 30.0, 60.0])
def test_sharp_cone_closed_forms_below_half_angle(half_angle_deg):
    theta = math.radians(half_angle_deg)
    alpha = np.radians(np.linspace(0.0, half_angle_deg, 7))
    # one panel is the exact cone; docs/theory.md D3 closed forms
    result = newtonian_coefficients(sharp_cone(half_angle_deg), alpha, CP_MAX)
    ca = CP_MAX * (math.sin(theta) ** 2 * np.cos(alpha) ** 2
                   + 0.5 * math.cos(theta) ** 2 * np.sin(alpha) ** 2)
    cn = CP_MAX * math.cos(theta) ** 2 * np.sin(alpha) * np.cos(alpha)
    np.testing.assert_allclose(result.ca, ca, rtol=1e-12)
    np.testing.assert_allclose(result.cn, cn, rtol=1e-12, atol=1e-15)
    # centre of pressure 2/3 of the slant length along the normal: x_cp = -2L / (3 cos^2)
    cm_apex = -cn * 2.0 / (3.0 * math.cos(theta) ** 2) / (2.0 * math.tan(theta))
    np.testing.assert_allclose(result.cm, cm_apex, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(("half_angle_deg", "alpha_deg"), [(10.0, 25.0), (30.0, 45.0),
                                                           (30.0, 80.0), (45.0, 60.0)])
def test_sharp_cone_with_shadow_above_half_angle(half_angle_deg, alpha_deg):
    theta, alpha = math.radians(half_angle_deg), math.radians(alpha_deg)
    a, b = math.cos(alpha) * math.sin(theta), math.sin(alpha) * math.cos(theta)
    edge = math.acos(-a / b)  # windward arc |phi| < edge
    s, c = math.sin(edge), math.cos(edge)
    # integrals of (a + b cos phi)^2 (1, cos phi) over the windward arc, per unit C_p,max
    ca = (2 * a * a * edge + 4 * a * b * s + b * b * (edge + s * c)) / (2 * math.pi)
    cn = (2 * a * a * s + 2 * a * b * (edge + s * c) + b * b * (2 * s - 2 * s**3 / 3)) \
        / (2 * math.pi * math.tan(theta))
    result = newtonian_coefficients(sharp_cone(half_angle_deg), alpha, CP_MAX)
    assert float(result.ca) == pytest.approx(CP_MAX * ca, rel=1e-12)
    assert float(result.cn) == pytest.approx(CP_MAX * cn, rel=1e-12)
    cm_apex = -float(result.cn) * 2.0 / (3.0 * math.cos(theta) ** 2) / (2 * math.tan(theta))
    assert float(result.cm) == pytest.approx(cm_apex, rel=1e-12)


def test_cone_shadow_boundary_in_the_surface_pressure():
    theta, alpha = math.radians(20.0), math.radians(35.0)
    phi = np.linspace(-math.pi, math.pi, 3601)
    cp = surface_pressure(sharp_cone(20.0), alpha, phi, CP_MAX)[0]
    edge = math.acos(-math.tan(theta) / math.tan(alpha))
    lit = np.abs(phi) < edge - 1e-9
    dark = np.abs(phi) > edge + 1e-9
    assert np.all(cp[lit] > 0.0) and np.all(cp[dark] == 0.0)
    assert cp[np.argmin(np.abs(phi))] == pytest.approx(CP_MAX * math.sin(theta + alpha) ** 2)
    # below the half-angle nothing is in shadow
    assert np.all(surface_pressure(sharp_cone(20.0), math.radians(19.0), phi, CP_MAX) > 0.0)


def test_sharp_cone_small_alpha_closed_forms():
    theta = math.radians(25.0)
    d = small_alpha_derivatives(sharp_cone(25.0), CP_MAX)
    assert d.ca_zero == pytest.approx(CP_MAX * math.sin(theta) ** 2, rel=1e-12)
    assert d.cn_alpha_per_rad == pytest.approx(CP_MAX * math.cos(theta) ** 2, rel=1e-12)
    # about the apex: C_m,alpha = -C_p,max / (3 tan), C_mQ = -C_p,max / (4 sin^2)
    assert d.cm_alpha_per_rad == pytest.approx(-CP_MAX / (3 * math.tan(theta)), rel=1e-12)
    assert d.cmq_per_rad == pytest.approx(-CP_MAX / (4 * math.sin(theta) ** 2), rel=1e-12)
    assert d.cmq_at_center_of_pressure_per_rad == pytest.approx(
        -CP_MAX / (36 * math.sin(theta) ** 2), rel=1e-10)


@pytest.mark.parametrize("alpha_deg", [0.0, 17.0, 40.0, 75.0])
def test_sphere_drag_is_half_cp_max_at_any_alpha(alpha_deg):
    # the windward half of a sphere at any alpha is a hemisphere facing the flow:
    # C_D = 2 C_p,max int_0^(pi/2) cos^3 b sin b db = C_p,max / 2 (test_hemisphere_forebody)
    alpha = math.radians(alpha_deg)
    r = newtonian_coefficients(sphere(2000), alpha, CP_MAX)
    drag = float(r.ca) * math.cos(alpha) + float(r.cn) * math.sin(alpha)
    lift = float(r.cn) * math.cos(alpha) - float(r.ca) * math.sin(alpha)
    assert drag == pytest.approx(CP_MAX / 2.0, rel=1e-6)
    assert abs(lift) < 1e-6 and abs(float(r.cm)) < 1e-6  # force through the centre
    assert abs(float(r.cmq)) < 1e-6  # a sphere spinning about its centre feels nothing


@pytest.mark.parametrize("alpha_deg", [0.0, 30.0, 60.0])
def test_flat_disc_normal_to_the_flow(alpha_deg):
    alpha = math.radians(alpha_deg)
    r = newtonian_coefficients(disc(), alpha, CP_MAX)
    assert float(r.ca) == pytest.approx(CP_MAX * math.cos(alpha) ** 2, rel=1e-14)
    assert float(r.cn) == 0.0 and abs(float(r.cm)) < 1e-15
    # rotating about its centre: C_mQ = -C_p,max cos(alpha) / 4 (int r^3 cos^2 phi)
    assert float(r.cmq) == pytest.approx(-CP_MAX * math.cos(alpha) / 4.0, rel=1e-14)
    assert abs(float(r.cnq)) < 1e-15 and abs(float(r.caq)) < 1e-15


def test_hemisphere_forebody():
    # Newtonian hemisphere, normal angle b from the axis, projected dA = 2 pi R^2 sin b cos b db:
    # C_A(0) = (C_p,max / pi R^2) int_0^(pi/2) cos^2 b dA = 2 C_p,max int cos^3 b sin b db
    # = C_p,max / 2; the identity C_A(0) + C_N,alpha = C_p,max then gives C_N,alpha = C_p,max / 2.
    angle = np.linspace(0.0, 0.5 * math.pi, 801)
    body = Profile(1 - np.cos(angle), np.sin(angle), math.pi, 2.0, 1.0)
    d = small_alpha_derivatives(body, CP_MAX)
    assert d.ca_zero == pytest.approx(CP_MAX / 2.0, rel=1e-5)  # Newtonian hemisphere
    assert d.cn_alpha_per_rad == pytest.approx(CP_MAX / 2.0, rel=1e-5)
    assert abs(d.cm_alpha_per_rad) < 1e-5  # about the centre


def test_sphere_cone_axial_and_normal_slope_closed_forms():
    # C_A(0) = C_p,max / S * int cos^2(beta) dA_projected over cap, cone and torus.
    g = SphereCone(half_angle_deg=60.0, nose_radius_m=0.8, base_radius_m=2.0,
                   shoulder_radius_m=0.2, reference_station_m=0.5)
    rn, rs, big = 0.8, 0.2, 2.0
    bt = math.radians(30.0)  # normal angle on the cone
    r1, r2 = rn * math.sin(bt), big - rs * (1 - math.sin(bt))
    cap = 2 * math.pi * rn**2 * (1 - math.cos(bt) ** 4) / 4
    cone = math.cos(bt) ** 2 * math.pi * (r2**2 - r1**2)

    def torus(beta):
        return 2 * math.pi * rs * ((big - rs) * (math.sin(beta) - math.sin(beta) ** 3 / 3)
                                   - rs * math.cos(beta) ** 4 / 4)

    ca_exact = CP_MAX * (cap + cone + torus(0.5 * math.pi) - torus(bt)) / g.reference_area
    d = small_alpha_derivatives(g.profile(3200), CP_MAX)
    assert d.ca_zero == pytest.approx(ca_exact, rel=1e-6)
    assert d.ca_zero + d.cn_alpha_per_rad == pytest.approx(CP_MAX, rel=1e-12)


# ----------------------------------------------------------------------------- identities


def test_zero_normal_force_and_moment_at_zero_alpha():
    for body in (sharp_cone(30.0, panels=5), sphere(50), disc(),
                 SphereCone(70.0, 1.0, 2.0, 0.1, 0.6).profile(100)):
        r = newtonian_coefficients(body, np.array([0.0]), CP_MAX)
        assert r.cn[0] == 0.0 and r.cm[0] == 0.0 and r.caq[0] == 0.0


def test_symmetry_in_alpha():
    body = SphereCone(60.0, 0.5, 1.0, 0.1, 0.4).profile(60)
    alpha = np.radians([5.0, 35.0, 70.0])
    plus, minus = (newtonian_coefficients(body, sign * alpha, CP_MAX) for sign in (1, -1))
    np.testing.assert_allclose(minus.ca, plus.ca, rtol=1e-13)
    np.testing.assert_allclose(minus.cn, -plus.cn, rtol=1e-13)
    np.testing.assert_allclose(minus.cm, -plus.cm, rtol=1e-13)
    np.testing.assert_allclose(minus.cmq, plus.cmq, rtol=1e-13)


sphere_cones = st.builds(
    lambda half, nose, shoulder, station: SphereCone(half, nose, 1.0, shoulder, station),
    st.floats(15.0, 80.0), st.floats(0.0, 0.9), st.floats(0.0, 0.2), st.floats(-2.0, 3.0))


@settings(max_examples=40, deadline=None)
@given(sphere_cones, st.floats(0.5, 3.0))
def test_small_alpha_identities(geometry, cp_max):
    # docs/theory.md D3, exact for the faceted body at any panel count
    body = geometry.profile(40)
    d = small_alpha_derivatives(body, cp_max)
    projected = body.forward_projected_area_m2 / body.reference_area_m2
    assert d.ca_zero + d.cn_alpha_per_rad == pytest.approx(cp_max * projected, rel=1e-12)
    assert d.cnq_per_rad == pytest.approx(-2.0 * d.cm_alpha_per_rad, rel=1e-9, abs=1e-12)
    at_cp = small_alpha_derivatives(body.with_reference(d.center_of_pressure_station_m), cp_max)
    assert abs(at_cp.cm_alpha_per_rad) < 1e-9
    assert at_cp.cmq_per_rad <= 1e-12
    assert d.cmq_per_rad == pytest.approx(
        at_cp.cmq_per_rad - 2 * d.cm_alpha_per_rad**2 / d.cn_alpha_per_rad, rel=1e-9, abs=1e-12)


@settings(max_examples=20, deadline=None)
@given(sphere_cones, st.floats(0.0, 1.5))
def test_pitch_damping_is_never_destabilising(geometry, alpha):
    # C_mQ = -(4 C_p,max / S d^2) int_{g>0} g cos^2 m^2 dA <= 0 at any alpha and point
    r = newtonian_coefficients(geometry.profile(40), alpha, 1.0)
    assert float(r.cmq) <= 0.0


def test_small_alpha_derivatives_agree_with_the_alpha_integration():
    body = SphereCone(70.0, 1.125, 2.25, 0.16875, 0.6).profile(200)
    d = small_alpha_derivatives(body, CP_MAX)
    r = newtonian_coefficients(body, np.array([0.0, 1e-6]), CP_MAX)
    assert r.ca[0] == pytest.approx(d.ca_zero, rel=1e-14)
    assert r.cn_alpha[0] == pytest.approx(d.cn_alpha_per_rad, rel=1e-13)
    assert r.cm_alpha[0] == pytest.approx(d.cm_alpha_per_rad, rel=1e-13)
    assert r.cmq[0] == pytest.approx(d.cmq_per_rad, rel=1e-13)
    assert (r.cn[1] - r.cn[0]) / 1e-6 == pytest.approx(d.cn_alpha_per_rad, rel=1e-6)


@pytest.mark.parametrize("alpha_deg", [3.0, 25.0, 60.0])
def test_analytic_alpha_slopes_match_finite_differences(alpha_deg):
    body = SphereCone(60.0, 0.5, 1.0, 0.1, 0.4).profile(80)
    alpha, step = math.radians(alpha_deg), 1e-6
    r = newtonian_coefficients(body, np.array([alpha - step, alpha, alpha + step]), CP_MAX)
    for value, slope in ((r.ca, r.ca_alpha), (r.cn, r.cn_alpha), (r.cm, r.cm_alpha)):
        assert (value[2] - value[0]) / (2 * step) == pytest.approx(slope[1], rel=1e-6,
                                                                   abs=1e-9)


@pytest.mark.parametrize("alpha_deg", [0.0, 20.0, 50.0])
def test_rate_derivatives_match_brute_force_pressure_quadrature(alpha_deg):
    # Independent check of the azimuthal closed forms and of the rotation term: integrate
    # the surface C_p of the rotating body (panel mid-points, 4000 azimuths) and difference
    # in q_hat.
    body = SphereCone(60.0, 0.5, 1.0, 0.15, 0.3).profile(600)
    alpha = math.radians(alpha_deg)
    phi = (np.arange(4000) + 0.5) * 2 * math.pi / 4000
    station, radius = body.station_m, body.radius_m
    d_s, d_r = np.diff(station), np.diff(radius)
    length = np.hypot(d_s, d_r)
    n_x, n_r = (d_r / length)[:, None], (d_s / length)[:, None]
    x = (body.reference_station_m - 0.5 * (station[1:] + station[:-1]))[:, None]
    r = (0.5 * (radius[1:] + radius[:-1]))[:, None]
    area = r * length[:, None] * (2 * math.pi / 4000)

    def loads(q_hat):
        cp = surface_pressure(body, alpha, phi, CP_MAX, q_hat)
        c_n = np.sum(cp * n_r * np.cos(phi) * area) / body.reference_area_m2
        c_m = np.sum(cp * np.cos(phi) * (x * n_r - r * n_x) * area) / (
            body.reference_area_m2 * body.reference_length_m)
        return c_n, c_m

    (cn_p, cm_p), (cn_m, cm_m) = loads(1e-5), loads(-1e-5)
    exact = newtonian_coefficients(body, alpha, CP_MAX)
    assert (cm_p - cm_m) / 2e-5 == pytest.approx(float(exact.cmq), rel=2e-4)
    assert (cn_p - cn_m) / 2e-5 == pytest.approx(float(exact.cnq), rel=2e-4, abs=1e-6)
    cn_0, cm_0 = loads(0.0)
    assert cn_0 == pytest.approx(float(exact.cn), rel=2e-4, abs=1e-6)
    assert cm_0 == pytest.approx(float(exact.cm), rel=2e-4, abs=1e-6)


# ----------------------------------------------------------------------------- transfer


@pytest.mark.parametrize("alpha_deg", [0.0, 20.0, 45.0])
def test_moment_and_rate_transfer_match_reintegration(alpha_deg):
    geometry = SphereCone(70.0, 1.125, 2.25, 0.16875, 0.6)
    alpha = math.radians(alpha_deg)
    old = newtonian_coefficients(geometry.profile(200), alpha, CP_MAX)
    new_station = 2.1  # 1.5 m further aft
    new = newtonian_coefficients(geometry.profile(200).with_reference(new_station), alpha,
                                 CP_MAX)
    offset_x = new_station - 0.6  # old point relative to the new one (x forward)
    d = 4.5
    assert float(transfer_moment(old.cm, old.ca, old.cn, offset_x, d)) == pytest.approx(
        float(new.cm), rel=1e-12, abs=1e-14)
    caq, cnq, cmq = transfer_rate_derivatives(
        alpha, (old.ca, old.cn, old.cm), (old.ca_alpha, old.cn_alpha, old.cm_alpha),
        (old.caq, old.cnq, old.cmq), offset_x, d)
    assert float(caq) == pytest.approx(float(new.caq), rel=1e-10, abs=1e-13)
    assert float(cnq) == pytest.approx(float(new.cnq), rel=1e-10, abs=1e-13)
    assert float(cmq) == pytest.approx(float(new.cmq), rel=1e-10, abs=1e-13)


def test_small_alpha_transfer_and_off_axis_static_transfer():
    body = SphereCone(70.0, 1.125, 2.25, 0.16875, 0.6).profile(200)
    d = small_alpha_derivatives(body, CP_MAX)
    moved = small_alpha_derivatives(body.with_reference(-0.4), CP_MAX)
    via = d.about(-0.4)
    for name in ("cm_alpha_per_rad", "cnq_per_rad", "cmq_per_rad"):
        assert getattr(via, name) == pytest.approx(getattr(moved, name), rel=1e-11)
    assert transfer_small_alpha(d.cm_alpha_per_rad, d.cn_alpha_per_rad, d.cnq_per_rad,
                                d.cmq_per_rad, 0.0, 4.5)[2] == d.cmq_per_rad
    # off-axis: M_new = M_old + (r_old - r_new) x F, F = (-C_A, 0, -C_N) in (x, y, z)
    c_a, c_n, c_m, offset = 1.4, 0.3, -0.05, np.array([0.7, 0.0, -0.25])
    cross = np.cross(offset, np.array([-c_a, 0.0, -c_n]))[1]
    assert transfer_moment(c_m, c_a, c_n, offset[0], 1.0, offset[2]) == pytest.approx(
        c_m + cross, rel=1e-14)


# ----------------------------------------------------------------------------- convergence


def _order(panels, errors) -> float:
    """Observed order: minus the least-squares slope of log(error) against log(panels)."""
    return -np.polyfit(np.log(panels), np.log(errors), 1)[0]


def test_sphere_drag_error_falls_as_panels_squared():
    alpha = math.radians(30.0)
    panels = [16, 32, 64, 128, 256]
    errors = []
    for n in panels:
        r = newtonian_coefficients(sphere(n), alpha, CP_MAX)
        errors.append(abs(float(r.ca) * math.cos(alpha) + float(r.cn) * math.sin(alpha)
                          - CP_MAX / 2))
    assert _order(panels, errors) == pytest.approx(2.0, abs=0.02)


def test_sphere_cone_axial_force_error_falls_as_panels_squared():
    # against the closed form of test_sphere_cone_axial_and_normal_slope_closed_forms
    g = SphereCone(60.0, 0.8, 2.0, 0.2, 0.5)
    exact = small_alpha_derivatives(g.profile(51200), CP_MAX).ca_zero
    panels = [50, 100, 200, 400, 800]
    errors = [abs(small_alpha_derivatives(g.profile(n), CP_MAX).ca_zero - exact)
              for n in panels]
    # (panel shares of nose, cone and shoulder are rounded, hence the small scatter)
    assert _order(panels, errors) == pytest.approx(2.0, abs=0.1)


def test_isotensoid_derivatives_converge_at_second_order():
    from iadsim.presets.paper_geometry import paper_iad_geometry

    g = paper_iad_geometry()
    reference = small_alpha_derivatives(g.profile(25600), CP_MAX)
    panels = [50, 100, 200, 400]
    runs = [small_alpha_derivatives(g.profile(n), CP_MAX) for n in panels]
    for name in ("ca_zero", "cn_alpha_per_rad", "cm_alpha_per_rad", "cmq_per_rad"):
        errors = [abs(getattr(run, name) - getattr(reference, name)) for run in runs]
        assert _order(panels, errors) == pytest.approx(2.0, abs=0.02), name


def test_rejects_bad_arguments():
    body = sharp_cone(30.0)
    with pytest.raises(InputError, match="cp_max"):
        newtonian_coefficients(body, 0.1, 0.0)
    with pytest.raises(InputError, match="alpha_rad"):
        newtonian_coefficients(body, np.nan, 1.0)


# ------------------------------------------------ closed forms through the geometry classes
# Nothing in these was tuned: the preset geometries (presets/paper_geometry.py) were fitted
# to Table 2, so the Newtonian module's own correctness rests on closed forms like these.


@pytest.mark.parametrize("half_angle_deg", [15.0, 40.0, 70.0])
def test_sphere_cone_class_in_its_sharp_cone_limit(half_angle_deg):
    # SphereCone with nose and shoulder radii 0 is a sharp cone (apex at station 0, the
    # reference point), split into 7 panels along one straight generator: exact at any
    # panel count.  Closed forms for alpha <= theta_c (docs/aerodynamics.md section 2,
    # PHYSICS.md section 3), with g = cos(a) sin(tc) + sin(a) cos(tc) cos(phi), m = -s/cos(tc):
    #   C_A = C_p,max [sin^2 tc cos^2 a + 1/2 cos^2 tc sin^2 a]
    #   C_N = C_p,max cos^2 tc sin a cos a,    C_N,alpha = C_p,max cos^2 tc cos 2a
    #   C_mQ(apex) = -C_p,max cos a / (4 sin^2 tc)   (int g cos^2 phi dphi = pi cos a sin tc)
    #   C_NQ(apex) = 2 C_p,max cos a / (3 tan tc),  C_AQ(apex) = 2 C_p,max sin a / (3 tan tc)
    theta = math.radians(half_angle_deg)
    cone = SphereCone(half_angle_deg, nose_radius_m=0.0, base_radius_m=1.3,
                      shoulder_radius_m=0.0, reference_station_m=0.0).profile(7)
    alpha = np.radians(np.linspace(0.0, half_angle_deg, 9))
    r = newtonian_coefficients(cone, alpha, CP_MAX)
    s2, c2 = math.sin(theta) ** 2, math.cos(theta) ** 2
    np.testing.assert_allclose(
        r.ca, CP_MAX * (s2 * np.cos(alpha) ** 2 + 0.5 * c2 * np.sin(alpha) ** 2), rtol=1e-12)
    np.testing.assert_allclose(r.cn, CP_MAX * c2 * np.sin(alpha) * np.cos(alpha), rtol=1e-12,
                               atol=1e-15)
    np.testing.assert_allclose(r.cn_alpha, CP_MAX * c2 * np.cos(2.0 * alpha), rtol=1e-12,
                               atol=1e-14)
    np.testing.assert_allclose(r.ca_alpha, CP_MAX * (0.5 * c2 - s2) * np.sin(2.0 * alpha),
                               rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(r.cmq, -CP_MAX * np.cos(alpha) / (4.0 * s2), rtol=1e-12)
    np.testing.assert_allclose(r.cnq, 2.0 * CP_MAX * np.cos(alpha) / (3.0 * math.tan(theta)),
                               rtol=1e-12)
    np.testing.assert_allclose(r.caq, 2.0 * CP_MAX * np.sin(alpha) / (3.0 * math.tan(theta)),
                               rtol=1e-12, atol=1e-14)


def test_sphere_cone_with_a_small_nose_approaches_the_sharp_cone():
    # A nose cap of radius r_n replaces the cone tip of base radius r_n cos(tc) (tangent
    # point): C_A(0) changes by C_p,max [(1 - sin^4 tc)/2 - sin^2 tc cos^2 tc] (r_n/R)^2,
    # the cap's projected-area integral of cos^2(normal angle) minus the cone's over the
    # same disc (docs/aerodynamics.md section 2, the C_A(0) integral).
    theta, big = math.radians(30.0), 1.0
    sharp = small_alpha_derivatives(SphereCone(30.0, 0.0, big, 0.0, 0.0).profile(4), CP_MAX)
    for nose in (0.02, 0.05, 0.1):
        blunt = small_alpha_derivatives(SphereCone(30.0, nose, big, 0.0, 0.0).profile(4000),
                                        CP_MAX)
        change = CP_MAX * ((1.0 - math.sin(theta) ** 4) / 2.0
                           - math.sin(theta) ** 2 * math.cos(theta) ** 2) * (nose / big) ** 2
        # (the faceted cap's second-order error is ~1e-4 of the change at 4000 panels)
        assert blunt.ca_zero - sharp.ca_zero == pytest.approx(change, rel=5e-4)
        # the exact identity C_A(0) + C_N,alpha = C_p,max holds for the blunt body too
        assert blunt.ca_zero + blunt.cn_alpha_per_rad == pytest.approx(CP_MAX, rel=1e-12)


@pytest.mark.parametrize("reference_station_m", [-0.7, 0.0, 1.9])
def test_flat_disc_loads_about_any_axial_point(reference_station_m):
    # Face normal n = (1, 0, 0): g = cos(a) over the whole face, so C_p = C_p,max cos^2 a
    # uniformly and the force -C_p n A is purely axial through every point of the axis:
    #   C_A = C_p,max cos^2 a,  C_A,alpha = -C_p,max sin 2a,  C_N = C_m = 0  about any axial P.
    # The moment arm m = x n_r - r n_x = -r does not depend on x, so
    #   C_mQ = -(4 C_p,max / (S d^2)) int cos(a) cos^2(phi) r^2 dA = -C_p,max cos(a) / 4
    # and C_NQ = 0 (n_r = 0) about every axial point: consistent with C_NQ = -2 C_m,alpha.
    face = Profile(np.array([0.0, 0.0]), np.array([0.0, 1.0]), math.pi, 2.0,
                   reference_station_m)
    alpha = np.radians([0.0, 20.0, 50.0, 85.0])
    r = newtonian_coefficients(face, alpha, CP_MAX)
    np.testing.assert_allclose(r.ca, CP_MAX * np.cos(alpha) ** 2, rtol=1e-14)
    np.testing.assert_allclose(r.ca_alpha, -CP_MAX * np.sin(2.0 * alpha), rtol=1e-13,
                               atol=1e-15)
    np.testing.assert_allclose(r.cmq, -CP_MAX * np.cos(alpha) / 4.0, rtol=1e-14)
    for value in (r.cn, r.cm, r.cn_alpha, r.cm_alpha, r.cnq):
        np.testing.assert_allclose(value, 0.0, atol=1e-15)
