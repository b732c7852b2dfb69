"""Many eq-28 refinement problems at once, by blocks of the uniform time grid: residuals
and normal equations without forming the m x n Jacobians.

Every problem (a record and a start of :func:`iadsim.analysis.fit.fit_decay`) has nine
parameter slots, (B, w, c, s) of two modes and the offset; a slot the problem does not
have (a second mode, w and s of an aperiodic mode, the offset) is held at 0 and its row
of the normal equations is the identity's.  An aperiodic mode is then an oscillating one
with w = s = 0, since Im((s + i c) e^{Bt}) = c e^{Bt}.

On the grid t_k = k dt write k = K j + i (K = ``BLOCK``).  A mode's e^{(B + i w) t_k} is the
product Zc_j Zf_i of a coarse factor e^{(B + i w) K j dt} and a fine one e^{(B + i w) i dt},
and t_k = Tc_j + Tf_i.  Every Jacobian row of eq (28), and the model itself, is then a sum of
coarse-times-fine products over the fine rows F = [Re Zf, Im Zf, Tf Re Zf, Tf Im Zf] of each
mode (and ones for the offset).  With row a of the Jacobian on the blocks equal to C_a F
(C_a: blocks x 9 coarse coefficients):

    (J^T J)_ab = sum_j C_a[j] (F F^T) C_b[j]^T,      (J^T f)_a = sum_j C_a[j] . (F f_j),

a few small matrix products instead of the m x n Jacobian and its m x n x n product.  The
samples that do not fill a block (the last partial block and an appended stopping point)
are added term by term.  Residuals and normal equations agree with
:class:`iadsim.analysis.fit._Model` to a few ulp (``tests/unit/test_fast_fit.py``).

Where a trial point makes a mode grow beyond the limit at which that model clips the
exponential, the problem is evaluated by that model itself (see :meth:`Problems._clipped`).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from iadsim.analysis import fit

#: Samples per block (the fine grid).
BLOCK = 64

#: Parameter slots: (B, w, c, s) of two modes, then the offset.
SLOTS = 9
OFFSET_SLOT = 8

def _nonzeros():
    """The non-zero coarse coefficients of the Jacobian rows: (row, fine row, coarse vector,
    sign) with row a on the blocks = sum over its entries of sign * V[vector] x F[fine row].

    Per mode m, the fine rows are F[4m + q] = [Re Zf, Im Zf, Tf Re Zf, Tf Im Zf][q] and the
    coarse vectors V[6m + v] = [Tc Im U, Tc Re U, Im U, Re U, Re Zc, Im Zc][v],
    U = (s + i c) Zc.  From e^{Bt}(c cos wt + s sin wt) = Im u, u = (s + i c) z, t = Tc + Tf:
    d/dB = t Im u, d/dw = t Re u, d/dc = Re z, d/ds = Im z.  The offset's row is ones
    (F[8]) times the block mask (V[12]).
    """
    per_mode = [  # (row, fine row, vector, sign)
        (0, 0, 0, 1.0), (0, 1, 1, 1.0), (0, 2, 2, 1.0), (0, 3, 3, 1.0),  # t Im u
        (1, 0, 1, 1.0), (1, 1, 0, -1.0), (1, 2, 3, 1.0), (1, 3, 2, -1.0),  # t Re u
        (2, 0, 4, 1.0), (2, 1, 5, -1.0),  # Re z
        (3, 0, 5, 1.0), (3, 1, 4, 1.0),  # Im z
    ]
    entries = [(4 * m + r, 4 * m + q, 6 * m + v, sign)
               for m in range(2) for r, q, v, sign in per_mode]
    entries.append((OFFSET_SLOT, OFFSET_SLOT, 12, 1.0))
    rows, fine, vectors, signs = (np.array(column) for column in zip(*entries, strict=True))
    gather = np.zeros((rows.size, SLOTS))
    gather[np.arange(rows.size), rows] = 1.0
    return fine.astype(int), vectors.astype(int), signs, gather


_FINE, _VECTOR, _SIGN, _GATHER = _nonzeros()
_SIGNS = np.outer(_SIGN, _SIGN)


def _rows(array: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``array[index]``, without a copy when ``index`` is every row in order."""
    if index.size == array.shape[0] and (index.size == 0 or index[-1] == index.size - 1):
        return array
    return array[index]


