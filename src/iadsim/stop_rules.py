"""How a run ends: the termination and status vocabulary, and the stop rules of a case.

A stop rule is a *margin*: a function of the state that is negative while the case may go
on and crosses zero upwards where the rule stops it.  The margins are written once, with an
array namespace ``xp`` (``numpy`` or the JAX backend's), and feed both integrators: the
SciPy path makes one terminal event per margin (:meth:`StopRules.scipy_events`), the
batched path one diffrax event on their maximum (:mod:`iadsim.backends.jax_backend`).

==================  ======================  ============================================
termination         margin                  rule on when
==================  ======================  ============================================
``mach``            stop_mach - Mach        ``case.stop_mach`` is set
``alpha``           abs(alpha) - limit      ``case.max_abs_alpha_deg`` is set
``alpha_iad``       abs(alpha') - limit     ``case.max_abs_alpha_deg`` is set
``altitude-range``  max(low - h, h - high)  the atmosphere's valid altitudes are bounded
==================  ======================  ============================================

``duration`` ends a run that reached ``case.duration_s``; ``solver-failure`` one the
integrator gave up on; ``altitude-range`` (the case left its atmosphere's valid altitudes)
is a failure too.

The margins read the motion model (:class:`iadsim.dynamics.EquationsOfMotion` or
:class:`iadsim.dynamics3d.EquationsOfMotion3D`): in 3-D the angle stops are on the total
angles of attack alpha_T, alpha'_T.
"""

import math
from dataclasses import dataclass

import numpy as np

from iadsim import scalar_math
from iadsim.case import Case
from iadsim.constants import DEG

#: Every way a run ends.  Integer codes (the batched backend's) index this tuple.
TERMINATIONS = ("duration", "mach", "alpha", "alpha_iad", "solver-failure", "altitude-range")
#: Terminations of a completed run (not a failure), which the regime analysis accepts.
COMPLETED = ("mach", "alpha", "alpha_iad", "duration")
#: The angle-of-attack stops.
ANGLE_STOPS = ("alpha", "alpha_iad")
#: Run status.  Integer codes index this tuple.
STATUSES = ("success", "failed")


def mach_margin(y, eom, stop_mach, alpha_limit_rad, xp=np):
    """stop_mach - Mach: crosses zero when the flight slows to the Mach floor."""
    return stop_mach - eom.mach(y, xp)


def alpha_margin(y, eom, stop_mach, alpha_limit_rad, xp=np):
    """|alpha| - limit (the aeroshell's angle of attack at C; in 3-D its total one)."""
    return eom.attack_angle_rad(y, xp) - alpha_limit_rad


def alpha_iad_margin(y, eom, stop_mach, alpha_limit_rad, xp=np):
    """|alpha'| - limit (the IAD's angle of attack; in 3-D its total one)."""
    return eom.iad_attack_angle_rad(y, xp) - alpha_limit_rad


def altitude_margin(y, eom, stop_mach, alpha_limit_rad, xp=np):
    """max(low - h, h - high): positive outside the atmosphere's valid altitudes."""
    low, high = eom.atmosphere.altitude_bounds()
    altitude = y[eom.altitude_index]
    return xp.maximum(low - altitude, altitude - high)


#: Margin of each stop rule, by termination name.
MARGINS = {"mach": mach_margin, "alpha": alpha_margin, "alpha_iad": alpha_iad_margin,
           "altitude-range": altitude_margin}


@dataclass(frozen=True)
class StopRules:
    """Which stop rules a case has.  Static switches: each selects a margin.

    Parameters
    ----------
    mach
        Stop at ``case.stop_mach``.
    alpha
        Stop when |alpha| or |alpha'| reaches ``case.max_abs_alpha_deg``.
    altitude_range
        Stop (a failure) when the state leaves the atmosphere's valid altitudes.
    """

    mach: bool
    alpha: bool
    altitude_range: bool = False

    @classmethod
    def of(cls, case: Case, atmosphere) -> "StopRules":
        """The rules of ``case`` flown through ``atmosphere``."""
        low, high = atmosphere.altitude_range_m
        return cls(mach=case.stop_mach is not None, alpha=case.max_abs_alpha_deg is not None,
                   altitude_range=math.isfinite(low) or math.isfinite(high))

    @property
    def names(self) -> tuple[str, ...]:
        """Termination name of each margin, in :meth:`margins` order."""
        return ((("mach",) if self.mach else ()) + (ANGLE_STOPS if self.alpha else ())
                + (("altitude-range",) if self.altitude_range else ()))

    @property
    def codes(self) -> tuple[int, ...]:
        """:data:`TERMINATIONS` index of each margin."""
        return tuple(TERMINATIONS.index(name) for name in self.names)

    def margins(self, y, eom, stop_mach, alpha_limit_rad, xp=np) -> list:
        """Every margin at state ``y`` of the motion model ``eom`` (planar or 3-D), in
        :attr:`names` order."""
        return [MARGINS[name](y, eom, stop_mach, alpha_limit_rad, xp)
                for name in self.names]

    def scipy_events(self, eom, case: Case) -> list:
        """One terminal ``solve_ivp`` event per margin (zero crossing upwards)."""
        alpha_limit = alpha_limit_rad(case)
        events = []
        for name in self.names:
            def event(t, y, margin=MARGINS[name]):
                return scalar_math.on_floats(margin, y, eom, case.stop_mach, alpha_limit)
            event.terminal, event.direction = True, 1
            events.append(event)
        return events


def alpha_limit_rad(case: Case) -> float | None:
    """The case's |alpha|, |alpha'| limit [rad] (None without an angle stop)."""
    return None if case.max_abs_alpha_deg is None else case.max_abs_alpha_deg * DEG
