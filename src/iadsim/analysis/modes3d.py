"""Linear modes of the 3-D motion with spin: coupled pitch-yaw, nutation and precession.

The vector field is the simulation's (:class:`iadsim.dynamics3d.EquationsOfMotion3D`), the
Jacobian taken by central differences (as :mod:`iadsim.analysis.modes`) in these
coordinates of the 20-component state:

=======================  ==================================================================
coordinate               note
=======================  ==================================================================
V, v/u, w/u              airspeed of C and the tangents of sideslip and attack (not u, v,
                         w: at a frozen point of a decelerating flight the body-axis v, w
                         would carry the deceleration into the modes, see modal_coordinates)
p, q, r                  aeroshell body rates; the reference p is the case's spin
hinge rates, angles      (delta theta, delta psi) and their rates when the hinge is free;
                         (twist) and its rate when the twist is free
=======================  ==================================================================

Left out, held at the reference: the attitude quaternion (4 components, one constraint;
nothing but gravity's direction depends on it), the position (only the density and speed of
sound depend on the altitude) and the non-rolling frame's roll angle (nothing depends on
it).  At the constant-velocity trim (gravity off, constant density) this is exact: they are
neutral/ignorable coordinates.  Elsewhere the modes are *frozen* ones, without the planar
linearisation's path mode (theta, h).

Circular modes: for an axisymmetric vehicle (CMs on the axis) the Jacobian commutes with a
rotation about the body axis, so it splits into an axial block (V, p, twist) and a
transverse one whose 2 x 2 blocks act on each pair (y, z) as a complex number c = y + i z:
the complex matrix J+ on (v + i w) / u, q + i r, ... .  Each eigenvalue of J+ is one
circular mode in body axes; in the non-rolling frame (c_nr = e^{i phi_nr} c, d phi_nr / dt
= p, :mod:`iadsim.outputs3d`) it is lambda_nr = lambda_body + i p: the complex angle
xi = beta_nr + i alpha_nr turns as e^{lambda_nr t}, positively (from +y to +z, the sense
of a positive p) when Im lambda_nr > 0.  The real Jacobian's eigenvalues are those of J+
and their conjugates: at p = 0 each planar oscillatory pair appears twice (pitch and yaw
plane).  With spin the two circular modes of a pair differ: the faster is the nutation,
the slower the precession (:mod:`iadsim.analysis.epicyclic`).
"""

import math
from dataclasses import dataclass, field

import numpy as np

from iadsim import rotations as rot
from iadsim.analysis.modes import ROUND_OFF, Mode, mode_eigenvalues
from iadsim.case import Case
from iadsim.constants import DEG
from iadsim.dynamics import equations_for
from iadsim.dynamics3d import STATE_NAMES_3D
from iadsim.environment import Environment
from iadsim.errors import InputError
from iadsim.vehicle import Vehicle

RELATIVE_STEP = 1e-6
#: Relative size of the non-circular part of the transverse Jacobian above which the vehicle
#: is not treated as axisymmetric (central differences leave ~1e-9 of the entries).
AXISYMMETRY_TOLERANCE = 1e-6

_INDEX = {name: i for i, name in enumerate(STATE_NAMES_3D)}
#: Transverse pairs (y, z) in order, and the axial coordinates.
PAIRS = (("slip_tan", "attack_tan"), ("q_rad_s", "r_rad_s"),
         ("delta_theta_rate_rad_s", "delta_psi_rate_rad_s"),
         ("delta_theta_rad", "delta_psi_rad"))
HINGE_PAIRS = PAIRS[2:]
TWIST = ("twist_rate_rad_s", "twist_rad")


def coordinates_for(vehicle: Vehicle) -> tuple[tuple, tuple]:
    """(axial, transverse pairs) kept for ``vehicle``."""
    axial = ("speed_m_s", "p_rad_s")
    pairs = PAIRS[:2]
    if not vehicle.rigid:
        pairs = PAIRS
        if vehicle.interface.twist_free:
            axial = axial + TWIST
    return axial, pairs


def _to_state(z: dict, y_ref: np.ndarray) -> np.ndarray:
    """Full states (20, k) of coordinate arrays ``z`` (name -> (k,)); the rest at y_ref."""
    count = len(next(iter(z.values())))
    y = np.repeat(y_ref[:, None], count, axis=1)
    slip, attack = z["slip_tan"], z["attack_tan"]
    u = z["speed_m_s"] / np.sqrt(1.0 + slip * slip + attack * attack)
    y[0], y[1], y[2] = u, u * slip, u * attack
    for name, values in z.items():
        if name in _INDEX:
            y[_INDEX[name]] = values
    return y


