"""Rigid-body validation (paper Sec. III.A, PHYSICS.md s.8): closed forms for the locked-
hinge vehicle against simulation.

Rigid axisymmetric body, moments about its centre of mass, small alpha, gravity neglected:

    alpha'' + f1 alpha' + f2 alpha = 0,
    f1 = (rho V S / 2m) C_L,alpha - (rho V S d^2 / 4I) (C_mq + C_m,alpha-dot),
    f2 = -(rho V^2 S d / 2I) C_m,alpha                                    (leading term)

(Tobak & Allen, NACA TN 4275, 1958; Allen, NACA TN 4048, 1957; Murphy, BRL 1216, 1963).
The pair's coefficients are summed over both bodies and moved from the attachment point C
to the pair's centre of mass, a distance l aft of C:

    C_m,alpha(CM) = C_m,alpha(C) + (l/d) C_F,alpha,
    C_mq(CM)      = C_mQ(C) - (2 l / d) C_m,alpha(CM),

where C_F,alpha = C_N,alpha in free flight.  With the constant-velocity case's virtual
thrust (acting at C, cancelling the drag along the velocity of C) only the lift acts at C,
so C_F,alpha = C_L,alpha = C_N,alpha - C_A there.  The rate term comes from alpha at C
being alpha(CM) - Q l / V.  The model has no alpha-dot derivative (C_m,alpha-dot = 0).
Derivations: docs/analysis.md.
"""

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import special

from iadsim import checks, presets
from iadsim.aero.derivatives import axial_at_zero, damping_at_zero, static_slopes
from iadsim.aero.linear import CMQ_SETTINGS
from iadsim.analysis.fit import fit_decay
from iadsim.analysis.regime import oscillation_peaks
from iadsim.case import Case
from iadsim.environment import Environment
from iadsim.errors import InputError
from iadsim.simulate import SolverOptions, simulate
from iadsim.vehicle import Vehicle

#: Tolerances of the validation table (relative differences).
DECAY_CONSTANT_RTOL = 0.01  # constant V and rho: B = -f1/2
AMPLITUDE_RATIO_RTOL = 0.01  # the aim: within 1 % of the amplitude ratio
ENVELOPE_RTOL = 0.01  # slowly-varying envelope along the free flight
STIFF_HINGE_RTOL = 0.01  # kappa_hat = 1e4 flexible run vs the locked hinge
DESCENT_RTOL = 0.01  # constant V through the exponential atmosphere: Bessel solution

#: The exponential-atmosphere descent at constant velocity: flight-path angle [deg] and
#: duration [s].  At Mach 4.5 from 20 km the density grows e^0.9-fold (x2.5) in 10 s,
#: so the oscillation's frequency rises by 58 % and the law differs from law 1 clearly.
DESCENT_FLIGHT_PATH_DEG = -60.0
DESCENT_DURATION_S = 10.0

#: Initial angle of attack of the validation runs [deg]: small, so the linear closed forms
#: apply (C_A cos^3 alpha + C_N sin alpha changes the drag by O(alpha^2), 1e-3 at 1.5 deg).
VALIDATION_ALPHA_DEG = 1.0

#: The validation runs stop when |alpha| or |alpha'| reaches this [deg]: beyond it the
#: drag's alpha dependence makes the constant-density law drift (4 % when an unstable
#: C_mQ run grows to 25 deg).
LINEAR_LIMIT_DEG = 5.0


