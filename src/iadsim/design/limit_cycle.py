"""Limit cycles of an amplitude-dependent pitch damping, predicted from the linearised motion.

At a reference state (the constant-velocity trim, or a frozen point of a flight) each body's
C_mQ(alpha) is replaced by its describing function C_mQ,eff(A_body)
(:func:`iadsim.aero.describing.effective_damping`), with A_body the amplitude of that body's
angle of attack at its moment reference point in the least-damped oscillatory mode, for an
aeroshell amplitude A.  The Jacobian is affine in the two constant C_mQ values (the damping
moment is C_mQ Q d / 2V q S d, and Q = 0 at the reference), so

    J(c_shell, c_iad) = J_0 + c_shell D_shell + c_iad D_iad

comes from three linearisations (:func:`iadsim.analysis.modes.linearise`), and B(A), the
real part of the least-damped oscillatory eigenvalue of J(C_mQ,eff(A)), costs one small
eigenproblem.  Roots of B(A) = 0 are limit cycles (first-order averaging): dB/dA < 0 a
stable one (the amplitude the motion settles at), dB/dA > 0 an unstable one (a threshold
above which the motion grows).  See docs/design.md, "Limit cycles".
"""

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize

from iadsim.aero import optional
from iadsim.aero.describing import ConstantDamping, effective_damping
from iadsim.analysis.modes import linearise
from iadsim.design.affine import require_planar
from iadsim.dynamics import flow_at_c
from iadsim.errors import InputError
from iadsim.simulate import equations_for

BODIES = ("aeroshell", "iad")
#: Fixed-point passes of amplitude ratio -> C_mQ,eff -> mode shape (the ratio moves by
#: < 1e-6 after the second on the paper vehicle; a fixed count keeps B(A) one function).
SHAPE_PASSES = 3
#: Default amplitude scan: aeroshell alpha amplitudes up to this [deg] in this many steps.
DEFAULT_MAX_AMPLITUDE_DEG = 45.0
DEFAULT_SCAN_POINTS = 180
#: Smallest amplitude of the scan [deg] (B(A) there is the linear B to ~1e-9 relative).
MIN_AMPLITUDE_DEG = 1e-3
#: An eigenvalue with |Im| above this fraction of its modulus is oscillatory.
OSCILLATORY_FRACTION = 1e-9


@dataclass(frozen=True)
class DampingAffine:
    """J(c_shell, c_iad) = j_zero + c_shell d_shell + c_iad d_iad at one reference state.

    Attributes
    ----------
    coordinates
        Names of the kept coordinates (:data:`iadsim.modal_coordinates.COORDINATES`).
    j_zero, d_shell, d_iad
        The Jacobian with both C_mQ = 0, and its change per unit C_mQ of each body.
    speed_m_s, mach
        Airspeed and Mach number of the reference.
    reference_x_m
        Moment reference points (x_P) of the two bodies [m].
    label
        Where the reference is ("trim", "t = 12.5 s, Mach 3.9").
    """

    coordinates: tuple
    j_zero: np.ndarray
    d_shell: np.ndarray
    d_iad: np.ndarray
    speed_m_s: float
    mach: float
    reference_x_m: tuple
    label: str = "trim"

    def jacobian(self, cmq_shell: float, cmq_iad: float) -> np.ndarray:
        return self.j_zero + cmq_shell * self.d_shell + cmq_iad * self.d_iad

    def body_ratios(self, vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """|alpha_P| of each body over |alpha| of the aeroshell (at C) in the mode(s)
        ``vectors`` (..., k): alpha_P = alpha - Q x_P / V, alpha' = alpha - Delta theta."""
        index = {name: i for i, name in enumerate(self.coordinates)}

        def part(name, default=None):
            if name in index:
                return vectors[..., index[name]]
            return np.zeros(vectors.shape[:-1]) if default is None else default

        alpha, q_rate = part("alpha_rad"), part("q_rad_s")
        q_iad = part("q_iad_rad_s", q_rate)
        size = np.abs(alpha)
        if np.any(size == 0.0):
            raise InputError("mode", "move the aeroshell's angle of attack (the amplitude "
                             "is the aeroshell's alpha)", "alpha component 0")
        shell = alpha - q_rate * self.reference_x_m[0] / self.speed_m_s
        iad = alpha - part("delta_theta_rad") - q_iad * self.reference_x_m[1] / self.speed_m_s
        return np.abs(shell) / size, np.abs(iad) / size


def _with_constant_damping(vehicle, values):
    bodies = {name: replace(getattr(vehicle, name), aero=ConstantDamping(
        getattr(vehicle, name).aero, value)) for name, value in zip(BODIES, values, strict=True)}
    return replace(vehicle, **bodies)


def damping_affine(vehicle, environment, case, reference_state, label: str = "trim"
                   ) -> DampingAffine:
    """:class:`DampingAffine` of ``vehicle`` (its interface, locked or free) at
    ``reference_state``."""
    require_planar(case)
    y = np.asarray(reference_state, dtype=float)
    if y[2] != 0.0 or y[3] != 0.0:
        raise InputError("reference_state", "have Q = Q' = 0 (the damping moment is then "
                         "linear in C_mQ)", y[2:4].tolist())
    lins = [linearise(equations_for(_with_constant_damping(vehicle, values), environment,
                                    case), y)
            for values in ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0))]
    if len({lin.coordinates for lin in lins}) != 1:
        raise InputError("vehicle", "keep the same coordinates whatever its C_mQ",
                         [lin.coordinates for lin in lins])
    flow = flow_at_c(y, environment.atmosphere)
    return DampingAffine(
        coordinates=lins[0].coordinates, j_zero=lins[0].jacobian,
        d_shell=lins[1].jacobian - lins[0].jacobian, d_iad=lins[2].jacobian - lins[0].jacobian,
        speed_m_s=float(flow.speed_m_s), mach=float(flow.mach),
        reference_x_m=tuple(float(optional.moment_reference_x_m(getattr(vehicle, name).aero))
                            for name in BODIES),
        label=label)


