"""The sweep's eq-28 fit (``fast_fit.fit_many``: MINPACK's iteration on the normal
equations, many records at once) against known answers and against the reference
``fit_decay`` (MINPACK through ``leastsq``), whose decisions it shares."""

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import leastsq
from threadpoolctl import threadpool_limits

from iadsim.analysis import eq28_kernels, fit, fit_refinement, lmder
from iadsim.analysis.eq28_terms import BLOCK, Problems, blockable
from iadsim.analysis.fast_fit import fit_many
from iadsim.analysis.fit import fit_decay
from iadsim.errors import InputError

TIME = np.linspace(0.0, 5.0, 1001)  # the constant-velocity record at 200 /s
FLIGHT = np.append(np.arange(3371) / 200.0, 16.8537)  # a free flight stopped off the grid


def signal(time, modes):
    """sum A e^{B t} cos(w t + phi) for modes given as (A, B, w, phi)."""
    return sum(a * np.exp(b * time) * np.cos(w * time + phi) for a, b, w, phi in modes)


TWO_MODES = {
    "separated": [(4.0, -0.3, 10.0, 0.2), (1.0, -2.0, 40.0, 1.0)],
    "close frequencies": [(4.0, -0.1, 10.0, 0.2), (2.0, -0.3, 11.0, 1.0)],
    "growing long mode": [(2.0, 0.3, 8.0, -0.4), (1.0, -0.5, 30.0, 1.0)],
    "growing short mode": [(3.0, -0.2, 6.0, 0.0), (0.5, 0.15, 25.0, 2.5)],
}


def fit_one(time, alpha):
    return fit_many([(time, alpha)])[0]


@pytest.mark.parametrize("name", TWO_MODES)
def test_noiseless_two_modes_recovered_exactly(name):
    truth = sorted(TWO_MODES[name], key=lambda mode: mode[2])
    result = fit_one(TIME, signal(TIME, truth))
    assert result.accepted and result.n_modes == 2
    got = [(result.a1, result.b1_per_s, result.omega1_rad_s, result.phi1),
           (result.a2, result.b2_per_s, result.omega2_rad_s, result.phi2)]
    for (a, b, w, phi), (a0, b0, w0, phi0) in zip(got, truth, strict=True):
        assert (b, w) == (pytest.approx(b0, abs=1e-8), pytest.approx(w0, abs=1e-8))
        assert a == pytest.approx(a0, rel=1e-8)
        assert math.remainder(phi - phi0, 2 * math.pi) == pytest.approx(0.0, abs=1e-8)
    assert result.b_long_per_s == pytest.approx(truth[0][1], abs=1e-8)


@settings(max_examples=25, deadline=None)
@given(b=st.floats(-0.8, 0.4), omega=st.floats(3.0, 40.0), phi=st.floats(-3.0, 3.0),
       amplitude=st.floats(0.1, 20.0), t0=st.floats(0.0, 50.0))
def test_any_single_mode_recovered(b, omega, phi, amplitude, t0):
    time = t0 + TIME
    alpha = amplitude * np.exp(b * time) * np.cos(omega * time + phi)
    result = fit_one(time, alpha)
    assert result.accepted
    assert result.b_long_per_s == pytest.approx(b, abs=1e-7)
    assert result.omega1_rad_s == pytest.approx(omega, abs=1e-7)
    np.testing.assert_allclose(result.model(time), alpha, atol=1e-6 * np.abs(alpha).max())


