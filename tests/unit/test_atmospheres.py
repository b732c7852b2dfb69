"""Earth and tabulated atmospheres, and every atmosphere's valid range.

US-1976 is checked against the standard's own printed table; a tabulated profile must
round-trip through its files and refuse bad tables naming the file, the column and the row.
"""

import math
import warnings

import numpy as np
import pytest

from iadsim import atmosphere, config, presets
from iadsim.errors import InputError
from iadsim.simulate import simulate

#: U.S. Standard Atmosphere, 1976 (NOAA-S/T 76-1562, NASA-TM-X-74335), Table I (SI units,
#: geometric altitude): altitude [m] -> (temperature [K], density [kg/m^3]).
US1976_TABLE_I = {
    0.0: (288.150, 1.2250),
    11_000.0: (216.774, 3.6480e-1),
    20_000.0: (216.650, 8.8910e-2),
    32_000.0: (228.490, 1.3555e-2),
    50_000.0: (270.650, 1.0269e-3),
    70_000.0: (219.585, 8.2829e-5),
    100_000.0: (195.08, 5.604e-7),
}


@pytest.mark.parametrize("altitude", sorted(US1976_TABLE_I))
def test_us1976_matches_the_standards_table(altitude):
    model = presets.environment("earth").atmosphere
    temperature, density = US1976_TABLE_I[altitude]
    assert float(model.temperature(altitude)) == pytest.approx(temperature, rel=1e-4)
    # The table prints 5 digits; the package integrates the standard's equations (above
    # 86 km its number densities), 0.15 % from the printed 5.604e-7 at 100 km.
    rel = 2e-3 if altitude > 86e3 else 2e-4
    assert float(model.density(altitude)) == pytest.approx(density, rel=rel)


def test_us1976_speed_of_sound_is_the_standards_below_86_km_and_ranges_to_150_km():
    model = presets.environment("earth").atmosphere
    # Table I: a = 340.294 m/s at sea level, 295.069 m/s at 20 km (sqrt(gamma R* T_M / M0)).
    assert float(model.speed_of_sound(0.0)) == pytest.approx(340.294, rel=1e-5)
    assert float(model.speed_of_sound(20e3)) == pytest.approx(295.069, rel=1e-5)
    assert model.altitude_range_m == (0.0, 150e3)
    environment = presets.environment("earth")
    assert environment.gravity_m_s2 == 9.80665


def test_log_density_interpolation_is_exact_for_an_exponential_profile():
    altitude = np.linspace(0.0, 50e3, 11)
    density = 1.2 * np.exp(-altitude / 7000.0)
    table = atmosphere.tabulated_atmosphere(altitude, density, temperature_k=np.full(11, 250.0),
                                            gas_constant_j_kg_k=287.0, gamma=1.4)
    between = np.array([1234.0, 17e3, 44321.0])
    np.testing.assert_allclose(table.density(between), 1.2 * np.exp(-between / 7000.0),
                               rtol=1e-13)
    np.testing.assert_allclose(table.speed_of_sound(between), math.sqrt(1.4 * 287.0 * 250.0))


def write_profile(path, rows, header="altitude_m,density_kg_m3,temperature_k"):
    path.write_text("# a profile\n" + header + "\n" + "\n".join(rows) + "\n")
    return path


def test_a_tabulated_profile_round_trips_through_csv_and_netcdf(tmp_path):
    earth = presets.environment("earth").atmosphere
    altitude = np.linspace(10e3, 60e3, 51)
    rows = [f"{float(h)!r},{float(earth.density(h))!r},{float(earth.temperature(h))!r}"
            for h in altitude]
    from_csv = atmosphere.read_profile(write_profile(tmp_path / "p.csv", rows),
                                       gas_constant_j_kg_k=287.053, gamma=1.4)
    import xarray as xr

    xr.Dataset({"altitude_m": ("row", altitude),
                "density_kg_m3": ("row", np.exp(from_csv.log_density)),
                "speed_of_sound_m_s": ("row", from_csv.speed_of_sound_m_s)}
               ).to_netcdf(tmp_path / "p.nc")
    from_nc = atmosphere.read_profile(tmp_path / "p.nc", gas_constant_j_kg_k=287.053, gamma=1.4)
    for table in (from_csv, from_nc):
        np.testing.assert_array_equal(table.altitude_m, altitude)
        np.testing.assert_allclose(table.density(altitude), earth.density(altitude), rtol=1e-14)
        np.testing.assert_allclose(table.temperature(altitude), earth.temperature(altitude),
                                   rtol=1e-12)
    assert from_csv.altitude_range_m == (10e3, 60e3)


