"""The paper's two-mode fit of the aeroshell angle of attack (eq 28, docs/theory.md D7).

alpha(t) = A1 e^{B1 t} cos(w1 t + phi1) + A2 e^{B2 t} cos(w2 t + phi2)

The fit needs no hand-made starting point: a matrix-pencil estimate of the signal's poles
gives the initial B, w of the two most energetic modes, and a nonlinear least-squares
refinement (MINPACK Levenberg-Marquardt, ``lmder`` through ``scipy.optimize.leastsq``)
fits the samples themselves.  See docs/analysis.md for the choices (no mean removal,
which mode is "the long-period one", when a fit counts).
"""

import math
from dataclasses import asdict, dataclass

import numpy as np

from iadsim import checks
from iadsim.analysis.fit_pencil import (
    ABSENT_MODE_ENERGY,
    MAX_PENCIL_COLUMNS,
    MAX_PENCIL_POLES,
    NOISE_PLATEAU_FACTOR,
    SINGULAR_FLOOR,
    UNIFORM_STEP_RTOL,
    PencilMode,
    degenerate,
    distinct,
    modes_from_poles,
    pencil_poles,
    uniform_grid,
)
from iadsim.analysis.fit_refinement import (
    MAX_EVALUATIONS,
    MAX_GROWTH,
    MIN_EXPONENT,
    TOLERANCE,
    Samples,
    least_squares,
    refinement_stop,
    start_vector,
)

#: The paper's acceptance rule: R^2 in excess of 0.99 (Sec. III.B).
PAPER_R2_THRESHOLD = 0.99

#: Fewest samples a fit is attempted on (8 parameters need clearly more than 8 points).
MIN_SAMPLES = 24

#: How many distinct pencil modes (strongest first) are tried as the second mode.
SECOND_MODE_TRIES = 3

#: A mode completing less than half a cycle while it is visible is not an oscillation: it
#: cannot be "the longer-period motion" whose B the paper reads (it is a drift, offset or
#: fast aperiodic transient).
MIN_HALF_CYCLES = 1.0

#: A decaying mode is visible until it has fallen by this factor (to 1 % of its start):
#: a fitted pole at omega = 0.87 rad/s with B = -43 1/s (an overdamped hinge transient, gone
#: in 0.1 s) is not a slow oscillation, though 0.87 rad/s x 5 s exceeds half a cycle.
VISIBLE_DECAY_FACTOR = 100.0

#: Two modes are distinct only if their frequencies lie at least this fraction of the
#: record's frequency resolution 2 pi / T apart (two aperiodic modes: their decay rates).
#: A second pencil pole at the same frequency is the signature of a non-linear term (the
#: cubic term of C_A cos^2 alpha decays like e^{3Bt}), which eq (28) cannot represent:
#: fitting it as a second mode splits one motion into two ill-conditioned halves.
DISTINCT_MODE_FRACTION = 0.25


@dataclass(frozen=True)
class FitResult:
    """Result of :func:`fit_decay`; NaN where a quantity does not exist.

    Attributes
    ----------
    b1_per_s, omega1_rad_s, a1, phi1
        Decay constant [1/s] (positive = growing, the paper's sign), angular frequency
        [rad/s], amplitude [deg] and phase [rad] of mode 1, the lower-frequency mode.
    b2_per_s, omega2_rad_s, a2, phi2
        The same for mode 2 (NaN for a one-mode fit).
    b_long_per_s
        B of the lower-frequency *oscillatory* mode: the paper's stability measure.
    r2
        Coefficient of determination of the fit over all samples.
    accepted
        Whether the fit counts: R^2 above the threshold and an oscillatory mode found.
    reason
        Why it does not count ("" when accepted).
    n_modes
        Number of fitted modes (0 when no fit was possible, 1 or 2).
    offset_deg
        Fitted constant term [deg] (0 unless ``fit_decay(..., offset=True)``).
    rmse_deg
        Root-mean-square residual [deg].
    refinement
        How the chosen refinement ended where it did not converge by MINPACK's tests ("":
        it did; :func:`refinement_stop`).  A fit that ran out of evaluations keeps the
        paper's acceptance by R^2, and says so here.
    """

    b1_per_s: float
    omega1_rad_s: float
    a1: float
    phi1: float
    b2_per_s: float
    omega2_rad_s: float
    a2: float
    phi2: float
    b_long_per_s: float
    r2: float
    accepted: bool
    reason: str
    n_modes: int
    offset_deg: float = 0.0
    rmse_deg: float = math.nan
    refinement: str = ""

    @property
    def omega_long_rad_s(self) -> float:
        """The fitted frequency of the mode ``b_long_per_s`` belongs to (NaN if none)."""
        for b, omega in ((self.b1_per_s, self.omega1_rad_s), (self.b2_per_s, self.omega2_rad_s)):
            if b == self.b_long_per_s:
                return omega
        return math.nan

    def as_dict(self) -> dict:
        """JSON-ready dict (the CLI keys first); NaN becomes None."""
        values = asdict(self)
        keys = ("b1_per_s", "omega1_rad_s", "b2_per_s", "omega2_rad_s", "b_long_per_s", "r2",
                "accepted", "reason")
        ordered = {key: values.pop(key) for key in keys}
        ordered.update(values)
        return {key: (None if isinstance(value, float) and not math.isfinite(value) else value)
                for key, value in ordered.items()}

    def model(self, time_s) -> np.ndarray:
        """Evaluate the fitted eq (28) (plus offset) at ``time_s`` [deg]."""
        time = np.asarray(time_s, dtype=float)
        total = np.full_like(time, self.offset_deg if math.isfinite(self.offset_deg) else 0.0)
        for a, b, omega, phi in ((self.a1, self.b1_per_s, self.omega1_rad_s, self.phi1),
                                 (self.a2, self.b2_per_s, self.omega2_rad_s, self.phi2)):
            if math.isfinite(a):
                total += a * np.exp(b * time) * np.cos(omega * time + phi)
        return total


