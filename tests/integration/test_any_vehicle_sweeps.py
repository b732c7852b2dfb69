"""Any vehicle, any atmosphere through the batched backend: a sweep point equals
``simulate`` of the same configuration with that path set.

Vehicles: the Mars Newtonian example (coefficients derived per geometry point), the Earth
HIAD example in US-1976, and the same HIAD with a tabulated aerodynamic model and a
tabulated atmosphere read from files.  Agreement: the backends' documented 5e-4 deg on the
angle of attack (``iadsim.backends.BackendOptions``), the same termination.
"""

import copy
from pathlib import Path

import numpy as np
import pytest

from iadsim import config, paths, presets
from iadsim.aero.tabulated import write_aero_table_csv
from iadsim.simulate import simulate
from iadsim.sweep import Axis, SweepSpec, run_sweep

EXAMPLES = Path(__file__).parents[2] / "examples"
ALPHA_AGREEMENT_DEG = 5e-4  # iadsim.backends.BackendOptions, Notes
SHORT = {"duration_s": 2.0}


def example(name: str) -> dict:
    tables = config.read_toml(EXAMPLES / name)
    tables["case"] = {**tables["case"], **SHORT}
    return tables


def check_points_against_simulate(spec: SweepSpec):
    dataset, summary = run_sweep(spec, workers=1)
    assert summary.complete and summary.failures == 0
    flat = dataset.stack(case=spec.dims)
    for index in range(spec.size):
        cell = flat.isel(case=index)
        values = {path: (cell[path].item() if path in cell.coords else None)
                  for path in spec.dims}
        run = config.from_dict(paths.apply(spec.explicit, values))
        trajectory = simulate(run.vehicle, run.environment, run.case)
        assert trajectory.ok
        assert str(cell["termination"].values) == trajectory.termination
        assert float(cell["final_time_s"]) == pytest.approx(trajectory.final_time_s, abs=1e-6)
        assert abs(float(cell["final_alpha_deg"]) - trajectory["alpha_deg"][-1]) <= \
            ALPHA_AGREEMENT_DEG
        assert abs(float(cell["max_abs_alpha_deg"])
                   - np.abs(trajectory["alpha_deg"]).max()) <= ALPHA_AGREEMENT_DEG
    return dataset


def test_a_newtonian_vehicle_sweeps_over_a_geometry_field():
    spec = SweepSpec(config=example("mars-newtonian.toml"), fit=False,
                     axes=(Axis("vehicle.aeroshell.aero.geometry.half_angle_deg",
                                (65.0, 70.0)),))
    dataset = check_points_against_simulate(spec)
    # the geometry reached the coefficients: a blunter cone has a different motion
    alpha = dataset["final_alpha_deg"].values
    assert abs(alpha[0] - alpha[1]) > 10 * ALPHA_AGREEMENT_DEG


def test_an_earth_hiad_sweeps_in_us1976():
    spec = SweepSpec(config=example("earth-hiad.toml"), fit=False,
                     axes=(Axis("interface.kappa_hat", (300.0, 3000.0)),))
    check_points_against_simulate(spec)


def test_tabulated_aerodynamics_and_a_tabulated_atmosphere_sweep(tmp_path):
    tables = example("earth-hiad.toml")
    run = config.from_dict(tables)
    for body in ("aeroshell", "iad"):  # the Newtonian tables, written as the user's files
        csv = write_aero_table_csv(tmp_path / f"{body}.csv", getattr(run.vehicle, body).aero)
        tables["vehicle"][body]["aero"] = {"model": "table", "file": str(csv)}
    earth = presets.environment("earth").atmosphere
    # The preset's own altitudes: a table of its shape shares the US-1976 sweep's program.
    altitude = np.asarray(earth.altitude_m)
    lines = ["altitude_m,density_kg_m3,speed_of_sound_m_s"] + [
        f"{h!r},{float(earth.density(h))!r},{float(earth.speed_of_sound(h))!r}"
        for h in altitude.tolist()]
    (tmp_path / "profile.csv").write_text("\n".join(lines) + "\n")
    tables["environment"] = {"preset": "earth", "atmosphere": "table",
                             "file": str(tmp_path / "profile.csv")}
    spec = SweepSpec(config=copy.deepcopy(tables), fit=False,
                     axes=(Axis("interface.eta_hat", (0.5, 1.0)),))
    check_points_against_simulate(spec)
