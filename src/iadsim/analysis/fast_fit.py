"""The eq-28 fit at the integration's cost: variable projection, same decisions as
:func:`iadsim.analysis.fit.fit_decay` (the reference).

The reference refines every candidate start with MINPACK Levenberg-Marquardt on all eight
parameters (B, omega, c, s per mode).  The amplitudes c, s enter linearly, so for given
decay rates and frequencies they follow from a linear least-squares problem: this module
minimises the *variable projection* functional (Golub & Pereyra, SIAM J. Numer. Anal.
10(2), 1973; Kaufman, BIT 15, 1975)

    r(theta) = (I - P(theta)) y,    P = Phi (Phi^T Phi)^-1 Phi^T,

over theta = (B, omega) per mode only (two or four nonlinear parameters instead of four
or eight).  Its minimum is the reference's minimum: at the optimal amplitudes the
gradients agree, so both converge to the same fit (to the solvers' tolerances), while the
projected problem converges in fewer, cheaper iterations from the matrix-pencil start.

What is the same as the reference, by construction (the helpers are shared):
the signal checks, scaling and time origin, the pencil's model order and ranking of modes
(only the Vandermonde powers are formed by a running product instead of ``z ** k``), the
candidate second modes, the degeneracy rules, the choice of the least residual fit, the
mode order and ``b_long_per_s``, the acceptance rule.

What differs: the optimiser (a Levenberg-Marquardt iteration on theta with the Kaufman
Jacobian, a coarse pass on every ``COARSE_STRIDE``-th sample then a polish on all
samples), and therefore the last bits.  The two agree to |dB| <= 2e-6 1/s on the Fig 6
constant-velocity map, but not yet on free flight, where ill-determined records (aliased,
near-critically damped, chirps) end in other optima at ~2 % of the cells
(docs/analysis.md, benchmarks/bench_fit.py): sweeps use the reference, through
:func:`fit_many`, until they do.

Bits do not depend on the process: OpenBLAS splits matrix products differently with its
thread count (the Gram matrix of the pencil changed in its last bits between a 2-thread
main process and a 1-thread worker, which made a resumed sweep differ at ~1e-11), so
:func:`fit_many` (and :func:`fit_decay_fast`) run with BLAS held to one thread.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from threadpoolctl import threadpool_limits

from iadsim import checks
from iadsim.analysis import fit as reference
from iadsim.analysis.fit import FitResult

#: The coarse pass uses every this-many-th sample (records of at least
#: ``COARSE_MIN_SAMPLES`` * stride samples; shorter records go straight to the polish).
COARSE_STRIDE = 8

#: Fewest samples the coarse pass works on.
COARSE_MIN_SAMPLES = 200

#: Iteration budgets of the coarse pass and the polish (each iteration: one trial step).
COARSE_ITERATIONS = 40
POLISH_ITERATIONS = 40

#: Convergence: every nonlinear parameter moved by less than this, relative to its
#: magnitude plus the record's frequency resolution (the coarse pass stops at
#: ``COARSE_TOLERANCE``).
POLISH_TOLERANCE = 1e-11
COARSE_TOLERANCE = 1e-6

#: Relative decrease of the residual sum of squares below which a polish step counts as
#: no progress (the reference's ftol).
RELATIVE_DECREASE = 1e-12


# ----------------------------------------------------------------------------- the pencil


def pencil_poles(signal: np.ndarray, step_s: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`iadsim.analysis.fit.pencil_poles` with the Vandermonde matrix formed by a
    running product (``z ** k`` for complex z cost 20 ms of a 4000-sample record)."""
    n = signal.size
    columns = max(2, min(n // 3, reference.MAX_PENCIL_COLUMNS))
    hankel = np.ascontiguousarray(np.lib.stride_tricks.sliding_window_view(signal, columns + 1))
    eigenvalues, vectors = np.linalg.eigh(hankel.T @ hankel)
    order_index = np.argsort(eigenvalues)[::-1]
    singular = np.sqrt(np.clip(eigenvalues[order_index], 0.0, None))
    order = reference._model_order(singular)
    if order == 0:
        return np.empty(0, complex), np.empty(0, complex)
    v = vectors[:, order_index[:order]]
    z = np.linalg.eigvals(np.linalg.lstsq(v[:-1], v[1:], rcond=None)[0]).astype(complex)
    z = z[np.isfinite(z) & (np.abs(z) > 1e-12)]
    z = z[np.log(np.abs(z)) * (n - 1) <= reference.MAX_GROWTH]
    if z.size == 0:
        return np.empty(0, complex), np.empty(0, complex)
    powers = np.empty((n, z.size), dtype=complex)
    powers[0] = 1.0
    powers[1:] = z
    vandermonde = np.cumprod(powers, axis=0)
    residues = np.linalg.lstsq(vandermonde, signal.astype(complex), rcond=None)[0]
    return np.log(z) / step_s, residues


# ----------------------------------------------------------------------------- projection


#: Block length of the powers z^k (z^(B a + b) = (z^B)^a z^b: two short running products
#: and one outer product instead of a complex exp, cos and sin per sample).
POWER_BLOCK = 64


class _Grid:
    """Sample times, with the uniform prefix t_k = k dt recognised (a simulation's grid;
    the appended stopping point, if any, is the tail)."""

    def __init__(self, time: np.ndarray) -> None:
        self.time = time
        n = time.size
        step = float(time[1] - time[0])
        self.step = step
        uniform = 0
        if step > 0.0:
            for count in (n, n - 1):
                k = np.arange(count)
                if count >= 2 and np.max(np.abs(time[:count] - k * step)) <= 1e-9 * time[-1]:
                    uniform = count
                    break
        self.uniform = uniform
        self.tail = time[uniform:]

    def exponential(self, b: float, omega: float) -> np.ndarray | None:
        """exp((b + i omega) t) at the samples; None where the reference clips it (growth
        beyond e^MAX_GROWTH, decay beyond e^-(10 MAX_GROWTH)): use :func:`_clipped`."""
        exponent = b * float(self.time[-1])
        if not -10.0 * reference.MAX_GROWTH <= exponent <= reference.MAX_GROWTH:
            return None
        count = self.uniform
        if count < POWER_BLOCK:
            return np.exp(complex(b, omega) * self.time)
        z = np.exp(complex(b, omega) * self.step)
        small = np.empty(POWER_BLOCK, dtype=complex)
        small[0] = 1.0
        small[1:] = z
        small = np.cumprod(small)
        blocks = -(-count // POWER_BLOCK)
        big = np.empty(blocks, dtype=complex)
        big[0] = 1.0
        big[1:] = small[-1] * z
        big = np.cumprod(big)
        out = np.empty(self.time.size, dtype=complex)
        out[:count] = np.outer(big, small).ravel()[:count]
        if self.tail.size:
            out[count:] = np.exp(complex(b, omega) * self.tail)
        return out


def _clipped(time: np.ndarray, b: float, omega: float) -> np.ndarray:
    """The reference's envelope exp(clip(b t)) times exp(i omega t), evaluated directly."""
    envelope = np.exp(np.clip(b * time, -reference.MAX_GROWTH * 10.0, reference.MAX_GROWTH))
    return envelope * np.exp(1j * omega * time)


class _Projection:
    """The variable-projection problem of one guess on (time, signal).

    ``kinds[m]`` says whether mode m oscillates (nonlinear B, omega; linear c, s) or not
    (nonlinear B; linear c).  ``offset`` adds a constant column.
    """

    def __init__(self, time: np.ndarray, signal: np.ndarray, kinds: tuple[bool, ...],
                 offset: bool) -> None:
        self.time, self.signal, self.kinds, self.offset = time, signal, kinds, offset
        self.grid = _Grid(time)

    def basis(self, theta: np.ndarray) -> np.ndarray:
        """Phi: per oscillating mode e^{Bt} cos wt, e^{Bt} sin wt; per aperiodic one e^{Bt}."""
        columns, index = [], 0
        for oscillating in self.kinds:
            omega = float(theta[index + 1]) if oscillating else 0.0
            b = float(theta[index])
            values = self.grid.exponential(b, omega)
            if values is None:
                values = _clipped(self.time, b, omega)
            columns.append(values.real)
            if oscillating:
                columns.append(values.imag)
            index += 2 if oscillating else 1
        if self.offset:
            columns.append(np.ones_like(self.time))
        return np.column_stack(columns)

    def evaluate(self, theta: np.ndarray):
        """(residual, state for :meth:`jacobian`) or None when not finite or singular.

        The amplitudes solve the normal equations of the (at most five-column) basis; a
        basis too ill-conditioned for them (two modes collapsing onto one pole) fails, as
        the reference's fit of it is degenerate too.
        """
        phi = self.basis(theta)
        if not np.all(np.isfinite(phi)):
            return None
        gram = phi.T @ phi
        try:
            gram_inverse = np.linalg.inv(gram)
        except np.linalg.LinAlgError:
            return None
        linear = gram_inverse @ (phi.T @ self.signal)
        residual = self.signal - phi @ linear
        if not (np.all(np.isfinite(linear)) and np.all(np.isfinite(residual))):
            return None
        return residual, (phi, gram_inverse, linear)

    def jacobian(self, state) -> np.ndarray:
        """Kaufman's Jacobian of r = (I - P) y: -(I - P) (dPhi/dtheta) a."""
        phi, gram_inverse, linear = state
        derivative, index = [], 0
        time = self.time
        for oscillating in self.kinds:
            if oscillating:
                c, s = linear[index], linear[index + 1]
                cos, sin = phi[:, index], phi[:, index + 1]
                derivative.append(time * (c * cos + s * sin))
                derivative.append(time * (s * cos - c * sin))
                index += 2
            else:
                derivative.append(time * (linear[index] * phi[:, index]))
                index += 1
        d = np.column_stack(derivative)
        return -(d - phi @ (gram_inverse @ (phi.T @ d)))

    def modes(self, theta: np.ndarray, linear: np.ndarray):
        """Modes as (b, omega, c, s) and the offset."""
        out, t_index, l_index = [], 0, 0
        for oscillating in self.kinds:
            if oscillating:
                out.append((float(theta[t_index]), float(theta[t_index + 1]),
                            float(linear[l_index]), float(linear[l_index + 1])))
                t_index += 2
                l_index += 2
            else:
                out.append((float(theta[t_index]), 0.0, float(linear[l_index]), 0.0))
                t_index += 1
                l_index += 1
        return out, (float(linear[-1]) if self.offset else 0.0)


def _levenberg_marquardt(problem: _Projection, theta: np.ndarray, scale: np.ndarray,
                         iterations: int, tolerance: float, evaluated=None):
    """Minimise ||r(theta)||^2; returns (theta, residual, linear) or None.

    Levenberg-Marquardt on the Gauss-Newton normal equations damped by their diagonal
    (MINPACK's ``x_scale='jac'``), with Nielsen's update of the damping from the gain ratio
    (Madsen, Nielsen & Tingleff, *Methods for non-linear least squares problems*, 2004,
    sec. 3.2); a step is taken only if it lowers the residual.  Converged when every
    parameter moved by less than ``tolerance * scale`` or the cost fell by less than
    ``RELATIVE_DECREASE`` of itself.
    """
    found = evaluated if evaluated is not None else problem.evaluate(theta)
    if found is None:
        return None
    residual, state = found
    jac = problem.jacobian(state)
    cost = float(residual @ residual)
    normal, gradient = jac.T @ jac, jac.T @ residual
    damping, growth = 1e-3, 2.0
    for _ in range(iterations):
        diagonal = np.maximum(np.diag(normal), 1e-300)
        try:
            step = -np.linalg.solve(normal + damping * np.diag(diagonal), gradient)
        except np.linalg.LinAlgError:
            damping *= growth
            growth *= 2.0
            continue
        small = bool(np.all(np.abs(step) <= tolerance * scale))
        trial = theta + step
        new = problem.evaluate(trial)
        new_cost = float(new[0] @ new[0]) if new is not None else math.inf
        predicted = -float(step @ (2.0 * gradient + normal @ step))
        if new_cost <= cost:
            decrease = (cost - new_cost) / cost if cost > 0.0 else 0.0
            gain = (cost - new_cost) / predicted if predicted > 0.0 else 0.0
            theta, (residual, state), cost = trial, new, new_cost
            if small or decrease <= RELATIVE_DECREASE:
                break
            jac = problem.jacobian(state)
            normal, gradient = jac.T @ jac, jac.T @ residual
            damping *= max(1.0 / 3.0, 1.0 - (2.0 * gain - 1.0) ** 3)
            damping = max(damping, 1e-15)
            growth = 2.0
        else:
            if small:
                break
            damping *= growth
            growth *= 2.0
            if damping > 1e15:
                break
    return theta, residual, state[2]


def _start(guess, resolution: float):
    """(kinds, theta, scale) of a guess of pencil modes."""
    kinds = tuple(mode.omega > 0.0 for mode in guess)
    theta, scale = [], []
    for mode in guess:
        theta += [mode.b, mode.omega] if mode.omega > 0.0 else [mode.b]
        scale += [abs(mode.b) + resolution, abs(mode.omega) + resolution] if mode.omega > 0.0 \
            else [abs(mode.b) + resolution]
    return kinds, np.asarray(theta, float), np.asarray(scale, float)


def coarse_stride(samples: int) -> int:
    """Stride of the coarse pass for a record of ``samples`` (1: no coarse pass)."""
    return COARSE_STRIDE if samples >= COARSE_STRIDE * COARSE_MIN_SAMPLES else 1


#: A candidate whose cost on all samples after the coarse pass exceeds the best polished
#: cost by this factor is not polished: polishing lowers a coarse optimum's cost by far
#: less (the coarse and full optima of a smooth record nearly coincide).
PRUNE_FACTOR = 1.5


def _at_singular_limit(modes, kinds, resolution: float) -> bool:
    """Whether an oscillating mode ran towards omega = 0, where the projected problem
    (not the reference's) has a finite limit: span{e^{Bt}, t e^{Bt}}, a double real pole,
    reached by the reference only with diverging amplitudes.  The reference's path stays
    away from it, so such a guess is refined as the reference does."""
    return any(oscillating and abs(mode[1]) < resolution
               for mode, oscillating in zip(modes, kinds, strict=True))


def _reference_refinement(time, signal, guess, offset: bool):
    """The reference's refinement of a guess (MINPACK on all parameters)."""
    constant = 0.0 if offset else None
    try:
        return reference._least_squares(time, signal, guess, constant)
    except (ValueError, np.linalg.LinAlgError):
        return [(math.nan,) * 4], math.nan, np.full(1, math.nan)


def _best_fit(time, signal, start, offset: bool, resolution: float):
    """:func:`iadsim.analysis.fit._best_fit` with the projected refinement.

    Every candidate gets the coarse pass; then they are polished in order of their cost on
    all samples, skipping those that cannot beat the best polished non-degenerate fit
    (``PRUNE_FACTOR``).  Returns (modes, offset, R^2, SS_res) or None.
    """
    duration = float(time[-1])
    total_ss = float(np.sum((signal - signal.mean()) ** 2))
    total_energy = sum(mode.energy for mode in start)
    seconds = [mode for mode in start[1:]
               if reference._distinct(mode.b, mode.omega, start[0].b, start[0].omega,
                                      resolution)
               and mode.energy > reference.ABSENT_MODE_ENERGY * total_energy
               ][:reference.SECOND_MODE_TRIES]
    guesses = [[start[0], second] for second in seconds] + [start[:1]]
    stride = coarse_stride(time.size)
    candidates = []
    with np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore"):
        for order, guess in enumerate(guesses):
            kinds, theta, scale = _start(guess, resolution)
            if stride > 1:
                coarse = _Projection(time[::stride], signal[::stride], kinds, offset)
                found = _levenberg_marquardt(coarse, theta, scale, COARSE_ITERATIONS,
                                             COARSE_TOLERANCE)
                if found is not None:
                    theta = found[0]
            full = _Projection(time, signal, kinds, offset)
            evaluated = full.evaluate(theta)
            if evaluated is None and stride > 1:  # the coarse pass went astray
                theta = _start(guess, resolution)[1]
                evaluated = full.evaluate(theta)
            if evaluated is None:
                continue
            cost = float(evaluated[0] @ evaluated[0])
            candidates.append((cost, order, len(guess), full, theta, scale, evaluated))
        candidates.sort(key=lambda item: (item[0], item[1]))
        best = None
        for cost, order, size, full, theta, scale, evaluated in candidates:
            if stride > 1 and best is not None and cost > PRUNE_FACTOR * best[3]:
                break  # (a coarse optimum's cost; without the coarse pass, a start's)
            found = _levenberg_marquardt(full, theta, scale, POLISH_ITERATIONS,
                                         POLISH_TOLERANCE, evaluated)
            if found is None:
                continue
            theta, residual, linear = found
            modes, constant = full.modes(theta, linear)
            if _at_singular_limit(modes, full.kinds, resolution):
                modes, constant, residual = _reference_refinement(time, signal,
                                                                  guesses[order], offset)
            ss_res = float(residual @ residual)
            if not (math.isfinite(ss_res) and all(math.isfinite(v) for m in modes for v in m)):
                continue
            if size == 2 and reference._degenerate(modes, duration, resolution):
                continue
            if best is None or ss_res < best[3]:
                best = (modes, constant, 1.0 - ss_res / total_ss, ss_res)
    return best


def _fit(time_s, alpha_deg, r2_threshold: float, offset: bool) -> FitResult:
    problem, time, signal = reference._checked_signal(time_s, alpha_deg)
    if problem:
        return reference._rejected(problem)
    scale = float(np.max(np.abs(signal)))
    unit = signal / scale
    t0 = float(time[0])
    local = time - t0
    duration = float(local[-1])
    resolution = reference.DISTINCT_MODE_FRACTION * 2.0 * math.pi / duration
    step, uniform = reference._uniform(local, unit)
    try:
        poles, residues = pencil_poles(uniform, step)
    except np.linalg.LinAlgError as error:
        return reference._rejected(f"matrix pencil failed: {error}")
    start = reference._modes_from_poles(poles, residues, duration)
    if offset:  # poles at s ~ 0 (a constant) are the offset term, not a mode
        start = [m for m in start if not (m.omega == 0.0 and abs(m.b) < resolution)]
    if not start:
        return reference._rejected("matrix pencil found no signal poles")
    best = _best_fit(local, unit, start, offset, resolution)
    if best is None:
        return reference._rejected("least-squares refinement failed")
    return reference._result(*best, scale=scale, t0=t0, duration=duration,
                             samples=signal.size, r2_threshold=r2_threshold)


def fit_decay_fast(time_s, alpha_deg, *, r2_threshold: float = reference.PAPER_R2_THRESHOLD,
                   offset: bool = False) -> FitResult:
    """:func:`iadsim.analysis.fit.fit_decay` by variable projection (see the module notes);
    same parameters, same :class:`FitResult`, never raises for a bad signal."""
    checks.in_range("r2_threshold", r2_threshold, 0.0, 1.0)
    with threadpool_limits(1):
        return _fit(time_s, alpha_deg, r2_threshold, offset)


def fit_many(series: Iterable, *, r2_threshold: float = reference.PAPER_R2_THRESHOLD,
             projection: bool = False) -> list[FitResult]:
    """The eq-28 fit of each ``(time_s, alpha_deg)`` in ``series``, BLAS held to one thread
    for all (a sweep calls this once per chunk).

    ``projection=False`` (what sweeps use): the reference :func:`fit_decay`, whose answers
    the maps and claims were made with (its MINPACK run on a shared-basis evaluation, 2.5x
    the speed it had); ``True``: :func:`fit_decay_fast` (now only ~1.1x the reference's
    speed on the free-flight neutral map, and not yet its answers on free flight:
    docs/analysis.md).  Either way the bits do not depend on the process.
    """
    checks.in_range("r2_threshold", r2_threshold, 0.0, 1.0)
    with threadpool_limits(1):
        if projection:
            return [_fit(time_s, alpha_deg, r2_threshold, False) for time_s, alpha_deg in series]
        return [reference.fit_decay(time_s, alpha_deg, r2_threshold=r2_threshold)
                for time_s, alpha_deg in series]


__all__ = ["fit_decay_fast", "fit_many", "pencil_poles"]
