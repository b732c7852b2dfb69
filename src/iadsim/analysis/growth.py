"""Local growth rate sigma(t) = d ln A / dt of the angle-of-attack envelope, from a damped
sinusoid fitted to every two cycles of the record (docs/analysis.md section 3).

Windows
-------
The zero crossings of alpha (:func:`iadsim.analysis.oscillation.zero_crossings`, each placed
at the root of the straight line through the two samples around it) bound its half-cycles.
Window k spans the four half-cycles (two cycles) from crossing 2k to crossing 2k + 4, so
consecutive windows start one cycle apart and overlap by one.  Its samples run from the
sample before its first crossing through the sample after its last; its time t_c is the
midpoint of those two crossings.

Fit
---
In each window, with tau = t - t_c,

    alpha(t) ~ e^{sigma tau} (c cos(theta) + s sin(theta)) + d,
    theta = omega tau + chirp tau^2 / 2,

by Levenberg-Marquardt on every sample of the window (analytic Jacobian, Marquardt's
scaling of the damping by the diagonal of J^T J; all the windows of a record iterate in
one batch of 6 x 6 systems).  The start is omega from the crossings (four half-periods over
the window), no chirp, sigma from the ratio of the largest |alpha - mean| in the window's
second and first cycles, and (c, s, d) by linear least squares there.  A = hypot(c, s) is
the envelope at t_c, sigma its logarithmic rate, omega the local frequency and chirp its
rate of change, d an offset (a trim, or the mean of a slightly asymmetric swing).

The chirp and the offset are there because leaving them out biases sigma at first order:
a constant-frequency fit of a signal whose frequency falls as a free flight's does (10.7 to
6.4 rad/s in 20 s) read sigma = +0.009 1/s off a constant envelope (about -d ln omega/dt / 2,
the WKB growth the frequency's fall would give), and an offset leaks into sigma wherever it
is not a whole number of periods away from the window's edges.

Why a fit rather than successive peaks: ln(p_{k+1} / p_k) over half a period reads one
sample per half-cycle, is biased by an offset (the peaks alternate about it) and by the
frequency's drift; the fit uses every sample, separates the offset and, on a record that
*is* e^{sigma t} sin(omega t + phi) + d, returns sigma to rounding.  On a record whose rate
and frequency vary slowly (a decelerating flight), it returns the local rate sigma(t_c):
the linear parts of the variations over a window symmetric about t_c cancel, and what is
left is of second order in the window length (``tests/unit/test_growth.py``).

A window that is not fitted keeps NaN and says why (:attr:`EnvelopeGrowth.reasons`): its
swing is below :data:`AMPLITUDE_FLOOR` of the record's largest |alpha| (integration noise,
not an envelope), the iteration did not converge, the damped sinusoid does not describe it
(R^2 below :data:`MIN_R2`: two modes of comparable size, a motion that is not an
oscillation), or the fitted frequency is not the one of its zero crossings.
"""

import math
from dataclasses import dataclass

import numpy as np

from iadsim.analysis.oscillation import checked_record, zero_crossings

#: Half-cycles per window: two cycles, the fewest that determine a rate and a frequency
#: separately from the offset with every sample weighted alike.
WINDOW_HALF_CYCLES = 4

#: Half-cycles between the starts of consecutive windows (one cycle).
WINDOW_STEP_HALF_CYCLES = 2

#: A window whose largest |alpha| is below this fraction of the record's largest |alpha| is
#: not fitted: at the paper's tolerances (rtol 1e-8, atol 1e-10) the integration error is
#: ~1e-9 of the motion, and a run decayed 1e6-fold is no longer an envelope to read a rate
#: from (Fig 6's near-critically damped cells decay 1e-11-fold in their 5 s).
AMPLITUDE_FLOOR = 1e-6

#: A fitted window counts when its R^2 (about the window's mean) is above this: the fitted
#: damped sinusoid explains 99 % of the window's variance (the paper's acceptance level).
MIN_R2 = 0.99

#: The fitted frequency must lie within this factor of the frequency of the window's zero
#: crossings (four half-periods over the window) either way.
FREQUENCY_FACTOR = 1.5

#: Levenberg-Marquardt iterations per window, at most (from the crossings' start the windows
#: tested converged in 3-5: a 20-s free flight, the 160-s limit cycle, the chirps of the tests).
MAX_ITERATIONS = 60

#: Convergence: the step changes the model by at most this fraction of the window's
#: signal (root-mean-square over its samples) ...
STEP_TOLERANCE = 1e-13

