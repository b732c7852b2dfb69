"""Modified Newtonian aerodynamics of axisymmetric bodies (docs/aerodynamics.md).

Body axes as in the simulator: x forward along the axis toward the nose, z down; the
free stream seen by the body is V_inf = -V (cos alpha, 0, sin alpha), so alpha > 0 puts the
windward side at +z and gives C_N > 0 (force along -z).  Pitch rate Q about +y is positive
nose-up; rotation and moments are about the profile's reference point P (C in flight).

On a surface point p with outward normal n, the local relative velocity is
V_loc = V_inf - omega x (p - P) and

    C_p = C_p,max (V_loc . n / V)^2   where V_loc . n < 0 (windward),   0 elsewhere,

with base pressure zero.  Writing g = cos(alpha) n_x + sin(alpha) n_r cos(phi) and
m = (x - x_P) n_r - r n_x (phi measured from the windward meridian +z):

    V_loc . n / V = -g + 2 q_hat cos(phi) m / d,     q_hat = Q d / (2 V),

so the pitch-damping derivatives are the q_hat-derivatives of the same integrals, e.g.
C_mQ = -(4 C_p,max / (S d^2)) * integral over {g > 0} of g cos^2(phi) m^2 dA <= 0.

On each conical frustum n is constant, so the azimuthal integrals over the windward arc
{g > 0} are closed forms in cos^k(phi), k = 0..3, and the integrals along the panel are
polynomials of degree <= 3 in arc length (two-point Gauss-Legendre is exact).  The result is
the exact Newtonian answer for the faceted body; the error against the smooth body falls
as panels^-2.
"""

import math
from dataclasses import dataclass

import numpy as np

from iadsim import checks
from iadsim.aero.geometry import DEFAULT_PANELS, Profile
from iadsim.errors import InputError

# Two-point Gauss-Legendre rule on [0, 1]: exact for cubics in arc length.
_GAUSS_T = 0.5 + 0.5 * np.array([-1.0, 1.0]) / math.sqrt(3.0)
_GAUSS_W = np.array([0.5, 0.5])


# ----------------------------------------------------------------------------- C_p,max


def pitot_pressure_ratio(mach, gamma):
    """Stagnation pressure behind the bow shock over free-stream static pressure, p02 / p_inf.

    Notes
    -----
    Supersonic (M > 1), the Rayleigh pitot formula (NACA Report 1135, eq 100):
    p02/p = [(g+1)^2 M^2 / (4 g M^2 - 2 (g-1))]^(g/(g-1)) (1 - g + 2 g M^2) / (g + 1).
    Subsonic (M <= 1), isentropic stagnation: p0/p = (1 + (g-1) M^2 / 2)^(g/(g-1)).
    The two agree at M = 1.
    """
    mach = np.asarray(mach, dtype=float)
    if not np.all(np.isfinite(mach)) or np.any(mach <= 0.0):
        raise InputError("mach", "be finite and > 0", mach.tolist())
    gamma = checks.finite("gamma", gamma)
    if gamma <= 1.0:
        raise InputError("gamma", "be > 1", gamma)
    exponent = gamma / (gamma - 1.0)
    m2 = mach * mach
    supersonic = np.maximum(m2, 1.0)
    rayleigh = ((gamma + 1.0) ** 2 * supersonic / (4.0 * gamma * supersonic
                                                    - 2.0 * (gamma - 1.0))) ** exponent \
        * (1.0 - gamma + 2.0 * gamma * supersonic) / (gamma + 1.0)
    isentropic = (1.0 + 0.5 * (gamma - 1.0) * np.minimum(m2, 1.0)) ** exponent
    return np.where(mach > 1.0, rayleigh, isentropic)


def pitot_cp_max(mach, gamma):
    """C_p,max = (p02 / p_inf - 1) / (gamma M^2 / 2): the stagnation-point C_p of modified
    Newtonian theory (Lees), from :func:`pitot_pressure_ratio`."""
    mach = np.asarray(mach, dtype=float)
    ratio = pitot_pressure_ratio(mach, gamma)
    return (ratio - 1.0) / (0.5 * float(gamma) * mach * mach)


