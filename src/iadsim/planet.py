"""The planet the 3-D model flies over: what the equations of motion ask of it.

:class:`FlatPlanet` is the paper's: a flat surface, inertial axes (downrange, crossrange,
down) fixed to it, and a constant gravitational acceleration along down.  The dynamics
(:mod:`iadsim.dynamics3d`) read the planet through two functions only -- the gravitational
acceleration at a position and the rate of the position coordinates for an inertial
velocity -- so a rotating spherical planet (gravity towards its centre, position as
latitude, longitude, altitude) can be added beside it without touching the dynamics.
"""

from dataclasses import dataclass


@dataclass(frozen=True)
class FlatPlanet:
    """Flat planet with constant gravity ``gravity_m_s2`` (0 switches gravity off).

    Position coordinates: (downrange, crossrange, altitude) [m]; inertial axes x
    downrange, y crossrange (right), z down.
    """

    gravity_m_s2: float

    def gravity(self, position):
        """Gravitational acceleration at ``position``, in inertial axes [m/s^2]."""
        return (0.0 * position[0], 0.0 * position[0], self.gravity_m_s2 + 0.0 * position[0])

    def position_rate(self, position, velocity_inertial):
        """d(downrange, crossrange, altitude)/dt of a point moving at ``velocity_inertial``
        (inertial axes): altitude rises against z (down)."""
        return velocity_inertial[0], velocity_inertial[1], -velocity_inertial[2]

    def height(self, position, offset_inertial):
        """Altitude of a point ``offset_inertial`` (inertial axes) from ``position``."""
        return position[2] - offset_inertial[2]
