"""Eigenvalues of the affine Jacobian, the margins, and eigenvalue derivatives.

A margin turns the least-damped mode into one scalar g, positive where the requirement
is broken: g = Re(lambda) - B_req for a required decay rate, or g = zeta_req - zeta for a
required damping ratio (zeta = -Re lambda / |lambda|).  The derivatives of a simple
eigenvalue come from its left and right eigenvectors: d lambda = u^H dJ v / (u^H v); with
the rows of V^-1 as left eigenvectors u^H v = 1.  See docs/design.md.
"""

import math
from dataclasses import dataclass

import numpy as np

from iadsim import checks
from iadsim.analysis.modes import classify_shape
from iadsim.errors import InputError

MARGIN_KINDS = ("decay", "damping-ratio")
#: Largest accepted required decay rate magnitude [1/s] (the pitch modes decay at <~10 /s).
MAX_MARGIN_B_PER_S = 100.0
#: |Im lambda| below this fraction of the spectral radius is a real (aperiodic) root.
REAL_TOLERANCE = 1e-10
#: Newton tolerance on a margin's g (1/s, or of zeta), inside the required 1e-9.
NEWTON_TOLERANCE = 1e-10
#: Multiple of eps x the spectral radius below which g is rounding (Margin.tolerance).
ROUNDING_FACTOR = 64.0
#: Mode kinds that are not pitch modes of the pair (slow speed and path drift of a flight).
DRIFT_KINDS = ("speed", "path")
#: Coordinates of the hinge problem proper: with only these, every mode is a pitch mode.
PITCH_COORDINATES = {"alpha_rad", "q_rad_s", "q_iad_rad_s", "delta_theta_rad"}


@dataclass(frozen=True)
class Margin:
    """A requirement on the least-damped oscillatory mode.

    Attributes
    ----------
    kind
        'decay': Re lambda <= ``value`` [1/s] (B <= B_req, B_req <= 0); 'damping-ratio':
        zeta >= ``value`` (0 <= zeta_req < 1).
    value
        B_req [1/s] or zeta_req [1].
    """

    kind: str = "decay"
    value: float = 0.0

    def __post_init__(self) -> None:
        checks.one_of("margin.kind", self.kind, MARGIN_KINDS)
        if self.kind == "decay":
            checks.in_range("margin_b", self.value, -MAX_MARGIN_B_PER_S, 0.0)
        else:
            number = checks.finite("margin_zeta", self.value)
            if not 0.0 <= number < 1.0:
                raise InputError("margin_zeta", "lie in [0, 1) (a damping ratio)", self.value)

    @classmethod
    def from_options(cls, margin_b: float | None = None,
                     margin_zeta: float | None = None) -> "Margin":
        if margin_b is not None and margin_zeta is not None:
            raise InputError("margin", "be one of --margin-b or --margin-zeta, not both",
                             {"margin_b": margin_b, "margin_zeta": margin_zeta})
        if margin_zeta is not None:
            return cls("damping-ratio", margin_zeta)
        return cls("decay", 0.0 if margin_b is None else margin_b)

    @property
    def label(self) -> str:
        if self.kind == "decay":
            return f"B = {self.value:g} 1/s"
        return f"zeta = {self.value:g}"

    def tolerance(self, eigenvalue: complex, radius: float) -> float:
        """Newton tolerance on g at ``eigenvalue`` of a J of spectral radius ``radius``:
        1e-10 (1/s, or of zeta), inside the required 1e-9, or g's rounding level where that
        is larger.  LAPACK's eigenvalues are good to about eps x ||J|| (and change with the
        kernels that compute them), so no test finer than ROUNDING_FACTOR eps x radius is
        asked of Re lambda (of Re lambda / |lambda| for zeta): 1e-10 holds up to a radius of
        ~7e3 1/s, above which the tolerance grows with it (the paper box's corner kappa_hat =
        1e3, eta_hat = 5 has 8e3; measured rounding of Re lambda there: 7e-13 1/s)."""
        floor = ROUNDING_FACTOR * np.finfo(float).eps * radius
        if self.kind == "damping-ratio":
            floor /= max(abs(eigenvalue), np.finfo(float).tiny)
        return max(NEWTON_TOLERANCE, floor)

    def excess(self, eigenvalue: complex) -> float:
        """g: positive where the mode breaks the requirement."""
        if self.kind == "decay":
            return eigenvalue.real - self.value
        return self.value + eigenvalue.real / abs(eigenvalue)

    def excess_derivative(self, eigenvalue: complex, d_eigenvalue: complex) -> float:
        if self.kind == "decay":
            return d_eigenvalue.real
        a, b, size = eigenvalue.real, eigenvalue.imag, abs(eigenvalue)
        return d_eigenvalue.real / size - a * (a * d_eigenvalue.real
                                               + b * d_eigenvalue.imag) / size**3


