"""The environment a case flies in: an atmosphere and constant flat-planet gravity."""

from dataclasses import dataclass

from iadsim import checks
from iadsim.errors import InputError


@dataclass(frozen=True)
class Environment:
    """Atmosphere model and gravitational acceleration (acting along inertial down)."""

    atmosphere: object
    gravity_m_s2: float

    def __post_init__(self) -> None:
        checks.non_negative("gravity_m_s2", self.gravity_m_s2)
        for name in ("density", "speed_of_sound", "altitude_range_m"):
            if not hasattr(self.atmosphere, name):
                raise InputError("atmosphere", f"be an atmosphere model (with {name})",
                                 type(self.atmosphere).__name__)
