"""Tabulated aerodynamics: C_A, C_N, C_m, C_mQ interpolated in angle of attack and Mach.

The table covers alpha >= 0 only; negative angles follow from the axisymmetric body's
symmetry: C_A(-alpha) = C_A(alpha), C_N(-alpha) = -C_N(alpha), C_m(-alpha) = -C_m(alpha),
C_mQ(-alpha) = C_mQ(alpha).  Interpolation is a cubic Hermite spline in |alpha| (continuous
slope) and linear in Mach.  Outside the table it clamps: below the first / above the last
Mach it uses the end values (no extrapolation), and |alpha| beyond the last angle uses the
last angle's values.

Evaluation uses only array-namespace operations (``xp.searchsorted``, ``xp.clip``, indexing),
so the same code serves numpy and ``jax.numpy`` inside ``jax.jit`` / ``jax.vmap``.

A table comes from the modified Newtonian module (:func:`TabulatedAero.from_coefficient_table`)
or from a user's CSV file (:func:`read_aero_table_csv`, columns ``alpha_deg, mach, ca, cn, cm``
and optionally ``cmq``).
"""

import csv
import io
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from iadsim import checks
from iadsim.aero.linear import CMQ_SETTINGS
from iadsim.errors import InputError

#: Required and optional columns of an aerodynamic table CSV file.
TABLE_COLUMNS = ("alpha_deg", "mach", "ca", "cn", "cm")
OPTIONAL_COLUMNS = ("cmq",)

#: |C_N| and |C_m| allowed at alpha = 0 (an axisymmetric body has none there).
ZERO_ALPHA_TOLERANCE = 1e-9