def _records():
    """Records of the kinds a sweep fits, with the reference's answer as the truth."""
    rng = np.random.default_rng(7)
    records = {f"{name}, noisy": (TIME, signal(TIME, modes) + rng.normal(0, 0.05, TIME.size))
               for name, modes in TWO_MODES.items()}
    pitch = (4.0, -0.4, 10.4, 0.0)
    records["aperiodic hinge root"] = (TIME, signal(TIME, [pitch]) + 0.3 * np.exp(-23 * TIME))
    records["fast transient"] = (TIME, signal(TIME, [(1.0, -0.855, 9.5, 0.3),
                                                     (0.8, -43.0, 0.87, 1.0)]))
    records["cubic term"] = (TIME, signal(TIME, [(5.0, -0.2, 11.2, 0.0),
                                                 (0.25, -0.6, 11.19, 1.5)]))
    # A free flight: the pitch frequency falls as the dynamic pressure does (a chirp),
    # with a hinge mode, stopped off the grid: eq 28 fits it only approximately.
    chirp = 5.0 * np.exp(-0.05 * FLIGHT) * np.cos(10.7 * FLIGHT - 0.13 * FLIGHT ** 2)
    records["free-flight chirp"] = (FLIGHT, chirp + signal(FLIGHT, [(0.4, -0.6, 35.0, 1.0)]))
    records["slow decay, long record"] = (FLIGHT, signal(FLIGHT, [(5.0, -0.02, 9.0, 0.0),
                                                                  (0.7, -0.4, 35.0, 1.0)]))
    records["divergence"] = (TIME[:240], 5.0 * np.exp(1.7 * TIME[:240])
                             + 0.1 * np.exp(-2.4 * TIME[:240]))
    records["three equal modes"] = (TIME, signal(TIME, [(1.0, 0.0, 8.0, 0.0),
                                                        (1.0, 0.0, 13.0, 1.0),
                                                        (1.0, 0.0, 21.0, 2.0)]))
    return records


RECORDS = _records()


FIELDS = ("b1_per_s", "omega1_rad_s", "b2_per_s", "omega2_rad_s", "b_long_per_s")


@pytest.fixture(scope="module")
def together():
    """Every record fitted in one call (one batch), with the reference's answers."""
    names = list(RECORDS)
    fitted = fit_many(RECORDS[name] for name in names)
    return {name: (result, fit_decay(*RECORDS[name]))
            for name, result in zip(names, fitted, strict=True)}


@pytest.mark.parametrize("name", RECORDS)
def test_same_answer_as_the_reference(name, together):
    fast, reference = together[name]
    assert fast.accepted == reference.accepted
    assert fast.n_modes == reference.n_modes
    assert fast.reason.split(" = ")[0] == reference.reason.split(" = ")[0]
    assert fast.r2 == pytest.approx(reference.r2, abs=1e-9)
    for field in FIELDS:
        want = getattr(reference, field)
        if math.isnan(want):
            assert math.isnan(getattr(fast, field)), field
        else:
            assert getattr(fast, field) == pytest.approx(want, abs=1e-6), field


def test_a_record_fitted_alone_gets_the_bits_it_gets_in_a_batch(together):
    # A sweep's chunk is always fitted with the same neighbours, but the answer must not
    # depend on them: the problems share array operations only.
    for name in ("separated, noisy", "free-flight chirp", "cubic term"):
        assert fit_one(*RECORDS[name]) == together[name][0]


def test_bits_do_not_depend_on_the_blas_threads():
    # A two-thread OpenBLAS sums the pencil's Gram matrix in another order than a
    # one-thread one; the sweep's fit must not see it (resumed chunks are bit-identical).
    series = [RECORDS[name] for name in ("separated, noisy", "free-flight chirp",
                                         "aperiodic hinge root")]
    with threadpool_limits(1, user_api="blas"):
        one = fit_many(series)
    with threadpool_limits(2, user_api="blas"):
        two = fit_many(series)
    assert one == two


def test_a_record_off_the_block_grid_is_fitted_by_the_reference():
    time = np.sort(np.random.default_rng(3).uniform(0.0, 5.0, 400))  # no uniform grid
    alpha = signal(time, [(4.0, -0.3, 10.0, 0.2)])
    assert not blockable(time - time[0])
    assert fit_one(time, alpha) == fit_decay(time, alpha)
    short = TIME[:2 * BLOCK - 1]
    assert not blockable(short)
    assert fit_one(short, np.cos(9.0 * short)) == fit_decay(short, np.cos(9.0 * short))


@pytest.mark.parametrize("time, alpha, words", [
    (TIME[:10], np.cos(TIME[:10]), "too short"),
    (TIME, np.zeros(TIME.size), "flat"),
    (TIME, np.where(TIME > 2, np.nan, np.cos(TIME)), "non-finite"),
])
def test_bad_signals_return_the_reference_reason(time, alpha, words):
    result = fit_one(time, alpha)
    assert not result.accepted and words in result.reason
    assert result == fit_decay(time, alpha)


