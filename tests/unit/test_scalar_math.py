"""The vector field on Python floats (``EquationsOfMotion.one_state``, what SciPy's
integrators call) against the same functions on numpy arrays: the same bits, for every aero
model and atmosphere kind, and numpy's inf and NaN where ``math`` would raise."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from iadsim import config, presets, scalar_math
from iadsim.atmosphere import ConstantAtmosphere
from iadsim.dynamics import equations_for
from iadsim.stop_rules import MARGINS

EXAMPLES = Path(__file__).parents[2] / "examples"


def _paper(case_name, **changes):
    scenario = presets.paper_scenario(case_name, 3.0, 2.0, "unstable")
    return replace(scenario.vehicle, **changes), scenario.environment, scenario.case


def _flights():
    free = _paper("free-flight")
    vehicle, environment, case = free
    yield "paper free flight", free
    yield "paper constant velocity", _paper("constant-velocity")
    yield "locked hinge", (replace(vehicle, rigid=True), environment, case)
    yield "constant atmosphere", (vehicle, replace(environment, atmosphere=ConstantAtmosphere(
        density_kg_m3=3e-3, speed_of_sound_m_s=229.0)), case)
    for example in ("earth-hiad", "mars-newtonian"):  # Newtonian tables; US-1976 (tabulated)
        run = config.load(EXAMPLES / f"{example}.toml")
        yield example, (run.vehicle, run.environment, run.case)


FLIGHTS = dict(_flights())


def _states(rng, count):
    """States across the envelope: speeds 50-5000 m/s, angles to +-60 deg, rates to
    +-3 rad/s, altitudes 0-60 km."""
    speed = rng.uniform(50.0, 5000.0, count)
    alpha = rng.uniform(-1.0, 1.0, count)
    return np.column_stack([speed * np.cos(alpha), speed * np.sin(alpha),
                            rng.uniform(-3.0, 3.0, (count, 2)),
                            rng.uniform(-1.0, 1.0, (count, 2)),
                            rng.uniform(0.0, 60e3, count), rng.uniform(0.0, 1e5, count)])


@pytest.mark.parametrize("name", FLIGHTS)
def test_one_state_gives_the_bits_of_the_numpy_evaluation(name):
    vehicle, environment, case = FLIGHTS[name]
    eom = equations_for(vehicle, environment, case)
    for y in _states(np.random.default_rng(11), 200):
        expected = eom(0.0, y)
        got = eom.one_state(0.0, y)
        assert got.dtype == expected.dtype and got.shape == expected.shape == (8,)
        assert got.tobytes() == expected.tobytes(), (y, got - expected)


@pytest.mark.parametrize("name", ["paper free flight", "earth-hiad"])
def test_stop_margins_give_the_bits_of_the_numpy_evaluation(name):
    vehicle, environment, case = FLIGHTS[name]
    eom = equations_for(vehicle, environment, case)
    for y in _states(np.random.default_rng(5), 100):
        for margin in MARGINS.values():
            expected = margin(y, eom, 2.5, 0.5)
            got = scalar_math.on_floats(margin, y, eom, 2.5, 0.5)
            assert np.float64(got).tobytes() == np.float64(expected).tobytes()


@pytest.mark.parametrize("y", [
    [0.0, 0.0, 0.1, 0.0, 0.1, 0.0, 1e4, 0.0],  # at rest: the pitch-damping rate divides by 0
    [3e3, 10.0, 0.0, 0.0, 0.0, 0.0, -1e8, 0.0],  # far below ground: e^{-h/H} overflows
    [np.nan, 10.0, 0.0, 0.0, 0.0, 0.0, 1e4, 0.0],
    [3e3, 10.0, 0.0, 0.0, np.inf, 0.0, 1e4, 0.0],  # cos(inf): a domain error in math
])
def test_where_math_raises_one_state_returns_numpys_inf_and_nan(y):
    eom = equations_for(*FLIGHTS["paper free flight"])
    y = np.array(y)
    with np.errstate(all="ignore"):
        expected = eom(0.0, y)
        got = eom.one_state(0.0, y)
    assert not np.all(np.isfinite(expected))
    np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("name, low, high", [("cos", -7.0, 7.0), ("sin", -7.0, 7.0),
                                             ("sqrt", 0.0, 1e8)])
def test_the_math_functions_round_as_numpys(name, low, high):
    """The premise of the namespace: where it takes ``math``'s function, that function gives
    numpy's bits (on this machine's libraries; exp and arctan2 did not, and stay numpy's)."""
    arguments = np.random.default_rng(3).uniform(low, high, 20_000)
    ours = np.array([getattr(scalar_math, name)(float(x)) for x in arguments])
    assert ours.tobytes() == getattr(np, name)(arguments).tobytes()
    assert getattr(scalar_math, name) is not getattr(np, name)


def test_where_takes_a_scalar_condition_without_arrays():
    assert scalar_math.where(np.bool_(False), 1.0, 2.0) == 2.0
    assert type(scalar_math.where(True, 1.0, 2.0)) is float
    np.testing.assert_array_equal(scalar_math.where(np.array([True, False]), 1.0, 2.0),
                                  [1.0, 2.0])