def _rejected(reason: str, r2: float = math.nan) -> FitResult:
    nan = math.nan
    return FitResult(nan, nan, nan, nan, nan, nan, nan, nan, nan, r2, False, reason, 0)



# ----------------------------------------------------------------------------- public


def fit_decay(time_s, alpha_deg, *, r2_threshold: float = PAPER_R2_THRESHOLD,
              offset: bool = False) -> FitResult:
    """Fit eq (28) to an angle-of-attack history and report the long-period decay constant.

    Parameters
    ----------
    time_s
        Sample times [s], strictly increasing (uniform or nearly so; a simulation's
        appended stopping point is fine).
    alpha_deg
        Aeroshell angle of attack [deg] at those times.
    r2_threshold
        A fit is accepted only with R^2 strictly above this (paper: 0.99).
    offset
        Also fit a constant term.  Off by default: the constant-velocity trim of the
        axisymmetric vehicle is alpha = 0, and subtracting the sample mean instead would
        bias B (a decaying oscillation has a non-zero mean over a finite record).  A real
        offset or drift is otherwise picked up as an aperiodic (w = 0) mode.

    Returns
    -------
    FitResult
        Never raises for a bad signal: a short, flat, non-finite or non-monotonic-time
        record, a failed optimisation or R^2 at or below the threshold give
        ``accepted=False`` with the reason.

    Notes
    -----
    1. Matrix pencil (:func:`pencil_poles`) on the samples (linearly resampled to a uniform
       grid only if the time step varies) gives poles and residues; conjugate pairs are
       merged into real modes and ranked by their energy over the record.
    2. The strongest mode and a second one (3.) are refined by Levenberg-Marquardt on all
       samples, each mode as
       e^{Bt}(c cos wt + s sin wt) (linear in c, s, so no phase wrapping); A = hypot(c, s),
       phi = atan2(-s, c).  Real (aperiodic) pencil poles are fitted with w fixed at 0.
    3. The second mode is the best (least residual) of up to ``SECOND_MODE_TRIES`` pencil
       modes distinct from the first (``DISTINCT_MODE_FRACTION``).  One mode only when no
       distinct second mode carries ``ABSENT_MODE_ENERGY`` of the energy, or when every
       two-mode refinement collapses onto one pole or leaves a mode negligible.
    4. Mode 1 is the lower-frequency mode; ``b_long_per_s`` is B of the lower-frequency mode
       among those completing at least half a cycle while visible -- over the record, or
       until a decaying mode has fallen ``VISIBLE_DECAY_FACTOR``-fold (an aperiodic or
       overdamped component is not "the longer period motion" of Sec. III.B).
    """
    checks.in_range("r2_threshold", r2_threshold, 0.0, 1.0)
    prepared = prepare(time_s, alpha_deg, offset)
    if isinstance(prepared, FitResult):
        return prepared
    samples = Samples(prepared.time)

    def refine(guess):
        try:
            return least_squares(prepared.time, prepared.signal, guess, prepared.constant,
                                  samples)
        except (ValueError, np.linalg.LinAlgError):
            return None

    return finish(prepared, choose(prepared, refine), r2_threshold)


