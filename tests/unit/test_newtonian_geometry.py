"""Body geometry: shapes, validation at construction, the CSV profile reader."""

import math

import numpy as np
import pytest

from iadsim.aero.geometry import Isotensoid, Profile, SphereCone, read_profile_csv
from iadsim.aero.newtonian import small_alpha_derivatives
from iadsim.errors import InputError


def aeroshell(**changes) -> SphereCone:
    values = dict(half_angle_deg=70.0, nose_radius_m=1.125, base_radius_m=2.25,
                  shoulder_radius_m=0.16875, reference_station_m=0.6)
    values.update(changes)
    return SphereCone(**values)


def iad(**changes) -> Isotensoid:
    values = dict(outer_diameter_m=10.18, inner_radius_m=2.872, tau=1.107,
                  attachment_radius_m=2.25, reference_station_m=-0.7)
    values.update(changes)
    return Isotensoid(**values)


def test_sphere_cone_profile_is_tangent_continuous_and_ends_at_the_base():
    profile = aeroshell().profile(400)
    assert profile.station_m[0] == 0.0 and profile.radius_m[0] == 0.0
    assert profile.radius_m[-1] == 2.25
    normal_angle = np.arctan2(np.diff(profile.station_m), np.diff(profile.radius_m))
    assert np.all(np.diff(normal_angle) >= -1e-12)  # convex: the normal only turns outward
    assert np.abs(np.diff(normal_angle)).max() < 0.05  # no corner at the tangent points
    assert normal_angle[-1] == pytest.approx(0.5 * math.pi, abs=0.03)  # radial at R
    cone = np.isclose(normal_angle, math.radians(20.0), atol=1e-9)
    assert cone.sum() > 10  # the conical part has the 20 deg normal of a 70 deg cone
    assert aeroshell().reference_area == pytest.approx(math.pi * 2.25**2)
    assert aeroshell().reference_length == 4.5


def test_sphere_cone_limits_sharp_cone_and_sharp_shoulder():
    sharp = aeroshell(nose_radius_m=0.0, shoulder_radius_m=0.0).profile(10)
    slope = np.diff(sharp.radius_m) / np.diff(sharp.station_m)
    np.testing.assert_allclose(slope, math.tan(math.radians(70.0)))
    assert sharp.panel_count == 10


@pytest.mark.parametrize(("changes", "field"), [
    (dict(half_angle_deg=90.0), "half_angle_deg"),
    (dict(half_angle_deg=0.0), "half_angle_deg"),
    (dict(half_angle_deg=-10.0), "half_angle_deg"),
    (dict(nose_radius_m=3.0), "nose_radius_m"),
    (dict(nose_radius_m=-0.1), "nose_radius_m"),
    (dict(shoulder_radius_m=-0.1), "shoulder_radius_m"),
    (dict(base_radius_m=0.0), "base_radius_m"),
    (dict(shoulder_radius_m=3.0), "shoulder_radius_m"),
    (dict(reference_station_m=math.nan), "reference_station_m"),
    (dict(reference_area_m2=-1.0), "reference_area_m2"),
])
def test_sphere_cone_validation_names_field_rule_and_value(changes, field):
    with pytest.raises(InputError) as caught:
        aeroshell(**changes)
    assert caught.value.field == field
    assert field in str(caught.value) and "must" in str(caught.value)


def test_panels_must_be_an_integer():
    with pytest.raises(InputError, match="panels"):
        aeroshell().profile(2)
    with pytest.raises(InputError, match="panels"):
        aeroshell().profile(10.5)


def test_isotensoid_meridian_satisfies_its_shape_equation():
    geometry = iad()
    profile = geometry.profile(400)
    assert profile.radius_m[0] == 2.872 and profile.radius_m[-1] == 5.09
    assert profile.station_m[0] == 0.0
    rho = 0.5 * (profile.radius_m[1:] + profile.radius_m[:-1]) / geometry.outer_radius_m
    length = np.hypot(np.diff(profile.station_m), np.diff(profile.radius_m))
    sin_beta = np.diff(profile.station_m) / length  # beta from radial
    c2, tau = geometry.c_bar**2, geometry.tau
    np.testing.assert_allclose(sin_beta, (rho**2 - c2) / (1 - c2 + tau * (rho - 1)),
                               atol=2e-5)
    # the axial coordinate agrees with dz/drho = R tan(beta) integrated independently
    from scipy.integrate import quad

    def tan_beta(r):
        s = (r**2 - c2) / (1 - c2 + tau * (r - 1))
        return s / math.sqrt(max(1 - s * s, 0.0))

    depth = geometry.outer_radius_m * quad(tan_beta, geometry.c_bar, 1.0, limit=200)[0]
    assert profile.station_m[-1] == pytest.approx(depth, rel=1e-6)
    # reference area is the annulus from the attachment radius
    assert geometry.reference_area == pytest.approx(math.pi * (5.09**2 - 2.25**2))