# ----------------------------------------------------------------------------- panels


@dataclass(frozen=True, eq=False)
class Panels:
    """Per-frustum quantities of a profile, about its reference station.

    ``n_x``, ``n_r``: outward normal (forward and radial components); ``r_int`` = int r dl,
    ``rm_int`` = int r m dl, ``rmm_int`` = int r m^2 dl along each panel, with
    m = (x - x_P) n_r - r n_x the moment arm of a unit normal pressure (x forward).
    """

    n_x: np.ndarray
    n_r: np.ndarray
    r_int: np.ndarray
    rm_int: np.ndarray
    rmm_int: np.ndarray
    reference_area_m2: float
    reference_length_m: float


def panels(profile: Profile) -> Panels:
    """Frustum normals and moment integrals of ``profile`` (exact for straight panels)."""
    station, radius = profile.station_m, profile.radius_m
    d_s, d_r = np.diff(station), np.diff(radius)
    length = np.hypot(d_s, d_r)
    n_x, n_r = d_r / length, d_s / length
    s_g = station[:-1, None] + d_s[:, None] * _GAUSS_T[None, :]
    r_g = radius[:-1, None] + d_r[:, None] * _GAUSS_T[None, :]
    x_g = profile.reference_station_m - s_g  # body x (forward) relative to P
    arm = x_g * n_r[:, None] - r_g * n_x[:, None]
    weight = length[:, None] * _GAUSS_W[None, :]
    return Panels(
        n_x=n_x,
        n_r=n_r,
        r_int=(weight * r_g).sum(axis=1),
        rm_int=(weight * r_g * arm).sum(axis=1),
        rmm_int=(weight * r_g * arm * arm).sum(axis=1),
        reference_area_m2=profile.reference_area_m2,
        reference_length_m=profile.reference_length_m,
    )


def _azimuth_integrals(a, b):
    """int cos^k(phi) dphi, k = 0..3, over the windward arc {a + b cos(phi) > 0}."""
    full = (2.0 * np.pi, 0.0, np.pi, 0.0)
    safe_b = np.where(b != 0.0, b, 1.0)
    with np.errstate(over="ignore"):  # |a / b| overflowing to inf clips to +-1 as it should
        edge = np.arccos(np.clip(-a / safe_b, -1.0, 1.0))  # arc (-edge, edge): cos > -a/b
    sin_e, cos_e = np.sin(edge), np.cos(edge)
    arc = (2.0 * edge, 2.0 * sin_e, edge + sin_e * cos_e, 2.0 * sin_e - (2.0 / 3.0) * sin_e**3)
    out = []
    for k in range(4):
        # b > 0: windward where cos(phi) > -a/b; b < 0: where cos(phi) < -a/b (the rest of
        # the circle); b = 0: all or nothing by the sign of a.
        value = np.where(b > 0.0, arc[k], full[k] - arc[k])
        out.append(np.where(b == 0.0, np.where(a > 0.0, full[k], 0.0), value))
    return out


@dataclass(frozen=True, eq=False)
class NewtonianCoefficients:
    """Coefficients at each angle of attack, about the profile's reference point.

    Static ``ca``, ``cn``, ``cm``; their local alpha-slopes ``ca_alpha``, ``cn_alpha``,
    ``cm_alpha`` [1/rad]; rate derivatives ``caq``, ``cnq``, ``cmq`` [per rad of
    Q d / (2 V)], rotation about the reference point.
    """

    alpha_rad: np.ndarray
    ca: np.ndarray
    cn: np.ndarray
    cm: np.ndarray
    ca_alpha: np.ndarray
    cn_alpha: np.ndarray
    cm_alpha: np.ndarray
    caq: np.ndarray
    cnq: np.ndarray
    cmq: np.ndarray


