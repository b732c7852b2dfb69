"""The rigid-body validation table (paper Sec. III.A): the closed forms of
:mod:`iadsim.analysis.rigid_body` against simulated locked-hinge (and one stiff-hinge) runs.

Each row compares one closed-form quantity with the same quantity measured on a simulated
trajectory, with a named relative tolerance (docs/analysis.md, "Rigid-body validation").
"""

import math
from dataclasses import dataclass, replace

import numpy as np

from iadsim import checks, presets
from iadsim.aero.linear import CMQ_SETTINGS
from iadsim.analysis.fit import fit_decay
from iadsim.analysis.rigid_body import (
    constant_density_amplitude_ratio,
    constant_velocity_decay,
    exponential_descent_alpha,
    half_swings,
    locked_coefficients,
    slowly_varying_amplitude_ratio,
)
from iadsim.case import Case
from iadsim.environment import Environment
from iadsim.simulate import simulate
from iadsim.solver_options import SolverOptions
from iadsim.vehicle import Vehicle

#: Tolerances of the validation table (relative differences).
DECAY_CONSTANT_RTOL = 0.01  # constant V and rho: B = -f1/2
AMPLITUDE_RATIO_RTOL = 0.01  # the validation's aim: within 1 % of the amplitude ratio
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
    fitted_omega = fit.omega_long_rad_s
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
