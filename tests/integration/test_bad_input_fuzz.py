"""Property-based bad input: every malformed config or argument set ends in an InputError
(or argparse usage error) that names the field, never a crash or a silently altered value."""

import copy
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from iadsim import config, paths
from iadsim.case import THREE_D_INITIAL
from iadsim.cli import main
from iadsim.config.aero import LINEAR_OPTIONAL_KEYS, REFERENCE_KEY, ROLL_DAMPING_KEY
from iadsim.errors import InputError

VALID = paths.preset_tables("free-flight", 3.0, 2.0, "neutral")

# Fields that must be > 0 (a zero or negative value is non-physical).
POSITIVE = {
    ("vehicle", "aeroshell", "mass_kg"), ("vehicle", "aeroshell", "inertia_kg_m2"),
    ("vehicle", "aeroshell", "reference_area_m2"), ("vehicle", "aeroshell", "reference_length_m"),
    ("vehicle", "iad", "mass_kg"), ("vehicle", "iad", "inertia_kg_m2"),
    ("vehicle", "iad", "reference_area_m2"), ("vehicle", "iad", "reference_length_m"),
    ("vehicle", "aeroshell", "roll_inertia_kg_m2"), ("vehicle", "iad", "roll_inertia_kg_m2"),
    ("environment", "surface_density_kg_m3"), ("environment", "scale_height_m"),
    ("environment", "gas_constant_j_kg_k"), ("case", "duration_s"), ("case", "initial", "mach"),
    ("solver", "rtol"), ("solver", "atol"), ("solver", "samples_per_s"),
}
NON_NEGATIVE = {("interface", "kappa_hat"), ("interface", "eta_hat"),
                ("environment", "gravity_m_s2"), ("vehicle", "aeroshell", "aero", "ca_max"),
                ("vehicle", "iad", "aero", "ca_max")}


def leaves(table, prefix=()):
    for key, value in table.items():
        if isinstance(value, dict):
            yield from leaves(value, prefix + (key,))
        else:
            yield prefix + (key,), value


LEAVES = list(leaves(VALID))
NUMERIC = [path for path, value in LEAVES if isinstance(value, float)]


def set_path(table, path, value):
    table = copy.deepcopy(table)
    node = table
    for key in path[:-1]:
        node = node[key]
    if value is DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return table


DELETE = object()
WRONG_TYPES = st.one_of(st.text(max_size=5).filter(lambda s: s != "none"), st.booleans(),
                        st.lists(st.integers(), max_size=2), st.dictionaries(
                            st.text(max_size=3), st.integers(), max_size=1))


@st.composite
def broken_configs(draw):
    """(config tables, dotted field the error must name)."""
    kind = draw(st.sampled_from(["type", "nonfinite", "sign", "missing", "unknown"]))
    if kind == "type":
        path, value = draw(st.sampled_from(LEAVES))
        bad = draw(WRONG_TYPES.filter(lambda v: type(v) is not type(value)))
        return set_path(VALID, path, bad), path
    if kind == "nonfinite":
        path = draw(st.sampled_from(NUMERIC))
        return set_path(VALID, path, draw(st.sampled_from([math.nan, math.inf, -math.inf]))), path
    if kind == "sign":
        path = draw(st.sampled_from(sorted(POSITIVE | NON_NEGATIVE)))
        upper = -1e-300 if path in NON_NEGATIVE else 0.0
        value = draw(st.floats(max_value=upper, allow_nan=False, allow_infinity=False))
        return set_path(VALID, path, value), path
    if kind == "missing":
        path, _ = draw(st.sampled_from([leaf for leaf in LEAVES if leaf[0][-1] not in
                                        ("rigid", "cmq", "name", "q_deg_s", "q_iad_deg_s",
                                         REFERENCE_KEY, *LINEAR_OPTIONAL_KEYS,
                                         # the 3-D model's, optional in a planar file
                                         "motion", *THREE_D_INITIAL, ROLL_DAMPING_KEY,
                                         "roll_inertia_kg_m2", "y_cm_m")
                                        and leaf[0][0] != "solver"]))
        return set_path(VALID, path, DELETE), path
    path, _ = draw(st.sampled_from(LEAVES))
    key = draw(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12))
    parent = path[:-1]
    node = VALID
    for part in parent:
        node = node[part]
    if key in node or key == "preset":
        key = key + "_unknown"
    return set_path(VALID, parent + (key,), 1.0), parent + (key,)


