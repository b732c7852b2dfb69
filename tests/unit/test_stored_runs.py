"""Stored single runs: inside ``stored_runs`` a second simulate() of the same inputs reads
the first one's result back (every array equal bit for bit, nothing integrated), other
inputs integrate, and a damaged entry is integrated again."""

import importlib
from dataclasses import replace

import numpy as np
import pytest

from iadsim import presets, simulate
from iadsim.stored_runs import stored_runs

#: The module (the package's ``simulate`` attribute is the function).
simulate_module = importlib.import_module("iadsim.simulate")


def short_scenario(kappa_hat=3.0):
    scenario = presets.paper_scenario("constant-velocity", kappa_hat, 1.0)
    return scenario.vehicle, scenario.environment, replace(scenario.case, duration_s=0.5)


def assert_same(a, b):
    assert (a.case_name, a.status, a.termination, a.message, a.nfev) == \
        (b.case_name, b.status, b.termination, b.message, b.nfev)
    assert a.time_s.tobytes() == b.time_s.tobytes()
    assert a.states.tobytes() == b.states.tobytes()
    assert a.derived.keys() == b.derived.keys()
    for name in a.derived:
        assert np.asarray(a.derived[name]).tobytes() == np.asarray(b.derived[name]).tobytes()


def test_a_rerun_reads_the_stored_run_and_other_inputs_integrate(tmp_path, monkeypatch):
    inputs = short_scenario()
    with stored_runs(tmp_path):
        first = simulate(*inputs)
        assert len(list(tmp_path.glob("run-*.npz"))) == 1
        calls = []
        integrate = simulate_module._integrate
        monkeypatch.setattr(simulate_module, "_integrate",
                            lambda *a: calls.append(a) or integrate(*a))
        again = simulate(*inputs)
        assert calls == []  # read back, not integrated
        assert_same(first, again)
        other = simulate(*short_scenario(kappa_hat=30.0))
        assert len(calls) == 1 and len(list(tmp_path.glob("run-*.npz"))) == 2
        assert not np.array_equal(other.states[1], first.states[1])
    outside = simulate(*inputs)  # no block: integrated, identical
    assert len(calls) == 2
    assert_same(first, outside)


def test_a_damaged_entry_is_integrated_again(tmp_path):
    inputs = short_scenario()
    with stored_runs(tmp_path):
        first = simulate(*inputs)
        (entry,) = tmp_path.glob("run-*.npz")
        entry.write_bytes(b"not a numpy file")
        assert_same(first, simulate(*inputs))
        assert entry.read_bytes().startswith(b"PK")  # rewritten whole


def test_the_key_sees_every_field_and_refuses_what_it_cannot_read():
    from iadsim.provenance import inputs_digest
    from iadsim.trajectory import Trajectory

    vehicle, environment, case = short_scenario()
    key = inputs_digest(vehicle, environment, case)
    assert key == inputs_digest(*short_scenario())  # rebuilt equal inputs: the same key
    assert key != inputs_digest(vehicle, environment, replace(case, duration_s=0.5 + 1e-15))
    # a field hidden from repr still counts
    hidden = Trajectory("a", np.zeros(2), np.zeros((8, 2)), {"x": np.zeros(2)}, "success",
                        "duration", "", 1)
    shown = replace(hidden, derived={"x": np.ones(2)})
    assert repr(hidden) == repr(shown) and inputs_digest(hidden) != inputs_digest(shown)
    with pytest.raises(TypeError):
        inputs_digest(lambda t: t)


def test_single_runs_started_in_a_thread_store_and_read_back_in_the_block(tmp_path,
                                                                          monkeypatch):
    """``reproduce`` starts its single runs in a thread (``reproduce._Started``) inside the
    stored-runs block and waits after it has closed: the thread's runs are stored in the
    block's folder, a second start reads them back without integrating, and an error in the
    thread is raised by ``result``."""
    import threading

    from iadsim.reproduce import _Started

    def in_another_thread(*inputs):
        assert threading.current_thread() is not threading.main_thread()
        return simulate(*inputs)

    with stored_runs(tmp_path / "runs"):
        started = _Started(lambda: in_another_thread(*short_scenario()))
    first = started.result()
    assert len(list((tmp_path / "runs").glob("run-*.npz"))) == 1

    def no_integration(*args, **kwargs):
        raise AssertionError("integrated instead of reading the stored run back")

    monkeypatch.setattr(simulate_module, "_integrate", no_integration)
    with stored_runs(tmp_path / "runs"):
        started = _Started(lambda: in_another_thread(*short_scenario()))
    assert_same(first, started.result())
    started = _Started(lambda: in_another_thread(*short_scenario(kappa_hat=5.0)))  # no block
    started.join()  # (joining keeps the error for result())
    with pytest.raises(AssertionError, match="integrated instead"):
        started.result()
