"""The least-squares refinement of the eq-28 fit: the model of a guess of modes, its residual
and Jacobian, and MINPACK's Levenberg-Marquardt (:func:`iadsim.analysis.fit.fit_decay`,
step 2).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from iadsim.analysis.fit_pencil import PencilMode

#: Largest growth exp(B T) over the record that a mode may have (pencil poles beyond it are
#: spurious, and the model's exponentials are capped there in the refinement).
MAX_GROWTH = 60.0

#: Lowest exponent B t the model's exponentials are clipped at (e^-600 ~ 1e-261).
MIN_EXPONENT = -10.0 * MAX_GROWTH

#: Levenberg-Marquardt evaluation budget per start (a good start converges in 10-30).
MAX_EVALUATIONS = 200

#: MINPACK's ftol, xtol and gtol of the refinement.
TOLERANCE = 1e-12


def unpack(params: np.ndarray, kinds: tuple[bool, ...]):
    """Yield (b, omega, c, s) per mode; ``kinds`` says which modes oscillate."""
    index = 0
    for oscillating in kinds:
        if oscillating:
            yield params[index], params[index + 1], params[index + 2], params[index + 3]
            index += 4
        else:
            yield params[index], 0.0, params[index + 1], 0.0
            index += 2


class Samples:
    """Sample times with their uniform prefix t_k = k dt recognised (a simulation's grid;
    an appended stopping point is the tail).

    On the prefix, with k = K j + i (K = ceil(sqrt(N))), e^{(B + i w) t_k} is the product
    e^{(B + i w) K j dt} e^{(B + i w) i dt}: about 2 sqrt(N) complex exponentials and one
    outer product instead of an exp, a cos and a sin per sample (a cos cost 46 ns per
    sample here), each value within a few ulp of the direct one.
    """

    def __init__(self, time: np.ndarray) -> None:
        self.time = time
        self.uniform = uniform_prefix(time)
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


def uniform_prefix(time: np.ndarray) -> int:
    """Length of the prefix with t_k = k (t_1 - t_0) to rounding (0 when t_0 != 0)."""
    if time.size < 2 or time[0] != 0.0:
        return 0
    step = float(time[1])
    tolerance = 8.0 * np.finfo(float).eps * float(time[-1])
    for count in (time.size, time.size - 1):
        if np.max(np.abs(time[:count] - step * np.arange(count))) <= tolerance:
            return count
    return 0


class Eq28Model:
    """Eq (28) for one guess on (time, signal): residual and Jacobian (rows: d/d parameter,
    MINPACK's ``col_deriv``) share the exponentials of the parameter vector evaluated last
    (MINPACK asks for the Jacobian at the point whose residual it has just accepted).

    Per oscillating mode, with z = e^{(B + i w) t} and u = (s + i c) z:
    e^{Bt}(c cos wt + s sin wt) = Im u, its w-derivative t Re u, B-derivative t Im u,
    c- and s-derivatives Re z, Im z.
    """

    def __init__(self, samples: Samples, signal: np.ndarray, kinds: tuple[bool, ...],
                 offset: bool) -> None:
        self.samples, self.signal, self.kinds, self.offset = samples, signal, kinds, offset
        self._key, self._terms = None, []

    def _terms_at(self, params: np.ndarray):
        """Per mode (z, u) as above; for an aperiodic mode (e^{Bt}, c e^{Bt})."""
        key = params.tobytes()
        if key != self._key:
            terms = []
            for (b, omega, c, s), oscillating in zip(unpack(params, self.kinds), self.kinds,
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


def start_vector(guess: list[PencilMode]) -> tuple[tuple[bool, ...], np.ndarray]:
    """(kinds, parameter vector in ``unpack`` order) of a guess of pencil modes; an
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


def least_squares(time, signal, start: list[PencilMode], constant: float | None,
                   samples: Samples | None = None):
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
    model = Eq28Model(samples if samples is not None else Samples(time), signal, kinds, offset)
    with np.errstate(over="ignore", invalid="ignore"):
        if not np.all(np.isfinite(model.residual(x0))):
            raise ValueError("Residuals are not finite in the initial point.")
        x, _, info, _, code = leastsq(model.residual, x0, Dfun=model.jacobian_rows,
                                      full_output=True, col_deriv=True, ftol=TOLERANCE,
                                      xtol=TOLERANCE, gtol=TOLERANCE, maxfev=MAX_EVALUATIONS)
    modes = [tuple(float(v) for v in mode) for mode in unpack(x, kinds)]
    return modes, (float(x[-1]) if offset else 0.0), info["fvec"], refinement_stop(int(code))
