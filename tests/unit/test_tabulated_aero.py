"""TabulatedAero: interpolation, symmetry, clamping, JAX, CSV tables, pitch-damping settings."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from iadsim.aero.derivatives import static_slopes
from iadsim.aero.geometry import SphereCone
from iadsim.aero.newtonian import coefficient_table, newtonian_coefficients, pitot_cp_max
from iadsim.aero.tabulated import TabulatedAero, read_aero_table_csv, write_aero_table_csv
from iadsim.backends.jax_backend import register_pytrees
from iadsim.errors import InputError
from iadsim.presets.paper_geometry import paper_newtonian_aero

GEOMETRY = SphereCone(70.0, 1.125, 2.25, 0.16875, 0.615, 15.9, 4.5)
ALPHA_DEG = np.arange(0.0, 61.0, 2.0)
MACH = np.array([2.0, 3.0, 5.0])


@pytest.fixture(scope="module")
def table():
    return coefficient_table(GEOMETRY, ALPHA_DEG, MACH, gamma=1.33, panels=200)


@pytest.fixture(scope="module")
def model(table):
    return TabulatedAero.from_coefficient_table(table)


def test_exact_at_the_nodes(table, model):
    alpha = np.radians(ALPHA_DEG)[:, None]
    c_a, c_n, c_m = model.coefficients(alpha, MACH[None, :])
    np.testing.assert_allclose(c_a, table.ca, rtol=1e-13)
    np.testing.assert_allclose(c_n, table.cn, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(c_m, table.cm, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(model.pitch_damping(alpha, MACH[None, :]), table.cmq, rtol=1e-13)


def test_hermite_interpolation_between_nodes_matches_direct_integration(model):
    # cubic Hermite with the exact slopes: error ~ h^4 f''''/384, far below 1e-4 at 2 deg
    alpha = np.radians(ALPHA_DEG[:-1] + 1.0)
    direct = newtonian_coefficients(GEOMETRY.profile(200), alpha, float(pitot_cp_max(3.0, 1.33)))
    c_a, c_n, c_m = model.coefficients(alpha, 3.0)
    np.testing.assert_allclose(c_a, direct.ca, rtol=1e-5)
    np.testing.assert_allclose(c_n, direct.cn, rtol=1e-4)
    np.testing.assert_allclose(c_m, direct.cm, rtol=1e-4)


def test_first_derivative_is_continuous_across_nodes_and_zero(model):
    step = 1e-7
    for node_deg in (0.0, 10.0, 30.0):
        node = math.radians(node_deg)
        for k in range(3):
            centre = model.coefficients(node, 4.0)[k]
            left = (centre - model.coefficients(node - step, 4.0)[k]) / step
            right = (model.coefficients(node + step, 4.0)[k] - centre) / step
            assert left == pytest.approx(right, rel=1e-4, abs=1e-6)
    # and the slope at zero is the exact small-alpha derivative
    assert static_slopes(model, 5.0)[0] == pytest.approx(
        float(newtonian_coefficients(GEOMETRY.profile(200), 0.0,
                                     float(pitot_cp_max(5.0, 1.33))).cn_alpha), rel=1e-7)


def test_negative_alpha_by_symmetry(model):
    alpha = np.radians([3.0, 17.5, 44.0])
    plus = model.coefficients(alpha, 3.7)
    minus = model.coefficients(-alpha, 3.7)
    np.testing.assert_allclose(minus[0], plus[0], rtol=1e-15)
    np.testing.assert_allclose(minus[1], -plus[1], rtol=1e-15)
    np.testing.assert_allclose(minus[2], -plus[2], rtol=1e-15)
    np.testing.assert_allclose(model.pitch_damping(-alpha, 3.7), model.pitch_damping(alpha, 3.7))
    assert model.coefficients(0.0, 3.7)[1] == 0.0 and model.coefficients(0.0, 3.7)[2] == 0.0


def test_linear_in_mach_and_clamped_outside(table, model):
    alpha = math.radians(12.0)
    inside = model.coefficients(alpha, 4.0)
    low, high = model.coefficients(alpha, 3.0), model.coefficients(alpha, 5.0)
    for k in range(3):
        assert inside[k] == pytest.approx(0.5 * (low[k] + high[k]), rel=1e-14)
    for below, above in ((1.0, 2.0), (9.0, 5.0)):
        np.testing.assert_allclose(model.coefficients(alpha, below),
                                   model.coefficients(alpha, above), rtol=1e-15)
    # beyond the last angle: the last angle's values
    np.testing.assert_allclose(model.coefficients(math.radians(75.0), 3.0),
                               model.coefficients(math.radians(60.0), 3.0), rtol=1e-15)


def test_same_numbers_under_jax_jit_and_vmap(model):
    alpha = np.radians(np.array([-35.0, -4.0, 0.0, 0.3, 13.0, 59.0, 80.0]))
    mach = np.array([1.5, 2.0, 2.7, 3.0, 4.4, 5.0, 7.0])
    expected = model.coefficients(alpha, mach) + (model.pitch_damping(alpha, mach),)

    @jax.jit
    def evaluate(a, m):
        return model.coefficients(a, m, jnp) + (model.pitch_damping(a, m, jnp),)

    batched = jax.jit(jax.vmap(evaluate))(jnp.asarray(alpha), jnp.asarray(mach))
    for k in range(4):
        np.testing.assert_allclose(np.asarray(batched[k]), expected[k], rtol=1e-12, atol=1e-15)
        single = evaluate(float(alpha[4]), float(mach[4]))[k]
        assert float(single) == pytest.approx(float(expected[k][4]), rel=1e-12)


def test_single_mach_table_ignores_mach():
    t = coefficient_table(GEOMETRY, ALPHA_DEG, [4.6], cp_max=1.8, panels=100)
    model = TabulatedAero.from_coefficient_table(t)
    np.testing.assert_allclose(model.coefficients(0.2, 2.0), model.coefficients(0.2, 9.0))
    assert jax.jit(lambda a: model.coefficients(a, 3.0, jnp)[0])(0.2) == pytest.approx(
        float(model.coefficients(0.2, 3.0)[0]), rel=1e-13)


def test_cmq_settings_follow_the_linear_model_rule(model):
    stable = float(model.pitch_damping(0.1, 3.0))
    assert stable < 0.0
    assert model.with_cmq_setting("stable") is model
    assert float(model.with_cmq_setting("neutral").pitch_damping(0.1, 3.0)) == 0.0
    assert float(model.with_cmq_setting("unstable").pitch_damping(0.1, 3.0)) == pytest.approx(
        -stable, rel=1e-14)
    with pytest.raises(InputError, match="cmq"):
        model.with_cmq_setting("damped")


def test_csv_round_trip(tmp_path, table, model):
    path = write_aero_table_csv(tmp_path / "aero.csv", table)
    back = read_aero_table_csv(path)
    assert back.has_cmq
    np.testing.assert_allclose(back.ca, table.ca, rtol=1e-11)
    np.testing.assert_allclose(back.cmq, table.cmq, rtol=1e-11)
    # the slopes are estimated from the data: close to the exact ones, not equal
    alpha = np.radians(np.array([5.0, 21.0, 47.0]))
    for k in range(3):
        np.testing.assert_allclose(back.coefficients(alpha, 2.5)[k],
                                   model.coefficients(alpha, 2.5)[k], rtol=2e-3)


def test_csv_without_cmq_and_with_rows_in_any_order(tmp_path):
    path = tmp_path / "user.csv"
    path.write_text("# wind tunnel\nmach,alpha_deg,ca,cn,cm\n"
                    "3,10,1.0,0.1,-0.05\n2,0,1.1,0,0\n3,0,1.2,0,0\n2,10,0.9,0.2,-0.1\n")
    model = read_aero_table_csv(path)
    assert not model.has_cmq
    np.testing.assert_allclose(model.mach, [2.0, 3.0])
    np.testing.assert_allclose(model.ca, [[1.1, 1.2], [0.9, 1.0]])
    assert float(model.pitch_damping(0.1, 2.5)) == 0.0
    assert model.coefficients(math.radians(10.0), 3.0)[1] == pytest.approx(0.1)
    assert model.with_cmq_setting("neutral").pitch_damping(0.1, 2.5) == 0.0
    with pytest.raises(InputError, match="neutral"):
        model.with_cmq_setting("stable")


@pytest.mark.parametrize(("text", "message"), [
    ("alpha_deg,mach,ca,cn\n0,2,1,0\n", "columns"),
    ("alpha_deg,mach,ca,cn,cm,cl\n0,2,1,0,0,0\n", "columns"),
    ("alpha_deg,mach,ca,cn,cm\n0,2,1,0,0\n10,2,1,0.1\n", "have 5 values"),
    ("alpha_deg,mach,ca,cn,cm\n0,2,1,0,0\n10,2,x,0.1,0\n", "be a number"),
    ("alpha_deg,mach,ca,cn,cm\n0,2,1,0,0\n10,2,1,0.1,0\n0,3,1,0,0\n", "missing"),
    ("alpha_deg,mach,ca,cn,cm\n0,2,1,0,0\n10,2,1,0.1,0\n10,2,1,0.1,0\n", "more than once"),
    ("alpha_deg,mach,ca,cn,cm\n-5,2,1,-0.1,0\n0,2,1,0,0\n", ">= 0"),
    ("alpha_deg,mach,ca,cn,cm\n0,2,1,0.01,0\n10,2,1,0.1,0\n", "cn[alpha=0]"),
    ("alpha_deg,mach,ca,cn,cm\n5,2,1,0.01,0\n10,2,1,0.1,0\n", "run from 0"),
    ("alpha_deg,mach,ca,cn,cm\n0,2,1,0,0\n", "at least 2"),
    ("alpha_deg,mach,ca,cn,cm\n0,2,1,0,0\n10,2,nan,0.1,0\n", "finite"),
    ("", "header"),
])
def test_csv_errors_name_the_file_and_rule(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError) as caught:
        read_aero_table_csv(path)
    assert str(path) in str(caught.value) and message in str(caught.value)


@pytest.mark.parametrize(("changes", "field"), [
    (dict(alpha_deg=[1.0, 2.0]), "alpha_deg"),
    (dict(alpha_deg=[0.0, 0.0]), "alpha_deg"),
    (dict(mach=[-1.0]), "mach"),
    (dict(ca=np.ones((3, 1))), "ca"),
    (dict(cm=np.array([[0.1], [0.0]])), "cm[alpha=0]"),
    (dict(has_cmq=False, cmq=np.ones((2, 1))), "cmq"),
])
def test_construction_validates(changes, field):
    values = dict(alpha_deg=[0.0, 10.0], mach=[3.0], ca=np.ones((2, 1)),
                  cn=np.array([[0.0], [0.1]]), cm=np.array([[0.0], [-0.1]]),
                  cmq=np.zeros((2, 1)))
    values.update(changes)
    with pytest.raises(InputError) as caught:
        TabulatedAero(**values)
    assert caught.value.field == field


def test_arrays_are_read_only(model):
    with pytest.raises(ValueError):
        model.ca[0, 0] = 2.0


def test_paper_flight_models_cover_the_flight():
    # (how long they take to build: a benchmark's question, not a test's)
    shell, iad = paper_newtonian_aero("aeroshell"), paper_newtonian_aero("iad")
    assert shell.mach[0] <= 2.5 and shell.mach[-1] >= 5.0 and shell.alpha_deg[-1] >= 40.0
    assert float(shell.pitch_damping(0.1, 4.0)) == 0.0  # default cmq: neutral
    stable = paper_newtonian_aero("iad", "stable")
    assert float(stable.pitch_damping(0.0, 4.6)) == pytest.approx(-0.4216, abs=1e-3)
    assert iad.reference_area_m2 == 65.5 and iad.reference_length_m == 10.18


def test_pytree_hooks_let_jax_trace_and_batch_the_tables(model):
    register_pytrees(model)  # as the backend registers it (idempotent)
    alpha, mach = math.radians(14.0), 3.3

    @jax.jit
    def evaluate(m, a, mach_):
        return m.coefficients(a, mach_, jnp)[1]

    assert float(evaluate(model, alpha, mach)) == pytest.approx(
        float(model.coefficients(alpha, mach)[1]), rel=1e-13)
    # a batch of two tables (the second scaled by 2) stacked along a leading axis
    doubled = TabulatedAero(alpha_deg=model.alpha_deg, mach=model.mach, ca=2 * model.ca,
                            cn=2 * model.cn, cm=2 * model.cm, cmq=2 * model.cmq)
    leaves = [jax.tree_util.tree_leaves(m) for m in (model, doubled)]
    stacked = jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(model),
                                           [np.stack(pair) for pair in zip(*leaves,
                                                                           strict=True)])
    values = jax.vmap(evaluate, in_axes=(0, None, None))(stacked, alpha, mach)
    np.testing.assert_allclose(np.asarray(values),
                               [1.0, 2.0] * np.asarray(model.coefficients(alpha, mach)[1]),
                               rtol=1e-12)
