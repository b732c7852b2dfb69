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

#: The paper's acceptance rule: R^2 in excess of 0.99 (Sec. III.B).
PAPER_R2_THRESHOLD = 0.99

#: Fewest samples a fit is attempted on (8 parameters need clearly more than 8 points).
MIN_SAMPLES = 24

#: Matrix-pencil parameter L is N/3 (Hua & Sarkar 1990's recommended N/3..N/2) but at most
#: this many Hankel columns, which keeps the pencil at ~2 ms for a 1000-sample signal.
MAX_PENCIL_COLUMNS = 80

#: At most this many poles are kept from the pencil before the two strongest modes are
#: chosen (over-estimating the order and discarding weak poles is more robust in noise).
MAX_PENCIL_POLES = 12

#: Largest growth exp(B T) over the record that a mode may have (pencil poles beyond it are
#: spurious, and the model's exponentials are capped there in the refinement).
MAX_GROWTH = 60.0

#: Lowest exponent B t the model's exponentials are clipped at (e^-600 ~ 1e-261).
MIN_EXPONENT = -10.0 * MAX_GROWTH

#: A singular value of the Hankel matrix counts as signal when above this fraction of the
#: largest one (and above the noise plateau, see ``_model_order``); the Gram-matrix route of
#: :func:`pencil_poles` resolves singular values down to about sqrt(eps) = 1.5e-8.
SINGULAR_FLOOR = 1e-7

#: Factor over the noise plateau of the Hankel singular values (see ``_model_order``).
NOISE_PLATEAU_FACTOR = 2.0

#: How many distinct pencil modes (strongest first) are tried as the second mode.
SECOND_MODE_TRIES = 3

#: A second mode whose share of the signal energy is below this is "absent": one-mode fit.
ABSENT_MODE_ENERGY = 1e-6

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

#: Levenberg-Marquardt evaluation budget per start (a good start converges in 10-30).
MAX_EVALUATIONS = 200

#: MINPACK's ftol, xtol and gtol of the refinement.
TOLERANCE = 1e-12

#: Relative non-uniformity of the time step above which the pencil works on a resampled grid.
UNIFORM_STEP_RTOL = 1e-6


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


# ----------------------------------------------------------------------------- the pencil


def _uniform(time: np.ndarray, signal: np.ndarray) -> tuple[float, np.ndarray]:
    """(step, samples) on a uniform grid: the data itself when already uniform."""
    steps = np.diff(time)
    step = float(np.median(steps))
    if np.max(np.abs(steps - step)) <= UNIFORM_STEP_RTOL * step:
        return step, signal
    count = int(round((time[-1] - time[0]) / step)) + 1
    grid = time[0] + step * np.arange(count)
    return step, np.interp(grid, time, signal)