def _readonly(values) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class TabulatedAero:
    """Aerodynamic model interpolating tables on an (alpha >= 0, Mach) grid.

    Parameters
    ----------
    alpha_deg
        Angles of attack [deg], strictly increasing from 0 (at most 180).
    mach
        Mach numbers, strictly increasing (one value: no Mach dependence).
    ca, cn, cm, cmq
        Coefficients, shape (len(alpha_deg), len(mach)); moments about the moment reference
        point P, cmq per rad of Q d / (2 V) for rotation about P; alpha is P's.
    has_cmq
        False when the source had no pitch-damping data (``cmq`` is then zero and only the
        "neutral" setting applies).
    slopes
        Optional alpha-derivatives [1/rad] of (ca, cn, cm) with the same shapes, e.g. the
        exact Newtonian ones; None estimates them by finite differences.
    reference_area_m2, reference_length_m
        S and d the coefficients are normalised with (informative; None if unknown).  They
        must equal the Body's reference area and length.
    source
        The config table that built the model (written back by
        :func:`iadsim.config.aero.aero_to_table`).
    moment_reference_x_m
        x of P in the body frame relative to C [m] (x forward, as ``Body.x_cm_m``); 0 is C
        (docs/theory.md, "Loads").
    clp_per_rad
        Roll damping dC_l / d(p d / (2V)) [1/rad], one constant (default 0; < 0 damps; an
        axisymmetric body's Newtonian pressures give none, as they act through the axis).
        Read only by the 3-D model (:func:`iadsim.aero.optional.roll_damping`).

    Notes
    -----
    In alpha the interpolant is a cubic Hermite spline through the nodal values and slopes
    (continuous first derivative, so stiff integrators see a smooth right-hand side); slopes
    not given are second-order finite differences (numpy.gradient), with C_A' and C_mQ' set
    to zero at alpha = 0 so that the even extension is smooth.  In Mach it is linear.
    Symmetry: C_A(-alpha) = C_A(alpha), C_N and C_m odd, C_mQ even.  Clamped, not
    extrapolated, outside the table's Mach range and beyond its largest angle.
    """

    alpha_deg: np.ndarray
    mach: np.ndarray
    ca: np.ndarray
    cn: np.ndarray
    cm: np.ndarray
    cmq: np.ndarray
    has_cmq: bool = True
    slopes: tuple | None = field(default=None, repr=False)
    reference_area_m2: float | None = None
    reference_length_m: float | None = None
    source: dict | None = field(default=None, repr=False)
    moment_reference_x_m: float = 0.0
    clp_per_rad: float = 0.0

    def __post_init__(self) -> None:
        checks.finite("moment_reference_x_m", self.moment_reference_x_m)
        checks.finite("clp_per_rad", self.clp_per_rad)
        alpha = np.atleast_1d(np.asarray(self.alpha_deg, dtype=float))
        mach = np.atleast_1d(np.asarray(self.mach, dtype=float))
        for name, grid in (("alpha_deg", alpha), ("mach", mach)):
            if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid)):
                raise InputError(name, "be a non-empty 1-D list of finite numbers",
                                 grid.tolist())
            if np.any(np.diff(grid) <= 0.0):
                raise InputError(name, "be strictly increasing", grid.tolist())
        if alpha[0] != 0.0 or alpha[-1] > 180.0:
            raise InputError("alpha_deg", "run from 0 to at most 180 deg (negative angles "
                             "follow by symmetry)", alpha.tolist())
        if alpha.size < 2:
            raise InputError("alpha_deg", "have at least 2 angles", alpha.tolist())
        if np.any(mach <= 0.0):
            raise InputError("mach", "be > 0", mach.tolist())
        shape = (alpha.size, mach.size)
        for name in ("ca", "cn", "cm", "cmq"):
            object.__setattr__(self, name, _table(name, getattr(self, name), shape))
        for name in ("cn", "cm"):
            worst = float(np.abs(getattr(self, name)[0]).max())
            if worst > ZERO_ALPHA_TOLERANCE:
                raise InputError(f"{name}[alpha=0]", "be 0 (an axisymmetric body has no normal "
                                 "force or moment at zero alpha; the table is mirrored to "
                                 "negative alpha)", worst)
        if not isinstance(self.has_cmq, bool):
            raise InputError("has_cmq", "be true or false", self.has_cmq)
        if not self.has_cmq and np.any(self.cmq != 0.0):
            raise InputError("cmq", "be zero when has_cmq is false", "non-zero entries")
        if self.reference_area_m2 is not None:
            checks.positive("reference_area_m2", self.reference_area_m2)
        if self.reference_length_m is not None:
            checks.positive("reference_length_m", self.reference_length_m)
        alpha_rad = np.radians(alpha)
        estimated = [_slope(getattr(self, name), alpha_rad, even)
                     for name, even in (("ca", True), ("cn", False), ("cm", False))]
        if self.slopes is not None:
            if len(self.slopes) != 3:
                raise InputError("slopes", "be (ca_alpha, cn_alpha, cm_alpha) or None",
                                 len(self.slopes))
            given = tuple(_table(f"slopes[{k}]", values, shape)
                          for k, values in enumerate(self.slopes))
            object.__setattr__(self, "slopes", given)
            estimated = list(given)
        estimated.append(_slope(self.cmq, alpha_rad, True))
        values = np.stack([self.ca, self.cn, self.cm, self.cmq], axis=-1)  # (na, nm, 4)
        slopes = np.stack(estimated, axis=-1)
        step = np.diff(alpha_rad)[:, None, None]
        low, high = values[:-1], values[1:]
        slope_low, slope_high = step * slopes[:-1], step * slopes[1:]
        # Cubic Hermite on each interval in t = (alpha - alpha_i) / step, powers t^0..t^3.
        cubic = np.stack([low, slope_low, 3.0 * (high - low) - 2.0 * slope_low - slope_high,
                          2.0 * (low - high) + slope_low + slope_high], axis=2)
        object.__setattr__(self, "alpha_deg", _readonly(alpha))
        object.__setattr__(self, "mach", _readonly(mach))
        object.__setattr__(self, "_alpha_rad", _readonly(alpha_rad))
        object.__setattr__(self, "_inverse_step", _readonly(1.0 / np.diff(alpha_rad)))
        object.__setattr__(self, "_cubic", _readonly(cubic))  # (na - 1, nm, 4 powers, 4)
        object.__setattr__(self, "_cmq_is_zero", not np.any(self.cmq))

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_coefficient_table(cls, table, source: dict | None = None,
                               moment_reference_x_m: float = 0.0) -> "TabulatedAero":
        """Model from a :class:`iadsim.aero.newtonian.CoefficientTable` (with its exact
        alpha-slopes), computed about the point ``moment_reference_x_m`` ahead of C."""
        return cls(alpha_deg=table.alpha_deg, mach=table.mach, ca=table.ca, cn=table.cn,
                   cm=table.cm, cmq=table.cmq, has_cmq=True,
                   slopes=(table.ca_alpha, table.cn_alpha, table.cm_alpha),
                   reference_area_m2=table.reference_area_m2,
                   reference_length_m=table.reference_length_m, source=source,
                   moment_reference_x_m=moment_reference_x_m)

    def with_cmq_setting(self, setting: str) -> "TabulatedAero":
        """Copy with the pitch-damping setting applied to the table's own C_mQ.

        "stable" keeps the tabulated values, "neutral" zeroes them, "unstable" flips their
        sign: the same rule as :meth:`iadsim.aero.LinearAero.with_cmq_setting`, with the
        table playing the part of Table 2's stable value.  A table without C_mQ data
        accepts only "neutral".
        """
        checks.one_of("cmq", setting, CMQ_SETTINGS)
        if not self.has_cmq and setting != "neutral":
            raise InputError("cmq", "be neutral for a table without a cmq column (add a cmq "
                             "column to use stable or unstable pitch damping)", setting)
        if setting == "stable":
            return self
        sign = {"neutral": 0.0, "unstable": -1.0}[setting]
        return replace(self, cmq=sign * self.cmq + 0.0)

    # ------------------------------------------------------------------ JAX pytree hooks

    def tree_flatten(self):
        """Children and static data for ``jax.tree_util.register_pytree_node_class``.

        The children are what evaluation reads (alpha grid, its inverse steps, the Hermite
        cubics, the Mach grid, the moment reference point, the roll damping); a batch of
        same-shaped tables stacks along a leading axis.  Nothing here imports JAX: a
        compiled backend registers the class.
        """
        children = (self._alpha_rad, self._inverse_step, self._cubic, self.mach,
                    self.moment_reference_x_m, self.clp_per_rad)
        return children, (self.has_cmq, self._cmq_is_zero)

    @classmethod
    def tree_unflatten(cls, static, children) -> "TabulatedAero":
        """Rebuild from :meth:`tree_flatten` without validation (children may be tracers);
        the result supports evaluation only."""
        model = object.__new__(cls)
        for name in ("alpha_deg", "ca", "cn", "cm", "cmq", "slopes", "reference_area_m2",
                     "reference_length_m", "source"):
            object.__setattr__(model, name, None)
        for name, value in zip(("_alpha_rad", "_inverse_step", "_cubic", "mach",
                                "moment_reference_x_m", "clp_per_rad"), children, strict=True):
            object.__setattr__(model, name, value)
        object.__setattr__(model, "has_cmq", static[0])
        object.__setattr__(model, "_cmq_is_zero", static[1])
        return model

    # ------------------------------------------------------------------ evaluation

    def _interpolate(self, alpha_rad, mach, xp):
        """(C_A, C_N, C_m, C_mQ) at |alpha| (last axis): Hermite in alpha, linear in Mach."""
        grid_a = xp.asarray(self._alpha_rad)
        cubic = xp.asarray(self._cubic)
        a = xp.clip(xp.abs(xp.asarray(alpha_rad)), grid_a[0], grid_a[-1])
        i = xp.clip(xp.searchsorted(grid_a, a, side="right") - 1, 0, grid_a.shape[0] - 2)
        t = ((a - grid_a[i]) * xp.asarray(self._inverse_step)[i])[..., None]
        if np.size(self.mach) == 1:  # static: the grid's shape, never its traced values
            c = cubic[i, 0]  # (..., 4 powers, 4 quantities)
        else:
            grid_m = xp.asarray(self.mach)
            m = xp.clip(xp.asarray(mach), grid_m[0], grid_m[-1])
            j = xp.clip(xp.searchsorted(grid_m, m, side="right") - 1, 0, grid_m.shape[0] - 2)
            t_m = ((m - grid_m[j]) / (grid_m[j + 1] - grid_m[j]))[..., None, None]
            c = cubic[i, j]
            c = c + t_m * (cubic[i, j + 1] - c)
        return c[..., 0, :] + t * (c[..., 1, :] + t * (c[..., 2, :] + t * c[..., 3, :]))

    def coefficients(self, alpha_rad, mach, xp=np):
        """(C_A, C_N, C_m) about P at P's angle of attack ``alpha_rad`` and Mach ``mach``."""
        values = self._interpolate(alpha_rad, mach, xp)
        sign = xp.sign(alpha_rad)
        return values[..., 0], sign * values[..., 1], sign * values[..., 2]

    def pitch_damping(self, alpha_rad, mach, xp=np):
        """C_mQ about P [per rad of Q d / (2 V)], even in alpha."""
        if self._cmq_is_zero:  # a property of the table, not of the traced arguments
            return 0.0 * xp.asarray(alpha_rad) * xp.asarray(mach)
        return self._interpolate(alpha_rad, mach, xp)[..., 3]


