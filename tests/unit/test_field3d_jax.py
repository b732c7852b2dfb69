"""The 3-D vector field and the batched backend's 3-D series under ``jax.numpy`` are the
SciPy path's: the same equations written once with an array namespace (docs/theory-3d.md),
compiled by XLA in the batched backend and run on Python floats in ``iadsim.simulate``.

The complete batched 3-D check (sweep points against ``simulate``) compiles for minutes and
is opt-in (tests/validation/test_jax_vs_scipy_3d.py); this one jits only the field.
"""

from dataclasses import replace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from iadsim import config
from iadsim.backends.motion import SERIES_3D, angles_3d
from iadsim.dynamics import equations_for
from iadsim.outputs3d import DERIVED_3D
from iadsim.simulate import simulate

jax.config.update("jax_enable_x64", True)
EXAMPLE = config.load("examples/earth-hiad-3d.toml")


def random_states(count, seed):
    """States about flight: speed 300-700 m/s, angles of attack up to 20 deg, rates up to
    1 rad/s, a unit quaternion, hinge rotations up to 0.3 rad, altitude 5-40 km."""
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(count):
        velocity = rng.uniform(300.0, 700.0) * np.array(
            [1.0, *rng.uniform(-0.35, 0.35, 2)])
        quaternion = rng.normal(size=4)
        states.append(np.concatenate([
            velocity, rng.uniform(-1.0, 1.0, 6), quaternion / np.linalg.norm(quaternion),
            rng.uniform(-0.3, 0.3, 3), rng.uniform(-1e3, 1e3, 2),
            [rng.uniform(5e3, 4e4), rng.uniform(-3.0, 3.0)]]))
    return states


def _paper_3d(twist_free: bool):
    run = config.from_dict({"case": {"preset": "free-flight", "motion": "3d"},
                            "vehicle": {"preset": "paper", "cmq": "stable",
                                        "aeroshell": {"y_cm_m": 0.02}},
                            "interface": {"kappa_hat": 3.0, "eta_hat": 1.0}})
    vehicle = run.vehicle
    if twist_free:
        vehicle = replace(vehicle, interface=replace(
            vehicle.interface, twist_free=True, twist_kappa_nm_per_rad=2e4,
            twist_eta_nms_per_rad=3e3))
    return equations_for(vehicle, run.environment, run.case)


CASES = {
    "paper, linear aero, twist locked": lambda: _paper_3d(False),
    "paper, twist spring-damper": lambda: _paper_3d(True),
    "earth HIAD, Newtonian tables over Mach, US-1976":
        lambda: equations_for(EXAMPLE.vehicle, EXAMPLE.environment, EXAMPLE.case),
}


@pytest.mark.parametrize("name", CASES)
def test_compiled_field_is_the_float_field(name):
    eom = CASES[name]()
    field = jax.jit(lambda y: eom(0.0, y, xp=jnp))
    for y in random_states(6, seed=len(name)):
        expected = np.asarray(eom.one_state(0.0, y))
        got = np.asarray(field(jnp.asarray(y)))
        scale = np.maximum(np.abs(expected), 1e-3 * np.max(np.abs(expected)))
        assert np.max(np.abs(got - expected) / scale) < 1e-10, name
        assert np.any(expected[:9] != 0.0)


def test_the_backends_series_are_the_trajectorys():
    """The series a 3-D batch keeps on its grid (``angles_3d``, numpy and jax.numpy) are
    the derived series of ``iadsim.outputs3d`` of the same states."""
    run = config.from_dict({"case": {"preset": "constant-velocity", "motion": "3d",
                                     "duration_s": 1.0,
                                     "initial": {"beta_deg": 3.0, "p_deg_s": 60.0}},
                            "vehicle": {"preset": "paper", "cmq": "stable"},
                            "interface": {"kappa_hat": 3.0, "eta_hat": 1.0}})
    trajectory = simulate(run.vehicle, run.environment, run.case)
    assert set(SERIES_3D) <= set(DERIVED_3D)
    for xp in (np, jnp):
        series = angles_3d(xp.asarray(trajectory.states), xp)
        for name, values in zip(SERIES_3D, series, strict=True):
            np.testing.assert_allclose(np.asarray(values), trajectory[name], rtol=0,
                                       atol=1e-12, err_msg=f"{name} ({xp.__name__})")
    assert np.ptp(trajectory["beta_nr_deg"]) > 1.0  # the motion is not planar


def test_a_3d_plan_keeps_tsit5_up_to_the_3d_threshold():
    """'auto' sends a 3-D case to Rodas4 only above ``stiff_radius_3d_per_s`` (its Rodas4
    steps take a 20-state Jacobian by differences), a planar one above
    ``stiff_radius_per_s``: a 3-D hinge of radius between the two stays explicit."""
    from iadsim.backends import BackendOptions
    from iadsim.sweep.chunks import plan_chunks
    from iadsim.sweep.spec import Axis, SweepSpec

    options = BackendOptions()
    spec = SweepSpec.of_preset("free-flight", fixed={"case.motion": "3d",
                                                     "vehicle.cmq": "stable"},
                               points=(Axis("interface.kappa_hat", (3.0, 40.0)),
                                       Axis("interface.eta_hat", (1.0, 1.0))))
    chunks, radius = plan_chunks(spec)
    assert options.stiff_radius_per_s < radius[1] < options.stiff_radius_3d_per_s, radius
    assert [chunk.solver for chunk in chunks] == ["tsit5"]
    assert options.solver_for(radius[1]) == "rodas4"  # as a planar case it would not be
    assert options.solver_for(2 * options.stiff_radius_3d_per_s, "3d") == "rodas4"
