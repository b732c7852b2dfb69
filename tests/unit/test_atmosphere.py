import math

import numpy as np
import pytest

from iadsim import atmosphere, constants, presets
from iadsim.errors import InputError


def test_density_falls_by_e_per_scale_height():
    mars = atmosphere.mars_exponential()
    h = np.array([0.0, 5e3, 20e3, 47e3])
    ratio = mars.density(h) / mars.density(h + constants.MARS_SCALE_HEIGHT_M)
    np.testing.assert_allclose(ratio, math.e, rtol=1e-14)
    assert mars.density(0.0) == pytest.approx(0.0216, rel=1e-15)


def test_constant_velocity_density_is_the_exponential_model_near_20_km():
    # Paper Table 3 quotes 2.78e-3 kg/m^3, docs/theory.md D4 says this is rho(20 km).
    mars = atmosphere.mars_exponential()
    assert mars.density(20e3) == pytest.approx(2.78e-3, rel=2e-3)
    h = mars.altitude_at_density(2.78e-3)
    assert mars.density(h) == pytest.approx(2.78e-3, rel=1e-12)
    assert h == pytest.approx(20.0e3, abs=20.0)


def test_speed_of_sound_from_glenn_temperature_by_hand():
    # Hand evaluation: T(20 km) = -23.4 - 0.00222*20000 = -67.8 C = 205.35 K;
    # a = sqrt(1.33 * 192.1 * 205.35) = sqrt(52465.5) = 229.0535 m/s.
    # Below 7 km: T(2 km) = -32.996 C.
    mars = atmosphere.mars_exponential()
    assert mars.speed_of_sound(20e3) == pytest.approx(229.0535, abs=2e-4)
    assert mars.temperature.temperature_k(2e3) == pytest.approx(240.154, abs=1e-9)
    env = presets.environment("mars-constant-density")
    assert env.atmosphere.speed_of_sound(55e3) == pytest.approx(mars.speed_of_sound(20.01e3),
                                                                rel=1e-4)


@pytest.mark.parametrize("field,value", [("surface_density_kg_m3", -1.0),
                                         ("scale_height_m", 0.0), ("gamma", 1.0),
                                         ("gas_constant_j_kg_k", float("nan"))])
def test_non_physical_atmosphere_is_rejected(field, value):
    kwargs = dict(surface_density_kg_m3=0.0216, scale_height_m=9760.0,
                  gas_constant_j_kg_k=192.1, gamma=1.33,
                  temperature=atmosphere.GlennMarsTemperature())
    kwargs[field] = value
    with pytest.raises(InputError, match=field):
        atmosphere.ExponentialAtmosphere(**kwargs)