@settings(max_examples=1200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(broken_configs())
def test_every_broken_config_is_rejected_naming_its_field(broken):
    tables, path = broken
    with pytest.raises(InputError) as error:
        config.from_dict(tables)
    message = str(error.value)
    dotted = ".".join(path)
    # The field named is the broken one, or the table holding it (a table-level rule such as
    # "give kappa_hat and eta_hat" when one of the pair is missing).
    assert error.value.field == dotted or dotted.startswith(error.value.field + ".") or \
        error.value.field.startswith(".".join(path[:-1])), (error.value.field, dotted)
    assert "must" in message and "got" in message


def test_the_valid_config_loads():
    run = config.from_dict(VALID)
    assert run.kappa_hat == pytest.approx(3.0)


ARGUMENTS = st.lists(st.sampled_from([
    "--kappa-hat", "--eta-hat", "--kappa", "--eta", "--cmq", "--case", "--rtol", "--atol",
    "--samples-per-s", "--method", "-3", "nan", "inf", "0", "1e9", "stable", "orbit",
    "free-flight", "LSODA", "Euler", "--bogus", "x",
]), min_size=1, max_size=6)


def _simulate(argv) -> int:
    try:
        return main(["simulate", *argv])
    except SystemExit as exit_:  # argparse usage errors
        return exit_.code


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(ARGUMENTS)
def test_argument_sets_never_crash(tmp_path_factory, capsys, args):
    """Random flags for simulate end in exit 0 (the run succeeded), 1 (valid input, but the
    run failed: written with status "failed", test_a_valid_run_that_fails_exits_1) or 2 (bad
    input, one "iadsim: error:" line), never in a traceback (README: bad input exits 2)."""
    capsys.readouterr()
    out = tmp_path_factory.mktemp("fuzz") / "x.csv"
    code = _simulate([*args, "--samples-per-s", "5", "-o", str(out)])
    stdout, stderr = capsys.readouterr()
    assert code in (0, 1, 2), (code, stderr)
    if code == 2:
        assert stderr.strip().splitlines()[-1].startswith("iadsim: error: "), stderr
        assert not out.exists()
    else:
        assert out.exists() and stderr == ""
        assert (": success" in stdout) == (code == 0) and (": failed" in stdout) == (code == 1)


def test_a_valid_run_that_fails_exits_1(tmp_path, capsys):
    # Exit 1 is a result, not bad input: the config is valid, the integrator gives up
    # (max_steps = 10), the output is written with status "failed" -- as `iadsim reproduce`
    # exits 1 when a claim fails. Bad input exits 2 before anything runs.
    import tomli_w

    from iadsim import io

    tables = set_path(VALID, ("solver", "max_steps"), 10)
    path = tmp_path / "run.toml"
    path.write_text(tomli_w.dumps(tables))
    out = tmp_path / "x.csv"
    assert _simulate([str(path), "-o", str(out)]) == 1
    assert "failed (max_steps: more than 10 evaluations)" in capsys.readouterr().out
    assert io.read_trajectory(out).attrs["status"] == "failed"
    path.write_text(tomli_w.dumps(set_path(VALID, ("solver", "max_steps"), 0)))
    assert _simulate([str(path), "-o", str(tmp_path / "y.csv")]) == 2
    assert "solver.max_steps: must" in capsys.readouterr().err
    assert not (tmp_path / "y.csv").exists()
