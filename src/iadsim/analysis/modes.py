"""Linearised stability: Jacobian of the equations of motion at a trim, and its modes.

The vector field is the simulation's own (:func:`iadsim.dynamics.equations_for`), so the
virtual-thrust and gravity switches of the case are honoured and no equation is written
twice.  The Jacobian is taken by central differences in a reduced set of coordinates:

====================  =====================================================================
coordinate            kept when
====================  =====================================================================
V, alpha, Q           always (airspeed and angle of attack of C instead of u, w)
Q', Delta theta       the hinge is free (a locked hinge has Q' = Q, Delta theta = 0)
theta (common pitch)  something depends on it: gravity (rotating both bodies together
                      changes only the direction of the weight in body axes), or dh/dt
                      when h is kept (the path angle changes the altitude)
h                     something depends on it: density or speed of sound varying with h
X (downrange)         never: nothing depends on it
====================  =====================================================================

A coordinate on which no kept derivative depends (zero Jacobian column) is ignorable: its
zero eigenvalue is not a mode and it is dropped (iteratively: dropping h also drops theta
when only dh/dt depended on theta).  See docs/analysis.md.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from iadsim import checks, modal_coordinates
from iadsim.case import Case
from iadsim.constants import DEG
from iadsim.dynamics import equations_for
from iadsim.environment import Environment
from iadsim.errors import InputError
from iadsim.modal_coordinates import COORDINATES, HINGE_COORDINATES
from iadsim.trajectory import Trajectory
from iadsim.vehicle import Vehicle

#: Parts of an eigenvalue below this fraction of the largest |eigenvalue| (at least 1) are
#: round-off and set to zero (the speed mode of the constant-velocity case is exactly
#: neutral: the thrust holds any speed); a pair's member with Im < -ROUND_OFF x scale is
#: its conjugate, dropped.  One threshold for the finite-difference and the AD Jacobians.
ROUND_OFF = 1e-10

MODE_KINDS = ("aeroshell-pitch", "relative", "heave", "speed", "path")

#: Relative finite-difference step (times the coordinate's scale: V for the speed, V/d for
#: rates, 1 rad for angles, 10 km for altitude).  Central differences: truncation error
#: ~ step^2 ~ 1e-12, round-off ~ eps / step ~ 1e-10 of each Jacobian entry.
RELATIVE_STEP = 1e-6
ALTITUDE_SCALE_M = 1.0e4


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of the linearised motion (a conjugate pair reported once).

    Attributes
    ----------
    eigenvalue
        lambda [1/s] (the member of a pair with positive imaginary part).
    decay_per_s
        Re lambda: positive = growing (the paper's sign of B).
    omega_rad_s
        |Im lambda| (0 for an aperiodic mode).
    kind
        One of :data:`MODE_KINDS` (see :func:`classify_shape`).
    description
        Short words on the mode shape.
    shape
        Magnitudes of the eigenvector in comparable units: speed (dV/V), alpha, aeroshell
        pitch, IAD pitch, hinge angle [rad per unit mode], each divided by the largest.
    """

    eigenvalue: complex
    decay_per_s: float
    omega_rad_s: float
    kind: str
    description: str
    shape: dict = field(default_factory=dict, compare=False)

    @property
    def damping_ratio(self) -> float:
        """-Re lambda / |lambda| (NaN for lambda = 0)."""
        size = abs(self.eigenvalue)
        return -self.eigenvalue.real / size if size > 0 else math.nan

    @property
    def oscillatory(self) -> bool:
        return self.omega_rad_s > 0.0

    def as_dict(self) -> dict:
        return {
            "decay_per_s": self.decay_per_s,
            "omega_rad_s": self.omega_rad_s,
            "kind": self.kind,
            "description": self.description,
            "eigenvalue_real": self.eigenvalue.real,
            "eigenvalue_imag": self.eigenvalue.imag,
            "damping_ratio": None if math.isnan(self.damping_ratio) else self.damping_ratio,
            "shape": dict(self.shape),
        }


@dataclass(frozen=True)
class Linearisation:
    """Jacobian of the reduced coordinates at a reference state.

    Attributes
    ----------
    coordinates
        Names (from :data:`COORDINATES`) of the kept coordinates.
    jacobian
        d(dz/dt)/dz at the reference, SI units.
    reference_state
        The full 8-component state (:data:`iadsim.dynamics.STATE_NAMES`) linearised about.
    equilibrium
        Whether the reference is a trim (dz/dt = 0 there, to round-off); False for the
        frozen points of a decelerating flight.
    """

    coordinates: tuple
    jacobian: np.ndarray
    reference_state: np.ndarray
    equilibrium: bool

    def eigen(self) -> tuple[np.ndarray, np.ndarray]:
        return np.linalg.eig(self.jacobian)