def newtonian_coefficients(profile: Profile, alpha_rad, cp_max: float) -> NewtonianCoefficients:
    """Modified Newtonian C_A, C_N, C_m, their alpha-slopes and rate derivatives.

    Parameters
    ----------
    profile
        The body (its reference area, length and station are used).
    alpha_rad
        Angles of attack [rad], any shape; computed elementwise.
    cp_max
        Stagnation C_p (e.g. :func:`pitot_cp_max`); every coefficient is proportional to it.
    """
    cp_max = checks.positive("cp_max", cp_max)
    alpha = np.asarray(alpha_rad, dtype=float)
    if not np.all(np.isfinite(alpha)):
        raise InputError("alpha_rad", "be finite", alpha.tolist())
    p = panels(profile)
    flat = alpha.reshape(-1, 1)
    cos_a, sin_a = np.cos(flat), np.sin(flat)
    a, b = cos_a * p.n_x, sin_a * p.n_r  # g = a + b cos(phi)
    a_d, b_d = -sin_a * p.n_x, cos_a * p.n_r  # dg/dalpha
    j0, j1, j2, j3 = _azimuth_integrals(a, b)
    area, length = p.reference_area_m2, p.reference_length_m
    # int g^2 cos^k: (a^2 J_k + 2 a b J_{k+1} + b^2 J_{k+2}); likewise for the products.
    g2_0 = a * a * j0 + 2.0 * a * b * j1 + b * b * j2
    g2_1 = a * a * j1 + 2.0 * a * b * j2 + b * b * j3
    cross = a * b_d + a_d * b
    gd_0 = a * a_d * j0 + cross * j1 + b * b_d * j2
    gd_1 = a * a_d * j1 + cross * j2 + b * b_d * j3
    g_1 = a * j1 + b * j2
    g_2 = a * j2 + b * j3
    scale = cp_max / area

    def total(values):
        return values.sum(axis=1).reshape(alpha.shape)

    return NewtonianCoefficients(
        alpha_rad=alpha,
        ca=total(scale * p.n_x * g2_0 * p.r_int),
        cn=total(scale * p.n_r * g2_1 * p.r_int),
        cm=total(scale / length * g2_1 * p.rm_int),
        ca_alpha=total(2.0 * scale * p.n_x * gd_0 * p.r_int),
        cn_alpha=total(2.0 * scale * p.n_r * gd_1 * p.r_int),
        cm_alpha=total(2.0 * scale / length * gd_1 * p.rm_int),
        caq=total(-4.0 * scale / length * p.n_x * g_1 * p.rm_int),
        cnq=total(-4.0 * scale / length * p.n_r * g_2 * p.rm_int),
        cmq=total(-4.0 * scale / length**2 * g_2 * p.rmm_int),
    )


def surface_pressure(profile: Profile, alpha_rad: float, phi_rad, cp_max: float,
                     q_hat: float = 0.0) -> np.ndarray:
    """C_p at each panel's mid-point and each azimuth ``phi_rad`` (0 = windward, +z).

    Returns an array (panels, len(phi)).  ``q_hat`` = Q d / (2 V) adds the body rotation
    about the reference point.  Used to check the integrals by brute-force quadrature.
    """
    cp_max = checks.positive("cp_max", cp_max)
    station, radius = profile.station_m, profile.radius_m
    d_s, d_r = np.diff(station), np.diff(radius)
    length = np.hypot(d_s, d_r)
    n_x, n_r = (d_r / length)[:, None], (d_s / length)[:, None]
    x_mid = (profile.reference_station_m - 0.5 * (station[1:] + station[:-1]))[:, None]
    r_mid = (0.5 * (radius[1:] + radius[:-1]))[:, None]
    cos_phi = np.cos(np.asarray(phi_rad, dtype=float))[None, :]
    impact = math.cos(alpha_rad) * n_x + math.sin(alpha_rad) * n_r * cos_phi
    impact = impact - 2.0 * q_hat * cos_phi * (x_mid * n_r - r_mid * n_x) \
        / profile.reference_length_m
    return cp_max * np.where(impact > 0.0, impact, 0.0) ** 2