def slots_of(kinds: tuple[bool, ...], offset: bool) -> list[int]:
    """The slots of the reference's parameter vector (``fit._unpack`` order)."""
    slots = []
    for mode, oscillating in enumerate(kinds):
        slots += [4 * mode + k for k in ((0, 1, 2, 3) if oscillating else (0, 2))]
    return slots + ([OFFSET_SLOT] if offset else [])


def blockable(time: np.ndarray) -> bool:
    """Whether a record (local time from 0) has a uniform prefix of two blocks or more."""
    return fit._uniform_prefix(time) >= 2 * BLOCK


class Evaluation:
    """The terms and residuals of problems at their points (rows: problems)."""

    FIELDS = ("coarse", "fine", "extra_z", "u", "u_extra", "blocks", "extra", "fnorm")

    def __init__(self, *values) -> None:
        for name, value in zip(self.FIELDS, values, strict=True):
            setattr(self, name, value)

    @property
    def terms(self):
        return self.coarse, self.fine, self.extra_z, self.u, self.u_extra

    def take(self, rows: np.ndarray) -> Evaluation:
        return Evaluation(*(getattr(self, name)[rows] for name in self.FIELDS))


class Problems:
    """Refinement problems: ``records[p]`` is (local time, unit signal), ``kinds[p]`` the
    modes' kinds, ``offsets[p]`` whether an offset is fitted.  Every record must be
    :func:`blockable`."""

    def __init__(self, records, kinds, offsets) -> None:
        count = len(records)
        self.records, self.kinds, self.offsets = records, kinds, offsets
        self.slots = [slots_of(k, o) for k, o in zip(kinds, offsets, strict=True)]
        self.active = np.zeros((count, SLOTS), dtype=bool)
        for p, slots in enumerate(self.slots):
            self.active[p, slots] = True
        uniform = np.array([fit._uniform_prefix(time) for time, _ in records])
        self.blocks = uniform // BLOCK
        split = self.blocks * BLOCK
        extra = np.array([time.size for time, _ in records]) - split
        # The extra samples (a partial block and at most one appended point) are at most
        # BLOCK; a fixed width keeps every sum over them independent of the other problems.
        width, extra_width = int(self.blocks.max()), BLOCK
        if int(extra.max()) > extra_width:
            raise ValueError("a record with more than one point off its uniform grid")
        self.step = np.array([float(time[1]) for time, _ in records])
        self.duration = np.array([float(time[-1]) for time, _ in records])
        self.block_mask = np.arange(width)[None, :] < self.blocks[:, None]
        self.extra_mask = np.arange(extra_width)[None, :] < extra[:, None]
        # Padding holds t = 0 (finite exponentials) and is masked out of every sum.
        self.coarse_t = np.where(self.block_mask, np.arange(width)[None, :]
                                 * (BLOCK * self.step)[:, None], 0.0)
        self.fine_t = np.arange(BLOCK)[None, :] * self.step[:, None]
        self.extra_t = np.zeros((count, extra_width))
        self.signal_blocks = np.zeros((count, width, BLOCK))
        self.signal_extra = np.zeros((count, extra_width))
        for p, (time, signal) in enumerate(records):
            s = int(split[p])
            self.signal_blocks[p, :self.blocks[p]] = signal[:s].reshape(-1, BLOCK)
            self.extra_t[p, :extra[p]] = time[s:]
            self.signal_extra[p, :extra[p]] = signal[s:]
        self.split = split
        self.extra = extra
        self._models: dict[int, fit._Model] = {}

    # ------------------------------------------------------------------ layout

    def vector(self, p: int, params: np.ndarray) -> np.ndarray:
        """The nine slots of problem ``p`` from the reference's parameter vector."""
        x = np.zeros(SLOTS)
        x[self.slots[p]] = params
        return x

    def params(self, p: int, x: np.ndarray) -> np.ndarray:
        """The reference's parameter vector of problem ``p`` from its slots."""
        return np.asarray(x[self.slots[p]], dtype=float)

    def full_residual(self, p: int, blocks: np.ndarray, extra: np.ndarray) -> np.ndarray:
        """Problem ``p``'s residual at its samples, from the block layout."""
        return np.concatenate([blocks[:self.blocks[p]].ravel(),
                               extra[:self.extra_mask[p].sum()]])

    def _reference(self, p: int) -> fit._Model:
        if p not in self._models:
            time, signal = self.records[p]
            self._models[p] = fit._Model(fit._Samples(time), signal, self.kinds[p],
                                         self.offsets[p])
        return self._models[p]

    def _clipped(self, index: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Which problems the reference model evaluates with an exponential clipped at
        its growth limit e^MAX_GROWTH (evaluated by that model here).  Its other clip, of
        a decay beyond e^(-10 MAX_GROWTH) = 1e-261, is not reproduced: the blocks keep
        decaying, which changes the model by less than 1e-261 times the mode's amplitude."""
        growth = x[:, [0, 4]] * self.duration[index][:, None]
        return np.any(growth > fit.MAX_GROWTH, axis=1)

    # ------------------------------------------------------------------ terms

    def terms(self, index: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """(coarse Zc (n, 2, blocks), fine Zf (n, 2, BLOCK), extra z (n, 2, extra),
        U = (s + i c) Zc, (s + i c) z at the extra samples) of problems ``index`` at slots
        ``x``.  Zf and Zc are running products of e^{(B + i w) dt} and e^{(B + i w) K dt}
        (within ~BLOCK ulp of the exponentials: complex exp cost 60 ns a value here)."""
        poles = x[:, [0, 4]] + 1j * x[:, [1, 5]]  # (n, 2)
        amplitude = (x[:, [3, 7]] + 1j * x[:, [2, 6]])[:, :, None]
        step = self.step[index][:, None]
        fine = np.empty((index.size, 2, BLOCK), dtype=complex)
        fine[:, :, 0] = 1.0
        fine[:, :, 1:] = np.exp(poles * step)[:, :, None]
        np.cumprod(fine, axis=2, out=fine)
        width = self.coarse_t.shape[1]
        coarse = np.empty((index.size, 2, width), dtype=complex)
        coarse[:, :, 0] = 1.0
        mask = self.block_mask[index][:, None, :]
        coarse[:, :, 1:] = np.where(mask[:, :, 1:], np.exp(poles * (BLOCK * step))[:, :, None],
                                    1.0)  # (padding: the last block's factor, finite)
        np.cumprod(coarse, axis=2, out=coarse)
        coarse *= mask  # (then 0)
        extra = np.exp(poles[:, :, None] * self.extra_t[index][:, None, :])
        return coarse, fine, extra, amplitude * coarse, amplitude * extra

    # ------------------------------------------------------------------ residual

    def evaluate(self, index: np.ndarray, x: np.ndarray) -> Evaluation:
        """Terms, residuals and residual norms of problems ``index`` at slots ``x``."""
        terms = self.terms(index, x)
        blocks, extra = self.residual(index, x, terms)
        fnorm = np.sqrt(np.einsum("njk,njk->n", blocks, blocks)
                        + np.einsum("nk,nk->n", extra, extra))
        return Evaluation(*terms, blocks, extra, fnorm)

    def residual(self, index: np.ndarray, x: np.ndarray, terms):
        """(block residuals (n, blocks, BLOCK), extra residuals (n, extra)) of problems
        ``index`` at slots ``x`` with their :meth:`terms`; padding is 0."""
        _, fine, _, u, u_extra = terms
        offset = x[:, OFFSET_SLOT]
        coefficients = np.stack([u[:, 0].imag, u[:, 0].real, u[:, 1].imag, u[:, 1].real],
                                axis=2)  # (n, blocks, 4)
        fine_rows = np.stack([fine[:, 0].real, fine[:, 0].imag, fine[:, 1].real,
                              fine[:, 1].imag], axis=1)  # (n, 4, BLOCK)
        blocks = coefficients @ fine_rows
        blocks -= _rows(self.signal_blocks, index)
        extra = u_extra.imag.sum(axis=1) - _rows(self.signal_extra, index)
        if np.any(offset):  # (elsewhere the padding is 0 already: U and z are 0 there)
            blocks += offset[:, None, None]
            blocks *= _rows(self.block_mask, index)[:, :, None]
            extra += offset[:, None]
        extra *= _rows(self.extra_mask, index)
        for row in np.flatnonzero(self._clipped(index, x)):
            self._reference_residual(int(index[row]), x[row], blocks[row], extra[row])
        return blocks, extra

    def _reference_residual(self, p, x, blocks, extra) -> None:
        with np.errstate(over="ignore", invalid="ignore"):
            full = self._reference(p).residual(self.params(p, x))
        s = int(self.split[p])
        blocks[:], extra[:] = 0.0, 0.0  # (the padding too: the blocks overflowed there)
        blocks[:self.blocks[p]] = full[:s].reshape(-1, BLOCK)
        extra[:full.size - s] = full[s:]

    # ------------------------------------------------------------------ normal equations

    def normal_equations(self, index: np.ndarray, x: np.ndarray, evaluation: Evaluation):
        """(J^T J (n, 9, 9), J^T f (n, 9)) of problems ``index`` at slots ``x`` and their
        :meth:`evaluate` there; inactive slots have zero rows.

        With row a on the blocks = sum_e sign_e V[v_e] x F[q_e] (:func:`_nonzeros`):
        (J^T J)_ab = sum_{e in a, e' in b} sign_e sign_e' (V V^T)[v_e, v_e'] (F F^T)[q_e, q_e']
        and (J^T f)_a = sum_{e in a} sign_e (V P)[v_e, q_e] with P_j = F f_j.
        """
        coarse, fine, z_extra, u, u_extra = evaluation.terms
        blocks, extra = evaluation.blocks, evaluation.extra
        matrix, vectors = self._factors(index, evaluation)
        # (Products over the padded block and extra axes are NN products of contiguous
        # operands, whose sums the trailing zeros do not change: A @ A^T goes to syrk, whose
        # rounding depends on the padded length, i.e. on the other problems of a batch.)
        gram_v = vectors @ np.ascontiguousarray(vectors.transpose(0, 2, 1))
        gram_f = matrix @ matrix.transpose(0, 2, 1)
        products = (gram_v[:, _VECTOR[:, None], _VECTOR[None, :]]
                    * gram_f[:, _FINE[:, None], _FINE[None, :]]) * _SIGNS
        normal = (_GATHER.T @ products) @ _GATHER
        projected = vectors @ (blocks @ matrix.transpose(0, 2, 1))  # V P
        gradient = (projected[:, _VECTOR, _FINE] * _SIGN) @ _GATHER
        extra_rows = self._extra_rows(index, z_extra, u_extra)
        normal += extra_rows @ np.ascontiguousarray(extra_rows.transpose(0, 2, 1))
        gradient += (extra_rows @ extra[:, :, None])[:, :, 0]
        for row in np.flatnonzero(self._clipped(index, x)):
            normal[row], gradient[row] = self._reference_normal(int(index[row]), x[row],
                                                                blocks[row], extra[row])
        inactive = ~self.active[index]
        normal[inactive[:, :, None] | inactive[:, None, :]] = 0.0
        gradient[inactive] = 0.0
        return normal, gradient

    def _factors(self, index: np.ndarray, evaluation: Evaluation):
        """(F (n, 9, BLOCK), V (n, 13, blocks)) of :func:`_nonzeros`."""
        coarse, fine, _, u, _ = evaluation.terms
        n, width = index.size, coarse.shape[2]
        matrix = np.empty((n, SLOTS, BLOCK))
        per_mode = matrix[:, :8].reshape(n, 2, 4, BLOCK)
        per_mode[:, :, 0], per_mode[:, :, 1] = fine.real, fine.imag
        np.multiply(per_mode[:, :, :2], self.fine_t[index][:, None, None, :],
                    out=per_mode[:, :, 2:])
        matrix[:, OFFSET_SLOT] = 1.0
        vectors = np.empty((n, 13, width))
        tc = self.coarse_t[index][:, None, :]
        by_mode = vectors[:, :12].reshape(n, 2, 6, width)
        np.multiply(tc, u.imag, out=by_mode[:, :, 0])
        np.multiply(tc, u.real, out=by_mode[:, :, 1])
        by_mode[:, :, 2], by_mode[:, :, 3] = u.imag, u.real
        by_mode[:, :, 4], by_mode[:, :, 5] = coarse.real, coarse.imag
        vectors[:, 12] = self.block_mask[index]
        return matrix, vectors

    def scaled_r(self, index: np.ndarray, x: np.ndarray, evaluation: Evaluation,
                 scale: np.ndarray):
        """(R (n, 9, 9), the first 9 entries of Q^T f) of the QR factorisation of
        [J D^-1 | f] (D = diag(``scale``); an inactive slot's column is a unit vector of
        its own), without forming J: on the blocks J^T = F^T C_j^T with F^T = Q_F R_F, so
        J = diag(Q_F) [R_F C_j^T]_j and R is that of the stacked 9 x 9 blocks (orthogonal
        transformations only: MINPACK's accuracy where J^T J is ill-conditioned)."""
        n = index.size
        matrix, vectors = self._factors(index, evaluation)
        q_f, r_f = np.linalg.qr(matrix.transpose(0, 2, 1))  # (n, BLOCK, 9), (n, 9, 9)
        width = vectors.shape[2]
        stacked = np.zeros((n, SLOTS, SLOTS, width))  # (column a, row i, block j)
        r_entries = r_f[:, :, _FINE] * _SIGN  # (n, 9, entries)
        v_entries = vectors[:, _VECTOR]  # (n, entries, blocks)
        for slot in range(SLOTS):
            chosen = np.flatnonzero(_GATHER[:, slot])
            stacked[:, slot] = r_entries[:, :, chosen] @ v_entries[:, chosen]
        extra_rows = self._extra_rows(index, evaluation.extra_z, evaluation.u_extra)
        inactive = ~self.active[index]
        columns = np.concatenate([stacked.transpose(0, 3, 2, 1).reshape(n, width * SLOTS,
                                                                        SLOTS),
                                  extra_rows.transpose(0, 2, 1)], axis=1) / scale[:, None, :]
        columns[np.broadcast_to(inactive[:, None, :], columns.shape)] = 0.0
        projected = (evaluation.blocks @ q_f).reshape(n, width * SLOTS)
        residual = np.concatenate([projected, evaluation.extra], axis=1)
        system = np.concatenate([columns, residual[:, :, None]], axis=2)
        clipped = self._clipped(index, x)
        r = np.empty((n, SLOTS + 1, SLOTS + 1))
        for row, p in enumerate(index.tolist()):
            units = np.zeros((SLOTS, SLOTS + 1))
            units[np.arange(SLOTS), np.arange(SLOTS)] = inactive[row]
            if clipped[row]:
                full = self.full_residual(p, evaluation.blocks[row], evaluation.extra[row])
                own = np.column_stack([(self.jacobian_rows(p, x[row]) / scale[row][:, None]).T,
                                       full])
                own[:, :SLOTS][:, inactive[row]] = 0.0
            else:  # (the problem's own rows only: its QR does not depend on the batch)
                blocks_end, extra_start = SLOTS * int(self.blocks[p]), SLOTS * width
                own = np.concatenate([system[row, :blocks_end],
                                      system[row, extra_start:extra_start + self.extra[p]]])
            r[row] = np.triu(lapack.dgeqrf(np.vstack([own, units]))[0][:SLOTS + 1])
        return r[:, :SLOTS, :SLOTS], r[:, :SLOTS, SLOTS]

    def _extra_rows(self, index, z_extra, u_extra) -> np.ndarray:
        n, width = index.size, z_extra.shape[2]
        rows = np.empty((n, SLOTS, width))
        per_mode = rows[:, :8].reshape(n, 2, 4, width)
        te = self.extra_t[index][:, None, :]
        np.multiply(u_extra.imag, te, out=per_mode[:, :, 0])
        np.multiply(u_extra.real, te, out=per_mode[:, :, 1])
        per_mode[:, :, 2], per_mode[:, :, 3] = z_extra.real, z_extra.imag
        rows[:, OFFSET_SLOT] = 1.0
        rows *= self.extra_mask[index][:, None, :]
        return rows

    def jacobian_rows(self, p: int, x: np.ndarray) -> np.ndarray:
        """Problem ``p``'s Jacobian in slot order (9 x samples; inactive rows 0), from the
        reference model."""
        model = self._reference(p)
        params = self.params(p, x)
        with np.errstate(over="ignore", invalid="ignore"):
            model.residual(params)
            rows = model.jacobian_rows(params)
        out = np.zeros((SLOTS, rows.shape[1]))
        out[self.slots[p]] = rows
        return out

    def _reference_normal(self, p, x, blocks, extra):
        rows = self.jacobian_rows(p, x)
        residual = self.full_residual(p, blocks, extra)
        return rows @ rows.T, rows @ residual


__all__ = ["BLOCK", "OFFSET_SLOT", "Problems", "SLOTS", "blockable", "slots_of"]
