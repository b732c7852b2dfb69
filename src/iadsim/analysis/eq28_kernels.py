"""Compiled loops of :class:`iadsim.analysis.eq28_terms.Problems`: the eq-28 residual,
normal equations and scaled QR factor of one refinement problem.

The arithmetic is that module's (coarse-times-fine exponentials on blocks of the uniform
grid, the normal equations through the Gram matrices of the fine rows F and the coarse
vectors V, see :func:`iadsim.analysis.eq28_terms._nonzeros`); here it runs as loops
compiled by numba, so a problem costs its arithmetic and no array temporaries.  A problem
whose trial point makes a mode grow more than e^MAX_GROWTH over the record is evaluated as
the reference model (:class:`iadsim.analysis.fit_refinement.Eq28Model`) evaluates it, with
the exponent clipped at each sample, sample by sample.

Reproducibility: each problem is one loop nest over its own data, so its bits depend on
nothing else -- not on the other problems of a batch, their number or the padded widths
(the loops stop at the problem's own counts), not on BLAS threads.  The compiler may
reassociate sums to vectorise them (:data:`iadsim.analysis.compiled.FASTMATH`); that
order is fixed by the compiled code, the same for every problem and call on a machine
(another CPU may vectorise differently, as its BLAS does).

``data`` is the tuple :meth:`iadsim.analysis.eq28_terms.Problems.data` (rows: the problems
of a batch), ``p`` the problem's row and ``x`` its nine slots.
"""

from __future__ import annotations

import numpy as np

from iadsim.analysis.compiled import fresh_cache, inner, kernel
from iadsim.analysis.fit import MAX_GROWTH, MIN_EXPONENT
from iadsim.analysis.small_linalg import copy_matrix, householder

#: Samples per block (the fine grid).
BLOCK = 64

#: Parameter slots: (B, w, c, s) of two modes, then the offset.
SLOTS = 9

@kernel
def clipped(x, p, data):
    """Whether a mode of problem ``p`` grows more than e^MAX_GROWTH over its record."""
    duration = data[7][p]
    return x[0] * duration > MAX_GROWTH or x[4] * duration > MAX_GROWTH


@inner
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


@inner
def _terms(x, p, data):
    """(fine, coarse, units) of :func:`_factors` for problem ``p``."""
    count = data[1][p]
    fine = np.empty((2, BLOCK), dtype=np.complex128)
    coarse = np.empty((2, count + 1), dtype=np.complex128)
    units = np.empty(2, dtype=np.complex128)
    _factors(x, data[0][p], count, fine, coarse, units)
    return fine, coarse, units


@inner
def _extra_exponential(x, m, k, t, on_grid, count, fine, coarse):
    """e^{p_m t} at extra sample k: on the grid (k < on_grid) the partial block's coarse
    factor times the fine one, off it (an appended stopping point) the exponential."""
    if k < on_grid:
        return coarse[m, count] * fine[m, k]
    return np.exp(complex(x[4 * m], x[4 * m + 1]) * t)


@inner
def _fine_rows(fine, dt):
    """F (9, BLOCK): [Re Zf, Im Zf, Tf Re Zf, Tf Im Zf] of each mode, then ones."""
    rows_f = np.empty((SLOTS, BLOCK))
    for i in range(BLOCK):
        tf = i * dt
        for m in range(2):
            re, im = fine[m, i].real, fine[m, i].imag
            rows_f[4 * m, i], rows_f[4 * m + 1, i] = re, im
            rows_f[4 * m + 2, i], rows_f[4 * m + 3, i] = re * tf, im * tf
        rows_f[8, i] = 1.0
    return rows_f