#: ... or by at most this fraction of the fit's own misfit (root-mean-square residual): the
#: cost could fall by a further 1e-6 of itself at most, and the step is at the rounding
#: floor of the normal equations (a window of the 8-degree limit cycle, whose misfit is its
#: fifth harmonic, 1e-5 deg rms, stopped there at 1e-10 deg steps).
RESIDUAL_FRACTION = 1e-3

#: Parameters of a window's fit, in order.
PARAMETERS = ("sigma", "omega", "chirp", "c", "s", "c3", "s3", "offset")


@dataclass(frozen=True)
class EnvelopeGrowth:
    """Local growth rates of one record, one entry per two-cycle window.

    Attributes
    ----------
    window_time_s
        Centre t_c of each window [s].
    window_start_s, window_end_s
        Its first and last zero crossing [s].
    growth_rate_per_s
        sigma = d ln A / dt at t_c [1/s] (> 0 grows); NaN where the window was not fitted.
    amplitude_deg
        Envelope A at t_c [deg] (NaN where not fitted).
    omega_rad_s
        Local angular frequency at t_c [rad/s] (NaN where not fitted).
    chirp_rad_s2
        Its rate of change d omega / dt [rad/s^2] (NaN where not fitted).
    offset_deg
        Fitted constant d [deg] (NaN where not fitted).
    r2
        R^2 of the window's fit about its mean (NaN where no fit was tried).
    reasons
        Per window, why it was not fitted ("" where it was).
    record_reason
        Why the record has no window at all ("" when it has one).
    """

    window_time_s: np.ndarray
    window_start_s: np.ndarray
    window_end_s: np.ndarray
    growth_rate_per_s: np.ndarray
    amplitude_deg: np.ndarray
    omega_rad_s: np.ndarray
    chirp_rad_s2: np.ndarray
    offset_deg: np.ndarray
    r2: np.ndarray
    reasons: tuple
    record_reason: str = ""

    @property
    def fitted(self) -> np.ndarray:
        """Whether each window was fitted."""
        return np.array([reason == "" for reason in self.reasons], dtype=bool)

    @property
    def unfitted_count(self) -> int:
        return int(np.count_nonzero(~self.fitted))

    @property
    def growth_per_cycle(self) -> np.ndarray:
        """sigma 2 pi / omega: the change of ln A over one local period."""
        return self.growth_rate_per_s * 2.0 * math.pi / self.omega_rad_s

    @property
    def at_stop_per_s(self) -> float:
        """sigma of the last window (NaN when there is none or it was not fitted)."""
        return float(self.growth_rate_per_s[-1]) if self.reasons else math.nan

    @property
    def stop_reason(self) -> str:
        """Why :attr:`at_stop_per_s` is NaN ("" when it is not)."""
        return self.reasons[-1] if self.reasons else self.record_reason

    def extreme(self, which) -> float:
        """``np.min`` or ``np.max`` of sigma over the fitted windows (NaN if none)."""
        values = self.growth_rate_per_s[self.fitted]
        return float(which(values)) if values.size else math.nan

    def as_dict(self) -> dict:
        """JSON-ready dict of lists (NaN becomes None)."""
        def clean(values):
            return [float(v) if math.isfinite(v) else None for v in np.asarray(values)]
        return {"window_time_s": clean(self.window_time_s),
                "window_start_s": clean(self.window_start_s),
                "window_end_s": clean(self.window_end_s),
                "growth_rate_per_s": clean(self.growth_rate_per_s),
                "amplitude_deg": clean(self.amplitude_deg),
                "omega_rad_s": clean(self.omega_rad_s),
                "chirp_rad_s2": clean(self.chirp_rad_s2),
                "offset_deg": clean(self.offset_deg), "r2": clean(self.r2),
                "reasons": list(self.reasons), "record_reason": self.record_reason}