# ----------------------------------------------------------------------------- Jacobian


def _scales(coordinates, speed_m_s: float, length_m: float) -> np.ndarray:
    """Natural size of each coordinate (finite-difference steps are RELATIVE_STEP of it)."""
    scale = {"speed_m_s": speed_m_s, "alpha_rad": 1.0, "q_rad_s": speed_m_s / length_m,
             "q_iad_rad_s": speed_m_s / length_m, "delta_theta_rad": 1.0, "theta_rad": 1.0,
             "altitude_m": ALTITUDE_SCALE_M}
    return np.array([scale[name] for name in coordinates])


def linearise(eom, reference_state) -> Linearisation:
    """Central-difference Jacobian of ``eom`` at ``reference_state`` (8 components).

    The coordinates are :mod:`iadsim.modal_coordinates`' (airspeed and angle of attack,
    not the body-axis u, w; the pitch rates and angles; altitude).  Starts from every
    candidate coordinate and drops the ignorable ones (a zero column), repeating until none
    is left to drop.
    """
    y_ref = np.asarray(reference_state, dtype=float)
    if y_ref.shape != (8,) or not np.all(np.isfinite(y_ref)):
        raise InputError("reference_state", "be 8 finite numbers (STATE_NAMES order)",
                         reference_state)
    speed = float(math.hypot(y_ref[0], y_ref[1]))
    if speed <= 0.0:
        raise InputError("reference_state", "have a non-zero airspeed", speed)
    rigid = eom.vehicle.rigid
    candidates = tuple(name for name in COORDINATES
                       if not (rigid and name in HINGE_COORDINATES))
    scales = _scales(candidates, speed, eom.vehicle.aeroshell.reference_length_m)
    index = [COORDINATES.index(name) for name in candidates]
    z_all = modal_coordinates.from_state(y_ref)
    z_ref = z_all[index]

    # Every point of the differences, and the reference, in one call of the equations (a
    # batch of states along the last axis): column j +step_j, column n + j -step_j along
    # coordinate j, the last column the reference.  The same numbers as one call per point,
    # bit for bit, in about a tenth of the time.
    count = len(candidates)
    steps = RELATIVE_STEP * scales
    offsets = np.diag(steps)
    points = np.concatenate([z_ref[:, None] + offsets, z_ref[:, None] - offsets,
                             z_ref[:, None]], axis=1)
    full = np.repeat(z_all[:, None], points.shape[1], axis=1)
    full[index] = points
    y = modal_coordinates.to_state(full, y_ref, rigid)
    rates = modal_coordinates.rates(y, eom(0.0, y))[index]
    jacobian = (rates[:, :count] - rates[:, count:2 * count]) / (2.0 * steps)
    keep = list(range(count))
    while True:
        ignorable = [j for j in keep if all(jacobian[i, j] == 0.0 for i in keep)]
        if not ignorable:
            break
        keep = [j for j in keep if j not in ignorable]
    reduced = jacobian[np.ix_(keep, keep)]
    drift = np.abs(rates[keep, -1]) / scales[keep]
    equilibrium = bool(drift.max() <= 1e-9 * max(np.abs(reduced).max(), 1.0))
    return Linearisation(coordinates=tuple(candidates[j] for j in keep), jacobian=reduced,
                         reference_state=y_ref, equilibrium=equilibrium)


# ----------------------------------------------------------------------------- modes