@dataclass(frozen=True)
class RigidBodyCoefficients:
    """The locked pair as one rigid body, coefficients about its centre of mass.

    Coefficients are referred to S = S + S' and d = d' (the paper's eq-25 references).

    Attributes
    ----------
    mass_kg, inertia_kg_m2
        Total mass and pitch inertia about the pair's CM.
    cm_offset_m
        l: distance of the CM aft of C (positive aft).
    reference_area_m2, reference_length_m
        S + S' and d'.
    c_n_alpha, c_l_alpha, c_d
        Normal-force and lift slopes, drag coefficient at zero alpha (= C_A(0)).
    c_m_alpha, c_mq
        Pitching-moment slope and pitch damping about the CM (per Q d / 2V).
    virtual_thrust
        Whether the transfer used the lift (thrust at C) or the normal force.
    """

    mass_kg: float
    inertia_kg_m2: float
    cm_offset_m: float
    reference_area_m2: float
    reference_length_m: float
    c_n_alpha: float
    c_l_alpha: float
    c_d: float
    c_m_alpha: float
    c_mq: float
    virtual_thrust: bool

    def f1(self, density_kg_m3, speed_m_s):
        """Damping coefficient f1 [1/s] of alpha'' + f1 alpha' + f2 alpha = 0."""
        s, d, m, i = (self.reference_area_m2, self.reference_length_m, self.mass_kg,
                      self.inertia_kg_m2)
        return density_kg_m3 * speed_m_s * s * (self.c_l_alpha / (2.0 * m)
                                                 - d * d * self.c_mq / (4.0 * i))

    def lift_turn_rate(self, density_kg_m3, speed_m_s):
        """f_L = rho V S C_L,alpha / 2m [1/s]: gamma' = f_L alpha, the lift part of f1."""
        return density_kg_m3 * speed_m_s * self.reference_area_m2 * self.c_l_alpha / (
            2.0 * self.mass_kg)

    def f2(self, density_kg_m3, speed_m_s):
        """Stiffness f2 [1/s^2] (leading term)."""
        s, d, i = self.reference_area_m2, self.reference_length_m, self.inertia_kg_m2
        return -density_kg_m3 * speed_m_s**2 * s * d * self.c_m_alpha / (2.0 * i)

    @property
    def xi(self) -> float:
        """xi = C_D - C_L,alpha + (m d^2 / 2I) C_mq of the constant-density law."""
        d = self.reference_length_m
        return self.c_d - self.c_l_alpha + self.mass_kg * d * d / (2.0 * self.inertia_kg_m2) \
            * self.c_mq


def locked_coefficients(vehicle: Vehicle, mach: float, *, virtual_thrust: bool = False
                        ) -> RigidBodyCoefficients:
    """Sum both bodies' small-alpha derivatives and transfer them from C to the pair's CM.

    Notes
    -----
    Dimensional sums (per unit dynamic pressure): normal slope sum S_i C_N,alpha,i, axial
    sum S_i C_A,i(0), moment slope about C sum S_i d_i C_m,alpha,i, rate term
    sum S_i d_i^2 C_mQ,i / 2 (per Q / V).  A force at C, a distance l ahead of the CM,
    adds l F to the moment about the CM; alpha at C is alpha(CM) - Q l / V.  Both bodies'
    CMs lie on the centreline in the paper's vehicle; an off-axis CM is rejected.
    """
    shell, iad = vehicle.aeroshell, vehicle.iad
    if shell.z_cm_m != 0.0 or iad.z_cm_m != 0.0:
        raise InputError("vehicle", "have both centres of mass on the centreline (z_cm = 0) "
                         "for the axisymmetric closed forms", (shell.z_cm_m, iad.z_cm_m))
    mass = shell.mass_kg + iad.mass_kg
    x_cm = (shell.mass_kg * shell.x_cm_m + iad.mass_kg * iad.x_cm_m) / mass
    inertia = sum(body.inertia_kg_m2 + body.mass_kg * (body.x_cm_m - x_cm) ** 2
                  for body in (shell, iad))
    normal = axial = moment = rate = 0.0
    for body in (shell, iad):
        c_n_alpha, c_m_alpha = static_slopes(body.aero, mach)
        area, length = body.reference_area_m2, body.reference_length_m
        normal += area * c_n_alpha
        axial += area * axial_at_zero(body.aero, mach)
        moment += area * length * c_m_alpha
        rate += area * length**2 * damping_at_zero(body.aero, mach) / 2.0
    lift = normal - axial
    offset = -x_cm  # l > 0: CM aft of C
    moment_cm = moment + offset * (lift if virtual_thrust else normal)
    rate_cm = rate - offset * moment_cm
    area_ref, length_ref = shell.reference_area_m2 + iad.reference_area_m2, \
        iad.reference_length_m
    return RigidBodyCoefficients(
        mass_kg=mass, inertia_kg_m2=inertia, cm_offset_m=offset,
        reference_area_m2=area_ref, reference_length_m=length_ref,
        c_n_alpha=normal / area_ref, c_l_alpha=lift / area_ref, c_d=axial / area_ref,
        c_m_alpha=moment_cm / (area_ref * length_ref),
        c_mq=2.0 * rate_cm / (area_ref * length_ref**2), virtual_thrust=virtual_thrust)


