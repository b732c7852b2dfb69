"""The eq-28 fit: exact recovery of synthetic two-mode signals, noise, fallbacks, refusals."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares

from iadsim.analysis import fit, fit_refinement
from iadsim.analysis.fit import (
    MAX_EVALUATIONS,
    MAX_GROWTH,
    FitResult,
    fit_decay,
    pencil_poles,
)
from iadsim.analysis.fit_pencil import PencilMode, block_powers
from iadsim.analysis.fit_refinement import Eq28Model, Samples
from iadsim.analysis.fit_refinement import least_squares as refine_modes
from iadsim.errors import InputError

TIME = np.linspace(0.0, 5.0, 1001)  # the paper's 5 s constant-velocity record at 200 /s
FLIGHT = np.append(np.arange(3371) / 200.0, 16.8537)  # a free flight stopped off the grid


def signal(time, modes):
    """sum A e^{B t} cos(w t + phi) for modes given as (A, B, w, phi)."""
    return sum(a * np.exp(b * time) * np.cos(w * time + phi) for a, b, w, phi in modes)


def fitted(result: FitResult):
    modes = [(result.a1, result.b1_per_s, result.omega1_rad_s, result.phi1)]
    if result.n_modes == 2:
        modes.append((result.a2, result.b2_per_s, result.omega2_rad_s, result.phi2))
    return modes


def assert_modes(result, truth, *, b_tol, omega_tol, amp_rtol, phase_tol=None):
    """Compare fitted modes with the truth, both sorted by frequency (mode 1 is lower)."""
    truth = sorted(truth, key=lambda m: m[2])
    got = fitted(result)
    assert len(got) == len(truth)
    for (a, b, w, phi), (a0, b0, w0, phi0) in zip(got, truth, strict=True):
        assert b == pytest.approx(b0, abs=b_tol)
        assert w == pytest.approx(w0, abs=omega_tol)
        assert a == pytest.approx(a0, rel=amp_rtol)
        if phase_tol is not None:
            assert math.remainder(phi - phi0, 2 * math.pi) == pytest.approx(0.0, abs=phase_tol)


TWO_MODE_CASES = {
    # (A, B [1/s], omega [rad/s], phi [rad]) per mode
    "separated": [(4.0, -0.3, 10.0, 0.2), (1.0, -2.0, 40.0, 1.0)],
    "close frequencies": [(4.0, -0.1, 10.0, 0.2), (2.0, -0.3, 11.0, 1.0)],
    "growing long mode": [(2.0, 0.3, 8.0, -0.4), (1.0, -0.5, 30.0, 1.0)],
    "growing short mode": [(3.0, -0.2, 6.0, 0.0), (0.5, 0.15, 25.0, 2.5)],
    "equal amplitudes": [(1.0, -0.05, 11.0, 0.0), (1.0, -0.4, 17.0, -2.0)],
}


@pytest.mark.parametrize("name", TWO_MODE_CASES)
def test_noiseless_two_modes_recovered_exactly(name):
    truth = TWO_MODE_CASES[name]
    result = fit_decay(TIME, signal(TIME, truth))
    assert result.accepted and result.reason == ""
    assert result.n_modes == 2
    assert_modes(result, truth, b_tol=1e-8, omega_tol=1e-8, amp_rtol=1e-8, phase_tol=1e-8)
    assert result.r2 > 1.0 - 1e-14
    lower = min(truth, key=lambda m: m[2])
    assert result.b_long_per_s == pytest.approx(lower[1], abs=1e-8)


def test_aperiodic_component_is_not_the_long_period_mode():
    # A fast real exponential (an overdamped hinge mode) plus the pitch oscillation: the
    # real mode has the lower "frequency" (0) but B must be the oscillation's.
    time, truth = TIME, [(4.0, -0.4, 10.4, 0.0)]
    alpha = signal(time, truth) + 0.3 * np.exp(-23.0 * time)
    result = fit_decay(time, alpha)
    assert result.n_modes == 2
    assert result.omega1_rad_s == 0.0 and result.b1_per_s == pytest.approx(-23.0, rel=1e-8)
    assert result.b_long_per_s == pytest.approx(-0.4, abs=1e-10)


@pytest.mark.parametrize("b_fast, counted", [(-43.0, False), (-0.5, True)])
def test_slow_pole_that_dies_within_half_a_cycle_is_not_the_long_period_mode(b_fast,
                                                                             counted):
    # Fig 6 at kappa_hat 1.25, eta_hat 1.52 fitted a pole at 0.87 rad/s with B = -43 1/s
    # beside the pitch mode (9.5 rad/s, -0.855 1/s): 0.87 x 5 s > pi, but the pole falls
    # 100-fold in 0.11 s, a tenth of a half cycle.  Decaying slowly, it is an oscillation.
    pitch = (1.0, -0.855, 9.5, 0.3)
    alpha = signal(TIME, [pitch, (0.8, b_fast, 0.87, 1.0)])
    result = fit_decay(TIME, alpha)
    assert result.n_modes == 2 and result.accepted
    assert result.omega1_rad_s == pytest.approx(0.87, rel=1e-6)
    assert result.b1_per_s == pytest.approx(b_fast, rel=1e-6)
    expected = b_fast if counted else pitch[1]
    assert result.b_long_per_s == pytest.approx(expected, rel=1e-6)


def test_one_mode_fallback():
    truth = [(5.0, 0.03, 11.2, 0.0)]
    result = fit_decay(TIME, signal(TIME, truth))
    assert result.n_modes == 1 and result.accepted
    assert_modes(result, truth, b_tol=1e-10, omega_tol=1e-10, amp_rtol=1e-10, phase_tol=1e-9)
    assert all(math.isnan(v) for v in (result.b2_per_s, result.omega2_rad_s, result.a2,
                                        result.phi2))
    assert result.b_long_per_s == pytest.approx(0.03, abs=1e-10)


@pytest.mark.parametrize("epsilon", [1e-3, 1e-2, 5e-2])
def test_same_frequency_cubic_term_does_not_split_the_mode(epsilon):
    # A cubic non-linearity adds a component at the same frequency decaying as e^{3Bt}:
    # it must not be fitted as a separate "lower-frequency" mode with B = 3B.
    truth = [(5.0, -0.2, 11.2, 0.0), (5.0 * epsilon, -0.6, 11.19, 1.5)]
    result = fit_decay(TIME, signal(TIME, truth))
    assert result.n_modes == 1
    assert result.b_long_per_s == pytest.approx(-0.2, rel=0.02)


#: Bounds on the second mode's (B [1/s], omega [rad/s]) errors under the noise below, about
#: 5 standard deviations of 60 seeds: the fast-decaying (B = -2) mode of "separated" lives
#: 0.5 s and is known less well (std 0.04) than the others (std <= 0.006).
SECOND_MODE_TOLERANCE = {"separated": 0.2, "close frequencies": 0.03, "growing long mode": 0.03}


@pytest.mark.parametrize("name", SECOND_MODE_TOLERANCE)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noisy_two_modes_within_tolerance(name, seed):
    # White noise of 0.05 deg on a ~4 deg signal (1.25 %).  Over 60 seeds the long mode's B
    # and omega errors have std <= 1.8e-3 and amplitude <= 0.5 %: bounds are ~5 sigma.
    truth = TWO_MODE_CASES[name]
    second = SECOND_MODE_TOLERANCE[name]
    noise = np.random.default_rng(seed).normal(0.0, 0.05, TIME.size)
    result = fit_decay(TIME, signal(TIME, truth) + noise)
    assert result.accepted and result.n_modes == 2
    (a1, b1, w1, _), (a2, b2, w2, _) = sorted(truth, key=lambda m: m[2])
    assert result.b1_per_s == pytest.approx(b1, abs=0.01)
    assert result.omega1_rad_s == pytest.approx(w1, abs=0.01)
    assert result.a1 == pytest.approx(a1, rel=0.03)
    assert result.b2_per_s == pytest.approx(b2, abs=second)
    assert result.omega2_rad_s == pytest.approx(w2, abs=second)
    assert result.a2 == pytest.approx(a2, rel=0.08)
    # R^2 is limited by the noise: 1 - sigma^2 / var(signal)
    expected = 1.0 - 0.05**2 / np.var(signal(TIME, truth))
    assert result.r2 == pytest.approx(expected, abs=3e-3)


@settings(max_examples=40, deadline=None)
@given(b=st.floats(-0.8, 0.4), omega=st.floats(3.0, 40.0), phi=st.floats(-3.0, 3.0),
       amplitude=st.floats(0.1, 20.0), t0=st.floats(0.0, 50.0))
def test_any_single_mode_recovered(b, omega, phi, amplitude, t0):
    # Arbitrary time origin: a, phi are reported for e^{B t} cos(w t + phi) in the caller's t.
    time = t0 + TIME
    alpha = amplitude * np.exp(b * time) * np.cos(omega * time + phi)
    result = fit_decay(time, alpha)
    assert result.accepted
    assert result.b_long_per_s == pytest.approx(b, abs=1e-7)
    assert result.omega1_rad_s == pytest.approx(omega, abs=1e-7)
    np.testing.assert_allclose(result.model(time), alpha, atol=1e-6 * np.abs(alpha).max())


def test_non_uniform_last_sample_is_fitted():
    # simulate() appends the exact stopping point after the regular grid
    time = np.append(TIME[:-1], 4.99731)
    truth = TWO_MODE_CASES["separated"]
    result = fit_decay(time, signal(time, truth))
    assert_modes(result, truth, b_tol=1e-8, omega_tol=1e-8, amp_rtol=1e-8)


def test_three_equal_modes_are_refused_with_reason():
    truth = [(1.0, 0.0, 8.0, 0.0), (1.0, 0.0, 13.0, 1.0), (1.0, 0.0, 21.0, 2.0)]
    result = fit_decay(TIME, signal(TIME, truth))
    assert not result.accepted
    assert result.r2 <= 0.99
    assert "R^2" in result.reason and "0.99" in result.reason


def test_threshold_is_strict_and_configurable():
    truth = TWO_MODE_CASES["separated"]
    alpha = signal(TIME, truth) + np.random.default_rng(3).normal(0.0, 0.5, TIME.size)
    result = fit_decay(TIME, alpha)
    assert 0.8 < result.r2 < 0.99 and not result.accepted
    assert fit_decay(TIME, alpha, r2_threshold=0.8).accepted


def test_pure_noise_is_not_accepted():
    result = fit_decay(TIME, np.random.default_rng(0).normal(0.0, 1.0, TIME.size))
    assert not result.accepted and result.reason


def test_monotonic_record_has_no_long_period_mode():
    result = fit_decay(TIME, 5.0 * np.exp(0.4 * TIME))
    assert not result.accepted and "oscillatory" in result.reason
    assert math.isnan(result.b_long_per_s)


@pytest.mark.parametrize("time, alpha, words", [
    (TIME[:10], np.cos(TIME[:10]), "too short"),
    (TIME, np.full(TIME.size, 2.0), "flat"),
    (TIME, np.zeros(TIME.size), "flat"),
    (TIME, np.where(TIME > 2, np.nan, np.cos(TIME)), "non-finite"),
    (TIME[::-1], np.cos(TIME), "increasing"),
    (TIME, np.cos(TIME[:-1]), "equal length"),
    (TIME, "not a signal", "numeric"),
])
def test_bad_signals_return_a_reason_and_never_raise(time, alpha, words):
    result = fit_decay(time, alpha)
    assert not result.accepted
    assert words in result.reason
    assert result.n_modes == 0 and math.isnan(result.b_long_per_s)


@settings(max_examples=60, deadline=None)
@given(values=st.lists(st.floats(-1e200, 1e200) | st.sampled_from([math.nan, math.inf]),
                       min_size=0, max_size=120),
       step=st.floats(1e-6, 10.0))
def test_arbitrary_records_never_raise(values, step):
    alpha = np.asarray(values, dtype=float)
    result = fit_decay(step * np.arange(alpha.size), alpha)
    assert isinstance(result.accepted, bool) and isinstance(result.reason, str)
    assert result.accepted == (result.reason == "")
    json.dumps(result.as_dict(), allow_nan=False)


@pytest.mark.parametrize("factor", [1e-200, 1e-6, 1e6, 1e200])
def test_fit_is_scale_free(factor):
    truth = TWO_MODE_CASES["close frequencies"]
    reference = fit_decay(TIME, signal(TIME, truth))
    scaled = fit_decay(TIME, factor * signal(TIME, truth))
    assert scaled.b_long_per_s == pytest.approx(reference.b_long_per_s, rel=1e-9)
    assert scaled.a2 == pytest.approx(factor * reference.a2, rel=1e-9)
    assert scaled.r2 == pytest.approx(reference.r2, abs=1e-12)


def test_offset_option_fits_a_trim_offset():
    truth = [(3.0, -0.3, 10.0, 0.2)]
    alpha = signal(TIME, truth) + 0.7
    result = fit_decay(TIME, alpha, offset=True)
    assert result.offset_deg == pytest.approx(0.7, abs=1e-9)
    assert result.b_long_per_s == pytest.approx(-0.3, abs=1e-9)


def test_as_dict_has_the_cli_keys_and_is_strict_json():
    result = fit_decay(TIME, signal(TIME, [(5.0, 0.03, 11.2, 0.0)]))
    data = result.as_dict()
    keys = ["b1_per_s", "omega1_rad_s", "b2_per_s", "omega2_rad_s", "b_long_per_s", "r2",
            "accepted", "reason"]
    assert list(data)[:8] == keys
    assert data["b2_per_s"] is None  # NaN -> null
    json.dumps(data, allow_nan=False)


def test_r2_threshold_is_validated():
    with pytest.raises(InputError, match="r2_threshold"):
        fit_decay(TIME, np.cos(TIME), r2_threshold=1.5)


def test_pencil_poles_of_a_known_signal():
    step = TIME[1] - TIME[0]
    poles, residues = pencil_poles(signal(TIME, [(2.0, -0.5, 12.0, 0.3)]), step)
    upper = poles[np.argmax(poles.imag)]
    assert upper == pytest.approx(complex(-0.5, 12.0), abs=1e-9)
    assert 2 * abs(residues[np.argmax(poles.imag)]) == pytest.approx(2.0, rel=1e-9)


def test_a_mode_beyond_the_nyquist_frequency_is_not_a_fit():
    # Sampled at dt, a mode at 2 pi / dt is the constant's alias: its samples are those of
    # omega = 0.  A refinement that lands there is not chosen; one below Nyquist is.
    alpha = signal(TIME, TWO_MODE_CASES["separated"])
    prepared = fit.prepare(TIME, alpha)
    step = TIME[1] - TIME[0]
    assert prepared.nyquist_rad_s == pytest.approx(math.pi / step)
    residual = np.full(TIME.size, 1e-3)
    slow = (-0.3, 4.0, 1.0, 0.0)

    def refine_to(omega):
        return lambda guess: ([slow, (-0.1, omega, 0.5, 0.0)], 0.0, residual, "")

    alias = 2.0 * math.pi / step
    assert np.allclose(np.cos(alias * TIME), 1.0)  # what makes it an alias
    assert fit.choose(prepared, refine_to(alias)) is None
    assert fit.choose(prepared, refine_to(0.999 * prepared.nyquist_rad_s)) is not None


def test_a_refinement_out_of_evaluations_says_so(monkeypatch):
    noise = np.random.default_rng(3).normal(0.0, 0.02, TIME.size)
    alpha = signal(TIME, TWO_MODE_CASES["separated"]) + noise
    assert fit_decay(TIME, alpha).refinement == ""  # converged
    monkeypatch.setattr(fit_refinement, "MAX_EVALUATIONS", 1)  # (where the refinement reads it)
    result = fit_decay(TIME, alpha)
    assert result.refinement == "refinement stopped at its 1-evaluation limit"
    assert fit.refinement_stop(1) == "" and "rounding" in fit.refinement_stop(6)


# ----------------------------------------------------------------------------- evaluation


def _direct(time, b, omega):
    """The model's basis term by term: exp(clip(B t)) e^{i w t}."""
    return np.exp(np.clip(b * time, -10 * MAX_GROWTH, MAX_GROWTH)) * np.exp(1j * omega * time)