def classify_shape(eigenvalue: complex, vector: np.ndarray, coordinates, speed_m_s: float):
    """(kind, description, shape) of one eigenvector.

    Notes
    -----
    The eigenvector is put in angle-like units: dV/V, alpha, aeroshell pitch angle
    Q/lambda, IAD pitch angle Q'/lambda, hinge angle Delta theta, common pitch theta, and
    altitude over 10 km; "path" is the larger of the flight-path angle theta - alpha and
    the altitude term.  Then, in order:

    - ``speed``: dV/V is the largest component;
    - ``path``: flight-path angle or altitude dominates (gravity and altitude couplings of
      a decelerating flight);
    - ``relative``: the IAD pitches more than the aeroshell (the IAD swinging about C
      against the heavy aeroshell: the hinge mode, or at low kappa-hat the IAD's own
      aerodynamic pitch mode);
    - ``heave``: alpha exceeds twice the larger pitch angle (plunging without pitching);
    - ``aeroshell-pitch``: otherwise (the aeroshell pitches at least as much as the IAD).
    """
    value = dict(zip(coordinates, vector, strict=True))
    lam = eigenvalue if abs(eigenvalue) > 1e-12 else 1e-12
    q_iad = value.get("q_iad_rad_s", value["q_rad_s"])
    parts = {
        "speed": abs(value["speed_m_s"]) / speed_m_s,
        "alpha": abs(value["alpha_rad"]),
        "pitch": abs(value["q_rad_s"] / lam),
        "iad_pitch": abs(q_iad / lam),
        "hinge": abs(value.get("delta_theta_rad", 0.0)),
        # flight-path angle gamma = theta - alpha, and altitude over 10 km
        "path": max(abs(value["theta_rad"] - value["alpha_rad"])
                    if "theta_rad" in value else 0.0,
                    abs(value.get("altitude_m", 0.0)) / ALTITUDE_SCALE_M),
    }
    largest = max(parts.values()) or 1.0
    shape = {key: float(v / largest) for key, v in parts.items()}
    pitch = max(parts["pitch"], parts["iad_pitch"])
    if parts["speed"] == largest:
        kind = "speed"
        text = "speed change of the pair" + (
            "; neutral (the virtual thrust holds any speed)" if eigenvalue == 0 else "")
    elif parts["path"] == largest:
        kind = "path"
        text = "altitude / flight-path drift"
    elif parts["iad_pitch"] > parts["pitch"]:
        kind = "relative"
        text = (f"IAD pitching about the hinge C; aeroshell pitch "
                f"{parts['pitch'] / parts['iad_pitch']:.2g} of the IAD's")
    elif parts["alpha"] > 2.0 * pitch:
        kind = "heave"
        text = f"plunge: alpha {parts['alpha'] / max(pitch, 1e-300):.2g} x the pitch angle"
    else:
        kind = "aeroshell-pitch"
        ratio = parts["iad_pitch"] / parts["pitch"] if parts["pitch"] > 0 else math.nan
        text = (f"aeroshell pitch oscillation, IAD pitch {ratio:.2g} of the aeroshell's, "
                f"hinge angle {parts['hinge'] / max(parts['pitch'], 1e-300):.2g}")
    if eigenvalue.imag == 0.0:
        text += " (aperiodic)"
    return kind, text, shape


def mode_eigenvalues(values) -> tuple[np.ndarray, np.ndarray]:
    """(indices, eigenvalues) of the eigenvalues that are modes: conjugate pairs once (the
    member with Im >= 0), parts below :data:`ROUND_OFF` of the scale set to zero."""
    values = np.asarray(values, dtype=complex)
    scale = max(float(np.max(np.abs(values))), 1.0)
    index = np.flatnonzero(values.imag >= -ROUND_OFF * scale)
    kept = values[index]
    real = np.where(np.abs(kept.real) <= ROUND_OFF * scale, 0.0, kept.real)
    imag = np.where(np.abs(kept.imag) <= ROUND_OFF * scale, 0.0, kept.imag)
    return index, real + 1j * imag


def modes_of(linearisation: Linearisation) -> list[Mode]:
    """Modes of a linearisation, conjugate pairs once, sorted by frequency then decay."""
    values, vectors = linearisation.eigen()
    y_ref = linearisation.reference_state
    speed = float(math.hypot(y_ref[0], y_ref[1]))
    modes = []
    for index, value in zip(*mode_eigenvalues(values), strict=True):
        eigenvalue = complex(value)
        kind, text, shape = classify_shape(eigenvalue, vectors[:, index],
                                           linearisation.coordinates, speed)
        modes.append(Mode(eigenvalue=eigenvalue, decay_per_s=float(eigenvalue.real),
                          omega_rad_s=abs(float(eigenvalue.imag)), kind=kind,
                          description=text, shape=shape))
    return sorted(modes, key=lambda mode: (mode.omega_rad_s, mode.decay_per_s))