# ----------------------------------------------------------------------------- small alpha


@dataclass(frozen=True)
class SmallAlphaDerivatives:
    """Derivatives at alpha = 0 about a reference station (Table 2's quantities).

    ``ca_zero`` is C_A(0) (Table 2's "Max C_A"); slopes per rad; rate derivatives per rad
    of Q d / (2 V) with rotation about the reference point.
    """

    ca_zero: float
    cn_alpha_per_rad: float
    cm_alpha_per_rad: float
    cnq_per_rad: float
    cmq_per_rad: float
    reference_station_m: float
    reference_length_m: float

    @property
    def center_of_pressure_station_m(self) -> float:
        """Station where C_m,alpha = 0 (x_cp - x_P = C_m,alpha d / C_N,alpha, x forward)."""
        return self.reference_station_m - self.cm_alpha_per_rad * self.reference_length_m \
            / self.cn_alpha_per_rad

    @property
    def cmq_at_center_of_pressure_per_rad(self) -> float:
        """C_mQ(cp) = C_mQ(P) + 2 C_m,alpha(P)^2 / C_N,alpha (docs/theory.md D3); <= 0."""
        return self.cmq_per_rad + 2.0 * self.cm_alpha_per_rad**2 / self.cn_alpha_per_rad

    def about(self, reference_station_m: float) -> "SmallAlphaDerivatives":
        """The same derivatives about another station on the axis (moment transfer)."""
        offset_x = reference_station_m - self.reference_station_m  # x_old - x_new, x forward
        cm_alpha, cnq, cmq = transfer_small_alpha(
            self.cm_alpha_per_rad, self.cn_alpha_per_rad, self.cnq_per_rad, self.cmq_per_rad,
            offset_x, self.reference_length_m)
        return SmallAlphaDerivatives(self.ca_zero, self.cn_alpha_per_rad, cm_alpha, cnq, cmq,
                                     float(reference_station_m), self.reference_length_m)


def small_alpha_derivatives(profile: Profile, cp_max: float) -> SmallAlphaDerivatives:
    """C_A(0), C_N,alpha, C_m,alpha, C_NQ, C_mQ at alpha = 0, in closed form per panel.

    Notes
    -----
    At alpha = 0 the windward panels are those with n_x > 0, all fully wetted, and
    C_A(0) = (2 pi C_p,max / S) sum n_x^3 int r dl,
    C_N,alpha = (2 pi C_p,max / S) sum n_x n_r^2 int r dl,
    C_m,alpha = (2 pi C_p,max / (S d)) sum n_x n_r int r m dl,
    C_NQ = -2 C_m,alpha,  C_mQ = -(4 pi C_p,max / (S d^2)) sum n_x int r m^2 dl.
    """
    cp_max = checks.positive("cp_max", cp_max)
    p = panels(profile)
    wet = p.n_x > 0.0
    n_x, n_r = p.n_x[wet], p.n_r[wet]
    scale = 2.0 * math.pi * cp_max / p.reference_area_m2
    length = p.reference_length_m
    cm_alpha = scale / length * float(np.sum(n_x * n_r * p.rm_int[wet]))
    return SmallAlphaDerivatives(
        ca_zero=scale * float(np.sum(n_x**3 * p.r_int[wet])),
        cn_alpha_per_rad=scale * float(np.sum(n_x * n_r**2 * p.r_int[wet])),
        cm_alpha_per_rad=cm_alpha,
        cnq_per_rad=-2.0 * scale / length * float(np.sum(n_x * n_r * p.rm_int[wet])),
        cmq_per_rad=-2.0 * scale / length**2 * float(np.sum(n_x * p.rmm_int[wet])),
        reference_station_m=profile.reference_station_m,
        reference_length_m=length,
    )


# ----------------------------------------------------------------------------- transfer


