"""Atmosphere models: density and speed of sound as functions of altitude.

Every model is a frozen dataclass with ``density(h, xp)``, ``speed_of_sound(h, xp)`` and
``altitude_range_m`` (the altitudes where it is valid); ``xp`` is the array namespace
(``numpy`` or ``jax.numpy``) so the same code serves the reference SciPy path and the
compiled batched path.  Models: the paper's exponential Mars atmosphere, a constant one
(the constant-velocity case), and a tabulated profile (a user's CSV or NetCDF file, or the
U.S. Standard Atmosphere 1976 computed by the ``ussa1976`` package), interpolated linearly in
log-density.
"""

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

from iadsim import checks, constants
from iadsim.errors import InputError


@dataclass(frozen=True)
class GlennMarsTemperature:
    """Piecewise-linear temperature of the NASA Glenn Mars model.

    Notes
    -----
    T [deg C] = upper_t0_c + upper_lapse_c_per_m h above ``break_altitude_m`` and
    lower_t0_c + lower_lapse_c_per_m h below (docs/theory.md D4).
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
    min_altitude_m: float = constants.MARS_MIN_ALTITUDE_M
    max_altitude_m: float = constants.MARS_MAX_ALTITUDE_M

    def __post_init__(self) -> None:
        checks.positive("surface_density_kg_m3", self.surface_density_kg_m3)
        checks.positive("scale_height_m", self.scale_height_m)
        checks.positive("gas_constant_j_kg_k", self.gas_constant_j_kg_k)
        if not checks.finite("gamma", self.gamma) > 1.0:
            raise checks.InputError("gamma", "be > 1", self.gamma)
        _check_range(self.min_altitude_m, self.max_altitude_m)
        for altitude in (self.min_altitude_m, self.max_altitude_m):
            if not self.temperature.temperature_k(altitude) > 0.0:
                raise InputError("max_altitude_m", "keep the temperature model above 0 K "
                                 f"(T({altitude:g} m) = "
                                 f"{float(self.temperature.temperature_k(altitude)):.4g} K)",
                                 altitude)

    @property
    def altitude_range_m(self) -> tuple[float, float]:
        return (self.min_altitude_m, self.max_altitude_m)

    def altitude_bounds(self):
        """(lowest, highest) valid altitude, as the model's own (possibly traced) values."""
        return self.min_altitude_m, self.max_altitude_m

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

    @property
    def altitude_range_m(self) -> tuple[float, float]:
        """Any altitude: the density does not depend on it."""
        return (-math.inf, math.inf)


def _check_range(low: float, high: float) -> None:
    checks.finite("min_altitude_m", low)
    checks.finite("max_altitude_m", high)
    if not high > low:
        raise InputError("max_altitude_m", f"exceed min_altitude_m = {low:g}", high)


@dataclass(frozen=True, eq=False)
class TabulatedAtmosphere:
    """A profile: density, temperature and speed of sound at tabulated altitudes.

    Between the nodes the log of the density, the temperature and the speed of sound are
    interpolated linearly (``xp.interp``: the same arithmetic in numpy and jax.numpy).  The
    valid range is the table's; the simulation refuses to start or continue outside it.

    Parameters
    ----------
    altitude_m
        Strictly increasing altitudes [m].
    log_density
        ln(rho / (1 kg/m^3)) at the nodes.
    temperature_k, speed_of_sound_m_s
        At the nodes.
    source
        Where the table came from (a file, or ``ussa1976 <version>``), recorded in outputs.

    Build one with :func:`tabulated_atmosphere` (from density and temperature or speed of
    sound), :func:`read_profile` (a file) or :func:`us1976`.
    """

    altitude_m: np.ndarray
    log_density: np.ndarray
    temperature_k: np.ndarray
    speed_of_sound_m_s: np.ndarray
    source: str = field(default="", compare=False)

    def density(self, altitude_m, xp=np):
        return xp.exp(xp.interp(altitude_m, xp.asarray(self.altitude_m),
                                xp.asarray(self.log_density)))

    def speed_of_sound(self, altitude_m, xp=np):
        return xp.interp(altitude_m, xp.asarray(self.altitude_m),
                         xp.asarray(self.speed_of_sound_m_s))

    def temperature(self, altitude_m, xp=np):
        return xp.interp(altitude_m, xp.asarray(self.altitude_m),
                         xp.asarray(self.temperature_k))

    @property
    def altitude_range_m(self) -> tuple[float, float]:
        return (float(self.altitude_m[0]), float(self.altitude_m[-1]))

    def altitude_bounds(self):
        """(lowest, highest) tabulated altitude, as the model's own (possibly traced) values."""
        return self.altitude_m[0], self.altitude_m[-1]