@pytest.mark.parametrize("b, omega", [(-0.3, 10.0), (0.2, 41.0), (-5.0, 0.0), (0.0, 3.0),
                                      (-0.02, 1256.0)])
def test_basis_by_blocks_is_the_exponential_to_a_few_ulp(b, omega):
    samples = Samples(FLIGHT)
    assert samples.uniform == FLIGHT.size - 1  # the stopping point is the tail
    got, want = samples.exponential(b, omega), _direct(FLIGHT, b, omega)
    assert (got.dtype == complex) == (omega != 0.0)
    # both round the phase w t: a few ulp of (1 + |B + i w| t) relative to |e^{(B + iw) t}|
    bound = 8 * np.finfo(float).eps * (1 + abs(complex(b, omega)) * FLIGHT) * np.abs(want)
    assert np.all(np.abs(got - want) <= bound)


@pytest.mark.parametrize("time", [FLIGHT, FLIGHT + 0.3, FLIGHT * (1 + 1e-3 * np.sin(FLIGHT))])
@pytest.mark.parametrize("b", [4.0, -40.0])
def test_basis_beyond_the_growth_cap_is_the_clipped_formula_bit_for_bit(time, b):
    # e^{4 x 16.9} > e^60 and e^{-40 x 16.9} < e^-600: the model's exponent is clipped
    assert np.array_equal(Samples(time).exponential(b, 7.0), _direct(time, b, 7.0))