def transfer_moment(c_m, c_a, c_n, offset_x_m, reference_length_m, offset_z_m=0.0):
    """Pitching moment about a new point from the moment about an old one.

    ``offset_x_m``, ``offset_z_m``: position of the old point relative to the new one, body
    axes (x forward, z down).  C_m,new = C_m,old + (offset_x C_N - offset_z C_A) / d, from
    M_new = M_old + (r_old - r_new) x F with F = (-C_A, -C_N) q S.
    """
    return c_m + (offset_x_m * c_n - offset_z_m * c_a) / reference_length_m


def transfer_rate_derivatives(alpha_rad, static, slopes, rates, offset_x_m, reference_length_m,
                              offset_z_m=0.0):
    """Rate derivatives (C_AQ, C_NQ, C_mQ) for rotation and moments about a new point.

    Parameters
    ----------
    alpha_rad
        Angle of attack of the new point.
    static, slopes, rates
        (C_A, C_N, C_m), their alpha-slopes and their rate derivatives about the old point.
    offset_x_m, offset_z_m
        Old point relative to the new one, body axes [m].

    Notes
    -----
    Rotating at Q about the new point moves the old one at omega x offset, so the old point
    sees, to first order in q_hat = Q d / (2 V),
    delta alpha = -2 q_hat (l_x cos alpha + l_z sin alpha) and
    delta V / V = 2 q_hat (l_z cos alpha - l_x sin alpha), with l = offset / d; its
    coefficients, rescaled by (V_old / V_new)^2, and the moment transfer of
    :func:`transfer_moment` give the new rate derivatives.  At alpha = 0 on the axis:
    C_NQ,new = C_NQ - 2 l C_N,alpha and C_mQ,new = C_mQ + l C_NQ - 2 l (C_m,alpha + l C_N,alpha).
    """
    l_x, l_z = offset_x_m / reference_length_m, offset_z_m / reference_length_m
    cos_a, sin_a = np.cos(alpha_rad), np.sin(alpha_rad)
    d_alpha = -2.0 * (l_x * cos_a + l_z * sin_a)  # per unit q_hat
    d_speed = 2.0 * (l_z * cos_a - l_x * sin_a)  # delta V / V per unit q_hat
    new = []
    for value, slope, rate in zip(static[:2], slopes[:2], rates[:2], strict=True):
        new.append(rate + slope * d_alpha + 2.0 * d_speed * value)
    c_a, c_n, c_m = static
    c_aq, c_nq = new
    moment = c_m + l_x * c_n - l_z * c_a
    moment_slope = slopes[2] + l_x * slopes[1] - l_z * slopes[0]
    moment_rate = rates[2] + l_x * rates[1] - l_z * rates[0]
    c_mq = moment_rate + moment_slope * d_alpha + 2.0 * d_speed * moment
    return c_aq, c_nq, c_mq


def transfer_small_alpha(cm_alpha, cn_alpha, cnq, cmq, offset_x_m, reference_length_m):
    """(C_m,alpha, C_NQ, C_mQ) about a new point on the axis, at alpha = 0.

    ``offset_x_m``: old point relative to the new one, x forward.  C_N,alpha and C_A are
    unchanged; see :func:`transfer_rate_derivatives`.
    """
    l_x = offset_x_m / reference_length_m
    new_cm_alpha = cm_alpha + l_x * cn_alpha
    new_cnq = cnq - 2.0 * l_x * cn_alpha
    new_cmq = cmq + l_x * cnq - 2.0 * l_x * new_cm_alpha
    return new_cm_alpha, new_cnq, new_cmq


# ----------------------------------------------------------------------------- tables


@dataclass(frozen=True, eq=False)
class CoefficientTable:
    """C_A, C_N, C_m, C_mQ on an (alpha, Mach) grid, about the profile's reference point.

    Arrays ``ca``, ``cn``, ``cm``, ``cmq`` and the exact alpha-slopes ``ca_alpha``,
    ``cn_alpha``, ``cm_alpha`` [1/rad] have shape (len(alpha_deg), len(mach)); ``cp_max`` is
    the stagnation C_p used at each Mach.
    """

    alpha_deg: np.ndarray
    mach: np.ndarray
    cp_max: np.ndarray
    ca: np.ndarray
    cn: np.ndarray
    cm: np.ndarray
    cmq: np.ndarray
    ca_alpha: np.ndarray
    cn_alpha: np.ndarray
    cm_alpha: np.ndarray
    reference_area_m2: float
    reference_length_m: float
    reference_station_m: float