def trim_state(environment: Environment, case: Case) -> np.ndarray:
    """Constant-velocity trim: alpha = 0, Q = Q' = 0, Delta theta = 0, u = V0, w = 0.

    theta = theta' = the case's initial flight-path angle (theta0 - alpha0), so the trim
    flies the initial path; altitude h0, downrange 0.
    """
    h0 = case.initial.altitude_m
    speed = case.initial.mach * float(environment.atmosphere.speed_of_sound(h0))
    path = (case.initial.theta_deg - case.initial.alpha_deg) * DEG
    return np.array([speed, 0.0, 0.0, 0.0, path, path, h0, 0.0])


def linear_modes(vehicle: Vehicle, environment: Environment, case: Case) -> list[Mode]:
    """Modes of the linearised motion at the case's constant-velocity trim.

    Parameters
    ----------
    vehicle, environment, case
        As for :func:`iadsim.simulate`; the case's gravity and virtual-thrust switches apply.

    Returns
    -------
    list of Mode
        Conjugate pairs once, ignorable coordinates dropped.  For the paper's
        constant-velocity case (thrust on, gravity off, constant density) the reference is
        an exact trim; otherwise (e.g. free flight) it is a "frozen" point of a flight that
        is not in equilibrium (drag decelerates it), see :func:`frozen_modes_along`.
    """
    eom = equations_for(vehicle, environment, case)
    return modes_of(linearise(eom, trim_state(environment, case)))


@dataclass(frozen=True)
class FrozenModes:
    """Modes of the frozen linearisation at one point of a trajectory."""

    time_s: float
    mach: float
    altitude_m: float
    speed_m_s: float
    modes: list

    def pitch_mode(self) -> Mode | None:
        """The aeroshell-pitch mode (the oscillatory one of lowest frequency if several)."""
        found = [m for m in self.modes if m.kind == "aeroshell-pitch" and m.oscillatory]
        return found[0] if found else None


def frozen_modes_along(trajectory: Trajectory, vehicle: Vehicle, environment: Environment,
                       case: Case, every_s: float = 0.5) -> list[FrozenModes]:
    """Frozen-coefficient modes along a (free-flight) trajectory, one set every ``every_s``.

    At each chosen sample the flight condition (speed, altitude, flight-path angle
    gamma = theta - alpha) is frozen and the motion linearised about alpha = 0, Q = Q' = 0,
    Delta theta = 0, theta = theta' = gamma, u = V.

    Notes
    -----
    Frozen eigenvalues give the local frequency and the local damping (-f1/2 for a rigid
    pair) of the pitch mode.  They miss what comes from the coefficients changing in time:
    the (q0 / q)^(1/4) factor of the slowly-varying amplitude (docs/theory.md D8), the growth
    from the falling dynamic pressure; :func:`frozen_envelope` puts it back.  A fitted
    eq-28 B of a free flight is therefore not any one frozen Re lambda; see
    docs/analysis.md.
    """
    checks.positive("every_s", every_s)
    if not trajectory.time_s.size:
        raise InputError("trajectory", "hold samples (a failed run has none)",
                         trajectory.message)
    eom = equations_for(vehicle, environment, case)
    times = trajectory.time_s
    results = []
    for index in every_indices(times, every_s):
        y = trajectory.states[:, index]
        speed = float(math.hypot(y[0], y[1]))
        path = float(y[4] - math.atan2(y[1], y[0]))
        reference = np.array([speed, 0.0, 0.0, 0.0, path, path, y[6], y[7]])
        modes = modes_of(linearise(eom, reference))
        results.append(FrozenModes(time_s=float(times[index]),
                                   mach=float(trajectory.derived["mach"][index]),
                                   altitude_m=float(y[6]), speed_m_s=speed, modes=modes))
    return results


def every_indices(times, every_s: float) -> list[int]:
    """Indices of the samples at least ``every_s`` apart, from the first one."""
    chosen, next_time = [], times[0]
    for index, time in enumerate(times):
        if time >= next_time - 1e-12:
            chosen.append(index)
            next_time = time + every_s
    return chosen