@pytest.mark.parametrize(("rows", "header", "field_part"), [
    (["0,1.2,288", "10,1.0,280", "5,0.9,270"], None, "altitude_m row 3"),
    (["0,1.2,288", "10,-1.0,280"], None, "density_kg_m3 row 2"),
    (["0,1.2,288", "10,nan,280"], None, "density_kg_m3 row 2"),
    (["0,1.2", "10,1.0"], "altitude_m,density_kg_m3", "temperature_k"),
    (["0,288", "10,280"], "altitude_m,temperature_k", "density_kg_m3"),
    (["0,1.2,288", "10,1.0,abc"], None, "temperature_k"),
])
def test_bad_tables_name_the_file_the_column_and_the_row(tmp_path, rows, header, field_part):
    path = write_profile(tmp_path / "bad.csv", rows, header or
                         "altitude_m,density_kg_m3,temperature_k")
    with pytest.raises(InputError) as error:
        atmosphere.read_profile(path, gas_constant_j_kg_k=287.0, gamma=1.4)
    assert str(path) in error.value.field and field_part in str(error.value)


def config_with(environment: dict, **initial) -> dict:
    return {"case": {"preset": "free-flight", "initial": initial},
            "environment": environment, "interface": {"kappa_hat": 3.0, "eta_hat": 2.0}}


@pytest.mark.parametrize("altitude", [-50e3, 5e6])
def test_an_initial_altitude_outside_the_atmosphere_is_refused_by_name(altitude):
    with pytest.raises(InputError) as error:
        config.from_dict(config_with({"preset": "mars"}, altitude_m=altitude))
    assert error.value.field == "case.initial.altitude_m"
    assert "valid range [-10000, 100000] m" in error.value.rule


def test_a_run_that_leaves_the_table_fails_naming_the_time_and_altitude(tmp_path):
    earth = presets.environment("earth").atmosphere
    altitude = np.linspace(12e3, 40e3, 29)
    rows = [f"{float(h)!r},{float(earth.density(h))!r},{float(earth.temperature(h))!r}"
            for h in altitude]
    path = write_profile(tmp_path / "short.csv", rows)
    tables = config_with({"preset": "earth", "atmosphere": "table", "file": str(path)},
                         altitude_m=38e3, theta_deg=40.0)  # climbing out of the table
    run = config.from_dict(tables)
    assert run.environment.gravity_m_s2 == 9.80665  # the preset's, with its gas constants
    trajectory = simulate(run.vehicle, run.environment, run.case)
    assert not trajectory.ok and trajectory.termination == "altitude-range"
    assert trajectory.final_time_s > 0 and trajectory["altitude_m"][-1] == pytest.approx(40e3)
    assert "altitude 40000 m" in trajectory.message and "valid range [12000, 40000] m" in \
        trajectory.message


def test_an_overflowing_run_ends_with_one_reason_and_no_warnings():
    run = config.from_dict({"case": {"preset": "constant-velocity"},
                            "interface": {"kappa_hat": 3.0, "eta_hat": 1e300}})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning would raise here
        trajectory = simulate(run.vehicle, run.environment, run.case)
    assert not trajectory.ok and "non-finite" in trajectory.message


def test_zero_dynamic_pressure_refuses_the_hats_with_the_reason():
    from iadsim import nondim

    vehicle = presets.paper_vehicle()
    with pytest.raises(InputError) as error:
        nondim.interface_from_hats(vehicle, 1.0, 1.0, 0.0, 5.0)
    assert error.value.field == "interface" and "dynamic pressure" in error.value.rule