def alpha_grid_deg(alpha_max_deg: float = 90.0, alpha_step_deg: float = 1.0) -> np.ndarray:
    """Uniform grid 0, step, ..., alpha_max [deg] (alpha_max included)."""
    top = checks.in_range("alpha_max_deg", alpha_max_deg, 0.0, 180.0)
    step = checks.positive("alpha_step_deg", alpha_step_deg)
    if top <= 0.0:
        raise InputError("alpha_max_deg", "be > 0", alpha_max_deg)
    count = int(math.ceil(top / step - 1e-9))
    if count > 100_000:
        raise InputError("alpha_step_deg", "give at most 100000 angles", alpha_step_deg)
    return np.linspace(0.0, count * step, count + 1).clip(max=top)


def _grid(field: str, values, low: float, high: float) -> np.ndarray:
    array = np.atleast_1d(np.asarray(values, dtype=float))
    if array.ndim != 1 or array.size == 0:
        raise InputError(field, "be a non-empty list of numbers", values)
    if not np.all(np.isfinite(array)) or np.any(array < low) or np.any(array > high):
        raise InputError(field, f"have values in [{low}, {high}]", array.tolist())
    if np.any(np.diff(array) <= 0.0):
        raise InputError(field, "be strictly increasing", array.tolist())
    return array


def coefficient_table(geometry, alpha_deg, mach, *, gamma: float | None = None,
                      cp_max: float | None = None, panels: int = DEFAULT_PANELS,
                      moment_reference_x_m: float = 0.0) -> CoefficientTable:
    """Newtonian coefficient table of ``geometry`` (any shape with ``profile(panels)``).

    Exactly one of ``gamma`` (C_p,max from the pitot formula at each Mach) or ``cp_max``
    (a user value, the same at every Mach) must be given.  Coefficients are proportional
    to C_p,max, so the surface integrals are done once and scaled per Mach.  They are about
    the point ``moment_reference_x_m`` ahead of the geometry's reference station (its C):
    the station ``reference_station_m - moment_reference_x_m`` (stations are measured aft).
    """
    alpha = _grid("alpha_deg", alpha_deg, 0.0, 180.0)
    if alpha[0] != 0.0:
        raise InputError("alpha_deg", "start at 0 (negative alpha follows by symmetry)",
                         alpha.tolist())
    machs = _grid("mach", mach, 1e-6, 1e3)
    if (gamma is None) == (cp_max is None):
        raise InputError("gamma", "be given, or cp_max instead (exactly one of the two)",
                         {"gamma": gamma, "cp_max": cp_max})
    if gamma is not None:
        stagnation = pitot_cp_max(machs, gamma)
    else:
        stagnation = np.full(machs.shape, checks.positive("cp_max", cp_max))
    profile = geometry.profile(panels)
    if checks.finite("moment_reference_x_m", moment_reference_x_m) != 0.0:
        profile = profile.with_reference(profile.reference_station_m - moment_reference_x_m)
    unit = newtonian_coefficients(profile, np.radians(alpha), 1.0)

    def grid(values):
        table = values[:, None] * stagnation[None, :]
        table.setflags(write=False)
        return table

    return CoefficientTable(
        alpha_deg=alpha, mach=machs, cp_max=stagnation, ca=grid(unit.ca), cn=grid(unit.cn),
        cm=grid(unit.cm), cmq=grid(unit.cmq), ca_alpha=grid(unit.ca_alpha),
        cn_alpha=grid(unit.cn_alpha), cm_alpha=grid(unit.cm_alpha),
        reference_area_m2=profile.reference_area_m2,
        reference_length_m=profile.reference_length_m,
        reference_station_m=profile.reference_station_m)