def _rates(y: np.ndarray, dy: np.ndarray, names) -> np.ndarray:
    u, v, w = y[0], y[1], y[2]
    du, dv, dw = dy[0], dy[1], dy[2]
    speed = np.sqrt(u * u + v * v + w * w)
    known = {"speed_m_s": (u * du + v * dv + w * dw) / speed,
             "slip_tan": (dv * u - v * du) / (u * u), "attack_tan": (dw * u - w * du) / (u * u)}
    return np.array([known[n] if n in known else dy[_INDEX[n]] for n in names])


@dataclass(frozen=True)
class Linearisation3D:
    """Jacobian of the 3-D coordinates at a reference state (see the module notes).

    Attributes
    ----------
    coordinates
        Names, in the Jacobian's order: the axial ones, then each pair (y, z).
    axial_count
        How many leading coordinates are axial.
    jacobian
        Real d(dz/dt)/dz [SI], body axes.
    reference_state
        The 20-component state linearised about.
    equilibrium
        Whether the reference is a trim (dz/dt = 0 to round-off).
    """

    coordinates: tuple
    axial_count: int
    jacobian: np.ndarray
    reference_state: np.ndarray
    equilibrium: bool

    @property
    def spin_rad_s(self) -> float:
        return float(self.reference_state[_INDEX["p_rad_s"]])

    def circular_block(self) -> tuple[np.ndarray | None, float]:
        """(J+, non-circular residual): the complex transverse block, or None when the
        Jacobian is not rotation-invariant (residual above :data:`AXISYMMETRY_TOLERANCE`).
        """
        n = self.axial_count
        j = self.jacobian
        scale = max(float(np.abs(j).max()), 1e-300)
        coupling = max(float(np.abs(j[:n, n:]).max(initial=0.0)),
                       float(np.abs(j[n:, :n]).max(initial=0.0)))
        t = j[n:, n:]
        yy, yz, zy, zz = t[0::2, 0::2], t[0::2, 1::2], t[1::2, 0::2], t[1::2, 1::2]
        residual = max(coupling, float(np.abs(yy - zz).max()), float(np.abs(yz + zy).max()))
        residual /= scale
        if residual > AXISYMMETRY_TOLERANCE:
            return None, residual
        return 0.5 * (yy + zz) + 0.5j * (zy - yz), residual


def linearise_3d(eom, reference_state) -> Linearisation3D:
    """Central-difference Jacobian of the 3-D ``eom`` at ``reference_state`` (20 values)."""
    y_ref = np.asarray(reference_state, dtype=float)
    if y_ref.shape != (len(STATE_NAMES_3D),) or not np.all(np.isfinite(y_ref)):
        raise InputError("reference_state", "be 20 finite numbers (STATE_NAMES_3D order)",
                         reference_state)
    u, v, w = y_ref[:3]
    speed = float(math.sqrt(u * u + v * v + w * w))
    if not u > 0.0:
        raise InputError("reference_state", "fly forward (u > 0)", float(u))
    axial, pairs = coordinates_for(eom.vehicle)
    names = axial + tuple(name for pair in pairs for name in pair)
    rate_scale = speed / eom.vehicle.aeroshell.reference_length_m
    scale = np.array([speed if n == "speed_m_s" else rate_scale if "rate" in n or
                      n in ("p_rad_s", "q_rad_s", "r_rad_s") else 1.0 for n in names])
    z_ref = {"speed_m_s": speed, "slip_tan": v / u, "attack_tan": w / u}
    z_ref = np.array([z_ref[n] if n in z_ref else y_ref[_INDEX[n]] for n in names])
    steps = RELATIVE_STEP * scale
    offsets = np.diag(steps)
    points = np.concatenate([z_ref[:, None] + offsets, z_ref[:, None] - offsets,
                             z_ref[:, None]], axis=1)
    y = _to_state(dict(zip(names, points, strict=True)), y_ref)
    dy = np.stack([np.asarray(eom(0.0, y[:, k])) for k in range(y.shape[1])], axis=1)
    rates = _rates(y, dy, names)
    count = len(names)
    jacobian = (rates[:, :count] - rates[:, count:2 * count]) / (2.0 * steps)
    drift = np.abs(rates[:, -1]) / scale
    equilibrium = bool(drift.max() <= 1e-9 * max(np.abs(jacobian).max(), 1.0))
    return Linearisation3D(coordinates=names, axial_count=len(axial), jacobian=jacobian,
                           reference_state=y_ref, equilibrium=equilibrium)


# ----------------------------------------------------------------------------- modes


