"""The sweep's eq-28 fit (variable projection, ``fast_fit``) against known answers and
against the reference ``fit_decay`` (MINPACK on all parameters), which it must reproduce."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from threadpoolctl import threadpool_limits

from iadsim.analysis.fast_fit import _Grid, fit_decay_fast, fit_many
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


@pytest.mark.parametrize("name", TWO_MODES)
def test_noiseless_two_modes_recovered_exactly(name):
    truth = sorted(TWO_MODES[name], key=lambda mode: mode[2])
    result = fit_decay_fast(TIME, signal(TIME, truth))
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
    result = fit_decay_fast(time, alpha)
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


@pytest.mark.parametrize("name", RECORDS)
def test_same_answer_as_the_reference(name):
    time, alpha = RECORDS[name]
    fast, reference = fit_decay_fast(time, alpha), fit_decay(time, alpha)
    assert fast.accepted == reference.accepted
    assert fast.n_modes == reference.n_modes
    assert fast.reason.split(" = ")[0] == reference.reason.split(" = ")[0]
    if reference.accepted:  # a refused fit may end in another, equally refused, minimum
        assert fast.r2 == pytest.approx(reference.r2, abs=1e-9)
    for field in ("b1_per_s", "omega1_rad_s", "b2_per_s", "omega2_rad_s", "b_long_per_s"):
        want = getattr(reference, field)
        if math.isnan(want):
            assert math.isnan(getattr(fast, field)), field
        elif reference.accepted:
            assert getattr(fast, field) == pytest.approx(want, abs=1e-6), field


@pytest.mark.parametrize("projection", [False, True])
def test_bits_do_not_depend_on_the_blas_threads(projection):
    # A two-thread OpenBLAS sums the pencil's Gram matrix in another order than a
    # one-thread one; the sweep's fit must not see it (resumed chunks are bit-identical).
    series = [RECORDS[name] for name in ("separated, noisy", "free-flight chirp",
                                         "aperiodic hinge root")]
    with threadpool_limits(1, user_api="blas"):
        one = fit_many(series, projection=projection)
    with threadpool_limits(2, user_api="blas"):
        two = fit_many(series, projection=projection)
    assert one == two


def test_powers_match_the_exponential_on_a_grid_with_a_stopping_point():
    grid = _Grid(FLIGHT)
    assert grid.uniform == FLIGHT.size - 1
    for b, omega in [(-0.3, 10.0), (0.2, 41.0), (-5.0, 0.0)]:
        want = np.exp(complex(b, omega) * FLIGHT)
        np.testing.assert_allclose(grid.exponential(b, omega), want, rtol=1e-12,
                                   atol=1e-14 * np.abs(want).max())
    assert grid.exponential(4.0, 1.0) is None  # e^{4 x 16.9} > e^60: clipped, as the reference


@pytest.mark.parametrize("time, alpha, words", [
    (TIME[:10], np.cos(TIME[:10]), "too short"),
    (TIME, np.zeros(TIME.size), "flat"),
    (TIME, np.where(TIME > 2, np.nan, np.cos(TIME)), "non-finite"),
])
def test_bad_signals_return_the_reference_reason(time, alpha, words):
    result = fit_decay_fast(time, alpha)
    assert not result.accepted and words in result.reason
    assert result == fit_decay(time, alpha)


def test_offset_option_fits_a_trim_offset():
    alpha = signal(TIME, [(3.0, -0.3, 10.0, 0.2)]) + 0.7
    result = fit_decay_fast(TIME, alpha, offset=True)
    assert result.offset_deg == pytest.approx(0.7, abs=1e-9)
    assert result.b_long_per_s == pytest.approx(-0.3, abs=1e-9)


def test_r2_threshold_is_validated():
    with pytest.raises(InputError, match="r2_threshold"):
        fit_many([(TIME, np.cos(TIME))], r2_threshold=-0.1)


def _bits(fits):
    """Every field of every FitResult, floats as their bytes (NaN compares equal)."""
    return [tuple(np.float64(v).tobytes() if isinstance(v, float) else v
                  for v in vars(fit).values()) for fit in fits]


def test_bits_do_not_depend_on_what_ran_before_in_the_process():
    # A sweep's chunk is refitted on resume, alone or after other chunks: each record's fit
    # must be the same bits whatever was fitted before it (no state carried between fits).
    names = ["separated, noisy", "free-flight chirp", "aperiodic hinge root",
             "slow decay, long record", "divergence"]
    series = [RECORDS[name] for name in names]
    forward = fit_many(series)
    backward = fit_many(series[::-1])[::-1]
    alone = [fit_many([record])[0] for record in series]
    assert _bits(forward) == _bits(backward) == _bits(alone)
