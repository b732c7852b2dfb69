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

from iadsim.analysis import eq28_kernels, fit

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
    return rows.astype(np.int64), fine.astype(np.int64), vectors.astype(np.int64), signs


_ROW, _FINE, _VECTOR, _SIGN = _nonzeros()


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
    """The residuals of problems at their points: on the blocks (rows, blocks, BLOCK) and
    at the extra samples (rows, extra), problem ``r``'s in row ``rows[r]`` (a subset is
    taken without copying them), and their norms ``fnorm`` (one per problem)."""

    def __init__(self, blocks: np.ndarray, extra: np.ndarray, fnorm: np.ndarray,
                 rows: np.ndarray | None = None) -> None:
        self.blocks, self.extra, self.fnorm = blocks, extra, fnorm
        self.rows = np.arange(fnorm.size) if rows is None else rows

    def take(self, rows: np.ndarray) -> Evaluation:
        return Evaluation(self.blocks, self.extra, self.fnorm[rows], self.rows[rows])

    def residual(self, r: int) -> tuple[np.ndarray, np.ndarray]:
        """Problem ``r``'s (block residuals, extra residuals)."""
        return self.blocks[self.rows[r]], self.extra[self.rows[r]]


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
        self.on_grid = uniform - split  # (extra samples on the grid: the partial block)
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
                               extra[:self.extra[p]]])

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

    # ------------------------------------------------------------------ residual

    def evaluate(self, index: np.ndarray, x: np.ndarray) -> Evaluation:
        """Residuals and residual norms of problems ``index`` at slots ``x`` (padding 0)."""
        n = index.size
        blocks = np.empty((n, self.signal_blocks.shape[1], BLOCK))
        extra, fnorm = np.empty((n, self.signal_extra.shape[1])), np.empty(n)
        clipped = self._clipped(index, x)
        eq28_kernels.residuals(np.ascontiguousarray(x), index, clipped, self.step,
                               self.blocks, self.extra, self.on_grid, self.extra_t,
                               self.signal_blocks, self.signal_extra, blocks, extra, fnorm)
        for row in np.flatnonzero(clipped):
            self._reference_residual(int(index[row]), x[row], blocks[row], extra[row])
            fnorm[row] = np.sqrt(np.sum(blocks[row] ** 2) + np.sum(extra[row] ** 2))
        return Evaluation(blocks, extra, fnorm)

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
        and (J^T f)_a = sum_{e in a} sign_e (V P)[v_e, q_e] with P_j = F f_j, plus the
        extra samples' rows term by term (:func:`iadsim.analysis.eq28_kernels.normal_equations`).
        """
        n = index.size
        normal, gradient = np.empty((n, SLOTS, SLOTS)), np.empty((n, SLOTS))
        clipped = self._clipped(index, x)
        eq28_kernels.normal_equations(
            np.ascontiguousarray(x), index, clipped, self.step, self.blocks, self.extra,
            self.on_grid, self.extra_t, evaluation.blocks, evaluation.extra, evaluation.rows,
            _ROW, _FINE, _VECTOR, _SIGN, normal, gradient)
        for row in np.flatnonzero(clipped):
            normal[row], gradient[row] = self._reference_normal(
                int(index[row]), x[row], *evaluation.residual(row))
        inactive = ~self.active[index]
        normal[inactive[:, :, None] | inactive[:, None, :]] = 0.0
        gradient[inactive] = 0.0
        return normal, gradient

    def scaled_r(self, index: np.ndarray, x: np.ndarray, evaluation: Evaluation,
                 scale: np.ndarray):
        """(R (n, 9, 9), the first 9 entries of Q^T f) of the QR factorisation of
        [J D^-1 | f] (D = diag(``scale``); an inactive slot's column is a unit vector of
        its own), without forming J: on the blocks J^T = F^T C_j^T with F^T = Q_F R_F, so
        J = diag(Q_F) [R_F C_j^T]_j and R is that of the stacked 9 x 9 blocks (orthogonal
        transformations only: MINPACK's accuracy where J^T J is ill-conditioned;
        :func:`iadsim.analysis.eq28_kernels.scaled_r`)."""
        n = index.size
        r, qtf = np.empty((n, SLOTS, SLOTS)), np.empty((n, SLOTS))
        clipped = self._clipped(index, x)
        inactive = ~self.active[index]
        eq28_kernels.scaled_r(
            np.ascontiguousarray(x), index, clipped, self.step, self.blocks, self.extra,
            self.on_grid, self.extra_t, evaluation.blocks, evaluation.extra, evaluation.rows,
            inactive,
            np.ascontiguousarray(scale, dtype=float), _ROW, _FINE, _VECTOR, _SIGN, r, qtf)
        for row in np.flatnonzero(clipped):
            p = int(index[row])
            full = self.full_residual(p, *evaluation.residual(row))
            own = np.column_stack([(self.jacobian_rows(p, x[row]) / scale[row][:, None]).T,
                                   full])
            own[:, :SLOTS][:, inactive[row]] = 0.0
            units = np.zeros((SLOTS, SLOTS + 1))
            units[np.arange(SLOTS), np.arange(SLOTS)] = inactive[row]
            factor = np.triu(lapack.dgeqrf(np.vstack([own, units]))[0][:SLOTS + 1])
            r[row], qtf[row] = factor[:SLOTS, :SLOTS], factor[:SLOTS, SLOTS]
        return r, qtf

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