def frozen_envelope(points: list[FrozenModes], trajectory: Trajectory
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude of the aeroshell pitch mode predicted from frozen modes, A(t) / A(t0).

    A(t) / A(t0) = (q0 / q)^(1/4) exp(int Re lambda_pitch dt): the frozen decay rates plus
    the slowly-varying-amplitude factor they miss (docs/theory.md D8); the integral is
    trapezoidal over the frozen points, q is the trajectory's dynamic pressure there.

    Returns
    -------
    (times [s], ratios) at the frozen points.
    """
    pitch = [point.pitch_mode() for point in points]
    if len(points) < 2 or any(mode is None for mode in pitch):
        raise InputError("points", "be at least two frozen points, each with an oscillatory "
                         "aeroshell-pitch mode", [p.time_s for p in points])
    time = np.array([point.time_s for point in points])
    decay = np.array([mode.decay_per_s for mode in pitch])
    q = np.interp(time, trajectory.time_s, trajectory.derived["dynamic_pressure_pa"])
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (decay[1:] + decay[:-1])
                                                * np.diff(time))))
    return time, (q[0] / q) ** 0.25 * np.exp(integral)


def matching_mode(modes, omega_rad_s: float) -> Mode:
    """The oscillatory mode whose frequency is nearest ``omega_rad_s`` (a fitted omega).

    Raises
    ------
    InputError
        When ``omega_rad_s`` is not a finite non-negative number or no mode oscillates.
    """
    checks.non_negative("omega_rad_s", omega_rad_s)
    oscillating = [mode for mode in modes if mode.oscillatory]
    if not oscillating:
        raise InputError("modes", "contain an oscillatory mode", [m.kind for m in modes])
    return min(oscillating, key=lambda mode: abs(mode.omega_rad_s - omega_rad_s))


# ----------------------------------------------------------------------------- fit vs modes

#: Agreement of a fitted B with the eigenvalue (issue: 2 %, or 2e-3 1/s where |B| is tiny).
B_RELATIVE_TOLERANCE = 0.02
B_ABSOLUTE_TOLERANCE_PER_S = 2e-3
#: The fitted frequency must be within this fraction of the matched mode's frequency.
OMEGA_RELATIVE_TOLERANCE = 0.05


@dataclass(frozen=True)
class FitModeComparison:
    """A fitted long-period B against the eigenvalue of the matching mode."""

    fit_b_per_s: float
    fit_omega_rad_s: float
    mode: Mode | None
    difference_per_s: float
    relative_difference: float
    agree: bool
    reason: str

    def as_dict(self) -> dict:
        def clean(x):
            return None if isinstance(x, float) and not math.isfinite(x) else x
        return {"fit_b_per_s": clean(self.fit_b_per_s),
                "fit_omega_rad_s": clean(self.fit_omega_rad_s),
                "mode": self.mode.as_dict() if self.mode else None,
                "difference_per_s": clean(self.difference_per_s),
                "relative_difference": clean(self.relative_difference),
                "agree": self.agree, "reason": self.reason}


def compare_fit(fit, modes, *, relative_tolerance: float = B_RELATIVE_TOLERANCE,
                absolute_tolerance_per_s: float = B_ABSOLUTE_TOLERANCE_PER_S
                ) -> FitModeComparison:
    """Compare ``fit.b_long_per_s`` with Re lambda of the mode matching the fitted omega.

    Agreement: |B_fit - Re lambda| <= max(relative_tolerance |Re lambda|,
    absolute_tolerance_per_s) and the frequencies within ``OMEGA_RELATIVE_TOLERANCE``.
    When they do not agree the reason says which test failed and the likely cause.
    """
    nan = math.nan
    omega = fit.omega_long_rad_s
    if not fit.accepted:
        return FitModeComparison(fit.b_long_per_s, omega, None, nan, nan, False,
                                 f"fit not accepted: {fit.reason}")
    mode = matching_mode(modes, omega)
    difference = fit.b_long_per_s - mode.decay_per_s
    relative = abs(difference) / abs(mode.decay_per_s) if mode.decay_per_s else math.inf
    omega_error = abs(omega - mode.omega_rad_s) / mode.omega_rad_s
    allowed = max(relative_tolerance * abs(mode.decay_per_s), absolute_tolerance_per_s)
    if omega_error > OMEGA_RELATIVE_TOLERANCE:
        reason = (f"no mode near the fitted omega {omega:.4g} rad/s (nearest {mode.kind} at "
                  f"{mode.omega_rad_s:.4g}): the fitted motion is not a linear mode "
                  "(large amplitude, or a beat of modes the fit merged)")
    elif abs(difference) > allowed:
        reason = (f"B differs by {difference:+.3g} 1/s (allowed {allowed:.3g}): non-linear "
                  "amplitude dependence (C_A cos^2 alpha, atan2), a record too short to "
                  "separate close modes, or a reference that is not a trim (free flight)")
    else:
        reason = ""
    return FitModeComparison(fit.b_long_per_s, omega, mode, difference, relative,
                             reason == "", reason)

