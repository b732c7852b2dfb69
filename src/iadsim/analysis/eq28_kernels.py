"""Compiled loops of :class:`iadsim.analysis.eq28_terms.Problems`: the eq-28 residuals and
normal equations of many refinement problems, one problem after another.

The arithmetic is that module's (coarse-times-fine exponentials on blocks of the uniform
grid, the normal equations through the Gram matrices of the fine rows F and the coarse
vectors V, see :func:`iadsim.analysis.eq28_terms._nonzeros`); here it runs as loops
compiled by numba, so a problem costs its arithmetic and no array temporaries.

Reproducibility: each problem is one loop nest over its own data, so its bits depend on
nothing else -- not on the other problems of a call, their number or the padded widths
(the loops stop at the problem's own counts), not on BLAS threads.  The compiler may
reassociate sums to vectorise them (``fastmath`` reassociation and contraction only: NaN
and infinity keep their IEEE meaning); that order is fixed by the compiled code, the same
for every problem and call on a machine (another CPU may vectorise differently, as its
BLAS does).

Arguments are the :class:`~iadsim.analysis.eq28_terms.Problems` arrays (rows: the
problems of the batch) and ``index``, the batch rows being evaluated; outputs are rows
aligned with ``index``; ``residual_rows[r]`` is the row of problem ``r``'s residuals in the
residual arrays.  Problems the caller marks ``clipped`` are skipped (left zero): their
model clips a growing exponential and the reference model evaluates them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Samples per block (``eq28_terms.BLOCK``) and parameter slots (``eq28_terms.SLOTS``).
BLOCK = 64
SLOTS = 9

_CACHE = True  # (compiled code kept beside the module: a new process loads it in ~0.1 s)

#: Reassociation and contraction only (see above).
_FASTMATH = {"reassoc", "contract"}


@njit(cache=_CACHE, fastmath=_FASTMATH)
def _factors(x, step, count, fine, coarse, units):
    """fine[m, i] = e^{p_m i dt}, coarse[m, j] = e^{p_m K j dt} (j <= count: the last one
    starts the partial block) as running products, units[m] = (s + i c) of mode m
    (p_m = B + i w)."""
    for m in range(2):
        pole = complex(x[4 * m], x[4 * m + 1])
        units[m] = complex(x[4 * m + 3], x[4 * m + 2])
        factor = np.exp(pole * step)
        fine[m, 0] = 1.0
        for i in range(1, BLOCK):
            fine[m, i] = fine[m, i - 1] * factor
        factor = np.exp(pole * (BLOCK * step))
        coarse[m, 0] = 1.0
        for j in range(1, count + 1):
            coarse[m, j] = coarse[m, j - 1] * factor


@njit(cache=_CACHE, fastmath=_FASTMATH)
def _extra_exponential(x, m, k, t, on_grid, count, fine, coarse):
    """e^{p_m t} at extra sample k: on the grid (k < on_grid) the partial block's coarse
    factor times the fine one, off it (an appended stopping point) the exponential."""
    if k < on_grid:
        return coarse[m, count] * fine[m, k]
    return np.exp(complex(x[4 * m], x[4 * m + 1]) * t)


@njit(cache=_CACHE, fastmath=_FASTMATH)
def _fine_rows(fine, dt, rows_f):
    """F (9, BLOCK): [Re Zf, Im Zf, Tf Re Zf, Tf Im Zf] of each mode, then ones."""
    for i in range(BLOCK):
        tf = i * dt
        for m in range(2):
            re, im = fine[m, i].real, fine[m, i].imag
            rows_f[4 * m, i], rows_f[4 * m + 1, i] = re, im
            rows_f[4 * m + 2, i], rows_f[4 * m + 3, i] = re * tf, im * tf
        rows_f[8, i] = 1.0


@njit(cache=_CACHE, fastmath=_FASTMATH)
def _coarse_vectors(coarse, units, count, dt, vectors):
    """V (13, count): [Tc Im U, Tc Re U, Im U, Re U, Re Zc, Im Zc] of each mode
    (U = (s + i c) Zc), then ones."""
    for j in range(count):
        tc = j * (BLOCK * dt)
        for m in range(2):
            u = units[m] * coarse[m, j]
            vectors[6 * m, j], vectors[6 * m + 1, j] = tc * u.imag, tc * u.real
            vectors[6 * m + 2, j], vectors[6 * m + 3, j] = u.imag, u.real
            vectors[6 * m + 4, j], vectors[6 * m + 5, j] = coarse[m, j].real, coarse[m, j].imag
        vectors[12, j] = 1.0


@njit(cache=_CACHE, fastmath=_FASTMATH)
def _extra_row(x, k, t, on_grid, count, fine, coarse, units, out):
    """The Jacobian row (9) at extra sample k, time t."""
    for m in range(2):
        z = _extra_exponential(x, m, k, t, on_grid, count, fine, coarse)
        u = units[m] * z
        out[4 * m], out[4 * m + 1] = t * u.imag, t * u.real
        out[4 * m + 2], out[4 * m + 3] = z.real, z.imag
    out[8] = 1.0


@njit(cache=_CACHE, fastmath=_FASTMATH)
def residuals(x, index, clipped, step, blocks, extra_count, on_grid, extra_t, signal_blocks,
              signal_extra, out_blocks, out_extra, out_fnorm):
    """Residuals on the blocks (n, width, BLOCK) and at the extra samples (n, extra), and
    their norms, of problems ``index`` at slots ``x`` (padding 0)."""
    width = signal_blocks.shape[1]
    fine = np.empty((2, BLOCK), dtype=np.complex128)
    coarse = np.empty((2, width + 1), dtype=np.complex128)
    units = np.empty(2, dtype=np.complex128)
    rows_f = np.empty((4, BLOCK))
    squares = np.empty(BLOCK)  # (a partial sum per fine sample: independent chains)
    for row in range(index.size):
        out_blocks[row] = 0.0
        out_extra[row] = 0.0
        out_fnorm[row] = 0.0
        if clipped[row]:
            continue
        p = index[row]
        count = blocks[p]
        _factors(x[row], step[p], count, fine, coarse, units)
        offset = x[row, SLOTS - 1]
        for i in range(BLOCK):
            rows_f[0, i], rows_f[1, i] = fine[0, i].real, fine[0, i].imag
            rows_f[2, i], rows_f[3, i] = fine[1, i].real, fine[1, i].imag
            squares[i] = 0.0
        for j in range(count):
            u0, u1 = units[0] * coarse[0, j], units[1] * coarse[1, j]
            c0, c1, c2, c3 = u0.imag, u0.real, u1.imag, u1.real
            for i in range(BLOCK):
                value = (c0 * rows_f[0, i] + c1 * rows_f[1, i] + c2 * rows_f[2, i]
                         + c3 * rows_f[3, i]) + offset - signal_blocks[p, j, i]
                out_blocks[row, j, i] = value
                squares[i] += value * value
        total = 0.0
        for i in range(BLOCK):
            total += squares[i]
        for k in range(extra_count[p]):
            value = offset - signal_extra[p, k]
            for m in range(2):
                value += (units[m] * _extra_exponential(
                    x[row], m, k, extra_t[p, k], on_grid[p], count, fine, coarse)).imag
            out_extra[row, k] = value
            total += value * value
        out_fnorm[row] = np.sqrt(total)


@njit(cache=_CACHE, fastmath=_FASTMATH)
def normal_equations(x, index, clipped, step, blocks, extra_count, on_grid, extra_t,
                     residual_blocks, residual_extra, residual_rows, entry_row, entry_fine,
                     entry_vector, entry_sign, out_normal, out_gradient):
    """J^T J (n, 9, 9) and J^T f (n, 9) of problems ``index`` at slots ``x`` with their
    residuals, by the Gram matrices of F and V (entries: ``eq28_terms._nonzeros``)."""
    width = residual_blocks.shape[1]
    entries = entry_row.size
    fine = np.empty((2, BLOCK), dtype=np.complex128)
    coarse = np.empty((2, width + 1), dtype=np.complex128)
    units = np.empty(2, dtype=np.complex128)
    rows_f = np.empty((SLOTS, BLOCK))
    vectors = np.empty((13, width))
    gram_f = np.empty((SLOTS, SLOTS))
    gram_v = np.empty((13, 13))
    projected = np.empty((SLOTS, width))
    extra_row = np.empty(SLOTS)
    for row in range(index.size):
        out_normal[row] = 0.0
        out_gradient[row] = 0.0
        if clipped[row]:
            continue
        p, own = index[row], residual_rows[row]
        count, dt = blocks[p], step[p]
        _factors(x[row], dt, count, fine, coarse, units)
        _fine_rows(fine, dt, rows_f)
        _coarse_vectors(coarse, units, count, dt, vectors)
        gram_f[:] = 0.0
        for i in range(BLOCK):
            for a in range(SLOTS):
                for b in range(a, SLOTS):
                    gram_f[a, b] += rows_f[a, i] * rows_f[b, i]
        gram_v[:] = 0.0
        for j in range(count):
            for a in range(13):
                for b in range(a, 13):
                    gram_v[a, b] += vectors[a, j] * vectors[b, j]
        for a in range(SLOTS):
            for b in range(a):
                gram_f[a, b] = gram_f[b, a]
        for a in range(13):
            for b in range(a):
                gram_v[a, b] = gram_v[b, a]
        for j in range(count):  # P_j = F f_j (nine chains in registers)
            s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = s8 = 0.0
            for i in range(BLOCK):
                value = residual_blocks[own, j, i]
                s0 += rows_f[0, i] * value
                s1 += rows_f[1, i] * value
                s2 += rows_f[2, i] * value
                s3 += rows_f[3, i] * value
                s4 += rows_f[4, i] * value
                s5 += rows_f[5, i] * value
                s6 += rows_f[6, i] * value
                s7 += rows_f[7, i] * value
                s8 += value
            projected[0, j], projected[1, j], projected[2, j] = s0, s1, s2
            projected[3, j], projected[4, j], projected[5, j] = s3, s4, s5
            projected[6, j], projected[7, j], projected[8, j] = s6, s7, s8
        for e in range(entries):
            total = 0.0
            for j in range(count):
                total += vectors[entry_vector[e], j] * projected[entry_fine[e], j]
            out_gradient[row, entry_row[e]] += entry_sign[e] * total
            for f in range(entries):
                out_normal[row, entry_row[e], entry_row[f]] += (
                    entry_sign[e] * entry_sign[f] * gram_v[entry_vector[e], entry_vector[f]]
                    * gram_f[entry_fine[e], entry_fine[f]])
        for k in range(extra_count[p]):
            _extra_row(x[row], k, extra_t[p, k], on_grid[p], count, fine, coarse, units,
                       extra_row)
            for a in range(SLOTS):
                out_gradient[row, a] += extra_row[a] * residual_extra[own, k]
                for b in range(SLOTS):
                    out_normal[row, a, b] += extra_row[a] * extra_row[b]


@njit(cache=_CACHE, fastmath=_FASTMATH)
def scaled_r(x, index, clipped, step, blocks, extra_count, on_grid, extra_t, residual_blocks,
             residual_extra, residual_rows, inactive, scale, entry_row, entry_fine,
             entry_vector, entry_sign, out_r, out_qtf):
    """R (n, 9, 9) and the first 9 entries of Q^T f of the QR factorisation of
    [J D^-1 | f] (D = diag(``scale``), an ``inactive`` slot's column a unit vector of its
    own) of problems ``index``: F^T = Q_F R_F, then the QR of the stacked rows
    R_F C_j^T (with Q_F^T f_j), the extra samples' rows and the unit rows."""
    width = residual_blocks.shape[1]
    entries = entry_row.size
    fine = np.empty((2, BLOCK), dtype=np.complex128)
    coarse = np.empty((2, width + 1), dtype=np.complex128)
    units = np.empty(2, dtype=np.complex128)
    rows_f = np.empty((SLOTS, BLOCK))
    vectors = np.empty((13, width))
    extra_row = np.empty(SLOTS)
    for row in range(index.size):
        out_r[row] = 0.0
        out_qtf[row] = 0.0
        if clipped[row]:
            continue
        p, own = index[row], residual_rows[row]
        count, dt, extras = blocks[p], step[p], extra_count[p]
        _factors(x[row], dt, count, fine, coarse, units)
        _fine_rows(fine, dt, rows_f)
        _coarse_vectors(coarse, units, count, dt, vectors)
        q_f, r_f = np.linalg.qr(np.ascontiguousarray(rows_f.T))  # (BLOCK, 9), (9, 9)
        base = SLOTS * count
        system = np.zeros((base + extras + SLOTS, SLOTS + 1))
        for j in range(count):
            for i in range(SLOTS):
                line = SLOTS * j + i
                for e in range(entries):
                    system[line, entry_row[e]] += (entry_sign[e] * vectors[entry_vector[e], j]
                                                   * r_f[i, entry_fine[e]])
                total = 0.0
                for k in range(BLOCK):
                    total += q_f[k, i] * residual_blocks[own, j, k]
                system[line, SLOTS] = total
        for k in range(extras):
            _extra_row(x[row], k, extra_t[p, k], on_grid[p], count, fine, coarse, units,
                       extra_row)
            system[base + k, :SLOTS] = extra_row
            system[base + k, SLOTS] = residual_extra[own, k]
        for a in range(SLOTS):
            for line in range(base + extras):
                system[line, a] = 0.0 if inactive[row, a] else system[line, a] / scale[row, a]
            system[base + extras + a, a] = 1.0 if inactive[row, a] else 0.0
        r = np.linalg.qr(system)[1]
        out_r[row] = r[:SLOTS, :SLOTS]
        out_qtf[row] = r[:SLOTS, SLOTS]


__all__ = ["normal_equations", "residuals", "scaled_r"]