def test_isotensoid_sphere_member_is_a_hemisphere():
    # tau = 1, c_bar = 0: sin beta = rho, a sphere; the forward half gives C_A = C_p,max / 2
    sphere = Isotensoid(outer_diameter_m=2.0, inner_radius_m=0.0, tau=1.0,
                        attachment_radius_m=0.0, reference_station_m=1.0)
    profile = sphere.profile(800)
    np.testing.assert_allclose((1 - profile.station_m) ** 2 + profile.radius_m**2, 1.0,
                               atol=1e-12)
    d = small_alpha_derivatives(profile, 1.0)
    assert d.ca_zero == pytest.approx(0.5, rel=1e-5)
    assert abs(d.cm_alpha_per_rad) < 1e-5  # about the centre


@pytest.mark.parametrize(("changes", "field"), [
    (dict(tau=1.6), "tau"),
    (dict(tau=-0.1), "tau"),
    (dict(inner_radius_m=5.09), "inner_radius_m"),
    (dict(inner_radius_m=-1.0), "inner_radius_m"),
    (dict(attachment_radius_m=3.0), "attachment_radius_m"),
    (dict(outer_diameter_m=0.0), "outer_diameter_m"),
])
def test_isotensoid_validation(changes, field):
    with pytest.raises(InputError) as caught:
        iad(**changes)
    assert caught.value.field == field


@pytest.mark.parametrize(("station", "radius", "field"), [
    ([0.0, 1.0, 0.5], [0.0, 1.0, 2.0], "profile.station_m[2]"),
    ([0.0, 1.0], [0.0, -1.0], "profile.radius_m[1]"),
    ([0.0, 1.0, 1.0], [0.0, 1.0, 1.0], "profile[2]"),
    ([0.0, math.inf], [0.0, 1.0], "profile.station_m[1]"),
    ([0.0], [0.0], "profile"),
    ([0.0, 1.0], [1.0, 1.0], "profile.radius_m"),
])
def test_profile_validation(station, radius, field):
    with pytest.raises(InputError) as caught:
        Profile(np.array(station), np.array(radius), 1.0, 1.0, 0.0)
    assert caught.value.field == field


def test_profile_csv_round_trip(tmp_path):
    angle = np.linspace(0.0, 0.5 * math.pi, 101)
    path = tmp_path / "hemisphere.csv"
    lines = ["# a hemisphere of radius 1 m", "radius_m, station_m"]
    lines += [f"{r:.15g},{s:.15g}" for s, r in zip(1 - np.cos(angle), np.sin(angle),
                                                    strict=True)]
    path.write_text("\n".join(lines) + "\n")
    profile = read_profile_csv(path, math.pi, 2.0, 1.0)
    np.testing.assert_allclose(profile.station_m, 1 - np.cos(angle), atol=1e-15)
    assert profile.reference_station_m == 1.0 and profile.name == "hemisphere"
    assert small_alpha_derivatives(profile, 2.0).ca_zero == pytest.approx(1.0, rel=1e-3)


@pytest.mark.parametrize(("text", "where"), [
    ("station_m,radius_m\n0,0\n1,1\n0.5,2\n", ":4 station_m"),  # not monotonic
    ("station_m,radius_m\n0,0\n1,-1\n", ":3 radius_m"),
    ("station_m,radius_m\n0,0\n1,abc\n", ":3 radius_m"),
    ("station_m,radius_m\n0,0\n1\n", ":3"),
    ("x,r\n0,0\n1,1\n", ":1"),
    ("station_m,radius_m,extra\n0,0,1\n1,1,1\n", ":1"),
    ("station_m,radius_m\n0,0\n", "at least 2"),
    ("", "header"),
    ("station_m,radius_m\n0,0\n0,0\n", "differ"),
])
def test_profile_csv_errors_name_file_row_and_rule(tmp_path, text, where):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError) as caught:
        read_profile_csv(path, 1.0, 1.0, 0.0)
    assert str(path) in str(caught.value) and where in str(caught.value)