# ----------------------------------------------------------------------------- closed forms


def constant_velocity_decay(coefficients: RigidBodyCoefficients, density_kg_m3: float,
                            speed_m_s: float) -> tuple[float, float]:
    """(B, omega) at constant V and rho: B = -f1/2, omega = sqrt(f2 - f1^2/4).

    Exact for the linear constant-coefficient equation; positive B grows.
    """
    f1 = coefficients.f1(density_kg_m3, speed_m_s)
    f2 = coefficients.f2(density_kg_m3, speed_m_s)
    return -0.5 * f1, math.sqrt(max(f2 - 0.25 * f1 * f1, 0.0))


def constant_density_amplitude_ratio(coefficients: RigidBodyCoefficients, initial_speed_m_s,
                                     speed_m_s):
    """A / A0 = (V0 / V)^(xi / (2 C_D)) for drag-only deceleration at constant density.

    Notes
    -----
    With ds = V dt and m dV/dt = -q S C_D, V = V0 exp(-rho S C_D s / 2m), and every term of
    the linear alpha equation scales with V^2: it has constant coefficients in s, so the
    envelope e^{sigma s} is exact; sigma s expressed through V gives the law.
    """
    return (np.asarray(initial_speed_m_s) / np.asarray(speed_m_s)) ** (
        coefficients.xi / (2.0 * coefficients.c_d))


def slowly_varying_amplitude_ratio(coefficients: RigidBodyCoefficients, time_s, density_kg_m3,
                                   speed_m_s):
    """A(t) / A(t0) = (q0 / q)^(1/4) exp(-1/2 int f1 dt) along a given rho(t), V(t).

    First-order WKB solution of alpha'' + f1 alpha' + f2 alpha = 0 with f2 proportional to
    q (Tobak & Allen 1958); the integral is cumulative trapezoidal over the samples.
    """
    time = np.asarray(time_s, dtype=float)
    density = np.asarray(density_kg_m3, dtype=float)
    speed = np.asarray(speed_m_s, dtype=float)
    f1 = coefficients.f1(density, speed)
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (f1[1:] + f1[:-1]) * np.diff(time))))
    q = density * speed**2
    return (q[0] / q) ** 0.25 * np.exp(-0.5 * integral)