def test_basis_off_a_uniform_grid_is_the_direct_formula():
    time = FLIGHT * (1 + 1e-3 * np.sin(FLIGHT))
    samples = Samples(time)
    assert samples.uniform == 0
    assert np.array_equal(samples.exponential(-0.3, 10.0), _direct(time, -0.3, 10.0))


@pytest.mark.parametrize("count", [1, 2, 24, 1001, 4055])
def test_vandermonde_powers_by_blocks(count):
    z = np.exp(np.array([-0.001 + 0.05j, 0.002 - 0.3j, -0.01 + 0j, 0.1j]))
    want = z[None, :] ** np.arange(count)[:, None]
    np.testing.assert_allclose(block_powers(z, count), want, rtol=1e-12)


@pytest.mark.parametrize("kinds, offset", [((True, True), False), ((True, False), True),
                                           ((False,), False)])
def test_jacobian_rows_are_the_derivatives_of_the_residual(kinds, offset):
    rng = np.random.default_rng(3)
    params = np.concatenate([[-0.3, 9.0, 0.8, -0.4] if osc else [-2.0, 0.5] for osc in kinds]
                            + ([[0.1]] if offset else []))
    model = Eq28Model(Samples(TIME), rng.normal(size=TIME.size), kinds, offset)
    rows = model.jacobian_rows(params).copy()
    for index in range(params.size):
        step = np.zeros(params.size)
        step[index] = 1e-6 * max(1.0, abs(params[index]))
        slope = (model.residual(params + step) - model.residual(params - step)) / (2 * step[index])
        np.testing.assert_allclose(rows[index], slope, rtol=1e-6, atol=1e-7)