@dataclass(frozen=True)
class Mode3D:
    """One mode of the 3-D linearisation.

    Attributes
    ----------
    eigenvalue
        lambda [1/s]: a circular mode's in the non-rolling frame (xi ~ e^{lambda t}, Im > 0
        turning in the sense of positive p); an axial mode's (real, or a pair once).
    decay_per_s, omega_rad_s
        Re lambda (> 0 grows) and |Im lambda|.
    sense
        +1 / -1: a circular mode turning with / against positive p; 0 for an axial mode or
        a non-turning one.
    kind
        "aeroshell-pitch", "relative" (the IAD swinging about C), "heave", "speed",
        "roll", "twist", or "coupled" (a vehicle that is not axisymmetric: body-axis
        eigenvalues).
    branch
        "nutation" (the faster circular mode of its kind), "precession" (the slower), or ""
        (no spin, or not a circular mode).
    """

    eigenvalue: complex
    decay_per_s: float
    omega_rad_s: float
    sense: int
    kind: str
    branch: str
    description: str
    shape: dict = field(default_factory=dict, compare=False)

    # the planar Mode's, on the same fields
    damping_ratio = Mode.damping_ratio
    oscillatory = Mode.oscillatory

    def as_dict(self) -> dict:
        return {**Mode.as_dict(self), "sense": self.sense, "branch": self.branch}


def _clean(value: complex, scale: float) -> complex:
    real = 0.0 if abs(value.real) <= ROUND_OFF * scale else value.real
    imag = 0.0 if abs(value.imag) <= ROUND_OFF * scale else value.imag
    return complex(real, imag)


def _circular_kind(lam: complex, vector: np.ndarray, pair_names) -> tuple[str, dict]:
    """kind and shape of a circular mode (complex eigenvector on the pairs)."""
    value = dict(zip(pair_names, vector, strict=True))
    lam = lam if abs(lam) > 1e-12 else 1e-12
    shell = value["q_rad_s"] / lam  # complex attitude angle of the aeroshell
    hinge = value.get("delta_theta_rad", 0.0)
    parts = {"alpha": abs(value["slip_tan"]), "pitch": abs(shell)}
    if "delta_theta_rad" in value:
        parts.update(iad_pitch=abs(shell - hinge), hinge=abs(hinge))
    largest = max(parts.values()) or 1.0
    shape = {key: float(v / largest) for key, v in parts.items()}
    iad = parts.get("iad_pitch", parts["pitch"])
    if iad > parts["pitch"]:
        return "relative", shape
    if parts["alpha"] > 2.0 * max(parts["pitch"], iad):
        return "heave", shape
    return "aeroshell-pitch", shape


def _circular_modes(lin: Linearisation3D, block: np.ndarray) -> list[Mode3D]:
    values, vectors = np.linalg.eig(block)
    spin = lin.spin_rad_s
    pair_names = lin.coordinates[lin.axial_count::2]
    scale = max(float(np.max(np.abs(values))), abs(spin), 1.0)
    modes = []
    for index, body_value in enumerate(values):
        lam = _clean(complex(body_value) + 1j * spin, scale)
        kind, shape = _circular_kind(lam, vectors[:, index], pair_names)
        sense = int(np.sign(lam.imag))
        modes.append(Mode3D(eigenvalue=lam, decay_per_s=lam.real, omega_rad_s=abs(lam.imag),
                            sense=sense, kind=kind, branch="", description="",
                            shape=shape))
    return _label_branches(modes, spin)


def _label_branches(modes: list[Mode3D], spin: float) -> list[Mode3D]:
    """Nutation / precession within each kind's pair of turning modes (spin only)."""
    labelled = []
    for mode in modes:
        same = [m for m in modes if m.kind == mode.kind and m.oscillatory]
        branch = ""
        if spin != 0.0 and len(same) == 2 and mode.oscillatory:
            other = same[1] if same[0] is mode else same[0]
            branch = "nutation" if mode.omega_rad_s > other.omega_rad_s else "precession"
        turning = {1: "turns with positive p", -1: "turns against positive p",
                   0: "does not turn"}[mode.sense]
        text = f"{mode.kind} circular mode{' (' + branch + ')' if branch else ''}, {turning}"
        if mode.kind == "aeroshell-pitch" and mode.shape.get("hinge") and mode.shape["pitch"]:
            text += f", IAD angle {mode.shape['iad_pitch'] / mode.shape['pitch']:.2g} of the " \
                    "aeroshell's"
        labelled.append(Mode3D(mode.eigenvalue, mode.decay_per_s, mode.omega_rad_s,
                               mode.sense, mode.kind, branch, text, mode.shape))
    return labelled


