"""Axisymmetric body geometry for the modified Newtonian module (docs/aerodynamics.md).

Every body is a meridian: a polyline of (axial station, radius) points ordered from the
nose to the tail, with the station measured *aft* (downstream) along the axis.  Rotating
each straight segment about the axis gives a conical frustum; the Newtonian integration
(:mod:`iadsim.aero.newtonian`) is exact on each frustum, so the only discretisation error
is the polyline's departure from the curved surface (second order in the panel count).

Each body carries its reference area, reference length and the station of its moment
reference point (the attachment point C for flight).  Shapes:

- :class:`SphereCone`: spherical nose, cone, toroidal shoulder (the aeroshell forebody);
- :class:`Isotensoid`: the isotensoid IAD meridian family of docs/theory.md D3, only its
  external curved surface (the flat front panel is not wetted);
- :class:`Profile`: any meridian given as points, e.g. read from a CSV file with
  :func:`read_profile_csv`.

Geometry is pure numbers in SI units; it knows nothing of the flow.
"""

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from iadsim import checks
from iadsim.errors import InputError

#: Default number of panels (meridian segments) used to discretise a curved shape.
DEFAULT_PANELS = 400

#: Columns of a profile CSV file: axial station measured aft [m], radius [m].
PROFILE_COLUMNS = ("station_m", "radius_m")

#: Gauss-Legendre order of the per-interval quadrature of the isotensoid's axial coordinate.
_ISOTENSOID_QUADRATURE_ORDER = 8


def _readonly(values) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


def _panels(field: str, panels: object) -> int:
    if isinstance(panels, bool) or not isinstance(panels, int | np.integer) or panels < 4:
        raise InputError(field, "be an integer >= 4", panels)
    return int(panels)


@dataclass(frozen=True, eq=False)
class Profile:
    """A body of revolution given by its meridian polyline.

    Parameters
    ----------
    station_m, radius_m
        Meridian points from nose to tail: axial station measured aft [m] (non-decreasing)
        and radius [m] (>= 0).  Each consecutive pair is one panel (a conical frustum).
    reference_area_m2, reference_length_m
        S and d of the coefficients.
    reference_station_m
        Axial station of the moment reference point (and of the rotation axis for pitch
        damping); the body frame origin C in flight.
    name
        Label used in messages and outputs.

    Notes
    -----
    The outward normal of the panel from (s0, r0) to (s1, r1) has body-axis components
    n_x = (r1 - r0) / L (forward, x toward the nose) and n_r = (s1 - s0) / L (radial), with
    L the panel's length: the body lies on the inner side of the meridian walked from nose
    to tail.  A constant-station run with increasing radius is a forward-facing flat face
    (a disc); with decreasing radius, an aft-facing one.
    """

    station_m: np.ndarray
    radius_m: np.ndarray
    reference_area_m2: float
    reference_length_m: float
    reference_station_m: float
    name: str = "profile"

    def __post_init__(self) -> None:
        station = np.asarray(self.station_m, dtype=float)
        radius = np.asarray(self.radius_m, dtype=float)
        if station.ndim != 1 or radius.ndim != 1 or station.shape != radius.shape:
            raise InputError("profile", "have matching 1-D station_m and radius_m arrays",
                             (station.shape, radius.shape))
        if station.size < 2:
            raise InputError("profile", "have at least 2 points", station.size)
        for field, values in (("station_m", station), ("radius_m", radius)):
            bad = np.flatnonzero(~np.isfinite(values))
            if bad.size:
                raise InputError(f"profile.{field}[{bad[0]}]", "be finite", values[bad[0]])
        negative = np.flatnonzero(radius < 0.0)
        if negative.size:
            raise InputError(f"profile.radius_m[{negative[0]}]", "be >= 0", radius[negative[0]])
        backward = np.flatnonzero(np.diff(station) < 0.0)
        if backward.size:
            i = backward[0] + 1
            raise InputError(f"profile.station_m[{i}]",
                             "be non-decreasing from nose to tail (station measured aft)",
                             station[i], hint=f"previous point is at {station[i - 1]!r}")
        repeated = np.flatnonzero(np.hypot(np.diff(station), np.diff(radius)) == 0.0)
        if repeated.size:
            i = repeated[0] + 1
            raise InputError(f"profile[{i}]", "differ from the previous point",
                             (station[i], radius[i]))
        if not np.any(np.diff(radius) != 0.0):
            raise InputError("profile.radius_m", "change along the profile (a body with no "
                             "frontal area has no Newtonian loads)", radius[0])
        checks.positive("reference_area_m2", self.reference_area_m2)
        checks.positive("reference_length_m", self.reference_length_m)
        checks.finite("reference_station_m", self.reference_station_m)
        object.__setattr__(self, "station_m", _readonly(station))
        object.__setattr__(self, "radius_m", _readonly(radius))
        object.__setattr__(self, "reference_area_m2", float(self.reference_area_m2))
        object.__setattr__(self, "reference_length_m", float(self.reference_length_m))
        object.__setattr__(self, "reference_station_m", float(self.reference_station_m))

    @property
    def panel_count(self) -> int:
        return self.station_m.size - 1

    @property
    def max_radius_m(self) -> float:
        return float(self.radius_m.max())

    @property
    def forward_projected_area_m2(self) -> float:
        """Frontal area of the forward-facing panels (n_x > 0): pi sum (r1^2 - r0^2)."""
        r0, r1 = self.radius_m[:-1], self.radius_m[1:]
        forward = r1 > r0
        return float(np.pi * np.sum(r1[forward] ** 2 - r0[forward] ** 2))

    def profile(self, panels: int | None = None) -> "Profile":
        """The polyline itself: a profile given by points is used as given."""
        return self

    def with_reference(self, reference_station_m: float) -> "Profile":
        """The same surface with its moment reference point moved."""
        return Profile(self.station_m, self.radius_m, self.reference_area_m2,
                       self.reference_length_m, reference_station_m, self.name)


