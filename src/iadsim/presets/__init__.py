"""Named presets: the paper's vehicle, environments and cases.  Nothing here is a default
that applies silently: each is chosen by name."""

from dataclasses import dataclass, replace

from iadsim import atmosphere, checks, constants, nondim
from iadsim.aero.linear import LinearAero
from iadsim.case import Case, InitialState
from iadsim.environment import Environment
from iadsim.vehicle import Body, Interface, Vehicle

VEHICLES = ("paper",)
ENVIRONMENTS = ("mars", "mars-constant-density", "earth")
CASES = ("free-flight", "constant-velocity")

#: Gas constant and ratio of specific heats of each environment preset's air (used by a
#: tabulated atmosphere given with temperatures): docs/theory.md D4 for Mars, US-1976 for Earth.
GAS_PROPERTIES = {
    "mars": {"gas_constant_j_kg_k": constants.MARS_GAS_CONSTANT_J_KG_K,
             "gamma": constants.MARS_GAMMA},
    "mars-constant-density": {"gas_constant_j_kg_k": constants.MARS_GAS_CONSTANT_J_KG_K,
                              "gamma": constants.MARS_GAMMA},
    "earth": {"gas_constant_j_kg_k": constants.EARTH_GAS_CONSTANT_J_KG_K,
              "gamma": constants.EARTH_GAMMA},
}

# Table 2, stable (negative) C_mQ about C for each body.
PAPER_STABLE_CMQ = {"aeroshell": -0.360, "iad": -0.311}

#: Roll (axial) moments of inertia of the paper's bodies about their own axes [kg m^2]:
#: ESTIMATES, not in the paper (whose model is planar), for its vehicle in 3-D.  IAD: a thin
#: flat axisymmetric body, I_x = 2 I_t by the perpendicular-axis theorem, 2 x 294 (Table 1).
#: Aeroshell: 1.2 x its transverse 2863 kg m^2, the ratio of blunt capsules (MSL's
#: I_xx / I_yy is about 1.1 to 1.2).  The planar model never reads them.
PAPER_ROLL_INERTIA_KG_M2 = {"aeroshell": 3400.0, "iad": 588.0}


def paper_aero(body: str, cmq: str = "neutral") -> LinearAero:
    """Table 2 aerodynamics of ``body`` ('aeroshell' or 'iad') with the chosen C_mQ setting."""
    checks.one_of("body", body, ("aeroshell", "iad"))
    table2 = {
        "aeroshell": LinearAero(ca_max=1.5498, cn_alpha_per_rad=0.2761,
                                cm_alpha_per_rad=-0.2007, cmq_per_rad=0.0),
        "iad": LinearAero(ca_max=0.7675, cn_alpha_per_rad=0.7786,
                          cm_alpha_per_rad=-0.3881, cmq_per_rad=0.0),
    }[body]
    return table2.with_cmq_setting(cmq, PAPER_STABLE_CMQ[body])


def paper_vehicle(cmq: str = "neutral", interface: Interface | None = None) -> Vehicle:
    """Table 1 mass properties and Table 2 aerodynamics.  The interface starts unset
    (kappa = eta = 0) unless given: use :func:`with_hats` to set kappa_hat, eta_hat.

    The roll inertias (read only by the 3-D model) are estimates, not the paper's:
    :data:`PAPER_ROLL_INERTIA_KG_M2` (IAD 588 kg m^2 = 2 x 294 by the perpendicular-axis
    theorem of a flat axisymmetric body; aeroshell 3400 kg m^2, about 1.2 x its transverse
    inertia, as blunt capsules such as MSL have).  The aerodynamics has no roll damping
    (C_lp = 0)."""
    aeroshell = Body(mass_kg=2648.0, inertia_kg_m2=2863.0, x_cm_m=-0.44, z_cm_m=0.0,
                     reference_area_m2=15.9, reference_length_m=4.5,
                     aero=paper_aero("aeroshell", cmq),
                     roll_inertia_kg_m2=PAPER_ROLL_INERTIA_KG_M2["aeroshell"])
    iad = Body(mass_kg=29.0, inertia_kg_m2=294.0, x_cm_m=-2.66, z_cm_m=0.0,
               reference_area_m2=65.5, reference_length_m=10.18, aero=paper_aero("iad", cmq),
               roll_inertia_kg_m2=PAPER_ROLL_INERTIA_KG_M2["iad"])
    return Vehicle(aeroshell=aeroshell, iad=iad,
                   interface=interface or Interface(kappa_nm_per_rad=0.0, eta_nms_per_rad=0.0))