@inner
def _coarse_vectors(coarse, units, count, dt):
    """V (13, count): [Tc Im U, Tc Re U, Im U, Re U, Re Zc, Im Zc] of each mode
    (U = (s + i c) Zc), then ones."""
    vectors = np.empty((13, count))
    for j in range(count):
        tc = j * (BLOCK * dt)
        for m in range(2):
            u = units[m] * coarse[m, j]
            vectors[6 * m, j], vectors[6 * m + 1, j] = tc * u.imag, tc * u.real
            vectors[6 * m + 2, j], vectors[6 * m + 3, j] = u.imag, u.real
            vectors[6 * m + 4, j], vectors[6 * m + 5, j] = coarse[m, j].real, coarse[m, j].imag
        vectors[12, j] = 1.0
    return vectors


@inner
def _jacobian_row(u0, u1, z0, z1, t, out):
    """The Jacobian row (9) at a sample of time t with z_m = e^{p_m t}, u_m = (s + i c) z_m."""
    out[0], out[1], out[2], out[3] = t * u0.imag, t * u0.real, z0.real, z0.imag
    out[4], out[5], out[6], out[7] = t * u1.imag, t * u1.real, z1.real, z1.imag
    out[8] = 1.0


@inner
def _sample_times(p, data):
    """The problem's sample times (Tc + Tf on the blocks, then its extra samples)."""
    step, count, extras, extra_t = data[0][p], data[1][p], data[2][p], data[4]
    times = np.empty(count * BLOCK + extras)
    for j in range(count):
        for i in range(BLOCK):
            times[j * BLOCK + i] = j * (BLOCK * step) + i * step
    for k in range(extras):
        times[count * BLOCK + k] = extra_t[p, k]
    return times


@inner
def _clipped_exponential(x, m, t):
    """The reference model's e^{B t} e^{i w t} with B t clipped to [MIN_EXPONENT, MAX_GROWTH]."""
    exponent = min(max(x[4 * m] * t, MIN_EXPONENT), MAX_GROWTH)
    return np.exp(exponent) * np.exp(complex(0.0, x[4 * m + 1] * t))


# ----------------------------------------------------------------------------- residual