def test_an_oscillating_mode_at_zero_frequency_keeps_its_four_derivatives():
    model = Eq28Model(Samples(TIME), np.zeros(TIME.size), (True,), False)
    params = np.array([-0.3, 0.0, 0.8, -0.4])
    rows = model.jacobian_rows(params)
    envelope = np.exp(-0.3 * TIME)
    np.testing.assert_allclose(model.residual(params), 0.8 * envelope, rtol=1e-14)
    np.testing.assert_allclose(rows, [TIME * 0.8 * envelope, TIME * -0.4 * envelope, envelope,
                                      np.zeros(TIME.size)], rtol=1e-14, atol=0)


def _term_by_term_minpack(time, alpha, guess):
    """The refinement as it was first written: scipy's least_squares(method="lm") on the
    model evaluated term by term (exp, cos, sin per sample, per call)."""
    kinds = tuple(mode.omega > 0.0 for mode in guess)

    def modes(p):
        index = 0
        for oscillating in kinds:
            yield (p[index:index + 4] if oscillating else (p[index], 0.0, p[index + 1], 0.0))
            index += 4 if oscillating else 2

    def residual(p):
        total = np.zeros_like(time)
        for b, omega, c, s in modes(p):
            total += (c * _direct(time, b, omega).real + s * _direct(time, b, omega).imag)
        return total - alpha

    def jacobian(p):
        columns = []
        for (b, omega, c, s), oscillating in zip(modes(p), kinds, strict=True):
            z = _direct(time, b, omega)
            columns.append(time * (c * z.real + s * z.imag))
            if oscillating:
                columns += [time * (s * z.real - c * z.imag), z.real, z.imag]
            else:
                columns.append(z.real)
        return np.column_stack(columns)

    start = np.concatenate([[m.b, m.omega, m.c, m.s] if m.omega > 0 else [m.b, m.c]
                            for m in guess])
    return least_squares(residual, start, jac=jacobian, method="lm", x_scale="jac",
                         xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=MAX_EVALUATIONS).x


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("time", [TIME, FLIGHT], ids=["5 s", "free flight"])
def test_refinement_is_the_term_by_term_minpack_run(seed, time):
    # Same MINPACK lmder, same starting point, residual and Jacobian equal to ~1e-15: the
    # iterates agree to round-off (the fitted parameters to ~1e-10 relative).
    rng = np.random.default_rng(seed)
    truth = [(1.0, -0.3, 10.0, 0.2), (0.2, -4.0, 0.0, 0.0)]  # pitch and a hinge root
    alpha = signal(time, truth) + rng.normal(0.0, 0.02, time.size)
    guess = [PencilMode(-0.25, 10.2, 0.9, -0.1, 1.0), PencilMode(-4.5, 0.0, 0.15, 0.0, 0.1)]
    modes, _, residual, _ = refine_modes(time, alpha, guess, None)
    got = np.concatenate([[b, w, c, s] if w else [b, c] for b, w, c, s in modes])
    want = _term_by_term_minpack(time, alpha, guess)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    assert residual @ residual <= 0.02 ** 2 * time.size * 1.1