@dataclass(frozen=True)
class AmplitudePoint:
    """The least-damped oscillatory mode at one aeroshell amplitude."""

    amplitude_rad: float
    decay_per_s: float  # B: Re(lambda)
    omega_rad_s: float
    iad_amplitude_rad: float
    effective_cmq: tuple  # (aeroshell, iad) C_mQ,eff


def _least_damped_oscillatory(matrices):
    """(eigenvalue, eigenvector, found) of the least-damped oscillatory mode of each matrix
    of a stack (..., k, k)."""
    values, vectors = np.linalg.eig(matrices)
    oscillatory = values.imag > OSCILLATORY_FRACTION * np.abs(values)
    best = np.argmax(np.where(oscillatory, values.real, -np.inf), axis=-1)
    value = np.take_along_axis(values, best[..., None], axis=-1)[..., 0]
    vector = np.take_along_axis(vectors, best[..., None, None], axis=-1)[..., 0]
    return value, vector, oscillatory.any(axis=-1)


@dataclass(frozen=True)
class DecayCurve:
    """B(A) and what goes with it, at every amplitude of an array (and every Jacobian of a
    stack): arrays of one shape."""

    amplitude_rad: np.ndarray
    decay_per_s: np.ndarray  # NaN where no mode oscillates
    omega_rad_s: np.ndarray
    iad_amplitude_rad: np.ndarray
    cmq_shell: np.ndarray
    cmq_iad: np.ndarray


def decay_curve(affine: DampingAffine, aero: tuple, amplitudes_rad, j_zero=None,
                paired: bool = False) -> DecayCurve:
    """B(A): the least-damped oscillatory mode with each body's C_mQ,eff at its amplitude.

    ``aero``: the two bodies' models (their C_mQ(alpha) at the reference Mach).
    ``j_zero``: a stack (..., k, k) of Jacobians to use instead of ``affine.j_zero`` (the
    interfaces of a map); the result then has shape j_zero.shape[:-2] + amplitudes' shape,
    or, ``paired``, the stack's shape with one amplitude per Jacobian.
    Each body's amplitude follows the mode shape by :data:`SHAPE_PASSES` fixed-point passes.
    """
    j0 = affine.j_zero if j_zero is None else np.asarray(j_zero, dtype=float)
    amplitude = np.asarray(amplitudes_rad, dtype=float)
    batch = j0.shape[:-2]
    if paired:
        if amplitude.shape != batch:
            raise InputError("amplitudes_rad", f"have the stack's shape {batch} (paired)",
                             amplitude.shape)
    else:
        j0 = j0.reshape(batch + (1,) * amplitude.ndim + j0.shape[-2:])
        amplitude = np.broadcast_to(amplitude, batch + amplitude.shape)
    ratios = (np.ones(amplitude.shape), np.ones(amplitude.shape))
    for _ in range(SHAPE_PASSES):
        cmq = [effective_damping(model, ratio * amplitude, affine.mach)
               for model, ratio in zip(aero, ratios, strict=True)]
        value, vector, found = _least_damped_oscillatory(
            j0 + cmq[0][..., None, None] * affine.d_shell
            + cmq[1][..., None, None] * affine.d_iad)
        ratios = affine.body_ratios(np.where(found[..., None], vector, 1.0))
    return DecayCurve(amplitude, np.where(found, value.real, math.nan),
                      np.where(found, value.imag, math.nan),
                      np.where(found, ratios[1] * amplitude, math.nan), cmq[0], cmq[1])


def decay_at(affine: DampingAffine, aero: tuple, amplitude_rad: float) -> AmplitudePoint:
    """:func:`decay_curve` at one amplitude."""
    curve = decay_curve(affine, aero, np.array([amplitude_rad]))
    return AmplitudePoint(float(amplitude_rad), float(curve.decay_per_s[0]),
                          float(curve.omega_rad_s[0]), float(curve.iad_amplitude_rad[0]),
                          (float(curve.cmq_shell[0]), float(curve.cmq_iad[0])))