@dataclass(frozen=True)
class Prepared:
    """A record ready for the refinement: local time from 0, alpha / max|alpha|, the
    pencil's guesses (``guesses``, in the order they are tried) and what the result needs."""

    time: np.ndarray
    signal: np.ndarray
    scale: float
    t0: float
    resolution: float
    constant: float | None
    guesses: list
    nyquist_rad_s: float

    @property
    def duration(self) -> float:
        return float(self.time[-1])


def prepare(time_s, alpha_deg, offset: bool = False) -> Prepared | FitResult:
    """Steps 1 and 3 of :func:`fit_decay` (the checks, the pencil, the guesses); a rejected
    :class:`FitResult` when the record cannot be fitted."""
    problem, time, signal = _checked_signal(time_s, alpha_deg)
    if problem:
        return _rejected(problem)
    # Work on alpha / max|alpha| from t = 0: scale-free and well conditioned.
    scale = float(np.max(np.abs(signal)))
    unit = signal / scale
    t0 = float(time[0])
    local = time - t0
    duration = float(local[-1])
    resolution = DISTINCT_MODE_FRACTION * 2.0 * math.pi / duration
    step, uniform = uniform_grid(local, unit)
    try:
        poles, residues = pencil_poles(uniform, step)
    except np.linalg.LinAlgError as error:
        return _rejected(f"matrix pencil failed: {error}")
    start = modes_from_poles(poles, residues, duration)
    constant = None
    if offset:  # poles at s ~ 0 (a constant) start the offset term, not a mode
        steady = [m for m in start if m.omega == 0.0 and abs(m.b) < resolution]
        constant = sum(m.c for m in steady)
        start = [m for m in start if m not in steady]
    if not start:
        return _rejected("matrix pencil found no signal poles")
    return Prepared(local, unit, scale, t0, resolution, constant,
                    _guesses(start, resolution), math.pi / step)


def finish(prepared: Prepared, best, r2_threshold: float) -> FitResult:
    """The :class:`FitResult` of the chosen refinement (None: every refinement failed)."""
    if best is None:
        return _rejected("least-squares refinement failed")
    return _result(*best, scale=prepared.scale, t0=prepared.t0, duration=prepared.duration,
                   samples=prepared.signal.size, r2_threshold=r2_threshold)


def _checked_signal(time_s, alpha_deg) -> tuple[str, np.ndarray, np.ndarray]:
    """("" or the reason the record cannot be fitted, time, alpha) as float arrays."""
    empty = np.empty(0)
    try:
        time = np.asarray(time_s, dtype=float)
        signal = np.asarray(alpha_deg, dtype=float)
    except (TypeError, ValueError):
        return "time and alpha must be numeric arrays", empty, empty
    if time.ndim != 1 or signal.shape != time.shape:
        return (f"time and alpha must be 1-D of equal length; got shapes {time.shape} and "
                f"{signal.shape}"), empty, empty
    if time.size < MIN_SAMPLES:
        return f"too short: {time.size} samples, need at least {MIN_SAMPLES}", empty, empty
    if not (np.all(np.isfinite(time)) and np.all(np.isfinite(signal))):
        return "signal or time contains non-finite values", empty, empty
    if np.any(np.diff(time) <= 0.0):
        return "time must be strictly increasing", empty, empty
    scale = float(np.max(np.abs(signal)))
    if scale == 0.0 or np.ptp(signal) <= 1e-12 * scale:
        return "flat signal: R^2 is undefined", empty, empty
    return "", time, signal


def _guesses(start: list[PencilMode], resolution: float) -> list[list[PencilMode]]:
    """[strongest, second] for each candidate second mode, then the strongest alone."""
    total_energy = sum(mode.energy for mode in start)
    seconds = [mode for mode in start[1:]
               if distinct(mode.b, mode.omega, start[0].b, start[0].omega, resolution)
               and mode.energy > ABSENT_MODE_ENERGY * total_energy][:SECOND_MODE_TRIES]
    return [[start[0], second] for second in seconds] + [start[:1]]