def envelope_growth(time_s, alpha_deg) -> EnvelopeGrowth:
    """Local growth rate of the envelope of ``alpha_deg`` over every two cycles.

    Parameters
    ----------
    time_s, alpha_deg
        The record [s], [deg]: 1-D, finite, time strictly increasing (``InputError``
        otherwise).

    Returns
    -------
    EnvelopeGrowth
        One entry per window of the module docstring; a record with fewer than five zero
        crossings has none, and says so in ``record_reason``.
    """
    time, alpha = checked_record(time_s, alpha_deg)
    crossings = zero_crossings(alpha)
    starts = np.arange(0, crossings.size - WINDOW_HALF_CYCLES, WINDOW_STEP_HALF_CYCLES)
    if starts.size == 0:
        return _no_windows(f"{crossings.size} zero crossings: a two-cycle window needs "
                           f"{WINDOW_HALF_CYCLES + 1}")
    roots = _crossing_times(time, alpha, crossings)
    first, last = crossings[starts], crossings[starts + WINDOW_HALF_CYCLES]
    t_start, t_end = roots[starts], roots[starts + WINDOW_HALF_CYCLES]
    centre = 0.5 * (t_start + t_end)
    width = int(np.max(last - first)) + 2
    index = first[:, None] + np.arange(width)[None, :]
    mask = index <= (last + 1)[:, None]
    index = np.where(mask, index, first[:, None])
    tau = np.where(mask, time[index] - centre[:, None], 0.0)
    signal = np.where(mask, alpha[index], 0.0)

    reasons = [""] * starts.size
    swing = np.max(np.abs(signal), axis=1)
    floor = AMPLITUDE_FLOOR * float(np.max(np.abs(alpha)))
    omega0 = WINDOW_HALF_CYCLES * math.pi / (t_end - t_start)
    tried = swing >= floor
    for w in np.flatnonzero(~tried):
        reasons[w] = (f"swing {swing[w]:.3g} deg is below {AMPLITUDE_FLOOR:g} of the record's "
                      "largest |alpha|: integration noise, not an envelope")
    params = np.full((starts.size, len(PARAMETERS)), np.nan)
    r2 = np.full(starts.size, np.nan)
    if np.any(tried):
        fitted, converged, fit_r2 = _fit(tau[tried], signal[tried], mask[tried], omega0[tried])
        params[tried], r2[tried] = fitted, fit_r2
        for w, ok in zip(np.flatnonzero(tried), converged, strict=True):
            reasons[w] = _judge(params[w], r2[w], omega0[w], ok)
    bad = np.array([reason != "" for reason in reasons])
    params[bad] = np.nan
    sigma, omega, chirp, c, s, _, _, offset = params.T
    return EnvelopeGrowth(window_time_s=centre, window_start_s=t_start, window_end_s=t_end,
                          growth_rate_per_s=sigma, amplitude_deg=np.hypot(c, s),
                          omega_rad_s=omega, chirp_rad_s2=chirp, offset_deg=offset, r2=r2,
                          reasons=tuple(reasons))


def _no_windows(reason: str) -> EnvelopeGrowth:
    empty = np.empty(0)
    return EnvelopeGrowth(empty, empty, empty, empty, empty, empty, empty, empty, empty, (),
                          reason)


def _crossing_times(time, alpha, crossings) -> np.ndarray:
    """The root of the line through the samples on either side of each crossing."""
    t0, t1 = time[crossings], time[crossings + 1]
    a0, a1 = alpha[crossings], alpha[crossings + 1]
    return t0 + (t1 - t0) * a0 / (a0 - a1)


def _judge(params, r2: float, omega0: float, converged: bool) -> str:
    """"" for a window whose fit counts, else why it does not."""
    if not np.all(np.isfinite(params)):
        return "the fit did not stay finite"
    if not converged:
        return f"the fit did not converge in {MAX_ITERATIONS} iterations"
    if not r2 > MIN_R2:
        return (f"R^2 = {r2:.4f} is not above {MIN_R2}: a single damped sinusoid does not "
                "describe the window")
    omega = abs(params[1])
    if not omega0 / FREQUENCY_FACTOR <= omega <= omega0 * FREQUENCY_FACTOR:
        return (f"fitted frequency {omega:.4g} rad/s is not the window's ({omega0:.4g} rad/s "
                "from its zero crossings)")
    return ""


def _model(params, tau, weight):
    """(model, Jacobian (windows, parameters, samples)) of the damped, chirped sinusoid with
    its third harmonic, both zero where ``weight`` is (the padding of shorter windows)."""
    sigma, omega, chirp, c, s, c3, s3, offset = (params[:, k, None]
                                                 for k in range(len(PARAMETERS)))
    envelope = np.exp(sigma * tau) * weight
    phase = (omega + 0.5 * chirp * tau) * tau
    cos, sin = np.cos(phase), np.sin(phase)
    cos3, sin3 = cos * (4.0 * cos * cos - 3.0), sin * (3.0 - 4.0 * sin * sin)
    swing = envelope * (c * cos + s * sin + c3 * cos3 + s3 * sin3)
    # d swing / d omega = tau d swing / d phase
    turn = tau * envelope * (s * cos - c * sin + 3.0 * (s3 * cos3 - c3 * sin3))
    jacobian = np.stack([tau * swing, turn, 0.5 * tau * turn, envelope * cos, envelope * sin,
                         envelope * cos3, envelope * sin3, weight], axis=1)
    return swing + offset * weight, jacobian