def _model_order(singular: np.ndarray) -> int:
    """Number of singular values above the floor and clearly above the noise plateau.

    The noise plateau is the median of the lower half of the spectrum; a signal singular
    value must exceed it ``NOISE_PLATEAU_FACTOR`` times.  For white noise the largest noise
    singular value of the (N - L) x (L + 1) Hankel matrix is about
    (1 + sqrt((L + 1) / (N - L))) times the median, 1.3 for N = 1000, L = 80.  Noiseless
    data have a plateau at round-off.
    """
    plateau = float(np.median(singular[len(singular) // 2:]))
    floor = max(SINGULAR_FLOOR * singular[0], NOISE_PLATEAU_FACTOR * plateau)
    return int(min(np.count_nonzero(singular > floor), MAX_PENCIL_POLES))


def pencil_poles(signal: np.ndarray, step_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time poles s_i and complex residues h_i with y_k ~ sum h_i exp(s_i k dt).

    Notes
    -----
    Matrix-pencil method (Hua & Sarkar, IEEE Trans. ASSP 38(5), 1990; Sarkar & Pereira,
    IEEE Antennas Propag. Mag. 37(1), 1995): SVD of the Hankel matrix, truncation to the
    model order, poles from the eigenvalues of the shifted right-singular-vector pencil,
    residues by linear least squares on the Vandermonde matrix.
    """
    n = signal.size
    columns = max(2, min(n // 3, MAX_PENCIL_COLUMNS))
    hankel = np.lib.stride_tricks.sliding_window_view(signal, columns + 1)
    # Right singular vectors from the small Gram matrix: a tall SVD is slow under threaded
    # BLAS on a busy machine, and the lost accuracy (singular values below sqrt(eps) of the
    # largest) only concerns modes far weaker than any eq-28 fit keeps.
    gram = hankel.T @ hankel
    eigenvalues, vectors = np.linalg.eigh(gram)
    order_index = np.argsort(eigenvalues)[::-1]
    singular = np.sqrt(np.clip(eigenvalues[order_index], 0.0, None))
    order = _model_order(singular)
    if order == 0:
        return np.empty(0, complex), np.empty(0, complex)
    v = vectors[:, order_index[:order]]
    z = np.linalg.eigvals(np.linalg.lstsq(v[:-1], v[1:], rcond=None)[0]).astype(complex)
    # Drop vanishing poles and spurious ones growing more than e^MAX_GROWTH over the record
    # (their powers would overflow the Vandermonde matrix).
    z = z[np.isfinite(z) & (np.abs(z) > 1e-12)]
    z = z[np.log(np.abs(z)) * (n - 1) <= MAX_GROWTH]
    if z.size == 0:
        return np.empty(0, complex), np.empty(0, complex)
    vandermonde = _powers(z, n)
    residues = np.linalg.lstsq(vandermonde, signal.astype(complex), rcond=None)[0]
    return np.log(z) / step_s, residues


def _powers(z: np.ndarray, count: int) -> np.ndarray:
    """z_i^k for k < count (row k) by blocks, z^{K j + i} = z^{K j} z^i with K ~ sqrt(count):
    2 sqrt(count) complex powers per pole instead of count (``z ** k`` of complex z cost
    20 ms of a 4000-sample record), each within a few ulp of ``z ** k``."""
    block = math.isqrt(max(count - 1, 0)) + 1
    fine = z[None, :] ** np.arange(block)[:, None]
    coarse = z[None, :] ** (block * np.arange(-(-count // block)))[:, None]
    return (coarse[:, None, :] * fine[None, :, :]).reshape(-1, z.size)[:count]


def _window_energy(b: float, duration: float) -> float:
    """Integral of e^{2bt} over [0, duration] (exponent clipped to stay finite)."""
    exponent = min(2.0 * b * duration, 700.0)
    if abs(exponent) < 1e-9:
        return duration
    return math.expm1(exponent) / (2.0 * b)


def _distinct(b1: float, w1: float, b2: float, w2: float, resolution: float) -> bool:
    """Whether two poles b + i w are separable modes: frequencies apart by the resolution,
    or, for two slow (below-resolution) frequencies, decay rates apart by it."""
    w1, w2 = abs(w1), abs(w2)
    if abs(w1 - w2) >= resolution:
        return True
    return max(w1, w2) < resolution and abs(b1 - b2) >= resolution


def _degenerate(modes, duration: float, resolution: float) -> bool:
    """A refined two-mode fit that collapsed onto one pole or left one mode negligible."""
    (b1, w1, c1, s1), (b2, w2, c2, s2) = modes
    if not _distinct(b1, w1, b2, w2, resolution):
        return True
    energies = [(c1 * c1 + s1 * s1) * _window_energy(b1, duration),
                (c2 * c2 + s2 * s2) * _window_energy(b2, duration)]
    return min(energies) <= ABSENT_MODE_ENERGY * sum(energies)


@dataclass(frozen=True)
class _Mode:
    """A starting mode: decay, frequency (0 for an aperiodic pole), cos and sin amplitudes."""

    b: float
    omega: float
    c: float
    s: float
    energy: float


def _modes_from_poles(poles, residues, duration: float) -> list[_Mode]:
    """Real modes of the pencil (conjugate pairs merged), strongest first."""
    modes = []
    for pole, residue in zip(poles, residues, strict=True):
        if pole.imag < -1e-9 * max(1.0, abs(pole)):
            continue  # the conjugate of a pole kept below
        b, omega = float(pole.real), abs(float(pole.imag))
        if omega * duration < 1e-6:  # real pole: h exp(b t)
            c, s = float(residue.real), 0.0
            omega = 0.0
        else:  # h e^{st} + conj  = 2 Re(h) e^{bt} cos(wt) - 2 Im(h) e^{bt} sin(wt)
            c, s = 2.0 * float(residue.real), -2.0 * float(residue.imag)
        modes.append(_Mode(b, omega, c, s, (c * c + s * s) * _window_energy(b, duration)))
    return sorted(modes, key=lambda mode: -mode.energy)


# ----------------------------------------------------------------------------- least squares


def _unpack(params: np.ndarray, kinds: tuple[bool, ...]):
    """Yield (b, omega, c, s) per mode; ``kinds`` says which modes oscillate."""
    index = 0
    for oscillating in kinds:
        if oscillating:
            yield params[index], params[index + 1], params[index + 2], params[index + 3]
            index += 4
        else:
            yield params[index], 0.0, params[index + 1], 0.0
            index += 2


class _Samples:
    """Sample times with their uniform prefix t_k = k dt recognised (a simulation's grid;
    an appended stopping point is the tail).

    On the prefix, with k = K j + i (K = ceil(sqrt(N))), e^{(B + i w) t_k} is the product
    e^{(B + i w) K j dt} e^{(B + i w) i dt}: about 2 sqrt(N) complex exponentials and one
    outer product instead of an exp, a cos and a sin per sample (a cos cost 46 ns per
    sample here), each value within a few ulp of the direct one.
    """

    def __init__(self, time: np.ndarray) -> None:
        self.time = time
        self.uniform = _uniform_prefix(time)
        block = math.isqrt(max(self.uniform - 1, 0)) + 1
        step = float(time[1] - time[0])
        self.fine = step * np.arange(block)
        self.coarse = (step * block) * np.arange(-(-self.uniform // block))
        self.tail = time[self.uniform:]

    def exponential(self, b: float, omega: float) -> np.ndarray:
        """e^{(B + i w) t} at the samples (real for w = 0), its exponent clipped to
        [MIN_EXPONENT, MAX_GROWTH] as in the reference model."""
        exponent = b * float(self.time[-1])
        if self.uniform < 2 or not MIN_EXPONENT <= exponent <= MAX_GROWTH:
            envelope = np.exp(np.clip(b * self.time, MIN_EXPONENT, MAX_GROWTH))
            return envelope if omega == 0.0 else envelope * np.exp(1j * omega * self.time)
        pole = b if omega == 0.0 else complex(b, omega)  # (no clipping within the record)
        coarse, fine = np.exp(pole * self.coarse), np.exp(pole * self.fine)
        out = np.empty(coarse.size * fine.size + self.tail.size, dtype=coarse.dtype)
        np.multiply.outer(coarse, fine, out=out[:coarse.size * fine.size].reshape(
            coarse.size, fine.size))
        count = self.uniform
        out[count:count + self.tail.size] = np.exp(pole * self.tail)
        return out[:self.time.size]


def _uniform_prefix(time: np.ndarray) -> int:
    """Length of the prefix with t_k = k (t_1 - t_0) to rounding (0 when t_0 != 0)."""
    if time.size < 2 or time[0] != 0.0:
        return 0
    step = float(time[1])
    tolerance = 8.0 * np.finfo(float).eps * float(time[-1])
    for count in (time.size, time.size - 1):
        if np.max(np.abs(time[:count] - step * np.arange(count))) <= tolerance:
            return count
    return 0


class _Model:
    """Eq (28) for one guess on (time, signal): residual and Jacobian (rows: d/d parameter,
    MINPACK's ``col_deriv``) share the exponentials of the parameter vector evaluated last
    (MINPACK asks for the Jacobian at the point whose residual it has just accepted).

    Per oscillating mode, with z = e^{(B + i w) t} and u = (s + i c) z:
    e^{Bt}(c cos wt + s sin wt) = Im u, its w-derivative t Re u, B-derivative t Im u,
    c- and s-derivatives Re z, Im z.
    """

    def __init__(self, samples: _Samples, signal: np.ndarray, kinds: tuple[bool, ...],
                 offset: bool) -> None:
        self.samples, self.signal, self.kinds, self.offset = samples, signal, kinds, offset
        self._key, self._terms = None, []

    def _terms_at(self, params: np.ndarray):
        """Per mode (z, u) as above; for an aperiodic mode (e^{Bt}, c e^{Bt})."""
        key = params.tobytes()
        if key != self._key:
            terms = []
            for (b, omega, c, s), oscillating in zip(_unpack(params, self.kinds), self.kinds,
                                                     strict=True):
                z = self.samples.exponential(float(b), float(omega))
                if oscillating:  # (complex also where an iterate has w = 0 exactly)
                    z = z.astype(complex, copy=False)
                terms.append((z, complex(s, c) * z if oscillating else c * z))
            self._key, self._terms = key, terms
        return self._terms

    def residual(self, params: np.ndarray) -> np.ndarray:
        total = np.full_like(self.signal, params[-1] if self.offset else 0.0)
        for _, u in self._terms_at(params):
            total += u if u.dtype != complex else u.imag
        return total - self.signal

    def jacobian_rows(self, params: np.ndarray) -> np.ndarray:
        time = self.samples.time
        rows = np.empty((params.size, time.size))
        index = 0
        for z, u in self._terms_at(params):
            if z.dtype != complex:
                np.multiply(time, u, out=rows[index])
                rows[index + 1] = z
                index += 2
                continue
            np.multiply(time, u.imag, out=rows[index])
            np.multiply(time, u.real, out=rows[index + 1])
            rows[index + 2], rows[index + 3] = z.real, z.imag
            index += 4
        if self.offset:
            rows[index] = 1.0
        return rows


def start_vector(guess: list[_Mode]) -> tuple[tuple[bool, ...], np.ndarray]:
    """(kinds, parameter vector in ``_unpack`` order) of a guess of pencil modes; an
    aperiodic mode (omega = 0) has no omega and s."""
    kinds = tuple(mode.omega > 0.0 for mode in guess)
    params = []
    for mode in guess:
        params += [mode.b, mode.omega, mode.c, mode.s] if mode.omega > 0.0 else [mode.b, mode.c]
    return kinds, np.asarray(params, float)


def refinement_stop(info: int) -> str:
    """What ended a refinement, from MINPACK's ``info`` (1-8): "" for convergence (1-4)."""
    if 1 <= info <= 4:
        return ""
    if info == 5:
        return f"refinement stopped at its {MAX_EVALUATIONS}-evaluation limit"
    if 6 <= info <= 8:
        return (f"refinement stopped where its tolerances are below rounding (MINPACK info "
                f"{info})")
    return f"refinement ended with MINPACK info {info}"


def _least_squares(time, signal, start: list[_Mode], constant: float | None,
                   samples: _Samples | None = None):
    """Refine the starting modes (and the offset from ``constant``, None: no offset term);
    returns (modes as (b, w, c, s), offset, residual, :func:`refinement_stop`).

    MINPACK's lmder (``scipy.optimize.leastsq``, the routine ``least_squares(method="lm",
    x_scale="jac")`` calls, without that wrapper's per-evaluation copies and checks).
    """
    from scipy.optimize import leastsq  # (here: ~0.3 s to import, for single fits only)

    offset = constant is not None
    kinds, x0 = start_vector(start)
    if offset:
        x0 = np.append(x0, constant)
    model = _Model(samples if samples is not None else _Samples(time), signal, kinds, offset)
    with np.errstate(over="ignore", invalid="ignore"):
        if not np.all(np.isfinite(model.residual(x0))):
            raise ValueError("Residuals are not finite in the initial point.")
        x, _, info, _, code = leastsq(model.residual, x0, Dfun=model.jacobian_rows,
                                      full_output=True, col_deriv=True, ftol=TOLERANCE,
                                      xtol=TOLERANCE, gtol=TOLERANCE, maxfev=MAX_EVALUATIONS)
    modes = [tuple(float(v) for v in mode) for mode in _unpack(x, kinds)]
    return modes, (float(x[-1]) if offset else 0.0), info["fvec"], refinement_stop(int(code))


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
    samples = _Samples(prepared.time)

    def refine(guess):
        try:
            return _least_squares(prepared.time, prepared.signal, guess, prepared.constant,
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
    step, uniform = _uniform(local, unit)
    try:
        poles, residues = pencil_poles(uniform, step)
    except np.linalg.LinAlgError as error:
        return _rejected(f"matrix pencil failed: {error}")
    start = _modes_from_poles(poles, residues, duration)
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


def _guesses(start: list[_Mode], resolution: float) -> list[list[_Mode]]:
    """[strongest, second] for each candidate second mode, then the strongest alone."""
    total_energy = sum(mode.energy for mode in start)
    seconds = [mode for mode in start[1:]
               if _distinct(mode.b, mode.omega, start[0].b, start[0].omega, resolution)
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
        if len(guess) == 2 and _degenerate(modes, duration, resolution):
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