def choose(prepared: Prepared, refine):
    """The least residual among the refinements (``refine(guess)``: (modes, offset,
    residual) or None when it failed) of the guesses that are not degenerate, trying them
    in order and stopping at an exact two-mode fit.  A refinement with a mode at or beyond
    the Nyquist frequency pi / dt of the samples is not a fit: sampled at dt, a mode at
    2 pi / dt is a constant (seen on 6 cells of Fig 7a and 9 of Fig 7b before this rule).

    Returns (modes, offset, R^2, SS_res, how the refinement ended) or None when every
    refinement failed.
    """
    signal, resolution = prepared.signal, prepared.resolution
    duration = prepared.duration
    total_ss = float(np.sum((signal - signal.mean()) ** 2))
    best = None
    for guess in prepared.guesses:
        refined = refine(guess)
        if refined is None:
            continue
        modes, fitted_constant, residual, stop = refined
        ss_res = float(residual @ residual)
        if not (math.isfinite(ss_res) and all(math.isfinite(v) for m in modes for v in m)):
            continue
        if len(guess) == 2 and degenerate(modes, duration, resolution):
            continue
        if any(abs(mode[1]) >= prepared.nyquist_rad_s for mode in modes):
            continue  # an alias (at 2 pi x the sample rate: of omega = 0), not a mode
        if best is None or ss_res < best[3]:
            best = (modes, fitted_constant, 1.0 - ss_res / total_ss, ss_res, stop)
        if len(guess) == 2 and best[2] > 1.0 - 1e-12:
            break  # exact two-mode fit: nothing to gain from other starts
    return best


def _at_origin(amplitude: float, b: float, t0: float) -> float:
    """A e^{-B t0}: the amplitude referred to the caller's t = 0 (inf if it overflows)."""
    exponent = -b * t0
    return amplitude * math.exp(exponent) if exponent < 700.0 else math.inf


def is_oscillatory(b_per_s: float, omega_rad_s: float, duration_s: float) -> bool:
    """Whether a mode completes ``MIN_HALF_CYCLES`` half cycles while visible in a record
    of ``duration_s``: over the record, or until it has decayed ``VISIBLE_DECAY_FACTOR``-fold.
    """
    visible = duration_s if b_per_s >= 0.0 else min(
        duration_s, math.log(VISIBLE_DECAY_FACTOR) / -b_per_s)
    return omega_rad_s * visible >= MIN_HALF_CYCLES * math.pi


def _result(modes, constant, r2, ss_res, stop, *, scale, t0, duration, samples, r2_threshold
            ) -> FitResult:
    """The FitResult of refined modes (unit signal, local time) in the caller's units."""
    reported = []
    for b, omega, c, s in modes:
        # e^{B(t - t0)} (c cos w(t - t0) + s sin w(t - t0)) = A e^{Bt} cos(|w| t + phi)
        s_signed = s if omega >= 0 else -s
        phase = math.atan2(-s_signed, c) - abs(omega) * t0
        reported.append((b, abs(omega), _at_origin(scale * math.hypot(c, s), b, t0),
                         math.remainder(phase, 2.0 * math.pi)))
    reported.sort(key=lambda mode: mode[1])
    oscillating = [m for m in reported if is_oscillatory(m[0], m[1], duration)]
    b_long = oscillating[0][0] if oscillating else math.nan
    nan4 = (math.nan,) * 4
    (b1, w1, a1, p1), (b2, w2, a2, p2) = reported[0], reported[1] if len(reported) > 1 else nan4
    if not oscillating:
        reason = ("no oscillatory mode: no mode completes half a cycle over the record "
                  f"before it has decayed {VISIBLE_DECAY_FACTOR:g}-fold")
    elif not r2 > r2_threshold:
        reason = f"R^2 = {r2:.6f} is not above the threshold {r2_threshold}"
    else:
        reason = ""
    return FitResult(
        b1_per_s=b1, omega1_rad_s=w1, a1=a1, phi1=p1,
        b2_per_s=b2, omega2_rad_s=w2, a2=a2, phi2=p2,
        b_long_per_s=b_long, r2=float(r2), accepted=reason == "", reason=reason,
        n_modes=len(reported), offset_deg=scale * constant,
        rmse_deg=scale * math.sqrt(ss_res / samples), refinement=stop,
    )



#: The fit's public names, with the settings and steps of its two parts
#: (:mod:`iadsim.analysis.fit_pencil`, :mod:`iadsim.analysis.fit_refinement`) re-exported.
__all__ = [
    "ABSENT_MODE_ENERGY", "DISTINCT_MODE_FRACTION", "MAX_EVALUATIONS", "MAX_GROWTH",
    "MAX_PENCIL_COLUMNS", "MAX_PENCIL_POLES", "MIN_EXPONENT", "MIN_HALF_CYCLES", "MIN_SAMPLES",
    "NOISE_PLATEAU_FACTOR", "PAPER_R2_THRESHOLD", "SECOND_MODE_TRIES", "SINGULAR_FLOOR",
    "TOLERANCE", "UNIFORM_STEP_RTOL", "VISIBLE_DECAY_FACTOR", "FitResult", "Prepared",
    "choose", "finish", "fit_decay", "is_oscillatory", "pencil_poles", "prepare",
    "refinement_stop", "start_vector",
]