@dataclass(frozen=True)
class SphereCone:
    """Spherically blunted cone with a toroidal shoulder (forebody only; base not wetted).

    Parameters
    ----------
    half_angle_deg
        Cone half-angle, in (0, 90) degrees.
    nose_radius_m
        Radius of the spherical nose cap (0: sharp cone).
    base_radius_m
        Maximum radius R, reached where the shoulder turns parallel to the axis.
    shoulder_radius_m
        Radius of the toroidal shoulder (0: sharp shoulder; the profile then ends at the
        cone's base edge).
    reference_station_m
        Station of the moment reference point, measured aft from the nose.
    reference_area_m2, reference_length_m
        S and d; None means the base disc pi R^2 and the diameter 2 R.

    Notes
    -----
    The nose cap (normal angle from the axis 0 .. 90 deg - half angle) is tangent to the
    cone, the cone to the shoulder torus, and the torus ends where its normal is radial, at
    r = R.  With nose and shoulder radii <= R the cone's length is >= 0, so every such
    shape fits.
    """

    half_angle_deg: float
    nose_radius_m: float
    base_radius_m: float
    shoulder_radius_m: float
    reference_station_m: float
    reference_area_m2: float | None = None
    reference_length_m: float | None = None

    def __post_init__(self) -> None:
        half = checks.finite("half_angle_deg", self.half_angle_deg)
        if not 0.0 < half < 90.0:
            raise InputError("half_angle_deg", "lie in (0, 90) degrees (exclusive)", half)
        base = checks.positive("base_radius_m", self.base_radius_m)
        nose = checks.non_negative("nose_radius_m", self.nose_radius_m)
        shoulder = checks.non_negative("shoulder_radius_m", self.shoulder_radius_m)
        checks.finite("reference_station_m", self.reference_station_m)
        if nose > base:
            raise InputError("nose_radius_m", f"be <= base_radius_m ({base!r})", nose)
        if shoulder > base:
            raise InputError("shoulder_radius_m", f"be <= base_radius_m ({base!r})", shoulder)
        if self.reference_area_m2 is not None:
            checks.positive("reference_area_m2", self.reference_area_m2)
        if self.reference_length_m is not None:
            checks.positive("reference_length_m", self.reference_length_m)

    @property
    def reference_area(self) -> float:
        if self.reference_area_m2 is not None:
            return float(self.reference_area_m2)
        return math.pi * self.base_radius_m**2

    @property
    def reference_length(self) -> float:
        if self.reference_length_m is not None:
            return float(self.reference_length_m)
        return 2.0 * self.base_radius_m

    def profile(self, panels: int = DEFAULT_PANELS) -> Profile:
        """Meridian points: panels shared among nose, cone and shoulder by arc length."""
        panels = _panels("panels", panels)
        half = math.radians(self.half_angle_deg)
        tangent = 0.5 * math.pi - half  # normal angle from the axis on the cone
        nose, shoulder, base = self.nose_radius_m, self.shoulder_radius_m, self.base_radius_m
        s1, r1 = nose * (1.0 - math.cos(tangent)), nose * math.sin(tangent)
        r2 = base - shoulder * (1.0 - math.sin(tangent))
        s2 = s1 + (r2 - r1) / math.tan(half)
        lengths = np.array([nose * tangent, math.hypot(s2 - s1, r2 - r1),
                            shoulder * (0.5 * math.pi - tangent)])
        # pieces shorter than 1e-9 of the meridian (e.g. a vanishing shoulder) are left out
        share = np.where(lengths > 1e-9 * lengths.sum(),
                         np.maximum(2, np.round(panels * lengths / lengths.sum())), 0)
        share = share.astype(int)
        stations, radii = [np.array([0.0])], [np.array([0.0])]
        if share[0]:
            angle = np.linspace(0.0, tangent, share[0] + 1)[1:]
            stations.append(nose * (1.0 - np.cos(angle)))
            radii.append(nose * np.sin(angle))
        if share[1]:
            t = np.linspace(0.0, 1.0, share[1] + 1)[1:]
            stations.append(s1 + (s2 - s1) * t)
            radii.append(r1 + (r2 - r1) * t)
        if share[2]:
            centre = s2 + shoulder * math.cos(tangent)
            angle = np.linspace(tangent, 0.5 * math.pi, share[2] + 1)[1:]
            stations.append(centre - shoulder * np.cos(angle))
            radii.append(base - shoulder + shoulder * np.sin(angle))
        radius = np.concatenate(radii)
        radius[-1] = base  # exact end point (the torus ends at r = R)
        return Profile(np.concatenate(stations), radius, self.reference_area,
                       self.reference_length, self.reference_station_m, "sphere-cone")


