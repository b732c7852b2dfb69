"""The stop rules' event root find (iadsim.backends.segment_program._BracketBisection) ends
where rounding lets it: a bracket of adjacent floats is an answer."""

import jax.numpy as jnp
import numpy as np
import optimistix as optx

from iadsim.backends import segment_program

#: A late altitude crossing: h(t) - bound in metres at 1.5 km/s, root half-way between the
#: float T_S and the next one, so the margin at either float is 1500 m/s x ulp(T_S) / 2 =
#: 1.1e-11 m, ten times optimistix's atol = 1e-12 whatever the rounding of the arithmetic
#: (t - T_S is exact near T_S; the product errs by < 1e-25 m).
T_S = 123.456789
RATE_M_S = 1500.0
HALF_STEP_M = 0.5 * RATE_M_S * float(np.spacing(T_S))
T_ROOT_S = T_S + 0.5 * float(np.spacing(T_S))  # (not a float: rounds to T_S or its neighbour)


def margin(t, args):
    return RATE_M_S * (t - T_S) - HALF_STEP_M


def solve(solver):
    return optx.root_find(margin, solver, jnp.asarray(120.0), throw=False, max_steps=256,
                          options={"lower": 100.0, "upper": 150.0})


def test_the_plain_test_cannot_be_met_on_a_margin_in_metres():
    # |margin| < 1e-12 m is below its change between two adjacent times (1500 m/s x 1.4e-14
    # s): optimistix's own rule runs to the step limit (the case would be a failure).
    plain = solve(optx.Bisection(rtol=1e-12, atol=1e-12, flip=False))
    assert plain.result == optx.RESULTS.nonlinear_max_steps_reached


def test_a_bracket_of_adjacent_floats_ends_the_root_find():
    found = solve(segment_program._BracketBisection(rtol=1e-12, atol=1e-12))
    assert found.result == optx.RESULTS.successful
    assert int(found.stats["num_steps"]) < 64  # 50 halvings of 50 s reach ulp(123 s)
    assert abs(float(found.value) - T_ROOT_S) <= float(np.spacing(T_S))


def test_an_order_one_margin_still_meets_the_plain_test():
    # A Mach or alpha margin (order 1, slope ~1/s): the same answer as optimistix's rule.
    def mach(t, args):
        return 0.05 * (t - 3.0) + 1e-17

    ours = optx.root_find(mach, segment_program._BracketBisection(rtol=1e-12, atol=1e-12),
                          jnp.asarray(2.0), options={"lower": 0.0, "upper": 10.0},
                          throw=False, max_steps=256)
    plain = optx.root_find(mach, optx.Bisection(rtol=1e-12, atol=1e-12, flip=False),
                           jnp.asarray(2.0), options={"lower": 0.0, "upper": 10.0},
                           throw=False, max_steps=256)
    assert ours.result == plain.result == optx.RESULTS.successful
    assert float(ours.value) == float(plain.value)