def environment(name: str) -> Environment:
    """'mars': exponential Mars atmosphere with gravity.  'mars-constant-density': density
    held at Table 3's 2.78e-3 kg/m^3 and the speed of sound of the altitude where the
    exponential model has that density (about 20 km).  'earth': the U.S. Standard
    Atmosphere 1976 (0-150 km) and standard gravity."""
    checks.one_of("environment", name, ENVIRONMENTS)
    if name == "earth":
        return Environment(atmosphere=atmosphere.us1976(),
                           gravity_m_s2=constants.EARTH_GRAVITY_M_S2)
    mars = atmosphere.mars_exponential()
    if name == "mars":
        return Environment(atmosphere=mars, gravity_m_s2=constants.MARS_GRAVITY_M_S2)
    density = constants.CONSTANT_VELOCITY_DENSITY_KG_M3
    altitude = mars.altitude_at_density(density)
    held = atmosphere.ConstantAtmosphere(density_kg_m3=density,
                                         speed_of_sound_m_s=float(mars.speed_of_sound(altitude)))
    return Environment(atmosphere=held, gravity_m_s2=constants.MARS_GRAVITY_M_S2)


def case(name: str) -> Case:
    """The paper's constant-velocity (Table 3) or free-flight (Table 4) case."""
    checks.one_of("case", name, CASES)
    if name == "free-flight":
        return Case(
            name="free-flight",
            initial=InitialState(mach=5.0, alpha_deg=5.0, theta_deg=0.0, delta_theta_deg=0.0,
                                 altitude_m=20000.0),
            duration_s=200.0,
            stop_mach=2.5,
            max_abs_alpha_deg=30.0,
            gravity=True,
            virtual_thrust=False,
        )
    return Case(
        name="constant-velocity",
        initial=InitialState(mach=4.5, alpha_deg=5.0, theta_deg=0.0, delta_theta_deg=0.0,
                             altitude_m=20000.0),
        duration_s=5.0,
        stop_mach=None,
        max_abs_alpha_deg=None,
        gravity=False,
        virtual_thrust=True,
    )


def case_environment(case_name: str) -> str:
    """The environment preset the paper pairs with each case."""
    checks.one_of("case", case_name, CASES)
    return {"free-flight": "mars", "constant-velocity": "mars-constant-density"}[case_name]


def initial_flight_condition(environment_: Environment, case_: Case) -> tuple[float, float]:
    """(q_inf,0 [Pa], Mach_0) of a case: the reference of kappa_hat (eq 25)."""
    h0 = atmosphere.check_altitude(environment_.atmosphere, case_.initial.altitude_m)
    speed = case_.initial.mach * float(environment_.atmosphere.speed_of_sound(h0))
    density = float(environment_.atmosphere.density(h0))
    return 0.5 * density * speed * speed, case_.initial.mach


def with_hats(vehicle: Vehicle, environment_: Environment, case_: Case, kappa_hat: float,
              eta_hat: float) -> Vehicle:
    """Vehicle whose interface realises (kappa_hat, eta_hat) for this case's initial q."""
    q0, mach0 = initial_flight_condition(environment_, case_)
    joint = nondim.interface_from_hats(vehicle, kappa_hat, eta_hat, q0, mach0)
    return vehicle.with_interface(joint)


@dataclass(frozen=True)
class Scenario:
    """A vehicle, environment and case ready for :func:`iadsim.simulate`."""

    vehicle: Vehicle
    environment: Environment
    case: Case


def paper_scenario(case_name: str, kappa_hat: float, eta_hat: float, cmq: str = "neutral",
                   *, gravity: bool | None = None, rigid: bool = False) -> Scenario:
    """The paper's vehicle in one of its two cases at (kappa_hat, eta_hat)."""
    case_ = case(case_name)
    if gravity is not None:
        case_ = replace(case_, gravity=gravity)
    environment_ = environment(case_environment(case_name))
    vehicle = with_hats(paper_vehicle(cmq), environment_, case_, kappa_hat, eta_hat)
    return Scenario(vehicle.locked() if rigid else vehicle, environment_, case_)