def tabulated_atmosphere(altitude_m, density_kg_m3, *, temperature_k=None,
                         speed_of_sound_m_s=None, gas_constant_j_kg_k: float,
                         gamma: float, source: str = "", where: str = "atmosphere"
                         ) -> TabulatedAtmosphere:
    """A :class:`TabulatedAtmosphere` from arrays, validated.

    Give ``temperature_k`` or ``speed_of_sound_m_s`` (or both); the other follows from
    a^2 = gamma R T.  Errors name ``where`` (a file), the column and the row.
    """
    checks.positive("gas_constant_j_kg_k", gas_constant_j_kg_k)
    if not checks.finite("gamma", gamma) > 1.0:
        raise InputError("gamma", "be > 1", gamma)
    altitude = _column(altitude_m, "altitude_m", where)
    if altitude.size < 2:
        raise InputError(f"{where}: altitude_m", "hold at least 2 rows", altitude.size)
    step = np.diff(altitude)
    if np.any(step <= 0.0):
        row = int(np.flatnonzero(step <= 0.0)[0]) + 1
        raise InputError(f"{where}: altitude_m row {row + 1}", "be strictly increasing "
                         f"(after {altitude[row - 1]:g})", float(altitude[row]))
    density = _column(density_kg_m3, "density_kg_m3", where, positive=True,
                      size=altitude.size)
    if temperature_k is None and speed_of_sound_m_s is None:
        raise InputError(f"{where}: temperature_k", "be given, or speed_of_sound_m_s "
                         "instead", "missing")
    temperature = None if temperature_k is None else _column(
        temperature_k, "temperature_k", where, positive=True, size=altitude.size)
    sound = None if speed_of_sound_m_s is None else _column(
        speed_of_sound_m_s, "speed_of_sound_m_s", where, positive=True, size=altitude.size)
    if sound is None:
        sound = np.sqrt(gamma * gas_constant_j_kg_k * temperature)
    if temperature is None:
        temperature = sound**2 / (gamma * gas_constant_j_kg_k)
    return TabulatedAtmosphere(altitude_m=_frozen(altitude), log_density=_frozen(np.log(density)),
                               temperature_k=_frozen(temperature),
                               speed_of_sound_m_s=_frozen(sound), source=source)


def _frozen(values: np.ndarray) -> np.ndarray:
    values = np.array(values, dtype=float)
    values.setflags(write=False)
    return values


def _column(values, name: str, where: str, positive: bool = False, size: int | None = None
            ) -> np.ndarray:
    array = np.asarray(values, dtype=float).ravel()
    if size is not None and array.size != size:
        raise InputError(f"{where}: {name}", f"have {size} rows (one per altitude)",
                         array.size)
    bad = ~np.isfinite(array) | ((array <= 0.0) if positive else False)
    if np.any(bad):
        row = int(np.flatnonzero(bad)[0])
        rule = "be finite and > 0" if positive else "be finite"
        raise InputError(f"{where}: {name} row {row + 1}", rule, float(array[row]))
    return array


#: Columns of a profile file: altitude and density, then temperature or speed of sound.
PROFILE_COLUMNS = ("altitude_m", "density_kg_m3")
PROFILE_OPTIONAL = ("temperature_k", "speed_of_sound_m_s")


def read_profile(path: Path | str, *, gas_constant_j_kg_k: float, gamma: float
                 ) -> TabulatedAtmosphere:
    """A tabulated atmosphere from a CSV file (header row; ``#`` lines are comments) or a
    NetCDF file (variables on one dimension), columns ``altitude_m``, ``density_kg_m3`` and
    ``temperature_k`` and/or ``speed_of_sound_m_s``."""
    path = Path(path)
    if not path.exists():
        raise InputError("environment.file", "name an existing file", str(path))
    columns = _read_netcdf_profile(path) if path.suffix == ".nc" else _read_csv_profile(path)
    missing = [name for name in PROFILE_COLUMNS if name not in columns]
    if missing:
        raise InputError(f"{path}: {missing[0]}", "be a column (altitude_m, density_kg_m3, "
                         "and temperature_k or speed_of_sound_m_s)", sorted(columns))
    return tabulated_atmosphere(
        columns["altitude_m"], columns["density_kg_m3"],
        temperature_k=columns.get("temperature_k"),
        speed_of_sound_m_s=columns.get("speed_of_sound_m_s"),
        gas_constant_j_kg_k=gas_constant_j_kg_k, gamma=gamma, source=str(path.resolve()),
        where=str(path))


