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
:class:`iadsim.analysis.fit_refinement.Eq28Model` to a few ulp (``tests/unit/test_fast_fit.py``).

Where a trial point makes a mode grow beyond the limit at which that model clips the
exponential, the problem is evaluated as that model evaluates it, sample by sample
(:func:`iadsim.analysis.eq28_kernels.clipped`).  The loops themselves are compiled
(:mod:`iadsim.analysis.eq28_kernels`); this module lays the problems out for them.
"""

from __future__ import annotations

import numpy as np

from iadsim.analysis import eq28_kernels, fit_refinement
from iadsim.analysis.eq28_kernels import BLOCK, SLOTS

#: The offset's slot (after (B, w, c, s) of two modes).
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
    """The slots of the reference's parameter vector (``fit_refinement.unpack`` order)."""
    slots = []
    for mode, oscillating in enumerate(kinds):
        slots += [4 * mode + k for k in ((0, 1, 2, 3) if oscillating else (0, 2))]
    return slots + ([OFFSET_SLOT] if offset else [])


def blockable(time: np.ndarray) -> bool:
    """Whether a record (local time from 0) has a uniform prefix of two blocks or more."""
    return fit_refinement.uniform_prefix(time) >= 2 * BLOCK


class Evaluation:
    """The residuals of problems at their points (rows: problems): on the blocks
    (n, blocks, BLOCK), at the extra samples (n, extra), and their norms (n)."""

    def __init__(self, blocks: np.ndarray, extra: np.ndarray, fnorm: np.ndarray) -> None:
        self.blocks, self.extra, self.fnorm = blocks, extra, fnorm

    def residual(self, r: int) -> tuple[np.ndarray, np.ndarray]:
        """Problem ``r``'s (block residuals, extra residuals)."""
        return self.blocks[r], self.extra[r]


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
        uniform = np.array([fit_refinement.uniform_prefix(time) for time, _ in records])
        self.blocks = uniform // BLOCK
        split = self.blocks * BLOCK
        extra = np.array([time.size for time, _ in records]) - split
        # The extra samples: a partial block and at most one appended point.
        width, extra_width = int(self.blocks.max()), BLOCK
        if int(extra.max()) > extra_width:
            raise ValueError("a record with more than one point off its uniform grid")
        step = np.array([float(time[1]) for time, _ in records])
        duration = np.array([float(time[-1]) for time, _ in records])
        extra_t = np.zeros((count, extra_width))
        self.signal_blocks = np.zeros((count, width, BLOCK))
        self.signal_extra = np.zeros((count, extra_width))
        for p, (time, signal) in enumerate(records):
            s = int(split[p])
            self.signal_blocks[p, :self.blocks[p]] = signal[:s].reshape(-1, BLOCK)
            extra_t[p, :extra[p]] = time[s:]
            self.signal_extra[p, :extra[p]] = signal[s:]
        self.extra = extra
        on_grid = uniform - split  # (extra samples on the grid: the partial block)
        #: The arrays the compiled loops read (:mod:`iadsim.analysis.eq28_kernels`).
        self.data = (step, self.blocks.astype(np.int64), extra.astype(np.int64),
                     on_grid.astype(np.int64), extra_t, self.signal_blocks, self.signal_extra,
                     duration, self.active)
        self.tables = (_ROW, _FINE, _VECTOR, _SIGN)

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
        return np.concatenate([blocks[:self.blocks[p]].ravel(), extra[:self.extra[p]]])

    # ------------------------------------------------------------------ the kernels one by one
    # (what lmder's compiled loop calls, exposed for checking against the explicit model)

    def evaluate(self, index: np.ndarray, x: np.ndarray) -> Evaluation:
        """Residuals and residual norms of problems ``index`` at slots ``x`` (padding 0)."""
        n = index.size
        blocks = np.empty((n, self.signal_blocks.shape[1], BLOCK))
        extra, fnorm = np.empty((n, self.signal_extra.shape[1])), np.empty(n)
        for row, p in enumerate(index.tolist()):
            fnorm[row] = eq28_kernels.residual(np.array(x[row], dtype=float), p, self.data,
                                               blocks[row], extra[row])
        return Evaluation(blocks, extra, fnorm)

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
        for row, p in enumerate(index.tolist()):
            eq28_kernels.normal_equations(np.array(x[row], dtype=float), p, self.data,
                                          self.tables, *evaluation.residual(row), normal[row],
                                          gradient[row])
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
        for row, p in enumerate(index.tolist()):
            eq28_kernels.scaled_r(np.array(x[row], dtype=float), p, self.data, self.tables,
                                  *evaluation.residual(row),
                                  np.array(scale[row], dtype=float), r[row], qtf[row])
        return r, qtf


__all__ = ["BLOCK", "OFFSET_SLOT", "Problems", "SLOTS", "blockable", "slots_of"]