@dataclass(frozen=True)
class Isotensoid:
    """External curved surface of an isotensoid IAD (docs/theory.md D3).

    Parameters
    ----------
    outer_diameter_m
        Equator diameter d' = 2 R.
    inner_radius_m
        Radius where the curved surface meets the flat front panel; there the meridian is
        radial (beta = 0), which fixes c_bar = inner_radius / R.
    tau
        Shape parameter of the family, 0 <= tau < 1 + c_bar (tau = 0: the "Mylar balloon"
        meridian; tau = 1 with c_bar = 0, the limit allowed: a sphere).
    attachment_radius_m
        Radius where the IAD (its flat front panel) attaches to the aeroshell; the
        reference area is the annulus pi (R^2 - attachment^2).  The flat panel between
        attachment_radius_m and inner_radius_m is not wetted.
    reference_station_m
        Station of the moment reference point, measured aft from the plane of the inner edge
        (negative: ahead of it).
    reference_area_m2, reference_length_m
        S and d; None means the annulus and the outer diameter.

    Notes
    -----
    With rho = r / R and beta the meridian angle from radial,
    sin beta = (rho^2 - c_bar^2) / (1 - c_bar^2 + tau (rho - 1)) and dz/drho = R tan beta
    (z aft).  Both rho(beta) (a quadratic) and dz/dbeta = R sin beta / (d sin beta / d rho)
    are smooth on 0 <= beta <= 90 deg, so the profile is built with beta as parameter and z
    by Gauss-Legendre quadrature; the profile ends at the equator (beta = 90 deg).  The aft
    surface behind the equator is not modelled (shadowed at alpha = 0; at alpha > 0 a thin
    windward strip behind the equator contributes at third order in alpha).
    """

    outer_diameter_m: float
    inner_radius_m: float
    tau: float
    attachment_radius_m: float
    reference_station_m: float
    reference_area_m2: float | None = None
    reference_length_m: float | None = None

    def __post_init__(self) -> None:
        diameter = checks.positive("outer_diameter_m", self.outer_diameter_m)
        inner = checks.non_negative("inner_radius_m", self.inner_radius_m)
        attach = checks.non_negative("attachment_radius_m", self.attachment_radius_m)
        tau = checks.non_negative("tau", self.tau)
        checks.finite("reference_station_m", self.reference_station_m)
        outer = 0.5 * diameter
        if inner >= outer:
            raise InputError("inner_radius_m", f"be < outer_diameter_m / 2 ({outer!r})", inner)
        if attach > inner:
            raise InputError("attachment_radius_m", f"be <= inner_radius_m ({inner!r})", attach)
        c_bar = inner / outer
        if tau > 1.0 + c_bar or (tau == 1.0 + c_bar and c_bar > 0.0):
            raise InputError("tau", f"be < 1 + inner_radius / R = {1.0 + c_bar:.6g} (else "
                             "sin beta leaves [0, 1]; tau = 1 is allowed with inner radius 0, "
                             "the sphere)", tau)
        if self.reference_area_m2 is not None:
            checks.positive("reference_area_m2", self.reference_area_m2)
        if self.reference_length_m is not None:
            checks.positive("reference_length_m", self.reference_length_m)

    @property
    def outer_radius_m(self) -> float:
        return 0.5 * self.outer_diameter_m

    @property
    def c_bar(self) -> float:
        return self.inner_radius_m / self.outer_radius_m

    @property
    def reference_area(self) -> float:
        if self.reference_area_m2 is not None:
            return float(self.reference_area_m2)
        return math.pi * (self.outer_radius_m**2 - self.attachment_radius_m**2)

    @property
    def reference_length(self) -> float:
        if self.reference_length_m is not None:
            return float(self.reference_length_m)
        return float(self.outer_diameter_m)

    def rho_of_beta(self, beta_rad):
        """Normalised radius rho = r / R where the meridian angle is beta (a quadratic root)."""
        sin_b = np.sin(beta_rad)
        c2, tau = self.c_bar**2, self.tau
        a = 1.0 - c2 - tau
        return 0.5 * (tau * sin_b + np.sqrt(tau * tau * sin_b * sin_b + 4.0 * (c2 + a * sin_b)))

    def dz_dbeta(self, beta_rad):
        """Axial slope dz/dbeta = R sin beta / (d sin beta / d rho) [m/rad]."""
        rho = self.rho_of_beta(beta_rad)
        c2, tau = self.c_bar**2, self.tau
        denominator = 1.0 - c2 + tau * (rho - 1.0)
        dsin_drho = (2.0 * rho * denominator - tau * (rho * rho - c2)) / denominator**2
        return self.outer_radius_m * np.sin(beta_rad) / dsin_drho

    def profile(self, panels: int = DEFAULT_PANELS) -> Profile:
        """Meridian points uniform in beta from the inner edge (z = 0) to the equator."""
        panels = _panels("panels", panels)
        beta = np.linspace(0.0, 0.5 * math.pi, panels + 1)
        nodes, weights = np.polynomial.legendre.leggauss(_ISOTENSOID_QUADRATURE_ORDER)
        half = 0.5 * np.diff(beta)
        mid = 0.5 * (beta[1:] + beta[:-1])
        points = mid[:, None] + half[:, None] * nodes[None, :]
        steps = (self.dz_dbeta(points) * weights[None, :]).sum(axis=1) * half
        station = np.concatenate([[0.0], np.cumsum(steps)])
        radius = self.outer_radius_m * self.rho_of_beta(beta)
        radius[0], radius[-1] = self.inner_radius_m, self.outer_radius_m
        return Profile(station, radius, self.reference_area, self.reference_length,
                       self.reference_station_m, "isotensoid")