def exponential_descent_alpha(coefficients: RigidBodyCoefficients, time_s, alpha0,
                              alpha_rate0, density0_kg_m3: float, speed_m_s: float,
                              density_growth_per_s: float) -> np.ndarray:
    """alpha(t) at constant V on a straight path through rho = rho0 e^{k t} (Bessel J0/Y0).

    Parameters
    ----------
    coefficients
        The rigid body about its CM.
    time_s
        Times from the start [s].
    alpha0, alpha_rate0
        alpha and alpha' at t = 0 (any angle unit, per second for the rate).
    density0_kg_m3, speed_m_s
        rho0 and the constant V.
    density_growth_per_s
        k = -V sin(gamma) / H > 0 for a descent at flight-path angle gamma through an
        atmosphere of scale height H.

    Notes
    -----
    With varying density the linear equation gains the rate of the path's turn: from
    alpha' = Q - f_L alpha (gamma' = f_L alpha, f_L = rho V S C_L,alpha / 2m),

        alpha'' + f1 alpha' + (f2 + f_L' + product term) alpha = 0,

    f1 = a rho, f2 = b rho, f_L = a_L rho, so f_L' = k a_L rho.  alpha = beta
    exp(-1/2 int f1 dt) gives beta'' + (f2 + f_L' - f1'/2 - f1^2/4 + product) beta = 0.
    Dropping the terms in rho^2 (relative size (f1/2)^2 / f2, 1e-5 here) leaves
    beta'' + Omega^2 e^{kt} beta = 0, Omega^2 = (b + k a_L - k a/2) rho0, which
    z = (2 Omega / k) e^{kt/2} turns into Bessel's equation of order 0:
    beta = C1 J0(z) + C2 Y0(z) (Allen, NACA TN 4048, 1957; Tobak & Allen, NACA TN 4275).
    C1, C2 follow from alpha0 and alpha_rate0.
    """
    k = checks.positive("density_growth_per_s", density_growth_per_s)
    a = coefficients.f1(1.0, speed_m_s)
    b = coefficients.f2(1.0, speed_m_s)
    a_lift = coefficients.lift_turn_rate(1.0, speed_m_s)
    omega_squared = (b + k * a_lift - 0.5 * k * a) * density0_kg_m3
    if not omega_squared > 0.0:
        raise InputError("coefficients", "give an oscillatory alpha equation "
                         "(f2 + f_L' > f1'/2) for the Bessel solution", omega_squared)
    z0 = 2.0 * math.sqrt(omega_squared) / k
    f1_0 = a * density0_kg_m3
    system = np.array([[special.j0(z0), special.y0(z0)],
                       [-0.5 * k * z0 * special.j1(z0), -0.5 * k * z0 * special.y1(z0)]])
    c1, c2 = np.linalg.solve(system, [alpha0, alpha_rate0 + 0.5 * f1_0 * alpha0])
    time = np.asarray(time_s, dtype=float)
    growth = np.exp(k * time)
    z = z0 * np.sqrt(growth)
    decay = np.exp(-0.5 * f1_0 / k * (growth - 1.0))
    return decay * (c1 * special.j0(z) + c2 * special.y0(z))


# ----------------------------------------------------------------------------- validation


@dataclass(frozen=True)
class ValidationRow:
    """One line of the rigid-body comparison."""

    quantity: str
    closed_form: float
    simulated: float
    relative_difference: float
    tolerance: float
    tolerance_name: str

    @property
    def passed(self) -> bool:
        return bool(abs(self.relative_difference) <= self.tolerance)

    def as_dict(self) -> dict:
        return {"quantity": self.quantity, "closed_form": self.closed_form,
                "simulated": self.simulated, "relative_difference": self.relative_difference,
                "tolerance": self.tolerance, "tolerance_name": self.tolerance_name,
                "pass": self.passed}


def _row(quantity, closed, simulated, tolerance, name) -> ValidationRow:
    return ValidationRow(quantity, float(closed), float(simulated),
                         float((simulated - closed) / abs(closed)), tolerance, name)