_AXIAL_KINDS = {"speed_m_s": ("speed", "speed change"), "p_rad_s": ("roll", "roll rate"),
                "twist_rate_rad_s": ("twist", "relative twist"),
                "twist_rad": ("twist", "relative twist")}


def _axial_modes(lin: Linearisation3D) -> list[Mode3D]:
    n = lin.axial_count
    values, vectors = np.linalg.eig(lin.jacobian[:n, :n])
    names = lin.coordinates[:n]
    modes = []
    for index, value in zip(*mode_eigenvalues(values), strict=True):
        lam = complex(value)
        vector = np.abs(vectors[:, index]) / np.array(
            [float(np.linalg.norm(lin.reference_state[:3])) if name == "speed_m_s" else 1.0
             for name in names])
        kind, text = _AXIAL_KINDS[names[int(np.argmax(vector))]]
        if lam == 0:
            text += "; neutral"
        modes.append(Mode3D(lam, lam.real, abs(lam.imag), 0, kind, "", text + " (axial)"))
    return modes


def modes_3d(lin: Linearisation3D) -> list[Mode3D]:
    """Modes of a 3-D linearisation: circular ones (each once, signed sense), axial ones
    (conjugate pairs once); sorted by kind's frequency then decay."""
    block, _ = lin.circular_block()
    if block is None:
        values, _ = np.linalg.eig(lin.jacobian)
        return [Mode3D(complex(v), float(v.real), abs(float(v.imag)), 0, "coupled", "",
                       "body-axis eigenvalue (vehicle not axisymmetric: no circular modes)")
                for v in mode_eigenvalues(values)[1]]
    modes = _circular_modes(lin, block) + _axial_modes(lin)
    return sorted(modes, key=lambda m: (m.omega_rad_s, m.decay_per_s))


def trim_state_3d(environment: Environment, case: Case) -> np.ndarray:
    """Constant-velocity trim with spin: u = V0, v = w = 0, p = the case's p, q = r = 0, an
    unloaded hinge, pitch attitude the initial path angle (theta0 - alpha0), roll phi0,
    altitude h0."""
    h0 = case.initial.altitude_m
    speed = case.initial.mach * float(environment.atmosphere.speed_of_sound(h0))
    path = (case.initial.theta_deg - case.initial.alpha_deg) * DEG
    roll = case.initial.phi_deg * DEG
    y = np.zeros(len(STATE_NAMES_3D))
    y[_INDEX["u_m_s"]] = speed
    y[_INDEX["p_rad_s"]] = case.initial.p_deg_s * DEG
    y[9:13] = rot.quaternion_from_euler(0.0, path, roll)
    y[_INDEX["altitude_m"]] = h0
    y[_INDEX["roll_nr_rad"]] = roll
    return y


def linear_modes_3d(vehicle: Vehicle, environment: Environment, case: Case) -> list[Mode3D]:
    """Modes of the 3-D motion at the case's trim with its roll rate as the spin."""
    if case.motion != "3d":
        raise InputError("case.motion", 'be "3d" for the 3-D modes', case.motion)
    eom = equations_for(vehicle, environment, case)
    return modes_3d(linearise_3d(eom, trim_state_3d(environment, case)))


def frozen_modes_along_3d(trajectory, vehicle: Vehicle, environment: Environment,
                          case: Case, every_s: float = 0.5) -> list:
    """Frozen 3-D modes along a trajectory (as :func:`iadsim.analysis.modes.frozen_modes_along`):
    at each chosen sample the speed, spin p, attitude and position are held and the motion
    linearised about v = w = 0, q = r = 0 and an unloaded hinge."""
    from iadsim import checks
    from iadsim.analysis.modes import FrozenModes, every_indices

    checks.positive("every_s", every_s)
    if not trajectory.time_s.size:
        raise InputError("trajectory", "hold samples (a failed run has none)",
                         trajectory.message)
    eom = equations_for(vehicle, environment, case)
    results = []
    for index in every_indices(trajectory.time_s, every_s):
        y = np.array(trajectory.states[:, index], dtype=float)
        speed = float(np.linalg.norm(y[:3]))
        reference = y.copy()
        reference[:9] = 0.0
        reference[_INDEX["u_m_s"]] = speed
        reference[_INDEX["p_rad_s"]] = y[_INDEX["p_rad_s"]]
        reference[13:16] = 0.0
        modes = modes_3d(linearise_3d(eom, reference))
        results.append(FrozenModes(time_s=float(trajectory.time_s[index]),
                                   mach=float(trajectory.derived["mach"][index]),
                                   altitude_m=float(y[_INDEX["altitude_m"]]),
                                   speed_m_s=speed, modes=modes))
    return results