def test_r2_threshold_is_validated():
    with pytest.raises(InputError, match="r2_threshold"):
        fit_many([(TIME, np.cos(TIME))], r2_threshold=-0.1)


# ----------------------------------------------------------------------------- the parts

#: (kinds, offset, reference parameter vector) of the problems below.
SHAPES = [
    ((True, True), False, [-0.3, 10.0, 0.5, 0.3, -2.0, 40.0, 0.1, 0.05]),
    ((True, False), True, [-0.1, 8.0, 0.7, -0.2, -23.0, 0.3, 0.1]),
    ((True,), False, [0.2, 12.0, -0.4, 0.6]),
    ((False,), True, [-0.5, 0.8, -0.2]),
    ((False, True), False, [-1.5, 0.4, -0.05, 9.0, 0.6, 0.1]),
]


def _problems():
    records, kinds, offsets, params = [], [], [], []
    for time in (TIME, FLIGHT, TIME[:2 * BLOCK + 5]):
        alpha = signal(time, [(1.0, -0.2, 10.0, 0.1), (0.2, -1.0, 35.0, 0.4)])
        unit = alpha / np.abs(alpha).max()
        for kind, offset, vector in SHAPES:
            records.append((time, unit))
            kinds.append(kind)
            offsets.append(offset)
            params.append(np.array(vector))
    return Problems(records, kinds, offsets), params


def test_residuals_and_normal_equations_by_blocks_are_the_explicit_ones():
    problems, params = _problems()
    index = np.arange(len(params))
    x = np.array([problems.vector(p, v) for p, v in enumerate(params)])
    evaluation = problems.evaluate(index, x)
    normal, gradient = problems.normal_equations(index, x, evaluation)
    for p, vector in enumerate(params):
        time, unit = problems.records[p]
        model = fit_refinement.Eq28Model(fit_refinement.Samples(time), unit, problems.kinds[p],
                                         problems.offsets[p])
        residual = model.residual(vector)
        rows = model.jacobian_rows(vector)
        slots = problems.slots[p]
        got = problems.full_residual(p, *evaluation.residual(p))
        np.testing.assert_allclose(got, residual, rtol=0, atol=1e-13 * np.abs(residual).max())
        assert evaluation.fnorm[p] == pytest.approx(np.linalg.norm(residual), rel=1e-13)
        want = rows @ rows.T
        np.testing.assert_allclose(normal[p][np.ix_(slots, slots)], want, rtol=0,
                                   atol=1e-13 * np.abs(want).max())
        np.testing.assert_allclose(gradient[p][slots], rows @ residual, rtol=0,
                                   atol=1e-13 * np.abs(rows @ residual).max())
        inactive = np.setdiff1d(np.arange(9), slots)
        assert not normal[p][inactive].any() and not gradient[p][inactive].any()


def test_r_by_blocks_is_the_qr_factor_of_the_scaled_jacobian():
    problems, params = _problems()
    index = np.arange(len(params))
    x = np.array([problems.vector(p, v) for p, v in enumerate(params)])
    evaluation = problems.evaluate(index, x)
    scale = np.random.default_rng(5).uniform(0.5, 3.0, (index.size, 9))
    r, qtf = problems.scaled_r(index, x, evaluation, scale)
    normal, gradient = problems.normal_equations(index, x, evaluation)
    for p in index:
        active = problems.active[p]
        d = np.where(active, scale[p], 1.0)
        want = np.where(np.outer(active, active), normal[p] / np.outer(d, d), 0.0)
        want[~active, ~active] = 1.0  # an inactive slot is a unit column of its own
        np.testing.assert_allclose(r[p].T @ r[p], want, rtol=0, atol=1e-12 * np.abs(want).max())
        np.testing.assert_allclose(r[p].T @ qtf[p], np.where(active, gradient[p] / d, 0.0),
                                   rtol=0, atol=1e-12 * np.abs(gradient[p]).max())


@pytest.mark.parametrize("name", ["separated, noisy", "free-flight chirp", "cubic term",
                                  "slow decay, long record"])