def read_profile_csv(path: Path | str, reference_area_m2: float, reference_length_m: float,
                     reference_station_m: float) -> Profile:
    """Read a meridian from a CSV file with columns ``station_m, radius_m``.

    The header row names the columns (any order, extra columns are an error); lines starting
    with ``#`` and blank lines are skipped.  Stations are measured aft and must not decrease
    from one row to the next; radii must be >= 0.  Errors name the file, row and column.
    """
    path = Path(path)
    header_line, header, data = checks.csv_header_and_rows(path, ", ".join(PROFILE_COLUMNS))
    if sorted(header) != sorted(PROFILE_COLUMNS):
        raise InputError(f"{path}:{header_line}", f"have the columns {', '.join(PROFILE_COLUMNS)}",
                         header)
    order = [header.index(name) for name in PROFILE_COLUMNS]
    values: list[list[float]] = []
    for number, line in data:
        cells = [cell.strip() for cell in next(csv.reader([line]))]
        if len(cells) != len(header):
            raise InputError(f"{path}:{number}", f"have {len(header)} values", line)
        point = []
        for column in order:
            try:
                number_value = float(cells[column])
            except ValueError:
                raise InputError(f"{path}:{number} {header[column]}", "be a number",
                                 cells[column]) from None
            point.append(number_value)
        if not all(math.isfinite(v) for v in point):
            raise InputError(f"{path}:{number}", "have finite values", line)
        if point[1] < 0.0:
            raise InputError(f"{path}:{number} radius_m", "be >= 0", point[1])
        if values and point[0] < values[-1][0]:
            raise InputError(f"{path}:{number} station_m",
                             "be non-decreasing from nose to tail (station measured aft)",
                             point[0], hint=f"the row before has {values[-1][0]!r}")
        values.append(point)
    if len(values) < 2:
        raise InputError(str(path), "have at least 2 data rows", len(values))
    data = np.array(values)
    try:
        return Profile(data[:, 0], data[:, 1], reference_area_m2, reference_length_m,
                       reference_station_m, path.stem)
    except InputError as error:
        raise InputError(f"{path}: {error.field}", error.rule, error.value) from None
