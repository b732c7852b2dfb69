"""How one output segment's diffrax result code is read (iadsim.backends.jax_backend)."""

import diffrax
import pytest

from iadsim.backends import jax_backend

RESULTS = diffrax.RESULTS
T1 = 0.32


def code(result, t_end, finite=True):
    return int(jax_backend.segment_result(result._value, t_end, T1, finite))


def test_a_clean_segment_is_successful():
    assert code(RESULTS.successful, T1) == RESULTS.successful._value
    assert code(RESULTS.event_occurred, 0.1) == RESULTS.event_occurred._value


def test_minimum_step_after_the_clipped_last_step_is_not_a_failure():
    # diffrax proposes the step after the one the segment end clipped; a remainder below
    # min_step_s / 10 reports dt_min_reached with the segment complete.
    assert code(RESULTS.dt_min_reached, T1) == RESULTS.successful._value


def test_minimum_step_before_the_end_is_a_step_size_collapse():
    assert code(RESULTS.dt_min_reached, 0.2) == RESULTS.dt_min_reached._value


@pytest.mark.parametrize("result", [RESULTS.dt_min_reached, RESULTS.max_steps_reached])
@pytest.mark.parametrize("t_end", [0.0, T1])
def test_a_non_finite_vector_field_is_reported_as_such(result, t_end):
    assert code(result, t_end, finite=False) == RESULTS.nonfinite._value


def test_step_limit_with_a_finite_field_stays_a_step_limit():
    assert code(RESULTS.max_steps_reached, 0.2) == RESULTS.max_steps_reached._value