def half_swings(time_s, alpha_deg) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Half peak-to-peak amplitudes of consecutive extrema: (t_k, t_k+1, A_k) with
    A_k = |p_k - p_k+1| / 2.

    A slowly varying trim offset (gravity turning the path puts one of ~0.004 deg on the
    locked pair) cancels in p_k - p_k+1, where it would bias single peaks.  The closed
    forms are compared with the mean of the envelope at t_k and t_k+1.
    """
    times, values = oscillation_peaks(time_s, alpha_deg)
    if times.size < 3:
        raise InputError("alpha_deg", "hold at least three extrema", times.size)
    return times[:-1], times[1:], 0.5 * np.abs(values[:-1] - values[1:])


def _swing_ratio(trajectory, envelope) -> tuple[float, float, float]:
    """(duration, simulated, closed form) ratio of the last to the first half swing of alpha.

    ``envelope(t)`` is the closed-form amplitude law, averaged over each swing's two
    extremum times like the simulated half swing.
    """
    t_start, t_end, swing = half_swings(trajectory.time_s, trajectory["alpha_deg"])
    closed = (envelope(t_start[-1]) + envelope(t_end[-1])) / (
        envelope(t_start[0]) + envelope(t_end[0]))
    duration = 0.5 * (t_start[-1] + t_end[-1] - t_start[0] - t_end[0])
    return float(duration), float(swing[-1] / swing[0]), float(closed)


@dataclass(frozen=True)
class ValidationSettings:
    """The runs of the validation table.

    Parameters
    ----------
    cmq
        Pitch-damping setting of both bodies ('stable', 'neutral', 'unstable').
    alpha_deg
        Initial angle of attack [deg]; at most half of ``limit_deg``.
    limit_deg
        Each run stops when |alpha| or |alpha'| reaches this [deg] (linear range).
    stiff_kappa_hat
        kappa_hat of the flexible run compared with the locked hinge (eta_hat = 2).
    solver
        Integrator settings (None: :class:`iadsim.SolverOptions` defaults).
    """

    cmq: str = "neutral"
    alpha_deg: float = VALIDATION_ALPHA_DEG
    limit_deg: float = LINEAR_LIMIT_DEG
    stiff_kappa_hat: float = 1.0e4
    solver: SolverOptions | None = None

    def __post_init__(self) -> None:
        checks.one_of("cmq", self.cmq, CMQ_SETTINGS)
        checks.in_range("limit_deg", self.limit_deg, 0.1, 30.0)
        checks.in_range("alpha_deg", self.alpha_deg, 1e-3, 0.5 * self.limit_deg)
        checks.positive("stiff_kappa_hat", self.stiff_kappa_hat)

    def linear_case(self, case: Case) -> Case:
        """``case`` started at ``alpha_deg`` and stopped at ``limit_deg``."""
        return replace(case, initial=replace(case.initial, alpha_deg=self.alpha_deg),
                       max_abs_alpha_deg=self.limit_deg)


def constant_velocity_rows(settings: ValidationSettings) -> list[ValidationRow]:
    """Locked pair in the paper's constant-velocity case: B, omega and the amplitude ratio."""
    scenario = presets.paper_scenario("constant-velocity", 1.0, 1.0, settings.cmq, rigid=True)
    case = settings.linear_case(scenario.case)
    vehicle, environment = scenario.vehicle, scenario.environment
    h0 = case.initial.altitude_m
    speed = case.initial.mach * float(environment.atmosphere.speed_of_sound(h0))
    density = float(environment.atmosphere.density(h0))
    coefficients = locked_coefficients(vehicle, case.initial.mach,
                                       virtual_thrust=case.virtual_thrust)
    b_closed, omega_closed = constant_velocity_decay(coefficients, density, speed)
    trajectory = simulate(vehicle, environment, case, settings.solver)
    fit = fit_decay(trajectory.time_s, trajectory["alpha_deg"])
    fitted_omega = fit.omega1_rad_s if fit.b1_per_s == fit.b_long_per_s else fit.omega2_rad_s
    duration, ratio, closed = _swing_ratio(trajectory, lambda t: math.exp(b_closed * t))
    return [
        _row("constant V, rho: decay constant B = -f1/2 [1/s] vs eq-28 fit", b_closed,
             fit.b_long_per_s, DECAY_CONSTANT_RTOL, "DECAY_CONSTANT_RTOL"),
        _row("constant V, rho: frequency sqrt(f2 - f1^2/4) [rad/s] vs eq-28 fit",
             omega_closed, fitted_omega, DECAY_CONSTANT_RTOL, "DECAY_CONSTANT_RTOL"),
        _row(f"constant V, rho: amplitude ratio exp(B t) over {duration:.2f} s",
             closed, ratio, AMPLITUDE_RATIO_RTOL, "AMPLITUDE_RATIO_RTOL"),
    ]


