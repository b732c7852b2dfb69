"""The vehicle: two rigid bodies joined at the attachment point C by a torsion spring-damper."""

import math
from dataclasses import dataclass, field, replace

from iadsim import checks
from iadsim.errors import InputError


@dataclass(frozen=True)
class Body:
    """One rigid body, described in its own frame (origin at C, x forward, z down).

    Parameters
    ----------
    mass_kg
        Mass.
    inertia_kg_m2
        Pitch moment of inertia about the body's own centre of mass (docs/theory.md D2: the
        paper's Table 1 value; the parallel-axis term is added by the dynamics).
    x_cm_m, z_cm_m
        Centre-of-mass location in the body frame.
    reference_area_m2, reference_length_m
        S and d of the aerodynamic coefficients.
    aero
        Aerodynamic model (see :mod:`iadsim.aero`).  A model that records the reference
        area and length its coefficients are normalised with (a Newtonian or tabulated
        one) must record this body's, to 1e-6: otherwise every force and moment would be
        scaled by their ratio.
    """

    mass_kg: float
    inertia_kg_m2: float
    x_cm_m: float
    z_cm_m: float
    reference_area_m2: float
    reference_length_m: float
    aero: object = field(repr=False)
    roll_inertia_kg_m2: float = math.nan
    y_cm_m: float = 0.0

    def __post_init__(self) -> None:
        checks.positive("mass_kg", self.mass_kg)
        if not math.isnan(self.roll_inertia_kg_m2):
            checks.positive("roll_inertia_kg_m2", self.roll_inertia_kg_m2)
        checks.finite("y_cm_m", self.y_cm_m)
        checks.positive("inertia_kg_m2", self.inertia_kg_m2)
        checks.finite("x_cm_m", self.x_cm_m)
        checks.finite("z_cm_m", self.z_cm_m)
        checks.positive("reference_area_m2", self.reference_area_m2)
        checks.positive("reference_length_m", self.reference_length_m)
        if not (hasattr(self.aero, "coefficients") and hasattr(self.aero, "pitch_damping")):
            raise InputError("aero", "be an aerodynamic model", type(self.aero).__name__)
        for name in ("reference_area_m2", "reference_length_m"):
            recorded = getattr(self.aero, name, None)
            if recorded is not None and not math.isclose(recorded, getattr(self, name),
                                                         rel_tol=1e-6):
                raise InputError(f"aero.{name}", f"equal the body's {name} "
                                 f"{getattr(self, name):g} (the coefficients are "
                                 "normalised with it: set the geometry's or the body's "
                                 f"{name} so that they agree)", recorded)

    @property
    def inertia_about_c_kg_m2(self) -> float:
        """Pitch inertia about the attachment point C (parallel-axis theorem)."""
        return self.inertia_kg_m2 + self.mass_kg * (self.x_cm_m**2 + self.z_cm_m**2)


@dataclass(frozen=True)
class Interface:
    """Torsion spring-damper at C: M_R = -kappa (theta - theta') - eta (Q - Q') (eq 19).

    In 3-D the same kappa and eta act isotropically in bending (pitch and yaw).  Twist
    about the axis is locked (the bodies roll together) unless ``twist_free``: then the
    twist spring-damper ``twist_kappa_nm_per_rad``, ``twist_eta_nms_per_rad`` acts on it.
    """

    kappa_nm_per_rad: float
    eta_nms_per_rad: float
    twist_free: bool = False
    twist_kappa_nm_per_rad: float = 0.0
    twist_eta_nms_per_rad: float = 0.0

    def __post_init__(self) -> None:
        checks.non_negative("kappa_nm_per_rad", self.kappa_nm_per_rad)
        checks.non_negative("eta_nms_per_rad", self.eta_nms_per_rad)
        checks.non_negative("twist_kappa_nm_per_rad", self.twist_kappa_nm_per_rad)
        checks.non_negative("twist_eta_nms_per_rad", self.twist_eta_nms_per_rad)
        if not isinstance(self.twist_free, bool):
            raise InputError("twist_free", "be true or false", self.twist_free)


@dataclass(frozen=True)
class Vehicle:
    """Aeroshell and IAD joined at C.  ``rigid=True`` locks the hinge (Delta theta = 0)."""

    aeroshell: Body
    iad: Body
    interface: Interface
    rigid: bool = False

    def __post_init__(self) -> None:
        for name in ("aeroshell", "iad"):
            if not isinstance(getattr(self, name), Body):
                raise InputError(name, "be a Body", type(getattr(self, name)).__name__)
        if not isinstance(self.interface, Interface):
            raise InputError("interface", "be an Interface", type(self.interface).__name__)

    @property
    def mass_kg(self) -> float:
        return self.aeroshell.mass_kg + self.iad.mass_kg

    def with_interface(self, interface: Interface) -> "Vehicle":
        return replace(self, interface=interface)

    def with_aero(self, aeroshell_aero, iad_aero) -> "Vehicle":
        return replace(
            self,
            aeroshell=replace(self.aeroshell, aero=aeroshell_aero),
            iad=replace(self.iad, aero=iad_aero),
        )

    def locked(self) -> "Vehicle":
        """The same vehicle with the hinge locked: one rigid body."""
        return replace(self, rigid=True)