def _table(name: str, values, shape) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.shape != shape:
        raise InputError(name, f"have shape (len(alpha_deg), len(mach)) = {shape}", array.shape)
    if not np.all(np.isfinite(array)):
        raise InputError(name, "be finite", "non-finite entries")
    return _readonly(array)


def _slope(values: np.ndarray, alpha_rad: np.ndarray, even: bool) -> np.ndarray:
    """d values / d alpha by second-order differences; zero at alpha = 0 if ``even``."""
    order = 2 if alpha_rad.size >= 3 else 1
    slope = np.gradient(values, alpha_rad, axis=0, edge_order=order)
    if even:
        slope[0] = 0.0
    else:  # odd: the central difference across zero, f(alpha_1) / alpha_1
        slope[0] = values[1] / alpha_rad[1]
    return slope


# ----------------------------------------------------------------------------- CSV files


def read_aero_table_csv(path: Path | str, source: dict | None = None) -> TabulatedAero:
    """Read a user's aerodynamic table: CSV columns alpha_deg, mach, ca, cn, cm[, cmq].

    One row per (alpha, Mach) point, in any order; together the rows must cover the full
    grid (every alpha at every Mach) exactly once.  Lines starting with ``#`` are comments.
    Coefficients are about the moment reference point (C unless the config's
    ``moment_reference_x_m`` says otherwise) with the simulator's signs
    (docs/aerodynamics.md); alpha_deg >= 0 starting at 0.
    """
    path = Path(path)
    header_number, header, lines = checks.csv_header_and_rows(
        path, f"{', '.join(TABLE_COLUMNS)}[, cmq]")
    allowed = TABLE_COLUMNS + OPTIONAL_COLUMNS
    unknown = [name for name in header if name not in allowed]
    missing = [name for name in TABLE_COLUMNS if name not in header]
    if unknown or missing or len(set(header)) != len(header):
        raise InputError(f"{path}:{header_number}", f"have the columns {', '.join(TABLE_COLUMNS)} "
                         "and optionally cmq, once each", header)
    has_cmq = "cmq" in header
    columns = [name for name in allowed if name in header]
    data = {name: [] for name in columns}
    for number, line in lines:
        cells = [cell.strip() for cell in next(csv.reader([line]))]
        if len(cells) != len(header):
            raise InputError(f"{path}:{number}", f"have {len(header)} values", line)
        for name in columns:
            cell = cells[header.index(name)]
            try:
                value = float(cell)
            except ValueError:
                raise InputError(f"{path}:{number} {name}", "be a number", cell) from None
            if not math.isfinite(value):
                raise InputError(f"{path}:{number} {name}", "be finite", cell)
            data[name].append(value)
    if not data["alpha_deg"]:
        raise InputError(str(path), "have data rows", "none")
    alpha_values = np.array(data["alpha_deg"])
    mach_values = np.array(data["mach"])
    alphas, machs = np.unique(alpha_values), np.unique(mach_values)
    if alphas[0] < 0.0:
        raise InputError(f"{path} alpha_deg", "be >= 0 (negative alpha follows by symmetry)",
                         float(alphas[0]))
    i = np.searchsorted(alphas, alpha_values)
    j = np.searchsorted(machs, mach_values)
    counts = np.zeros((alphas.size, machs.size), dtype=int)
    np.add.at(counts, (i, j), 1)
    if np.any(counts != 1):
        bad = np.argwhere(counts != 1)[0]
        what = "is missing" if counts[tuple(bad)] == 0 else "appears more than once"
        raise InputError(str(path), "cover every (alpha_deg, mach) pair of its grid once",
                         f"alpha_deg={alphas[bad[0]]!r}, mach={machs[bad[1]]!r} {what}")
    tables = {}
    for name in ("ca", "cn", "cm", "cmq"):
        grid = np.zeros((alphas.size, machs.size))
        if name in data:
            grid[i, j] = data[name]
        tables[name] = grid
    try:
        return TabulatedAero(alpha_deg=alphas, mach=machs, has_cmq=has_cmq, source=source,
                             **tables)
    except InputError as error:
        raise InputError(f"{path}: {error.field}", error.rule, error.value) from None


def aero_table_csv_text(alpha_deg, mach, ca, cn, cm, cmq=None) -> str:
    """The CSV text of a table (columns alpha_deg, mach, ca, cn, cm[, cmq]), Mach-major."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    header = list(TABLE_COLUMNS) + (["cmq"] if cmq is not None else [])
    writer.writerow(header)
    for j, mach_value in enumerate(np.asarray(mach, dtype=float)):
        for i, alpha_value in enumerate(np.asarray(alpha_deg, dtype=float)):
            row = [alpha_value, mach_value, ca[i, j], cn[i, j], cm[i, j]]
            if cmq is not None:
                row.append(cmq[i, j])
            writer.writerow([f"{float(value):.12g}" for value in row])
    return buffer.getvalue()


def write_aero_table_csv(path: Path | str, table) -> Path:
    """Write a :class:`TabulatedAero` or Newtonian ``CoefficientTable`` as CSV."""
    path = Path(path)
    has_cmq = getattr(table, "has_cmq", True)
    path.write_text(aero_table_csv_text(table.alpha_deg, table.mach, table.ca, table.cn,
                                        table.cm, table.cmq if has_cmq else None),
                    encoding="utf-8")
    return path