@dataclass(frozen=True)
class LimitCycle:
    """A root of B(A) = 0."""

    amplitude_rad: float
    stable: bool
    omega_rad_s: float
    iad_amplitude_rad: float
    effective_cmq: tuple
    slope_per_s_per_rad: float  # dB/dA at the root

    def as_dict(self) -> dict:
        return {"amplitude_deg": math.degrees(self.amplitude_rad), "stable": self.stable,
                "frequency_rad_s": self.omega_rad_s,
                "iad_amplitude_deg": math.degrees(self.iad_amplitude_rad),
                "effective_cmq": dict(zip(BODIES, self.effective_cmq, strict=True)),
                "decay_slope_per_s_per_deg": self.slope_per_s_per_rad * math.pi / 180.0}


@dataclass(frozen=True)
class LimitCycleAnswer:
    """Every limit cycle of one reference in the amplitude scan, and B(A) on the scan."""

    label: str
    mach: float
    cycles: list
    linear_decay_per_s: float
    scan: list  # AmplitudePoint, in increasing amplitude
    max_amplitude_rad: float

    @property
    def _linear_text(self) -> str:
        if math.isfinite(self.linear_decay_per_s):
            return f"B(0) = {self.linear_decay_per_s:.4g} 1/s"
        return "no oscillatory mode at small amplitude"

    @property
    def message(self) -> str:
        if not self.cycles:
            if not math.isfinite(self.linear_decay_per_s):
                return (f"no limit cycle up to {math.degrees(self.max_amplitude_rad):g} deg at "
                        f"{self.label} ({self._linear_text})")
            sign = "grows" if self.linear_decay_per_s > 0.0 else "decays"
            return (f"no limit cycle up to {math.degrees(self.max_amplitude_rad):g} deg at "
                    f"{self.label}: the least-damped mode {sign} at every amplitude "
                    f"({self._linear_text})")
        parts = [f"{'stable' if c.stable else 'unstable'} limit cycle at "
                 f"{math.degrees(c.amplitude_rad):.4g} deg" for c in self.cycles]
        return f"{'; '.join(parts)} at {self.label} ({self._linear_text})"

    def as_dict(self) -> dict:
        return {"query": "limit-cycle", "reference": self.label, "mach": self.mach,
                "limit_cycles": [c.as_dict() for c in self.cycles],
                "linear_decay_per_s": self.linear_decay_per_s,
                "max_amplitude_deg": math.degrees(self.max_amplitude_rad),
                "message": self.message}


def limit_cycles(affine: DampingAffine, aero: tuple,
                 max_amplitude_deg: float = DEFAULT_MAX_AMPLITUDE_DEG,
                 points: int = DEFAULT_SCAN_POINTS) -> LimitCycleAnswer:
    """Roots of B(A) = 0 for aeroshell amplitudes up to ``max_amplitude_deg``.

    A scan of ``points`` amplitudes brackets each sign change, Brent's method refines it
    (to 1e-12 rad, which rounding meets: A is ~0.1 rad, its ulp 1e-17), and the sign of
    dB/dA (central difference, 1e-6 rad) says whether the cycle is stable.
    """
    if not 0.0 < max_amplitude_deg <= 90.0:
        raise InputError("max_amplitude_deg", "be in (0, 90]", max_amplitude_deg)
    if points < 2:
        raise InputError("points", "be >= 2", points)
    amplitudes = np.radians(np.linspace(MIN_AMPLITUDE_DEG, max_amplitude_deg, points))
    curve = decay_curve(affine, aero, amplitudes)
    scan = [AmplitudePoint(float(a), float(b), float(w), float(i), (float(cs), float(ci)))
            for a, b, w, i, cs, ci in zip(curve.amplitude_rad, curve.decay_per_s,
                                          curve.omega_rad_s, curve.iad_amplitude_rad,
                                          curve.cmq_shell, curve.cmq_iad, strict=True)]

    def decay(a):
        return decay_at(affine, aero, a).decay_per_s

    cycles = []
    for left, right in zip(scan, scan[1:], strict=False):
        b_left, b_right = left.decay_per_s, right.decay_per_s
        if not (math.isfinite(b_left) and math.isfinite(b_right)) or (b_left > 0) == (
                b_right > 0):
            continue
        root = optimize.brentq(decay, left.amplitude_rad, right.amplitude_rad, xtol=1e-12)
        step = 1e-6
        slope = (decay(root + step) - decay(root - step)) / (2.0 * step)
        at = decay_at(affine, aero, root)
        cycles.append(LimitCycle(root, slope < 0.0, at.omega_rad_s, at.iad_amplitude_rad,
                                 at.effective_cmq, slope))
    return LimitCycleAnswer(affine.label, affine.mach, cycles, scan[0].decay_per_s, scan,
                            float(amplitudes[-1]))


def aero_of(vehicle) -> tuple:
    """The two bodies' aerodynamic models, in :data:`BODIES` order."""
    return tuple(getattr(vehicle, name).aero for name in BODIES)
