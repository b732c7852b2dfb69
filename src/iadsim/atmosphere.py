"""Atmosphere models: density and speed of sound as functions of altitude.

Every model is a frozen dataclass with ``density(h, xp)`` and ``speed_of_sound(h, xp)``;
``xp`` is the array namespace (``numpy`` or ``jax.numpy``) so the same code serves the
reference SciPy path and the compiled batched path.
"""

from dataclasses import dataclass

import numpy as np

from iadsim import checks, constants


@dataclass(frozen=True)
class GlennMarsTemperature:
    """Piecewise-linear temperature of the NASA Glenn Mars model.

    Notes
    -----
    T [deg C] = upper_t0_c + upper_lapse_c_per_m h above ``break_altitude_m`` and
    lower_t0_c + lower_lapse_c_per_m h below (PHYSICS.md section 4).
    """

    break_altitude_m: float = constants.GLENN_BREAK_ALTITUDE_M
    upper_t0_c: float = constants.GLENN_UPPER_T0_C
    upper_lapse_c_per_m: float = constants.GLENN_UPPER_LAPSE_C_PER_M
    lower_t0_c: float = constants.GLENN_LOWER_T0_C
    lower_lapse_c_per_m: float = constants.GLENN_LOWER_LAPSE_C_PER_M

    def __post_init__(self) -> None:
        for name in ("break_altitude_m", "upper_t0_c", "upper_lapse_c_per_m", "lower_t0_c",
                     "lower_lapse_c_per_m"):
            checks.finite(name, getattr(self, name))

    def temperature_k(self, altitude_m, xp=np):
        upper = self.upper_t0_c + self.upper_lapse_c_per_m * altitude_m
        lower = self.lower_t0_c + self.lower_lapse_c_per_m * altitude_m
        celsius = xp.where(altitude_m > self.break_altitude_m, upper, lower)
        return celsius + constants.CELSIUS_TO_KELVIN


@dataclass(frozen=True)
class ExponentialAtmosphere:
    """rho = rho0 exp(-h / H) (paper eq 23) with an ideal-gas speed of sound.

    Parameters
    ----------
    surface_density_kg_m3, scale_height_m
        rho0 and H of eq (23).
    gas_constant_j_kg_k, gamma
        Specific gas constant and ratio of specific heats for a = sqrt(gamma R T).
    temperature
        Temperature model used for the speed of sound.
    """

    surface_density_kg_m3: float
    scale_height_m: float
    gas_constant_j_kg_k: float
    gamma: float
    temperature: GlennMarsTemperature

    def __post_init__(self) -> None:
        checks.positive("surface_density_kg_m3", self.surface_density_kg_m3)
        checks.positive("scale_height_m", self.scale_height_m)
        checks.positive("gas_constant_j_kg_k", self.gas_constant_j_kg_k)
        if not checks.finite("gamma", self.gamma) > 1.0:
            raise checks.InputError("gamma", "be > 1", self.gamma)

    def density(self, altitude_m, xp=np):
        return self.surface_density_kg_m3 * xp.exp(-altitude_m / self.scale_height_m)

    def speed_of_sound(self, altitude_m, xp=np):
        temperature = self.temperature.temperature_k(altitude_m, xp)
        return xp.sqrt(self.gamma * self.gas_constant_j_kg_k * temperature)

    def altitude_at_density(self, density_kg_m3: float) -> float:
        """Altitude where the model's density equals ``density_kg_m3`` (inverse of eq 23)."""
        checks.positive("density_kg_m3", density_kg_m3)
        return float(self.scale_height_m * np.log(self.surface_density_kg_m3 / density_kg_m3))


@dataclass(frozen=True)
class ConstantAtmosphere:
    """Density and speed of sound held fixed, whatever the altitude (constant-velocity case)."""

    density_kg_m3: float
    speed_of_sound_m_s: float

    def __post_init__(self) -> None:
        checks.positive("density_kg_m3", self.density_kg_m3)
        checks.positive("speed_of_sound_m_s", self.speed_of_sound_m_s)

    def density(self, altitude_m, xp=np):
        return self.density_kg_m3 + 0.0 * altitude_m

    def speed_of_sound(self, altitude_m, xp=np):
        return self.speed_of_sound_m_s + 0.0 * altitude_m


def mars_exponential() -> ExponentialAtmosphere:
    """The paper's Mars atmosphere (eq 23) with the Glenn temperature model."""
    return ExponentialAtmosphere(
        surface_density_kg_m3=constants.MARS_SURFACE_DENSITY_KG_M3,
        scale_height_m=constants.MARS_SCALE_HEIGHT_M,
        gas_constant_j_kg_k=constants.MARS_GAS_CONSTANT_J_KG_K,
        gamma=constants.MARS_GAMMA,
        temperature=GlennMarsTemperature(),
    )