#: The static boundary: a real root crossing zero (g = lambda, target 0).
STATIC = Margin("decay", 0.0)


@dataclass(frozen=True)
class Spectrum:
    """Eigen-decomposition of J at one (kappa_hat, eta_hat).

    Notes
    -----
    The shape classification sorts the oscillatory modes (a flight's slow path modes are
    not the hinge problem's); a real root near zero has an ill-defined shape (its altitude
    and speed parts dominate), so real roots are judged by counting, not by shape.
    """

    kappa_hat: float
    eta_hat: float
    values: np.ndarray
    vectors: np.ndarray
    left: np.ndarray  # rows: left eigenvectors with left[i] @ vectors[:, i] = 1
    pitch: np.ndarray  # bool: an oscillatory pitch mode (not a flight's speed / path drift)

    def oscillatory(self) -> np.ndarray:
        scale = max(float(np.abs(self.values).max()), 1.0)
        return self.values.imag > REAL_TOLERANCE * scale

    def real_roots(self) -> np.ndarray:
        scale = max(float(np.abs(self.values).max()), 1.0)
        return np.abs(self.values.imag) <= REAL_TOLERANCE * scale

    def least_damped(self, margin: Margin) -> int | None:
        """Index of the oscillatory pitch mode with the largest g (None: none oscillates)."""
        candidates = np.flatnonzero(self.oscillatory() & self.pitch)
        if not candidates.size:
            return None
        return int(max(candidates, key=lambda i: margin.excess(complex(self.values[i]))))

    def positive_real_roots(self) -> int:
        """Number of real roots with positive real part."""
        scale = max(float(np.abs(self.values).max()), 1.0)
        return int(np.sum(self.real_roots() & (self.values.real > REAL_TOLERANCE * scale)))

    @property
    def radius(self) -> float:
        """The spectral radius of J [1/s]."""
        return float(np.abs(self.values).max())

    def tolerance(self, margin: Margin, index: int) -> float:
        """The Newton tolerance on ``margin``'s g of eigenvalue ``index`` here."""
        return margin.tolerance(complex(self.values[index]), self.radius)

    def nearest(self, eigenvalue: complex, upper_half: bool = True) -> int:
        distance = np.abs(self.values - eigenvalue)
        if upper_half:
            distance = np.where(self.values.imag >= 0.0, distance, np.inf)
        return int(np.argmin(distance))


def spectrum(affine, kappa_hat: float, eta_hat: float) -> Spectrum:
    """Eigenvalues, right and left eigenvectors, and the pitch-mode mask at one point."""
    values, vectors = np.linalg.eig(affine.jacobian(kappa_hat, eta_hat))
    left = np.linalg.inv(vectors)
    if set(affine.coordinates) <= PITCH_COORDINATES:
        pitch = np.ones(values.size, dtype=bool)
    else:
        # Only the upper-half oscillatory modes are ever judged by shape (least_damped).
        scale = max(float(np.abs(values).max()), 1.0)
        pitch = np.array([v.imag <= REAL_TOLERANCE * scale or classify_shape(
            complex(v), vectors[:, i], affine.coordinates, affine.speed_m_s)[0]
            not in DRIFT_KINDS for i, v in enumerate(values)])
    return Spectrum(kappa_hat, eta_hat, values, vectors, left, pitch)


def log_gradient(affine, point: Spectrum, index: int) -> tuple[complex, complex]:
    """(d lambda / d log10 kappa_hat, d lambda / d log10 eta_hat) of eigenvalue ``index``."""
    d_kappa, d_eta = affine.log_derivative_rows(point.kappa_hat, point.eta_hat)
    u_c = complex(point.left[index] @ affine.column)
    v = point.vectors[:, index]
    ln10 = math.log(10.0)
    return u_c * complex(d_kappa @ v) * ln10, u_c * complex(d_eta @ v) * ln10


def decay_and_omega(eigenvalue: complex) -> tuple[float, float, float]:
    """(Re lambda [1/s], |Im lambda| [rad/s], zeta) of one eigenvalue."""
    size = abs(eigenvalue)
    zeta = -eigenvalue.real / size if size > 0 else math.nan
    return float(eigenvalue.real), abs(float(eigenvalue.imag)), zeta
