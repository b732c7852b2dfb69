"""The matrix pencil of the eq-28 fit: the poles and residues of a record, and the real
modes they start the refinement from (:func:`iadsim.analysis.fit.fit_decay`, step 1).

Matrix-pencil method: Hua & Sarkar, IEEE Trans. ASSP 38(5), 1990; Sarkar & Pereira, IEEE
Antennas Propag. Mag. 37(1), 1995 (docs/analysis.md section 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from iadsim.analysis.fit_refinement import MAX_GROWTH

#: Matrix-pencil parameter L is N/3 (Hua & Sarkar 1990's recommended N/3..N/2) but at most
#: this many Hankel columns, which keeps the pencil at ~2 ms for a 1000-sample signal.
MAX_PENCIL_COLUMNS = 80

#: At most this many poles are kept from the pencil before the two strongest modes are
#: chosen (over-estimating the order and discarding weak poles is more robust in noise).
MAX_PENCIL_POLES = 12

#: A singular value of the Hankel matrix counts as signal when above this fraction of the
#: largest one (and above the noise plateau, see :func:`model_order`); the Gram-matrix route of
#: :func:`pencil_poles` resolves singular values down to about sqrt(eps) = 1.5e-8.
SINGULAR_FLOOR = 1e-7

#: Factor over the noise plateau of the Hankel singular values (see :func:`model_order`).
NOISE_PLATEAU_FACTOR = 2.0

#: A second mode whose share of the signal energy is below this is "absent": one-mode fit.
ABSENT_MODE_ENERGY = 1e-6

#: Relative non-uniformity of the time step above which the pencil works on a resampled grid.
UNIFORM_STEP_RTOL = 1e-6


def uniform_grid(time: np.ndarray, signal: np.ndarray) -> tuple[float, np.ndarray]:
    """(step, samples) on a uniform grid: the data itself when already uniform."""
    steps = np.diff(time)
    step = float(np.median(steps))
    if np.max(np.abs(steps - step)) <= UNIFORM_STEP_RTOL * step:
        return step, signal
    count = int(round((time[-1] - time[0]) / step)) + 1
    grid = time[0] + step * np.arange(count)
    return step, np.interp(grid, time, signal)


def model_order(singular: np.ndarray) -> int:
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
    order = model_order(singular)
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
    vandermonde = block_powers(z, n)
    residues = np.linalg.lstsq(vandermonde, signal.astype(complex), rcond=None)[0]
    return np.log(z) / step_s, residues


def block_powers(z: np.ndarray, count: int) -> np.ndarray:
    """z_i^k for k < count (row k) by blocks, z^{K j + i} = z^{K j} z^i with K ~ sqrt(count):
    2 sqrt(count) complex powers per pole instead of count (``z ** k`` of complex z cost
    20 ms of a 4000-sample record), each within a few ulp of ``z ** k``."""
    block = math.isqrt(max(count - 1, 0)) + 1
    fine = z[None, :] ** np.arange(block)[:, None]
    coarse = z[None, :] ** (block * np.arange(-(-count // block)))[:, None]
    return (coarse[:, None, :] * fine[None, :, :]).reshape(-1, z.size)[:count]


def window_energy(b: float, duration: float) -> float:
    """Integral of e^{2bt} over [0, duration] (exponent clipped to stay finite)."""
    exponent = min(2.0 * b * duration, 700.0)
    if abs(exponent) < 1e-9:
        return duration
    return math.expm1(exponent) / (2.0 * b)


def distinct(b1: float, w1: float, b2: float, w2: float, resolution: float) -> bool:
    """Whether two poles b + i w are separable modes: frequencies apart by the resolution,
    or, for two slow (below-resolution) frequencies, decay rates apart by it."""
    w1, w2 = abs(w1), abs(w2)
    if abs(w1 - w2) >= resolution:
        return True
    return max(w1, w2) < resolution and abs(b1 - b2) >= resolution


def degenerate(modes, duration: float, resolution: float) -> bool:
    """A refined two-mode fit that collapsed onto one pole or left one mode negligible."""
    (b1, w1, c1, s1), (b2, w2, c2, s2) = modes
    if not distinct(b1, w1, b2, w2, resolution):
        return True
    energies = [(c1 * c1 + s1 * s1) * window_energy(b1, duration),
                (c2 * c2 + s2 * s2) * window_energy(b2, duration)]
    return min(energies) <= ABSENT_MODE_ENERGY * sum(energies)


@dataclass(frozen=True)
class PencilMode:
    """A starting mode: decay, frequency (0 for an aperiodic pole), cos and sin amplitudes."""

    b: float
    omega: float
    c: float
    s: float
    energy: float


def modes_from_poles(poles, residues, duration: float) -> list[PencilMode]:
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
        modes.append(PencilMode(b, omega, c, s, (c * c + s * s) * window_energy(b, duration)))
    return sorted(modes, key=lambda mode: -mode.energy)