def constant_density_case(settings: ValidationSettings
                          ) -> tuple[Vehicle, Environment, Case]:
    """Locked pair decelerating by drag alone at constant density: from Mach 5 towards
    2.5, no gravity, no thrust (the constant-velocity case's density, 2.78e-3 kg/m^3)."""
    environment = presets.environment("mars-constant-density")
    case = settings.linear_case(replace(presets.case("free-flight"), name="constant-density",
                                        gravity=False))
    vehicle = presets.with_hats(presets.paper_vehicle(settings.cmq), environment, case,
                                1.0, 1.0)
    return vehicle.locked(), environment, case


def constant_density_rows(settings: ValidationSettings) -> list[ValidationRow]:
    """Drag-only deceleration at constant density: (V0/V)^(xi/2C_D), V from the run."""
    vehicle, environment, case = constant_density_case(settings)
    coefficients = locked_coefficients(vehicle, case.initial.mach)
    trajectory = simulate(vehicle, environment, case, settings.solver)
    speed0 = float(trajectory["speed_m_s"][0])

    def law(t):
        speed = np.interp(t, trajectory.time_s, trajectory["speed_m_s"])
        return constant_density_amplitude_ratio(coefficients, speed0, speed)

    _, ratio, closed = _swing_ratio(trajectory, law)
    return [_row(f"constant rho, drag only: amplitude ratio (V0/V)^(xi/2C_D), Mach "
                 f"{case.initial.mach:g} to {trajectory.final_mach:.3g}", closed, ratio,
                 AMPLITUDE_RATIO_RTOL, "AMPLITUDE_RATIO_RTOL")]


def free_flight_rows(settings: ValidationSettings) -> list[ValidationRow]:
    """The paper's Mars free flight (gravity on, exponential atmosphere): the slowly-varying
    envelope along the simulated rho(t), V(t), for the locked hinge and a stiff hinge."""
    scenario = presets.paper_scenario("free-flight", settings.stiff_kappa_hat, 2.0,
                                      settings.cmq)
    case = settings.linear_case(scenario.case)
    locked = scenario.vehicle.locked()
    coefficients = locked_coefficients(locked, case.initial.mach)
    runs = (("locked hinge", locked, "ENVELOPE_RTOL", ENVELOPE_RTOL),
            (f"kappa_hat {settings.stiff_kappa_hat:g}, eta_hat 2", scenario.vehicle,
             "STIFF_HINGE_RTOL", STIFF_HINGE_RTOL))
    rows = []
    for label, vehicle, name, tolerance in runs:
        trajectory = simulate(vehicle, scenario.environment, case, settings.solver)
        envelope = slowly_varying_amplitude_ratio(
            coefficients, trajectory.time_s, trajectory["density_kg_m3"],
            trajectory["speed_m_s"])
        _, ratio, closed = _swing_ratio(
            trajectory, lambda t, e=envelope, tr=trajectory: np.interp(t, tr.time_s, e))
        rows.append(_row(f"free flight ({label}): amplitude ratio (q0/q)^(1/4) "
                         f"exp(-1/2 int f1 dt), Mach {case.initial.mach:g} to "
                         f"{trajectory.final_mach:.3g}", closed, ratio, tolerance, name))
    return rows


def exponential_descent_case(settings: ValidationSettings
                             ) -> tuple[Vehicle, Environment, Case]:
    """Locked pair at constant velocity (the virtual thrust, no gravity) descending on a
    straight path at ``DESCENT_FLIGHT_PATH_DEG`` through the Mars exponential atmosphere."""
    environment = presets.environment("mars")
    base = presets.case("constant-velocity")
    initial = replace(base.initial, theta_deg=DESCENT_FLIGHT_PATH_DEG + settings.alpha_deg)
    case = settings.linear_case(replace(base, name="constant-velocity-descent",
                                        initial=initial, duration_s=DESCENT_DURATION_S))
    vehicle = presets.with_hats(presets.paper_vehicle(settings.cmq), environment, case,
                                1.0, 1.0)
    return vehicle.locked(), environment, case