def _gram(rows, other):
    """sum_m rows[w, i, m] other[w, j, m] (einsum's own loops: no BLAS, so the bits do not
    depend on its threads or kernels)."""
    return np.einsum("wim,wjm->wij", rows, other)


def _start(tau, signal, weight, omega0) -> np.ndarray:
    """Starting parameters: omega from the crossings, no chirp, sigma from the two cycles'
    largest swings, (c, s, c3, s3, offset) by linear least squares at those."""
    count = weight.sum(axis=1)
    mean = (signal * weight).sum(axis=1) / count
    swing = np.abs(signal - mean[:, None]) * weight
    second = tau >= 0.0
    peak_first = np.max(np.where(second, 0.0, swing), axis=1)
    peak_second = np.max(np.where(second, swing, 0.0), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma = np.log(peak_second / peak_first) * omega0 / (2.0 * math.pi)
    sigma = np.where(np.isfinite(sigma), sigma, 0.0)
    zero = np.zeros_like(sigma)
    params = np.stack([sigma, omega0, zero, zero, zero, zero, zero, mean], axis=1)
    _, jacobian = _model(params, tau, weight)
    linear = jacobian[:, 3:]
    rhs = _gram(linear, signal[:, None, :])[..., 0]
    params[:, 3:] = np.linalg.solve(_gram(linear, linear), rhs[..., None])[..., 0]
    return params


def _fit(tau, signal, mask, omega0):
    """Levenberg-Marquardt on every window at once (module docstring).

    Returns
    -------
    (parameters (windows, len(PARAMETERS)), converged (windows,), R^2 (windows,))
    """
    weight = mask.astype(float)
    signal = signal * weight
    params = _start(tau, signal, weight, omega0)
    count = weight.sum(axis=1)
    scale = np.sqrt((signal * signal).sum(axis=1) / count)
    damping = np.full(params.shape[0], 1e-3)
    converged = np.zeros(params.shape[0], dtype=bool)

    def cost_of(values):
        model, jacobian = _model(values, tau, weight)
        residual = model - signal
        return (residual * residual).sum(axis=1), residual, jacobian

    cost, residual, jacobian = cost_of(params)
    identity = np.eye(len(PARAMETERS))
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(MAX_ITERATIONS):
            active = ~converged
            if not np.any(active):
                break
            normal = _gram(jacobian, jacobian)
            gradient = _gram(jacobian, residual[:, None, :])[..., 0]
            diagonal = np.maximum(np.diagonal(normal, axis1=1, axis2=2), 1e-300)
            damped = normal + damping[:, None, None] * diagonal[:, None, :] * identity
            step = -np.linalg.solve(damped, gradient[..., None])[..., 0]
            trial = params + np.where(active[:, None], step, 0.0)
            trial_cost, trial_residual, trial_jacobian = cost_of(trial)
            better = active & np.isfinite(trial_cost) & (trial_cost <= cost)
            # root-mean-square change of the model by the step, sqrt(step' J'J step / n)
            change = np.sqrt(np.einsum("wi,wij,wj->w", step, normal, step) / count)
            # A step this small at a damping that at most halves the Gauss-Newton step: the
            # minimum, to rounding (whether or not rounding let the step lower the cost).
            misfit = np.sqrt(cost / count)
            small = change <= np.maximum(STEP_TOLERANCE * scale, RESIDUAL_FRACTION * misfit)
            converged |= active & (damping <= 1.0) & small
            params = np.where(better[:, None], trial, params)
            cost = np.where(better, trial_cost, cost)
            residual = np.where(better[:, None], trial_residual, residual)
            jacobian = np.where(better[:, None, None], trial_jacobian, jacobian)
            damping = np.where(better, np.maximum(damping / 10.0, 1e-12),
                               np.where(active, damping * 10.0, damping))
            converged |= active & (damping > 1e12)  # no descent left: at the minimum
    mean = signal.sum(axis=1) / count
    total = (((signal - mean[:, None]) * weight) ** 2).sum(axis=1)
    r2 = np.where(total > 0.0, 1.0 - cost / np.where(total > 0.0, total, 1.0), np.nan)
    return params, converged, r2