def test_iterates_are_minpacks(name):
    """From the same start, MINPACK (leastsq) and the normal-equation iteration take the
    same number of evaluations and end at the same point (they are the same iteration in
    exact arithmetic)."""
    prepared = fit.prepare(*RECORDS[name])
    guess = prepared.guesses[0]
    kinds, x0 = fit.start_vector(guess)
    model = fit_refinement.Eq28Model(fit_refinement.Samples(prepared.time), prepared.signal,
                                     kinds, False)
    want, _, info, _, _ = leastsq(model.residual, x0, Dfun=model.jacobian_rows,
                                  full_output=True, col_deriv=True, ftol=fit.TOLERANCE,
                                  xtol=fit.TOLERANCE, gtol=fit.TOLERANCE,
                                  maxfev=fit.MAX_EVALUATIONS)
    problems = Problems([(prepared.time, prepared.signal)], [kinds], [False])
    x, _, code, nfev = lmder.lmder(problems, problems.vector(0, x0)[None],
                                   ftol=fit.TOLERANCE, xtol=fit.TOLERANCE,
                                   gtol=fit.TOLERANCE, maxfev=fit.MAX_EVALUATIONS)
    assert code[0] > 0
    assert nfev[0] == info["nfev"]
    np.testing.assert_allclose(problems.params(0, x[0]), want, rtol=1e-9, atol=1e-12)


def kernel_outputs(kernels):
    """The compiled entry points that ``kernels`` runs and what they compute: "every", the
    sweep's fit of ``RECORDS`` (every kernel, through ``lmder``), or "normal-equations",
    the residuals and normal equations of ``_problems()`` (two kernels and their callees)."""
    if kernels == "every":
        fitted = fit_many(RECORDS.values())
        return [lmder._refine_all], [np.array([[getattr(r, f) for f in FIELDS] for r in fitted],
                                              dtype=float)]
    problems, params = _problems()
    index = np.arange(len(params))
    x = np.array([problems.vector(p, v) for p, v in enumerate(params)])
    evaluation = problems.evaluate(index, x)
    normal, gradient = problems.normal_equations(index, x, evaluation)
    return [eq28_kernels.residual, eq28_kernels.normal_equations], [
        evaluation.blocks, evaluation.extra, evaluation.fnorm, normal, gradient]


_IN_A_NEW_PROCESS = """
import hashlib, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from test_fast_fit import kernel_outputs
entries, arrays = kernel_outputs(sys.argv[2])
digest = hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in arrays))
print(digest.hexdigest(), ",".join(str(sum(e.stats.cache_hits.values())) for e in entries))
"""


def _assert_compiled_and_cached_kernels_agree(kernels, tmp_path):
    """Two processes with one empty numba cache: the first compiles the kernels, the second
    loads them from the cache; the two must compute the same bits (same machine)."""
    environment = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    runs = [subprocess.run([sys.executable, "-c", _IN_A_NEW_PROCESS,
                            str(Path(__file__).parent), kernels], env=environment,
                           check=True, capture_output=True, text=True).stdout.split()
            for _ in range(2)]
    (compiled_digest, compiled_hits), (loaded_digest, loaded_hits) = runs
    compiled_hits, loaded_hits = (list(map(int, h.split(","))) for h in (compiled_hits,
                                                                          loaded_hits))
    assert not any(compiled_hits) and all(loaded_hits)  # compiled, then loaded
    assert loaded_digest == compiled_digest


@pytest.mark.slow  # two processes, one of which compiles every kernel (~15 s here)
def test_kernels_compiled_in_this_process_give_the_bits_of_the_cached_ones(tmp_path):
    """A process that compiles the kernels (an empty numba cache: a fresh install, or any
    kernel source edited) fits the bits of a later process that loads them from the cache:
    else a sweep resumed after a cold start differs from the uninterrupted one (it did, by
    up to 1e-14 in B, while the kernels contracted multiply-adds)."""
    _assert_compiled_and_cached_kernels_agree("every", tmp_path)


def test_normal_equation_kernels_compiled_in_this_process_give_the_bits_of_the_cached_ones(
        tmp_path):
    """The CI-sized part of the test above: the residual and normal-equation kernels alone
    (~4 s of compilation, against ~13 s for all).  The smallest set that shows the
    regression: with multiply-adds contracted (``fastmath`` ``contract``), their normal
    equations differed between the compiling and the loading process, as the full fit's
    results did; the residual, ``scaled_r`` and ``symmetric_eigen`` alone did not."""
    _assert_compiled_and_cached_kernels_agree("normal-equations", tmp_path)