@dataclass(frozen=True)
class DescentComparison:
    """The simulated and the closed-form alpha(t) of the exponential-atmosphere descent.

    ``simulated_alpha_deg`` is the angle of attack at the pair's CM, alpha(C) + Q l / V
    (the trajectory's alpha is at C; they differ by up to 0.011 deg here, neutral C_mQ).
    """

    trajectory: object
    simulated_alpha_deg: np.ndarray
    closed_alpha_deg: np.ndarray
    density_growth_per_s: float


def exponential_descent_comparison(settings: ValidationSettings) -> DescentComparison:
    """Simulate the descent and evaluate the Bessel alpha(t) at the same times."""
    vehicle, environment, case = exponential_descent_case(settings)
    atmosphere = environment.atmosphere
    h0 = case.initial.altitude_m
    speed = case.initial.mach * float(atmosphere.speed_of_sound(h0))
    density0 = float(atmosphere.density(h0))
    coefficients = locked_coefficients(vehicle, case.initial.mach,
                                       virtual_thrust=case.virtual_thrust)
    growth = -speed * math.sin(math.radians(DESCENT_FLIGHT_PATH_DEG)) / \
        atmosphere.scale_height_m
    # alpha' = Q - gamma' with gamma' = L / (m V) at the start (no gravity)
    alpha0 = case.initial.alpha_deg
    alpha_rate0 = case.initial.q_deg_s - coefficients.lift_turn_rate(density0, speed) * alpha0
    trajectory = simulate(vehicle, environment, case, settings.solver)
    at_cm = trajectory["alpha_deg"] + trajectory["q_rate_deg_s"] * \
        coefficients.cm_offset_m / trajectory["speed_m_s"]
    closed = exponential_descent_alpha(coefficients, trajectory.time_s, alpha0, alpha_rate0,
                                       density0, speed, growth)
    return DescentComparison(trajectory, at_cm, closed, growth)


def exponential_descent_rows(settings: ValidationSettings) -> list[ValidationRow]:
    """Constant V through rho = rho0 e^{kt}: the Bessel alpha(t) against the simulation --
    the amplitude ratio and the frequency of the last swing, both measured alike on the
    simulated and on the closed-form series."""
    run = exponential_descent_comparison(settings)
    time_s = run.trajectory.time_s
    sim_ratio, sim_frequency, span = _last_swing(time_s, run.simulated_alpha_deg)
    closed_ratio, closed_frequency, _ = _last_swing(time_s, run.closed_alpha_deg)
    duration = float(time_s[-1])
    label = (f"constant V down {-DESCENT_FLIGHT_PATH_DEG:g} deg through rho0 e^(kt), "
             f"k = {run.density_growth_per_s:.3g}/s, Bessel J0/Y0")
    return [
        _row(f"{label}: amplitude ratio, last to first half swing, {span:.2f} s apart",
             closed_ratio, sim_ratio, DESCENT_RTOL, "DESCENT_RTOL"),
        _row(f"{label}: last swing's frequency [rad/s] (density x"
             f"{math.exp(run.density_growth_per_s * duration):.2f} in {duration:.2f} s)",
             closed_frequency, sim_frequency, DESCENT_RTOL, "DESCENT_RTOL"),
    ]


def _last_swing(time_s, alpha) -> tuple[float, float, float]:
    """(last / first half swing, pi / duration of the last half swing, time between the
    two swings' midpoints) of a series."""
    t_start, t_end, swing = half_swings(time_s, alpha)
    span = 0.5 * (t_start[-1] + t_end[-1] - t_start[0] - t_end[0])
    return (float(swing[-1] / swing[0]), float(math.pi / (t_end[-1] - t_start[-1])),
            float(span))


def validation_table(settings: ValidationSettings | None = None) -> list[ValidationRow]:
    """Every rigid-body comparison: constant V and rho, constant rho, constant V through the
    exponential atmosphere, Mars free flight.

    Returns
    -------
    list of ValidationRow
        (quantity, closed form, simulated, relative difference, tolerance, pass); about
        2 s of simulation in all.
    """
    settings = settings or ValidationSettings()
    return (constant_velocity_rows(settings) + constant_density_rows(settings)
            + exponential_descent_rows(settings) + free_flight_rows(settings))