def _read_csv_profile(path: Path) -> dict:
    header_number, header, rows = checks.csv_header_and_rows(
        path, "altitude_m, density_kg_m3, temperature_k or speed_of_sound_m_s")
    known = PROFILE_COLUMNS + PROFILE_OPTIONAL
    unknown = [name for name in header if name not in known]
    if unknown or len(set(header)) != len(header):
        raise InputError(f"{path}:{header_number}", f"have the columns {', '.join(known)} "
                         "(each at most once)", header)
    values = {name: [] for name in header}
    for number, line in rows:
        cells = [cell.strip() for cell in line.split(",")]
        if len(cells) != len(header):
            raise InputError(f"{path}:{number}", f"have {len(header)} values", line)
        for name, cell in zip(header, cells, strict=True):
            try:
                values[name].append(float(cell))
            except ValueError:
                raise InputError(f"{path}:{number} {name}", "be a number", cell) from None
    return {name: np.array(column) for name, column in values.items()}


def _read_netcdf_profile(path: Path) -> dict:
    try:
        with xr.open_dataset(path) as dataset:
            names = [n for n in PROFILE_COLUMNS + PROFILE_OPTIONAL if n in dataset.variables]
            return {name: np.asarray(dataset[name].values, dtype=float) for name in names}
    except (OSError, ValueError) as error:
        raise InputError(str(path), "be a readable NetCDF file", str(error)) from None


@functools.lru_cache(maxsize=1)
def us1976() -> TabulatedAtmosphere:
    """The U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562), 0-150 km every 100 m, computed
    by the ``ussa1976`` package (Nollet; its own implementation of the standard's
    equations).  Below 86 km the speed of sound is the standard's sqrt(gamma R* T_M / M0);
    above, where the standard gives none, sqrt(gamma p / rho) of the model's own p and rho
    (the two agree below 86 km, where M = M0)."""
    import ussa1976  # (here: it imports scipy.integrate, ~0.3 s, for this table only)

    altitude = np.arange(constants.US1976_MIN_ALTITUDE_M,
                         constants.US1976_MAX_ALTITUDE_M + constants.US1976_STEP_M / 2,
                         constants.US1976_STEP_M)
    table = ussa1976.compute(z=altitude, variables=["t", "p", "rho"])
    pressure = np.asarray(table["p"].values, dtype=float)
    density = np.asarray(table["rho"].values, dtype=float)
    return tabulated_atmosphere(
        altitude, density, temperature_k=np.asarray(table["t"].values, dtype=float),
        speed_of_sound_m_s=np.sqrt(constants.EARTH_GAMMA * pressure / density),
        gas_constant_j_kg_k=constants.EARTH_GAS_CONSTANT_J_KG_K, gamma=constants.EARTH_GAMMA,
        source=f"ussa1976 {ussa1976.__version__}")


def check_altitude(model, altitude_m: float, field: str = "case.initial.altitude_m") -> float:
    """``altitude_m`` inside the model's valid range, else an error naming ``field``."""
    low, high = model.altitude_range_m
    value = checks.finite(field, altitude_m)
    if not low <= value <= high:
        raise InputError(field, f"lie in the atmosphere's valid range [{low:g}, {high:g}] m",
                         altitude_m)
    return value


def mars_exponential() -> ExponentialAtmosphere:
    """The paper's Mars atmosphere (eq 23) with the Glenn temperature model."""
    return ExponentialAtmosphere(
        surface_density_kg_m3=constants.MARS_SURFACE_DENSITY_KG_M3,
        scale_height_m=constants.MARS_SCALE_HEIGHT_M,
        gas_constant_j_kg_k=constants.MARS_GAS_CONSTANT_J_KG_K,
        gamma=constants.MARS_GAMMA,
        temperature=GlennMarsTemperature(),
    )