@kernel
def residual(x, p, data, out_blocks, out_extra):
    """Problem ``p``'s residual at slots ``x`` into ``out_blocks`` (width, BLOCK) and
    ``out_extra`` (extra), padding 0; returns its norm."""
    count, extras, on_grid = data[1][p], data[2][p], data[3][p]
    extra_t, signal_blocks, signal_extra = data[4], data[5], data[6]
    out_blocks[:] = 0.0
    out_extra[:] = 0.0
    offset = x[SLOTS - 1]
    if clipped(x, p, data):
        times = _sample_times(p, data)
        units = (complex(x[3], x[2]), complex(x[7], x[6]))
        total = 0.0
        for sample in range(times.size):
            t = times[sample]
            value = offset
            for m in range(2):
                value += (units[m] * _clipped_exponential(x, m, t)).imag
            if sample < count * BLOCK:
                value -= signal_blocks[p, sample // BLOCK, sample % BLOCK]
                out_blocks[sample // BLOCK, sample % BLOCK] = value
            else:
                value -= signal_extra[p, sample - count * BLOCK]
                out_extra[sample - count * BLOCK] = value
            total += value * value
        return np.sqrt(total)
    fine, coarse, units = _terms(x, p, data)
    squares = np.zeros(BLOCK)  # (a partial sum per fine sample: independent chains)
    for j in range(count):
        u0, u1 = units[0] * coarse[0, j], units[1] * coarse[1, j]
        c0, c1, c2, c3 = u0.imag, u0.real, u1.imag, u1.real
        for i in range(BLOCK):
            value = (c0 * fine[0, i].real + c1 * fine[0, i].imag + c2 * fine[1, i].real
                     + c3 * fine[1, i].imag) + offset - signal_blocks[p, j, i]
            out_blocks[j, i] = value
            squares[i] += value * value
    total = 0.0
    for i in range(BLOCK):
        total += squares[i]
    for k in range(extras):
        value = offset - signal_extra[p, k]
        for m in range(2):
            value += (units[m] * _extra_exponential(x, m, k, extra_t[p, k], on_grid, count,
                                                    fine, coarse)).imag
        out_extra[k] = value
        total += value * value
    return np.sqrt(total)


# ----------------------------------------------------------------------------- J^T J, J^T f


@inner
def _zero_inactive(active, normal, gradient):
    for a in range(SLOTS):
        if not active[a]:
            gradient[a] = 0.0
            for b in range(SLOTS):
                normal[a, b] = normal[b, a] = 0.0


@inner
def _clipped_normal(x, p, data, residual_blocks, residual_extra, normal, gradient):
    """J^T J and J^T f of a clipped problem, sample by sample (the reference's rows)."""
    count = data[1][p]
    times = _sample_times(p, data)
    units = (complex(x[3], x[2]), complex(x[7], x[6]))
    row = np.empty(SLOTS)
    normal[:] = 0.0
    gradient[:] = 0.0
    for sample in range(times.size):
        t = times[sample]
        z0, z1 = _clipped_exponential(x, 0, t), _clipped_exponential(x, 1, t)
        _jacobian_row(units[0] * z0, units[1] * z1, z0, z1, t, row)
        value = (residual_blocks[sample // BLOCK, sample % BLOCK] if sample < count * BLOCK
                 else residual_extra[sample - count * BLOCK])
        for a in range(SLOTS):
            gradient[a] += row[a] * value
            for b in range(a, SLOTS):
                normal[a, b] += row[a] * row[b]
    for a in range(SLOTS):
        for b in range(a):
            normal[a, b] = normal[b, a]


@inner
def _gram(rows, count):
    """rows[:, :count] rows[:, :count]^T."""
    n = rows.shape[0]
    gram = np.zeros((n, n))
    for k in range(count):
        for a in range(n):
            for b in range(a, n):
                gram[a, b] += rows[a, k] * rows[b, k]
    for a in range(n):
        for b in range(a):
            gram[a, b] = gram[b, a]
    return gram


@inner
def _projected(rows_f, residual_blocks, count):
    """P (9, count): P_j = F f_j (nine chains in registers)."""
    projected = np.empty((SLOTS, count))
    for j in range(count):
        s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = s8 = 0.0
        for i in range(BLOCK):
            value = residual_blocks[j, i]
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
    return projected


@kernel
def normal_equations(x, p, data, tables, residual_blocks, residual_extra, normal, gradient):
    """J^T J (9, 9) and J^T f (9) of problem ``p`` at slots ``x`` with its residual there,
    by the Gram matrices of F and V (``tables``: ``eq28_terms._nonzeros``); inactive slots
    have zero rows."""
    active = data[8][p]
    if clipped(x, p, data):
        _clipped_normal(x, p, data, residual_blocks, residual_extra, normal, gradient)
        _zero_inactive(active, normal, gradient)
        return
    step, count, extras, on_grid, extra_t = data[0][p], data[1][p], data[2][p], data[3][p], data[4]
    entry_row, entry_fine, entry_vector, entry_sign = tables
    fine, coarse, units = _terms(x, p, data)
    rows_f = _fine_rows(fine, step)
    vectors = _coarse_vectors(coarse, units, count, step)
    gram_f, gram_v = _gram(rows_f, BLOCK), _gram(vectors, count)
    projected = _projected(rows_f, residual_blocks, count)
    normal[:] = 0.0
    gradient[:] = 0.0
    entries = entry_row.size
    for e in range(entries):
        total = 0.0
        for j in range(count):
            total += vectors[entry_vector[e], j] * projected[entry_fine[e], j]
        gradient[entry_row[e]] += entry_sign[e] * total
        for f in range(entries):
            normal[entry_row[e], entry_row[f]] += (
                entry_sign[e] * entry_sign[f] * gram_v[entry_vector[e], entry_vector[f]]
                * gram_f[entry_fine[e], entry_fine[f]])
    row = np.empty(SLOTS)
    for k in range(extras):
        t = extra_t[p, k]
        z0 = _extra_exponential(x, 0, k, t, on_grid, count, fine, coarse)
        z1 = _extra_exponential(x, 1, k, t, on_grid, count, fine, coarse)
        _jacobian_row(units[0] * z0, units[1] * z1, z0, z1, t, row)
        for a in range(SLOTS):
            gradient[a] += row[a] * residual_extra[k]
            for b in range(SLOTS):
                normal[a, b] += row[a] * row[b]
    _zero_inactive(active, normal, gradient)


# ----------------------------------------------------------------------------- QR route


@inner
def _r_of(system, scale, active, out_r, out_qtf):
    """R and Q^T f of [system's columns / scale | residual] with an inactive slot's column
    zero, over the unit rows of the inactive slots."""
    lines = system.shape[0]
    for a in range(SLOTS):
        for line in range(lines - SLOTS):
            system[line, a] = system[line, a] / scale[a] if active[a] else 0.0
        system[lines - SLOTS + a, a] = 0.0 if active[a] else 1.0
    householder(system, SLOTS)
    copy_matrix(system, out_r)
    for a in range(SLOTS):
        out_qtf[a] = system[a, SLOTS]


@kernel
def scaled_r(x, p, data, tables, residual_blocks, residual_extra, scale, out_r, out_qtf):
    """R (9, 9) and the first 9 entries of Q^T f of the QR factorisation of
    [J D^-1 | f] (D = diag(``scale``), an inactive slot's column a unit vector of its own):
    F^T = Q_F R_F, then the QR of the stacked rows R_F C_j^T (with Q_F^T f_j), the extra
    samples' rows and the unit rows; a clipped problem's explicit rows."""
    step, count, extras, on_grid, extra_t = data[0][p], data[1][p], data[2][p], data[3][p], data[4]
    active = data[8][p]
    if clipped(x, p, data):
        times = _sample_times(p, data)
        units = (complex(x[3], x[2]), complex(x[7], x[6]))
        system = np.zeros((times.size + SLOTS, SLOTS + 1))
        for sample in range(times.size):
            t = times[sample]
            z0, z1 = _clipped_exponential(x, 0, t), _clipped_exponential(x, 1, t)
            _jacobian_row(units[0] * z0, units[1] * z1, z0, z1, t, system[sample, :SLOTS])
            system[sample, SLOTS] = (residual_blocks[sample // BLOCK, sample % BLOCK]
                                     if sample < count * BLOCK
                                     else residual_extra[sample - count * BLOCK])
        _r_of(system, scale, active, out_r, out_qtf)
        return
    entry_row, entry_fine, entry_vector, entry_sign = tables
    fine, coarse, units = _terms(x, p, data)
    rows_f = _fine_rows(fine, step)
    vectors = _coarse_vectors(coarse, units, count, step)
    # [F^T | f_0 ... f_{count-1}] -> [R_F | Q_F^T f_j]
    factored = np.empty((BLOCK, SLOTS + count))
    for i in range(BLOCK):
        for a in range(SLOTS):
            factored[i, a] = rows_f[a, i]
        for j in range(count):
            factored[i, SLOTS + j] = residual_blocks[j, i]
    householder(factored, SLOTS)
    base = SLOTS * count
    system = np.zeros((base + extras + SLOTS, SLOTS + 1))
    for j in range(count):
        for i in range(SLOTS):
            line = SLOTS * j + i
            for e in range(entry_row.size):
                system[line, entry_row[e]] += (entry_sign[e] * vectors[entry_vector[e], j]
                                               * factored[i, entry_fine[e]])
            system[line, SLOTS] = factored[i, SLOTS + j]
    for k in range(extras):
        t = extra_t[p, k]
        z0 = _extra_exponential(x, 0, k, t, on_grid, count, fine, coarse)
        z1 = _extra_exponential(x, 1, k, t, on_grid, count, fine, coarse)
        _jacobian_row(units[0] * z0, units[1] * z1, z0, z1, t, system[base + k, :SLOTS])
        system[base + k, SLOTS] = residual_extra[k]
    _r_of(system, scale, active, out_r, out_qtf)


fresh_cache(__name__)

__all__ = ["BLOCK", "SLOTS", "clipped", "normal_equations", "residual", "scaled_r"]
