"""Numerical faults in a sweep: each failed case is recorded with its reason, the rest of the
sweep completes, and the unfaulted cases are the numbers of a sweep without the faults.

Three failures are forced, one mechanism each:

- **max steps**: a stiff interface (kappa_hat = 1000: ~400 Tsit5 steps over 1 s) under a
  step limit of 80 per output segment, which the soft cases (<= 75 steps in all) never reach;
- **NaN in the dynamics**: an initial pitch rate of 1e200 deg/s, whose square overflows in
  the equations of motion (inf - inf = NaN at t = 0);
- **step size collapse**: a minimum step of 1e-4 s (``BackendOptions.min_step_s``), which an
  interface stiff enough to need ~3e-5 s steps goes below.

Every sweep here uses one chunk per case (``chunk_size = 1``), so a case is integrated in a
batch of its own and its numbers cannot depend on its neighbours; the last test puts faulted
and sound cases in one batch.
"""

import re

import numpy as np
import pytest

from iadsim.backends import BackendOptions
from iadsim.sweep import Axis, SweepSpec, run_sweep
from iadsim.sweep import dataset as sweep_dataset

KAPPA, ETA, RATE = "interface.kappa_hat", "interface.eta_hat", "case.initial.q_deg_s"

SOUND_KAPPA_HATS = (0.1, 1.0, 10.0)
#: Per output segment; the sound cases take 75, 57 and 65 steps over the whole run.
MAX_STEPS = 80
OPTIONS = BackendOptions(solver="tsit5", max_steps=MAX_STEPS)
NAN_RATE_DEG_S = 1e200
STIFF_FOR_MAX_STEPS = 1000.0
STIFF_FOR_DTMIN = 1e7
DTMIN_S = 1e-4  # = jax_backend.FIRST_STEP_S: dt0 = max(dt0, dtmin) leaves the first step alone


def spec_of(kappa_hats, rates_deg_s=None, chunk_size=1, options=OPTIONS):
    axes = (Axis(KAPPA, tuple(kappa_hats)),)
    if rates_deg_s is not None:
        axes += (Axis(RATE, tuple(rates_deg_s)),)
    return SweepSpec.of_preset("constant-velocity", axes=axes,
                     fixed={ETA: 0.5, "vehicle.cmq": "stable", "case.duration_s": 1.0},
                     solver=options, chunk_size=chunk_size)


def compare_cases(reference, faulted, exact=True):
    """Every result variable of ``reference`` equals ``faulted``'s at the same cases: bit for
    bit (NaN where NaN) when ``exact``, else floats to 1e-7 relative (the eq-28 fit turns
    last-bit differences of the trajectory into ~1e-9 ones) and the rest exactly."""
    assert set(reference.data_vars) == set(faulted.data_vars)
    for name in reference.data_vars:
        want, got = reference[name].values, faulted[name].values
        assert want.shape == got.shape, name
        if want.dtype.kind == "f":
            assert np.array_equal(np.isnan(want), np.isnan(got)), name
            finite = ~np.isnan(want)
            if exact:
                assert want[finite].tobytes() == got[finite].tobytes(), name
            else:
                np.testing.assert_allclose(got[finite], want[finite], rtol=1e-7, atol=1e-12,
                                           err_msg=name)
        else:
            np.testing.assert_array_equal(got, want, err_msg=name)


def assert_failed(case, reason_pattern):
    assert str(case["status"].values) == "failed"
    assert str(case["termination"].values) == "solver-failure"
    message = str(case["message"].values)
    assert re.search(reason_pattern, message, re.IGNORECASE), message
    assert str(case["fit_reason"].values) == f"solver failed: {message}"
    for name in ("final_time_s", "final_alpha_deg", "b_long_per_s", "r2"):
        assert np.isnan(case[name].values), name  # no numbers from a failed integration
    assert not bool(case["fit_accepted"].values)


@pytest.fixture(scope="module")
def reference():
    dataset, summary = run_sweep(spec_of(SOUND_KAPPA_HATS), workers=1)
    assert summary.failures == 0 and summary.complete
    assert set(dataset["status"].values.ravel()) == {"success"}
    return dataset


def test_max_steps_fault_is_recorded_and_the_rest_are_unchanged(reference, tmp_path):
    spec = spec_of(SOUND_KAPPA_HATS + (STIFF_FOR_MAX_STEPS,))
    output = tmp_path / "max_steps.nc"
    dataset, summary = run_sweep(spec, output, workers=1)
    assert summary.complete and summary.failures == 1 and summary.cases == 4
    stiff = dataset.sel({KAPPA: STIFF_FOR_MAX_STEPS})
    assert_failed(stiff, r"maximum number of solver steps")
    assert int(stiff["num_steps"]) == MAX_STEPS  # it gave up in its first segment
    compare_cases(reference, dataset.sel({KAPPA: list(SOUND_KAPPA_HATS)}))
    # The file carries the same per-case record.
    stored = sweep_dataset.read(output)
    for name in ("status", "message", "termination", "fit_reason"):
        np.testing.assert_array_equal(stored[name].values, dataset[name].values)


def test_nan_in_the_dynamics_is_recorded_as_non_finite(reference):
    spec = spec_of(SOUND_KAPPA_HATS, rates_deg_s=(0.0, NAN_RATE_DEG_S))
    dataset, summary = run_sweep(spec, workers=1)
    assert summary.complete and summary.failures == len(SOUND_KAPPA_HATS)
    for kappa_hat in SOUND_KAPPA_HATS:
        case = dataset.sel({KAPPA: kappa_hat, RATE: NAN_RATE_DEG_S})
        # The reason is the NaN, not the step limit it would otherwise run into.
        assert_failed(case, r"non-?finite|nan")
        assert "max_steps" not in str(case["message"].values)
    sound = dataset.sel({RATE: 0.0}).drop_vars(RATE)
    compare_cases(reference, sound)


def test_step_size_collapse_is_recorded(reference):
    options = BackendOptions(solver="tsit5", max_steps=MAX_STEPS, min_step_s=DTMIN_S)
    spec = spec_of(SOUND_KAPPA_HATS + (STIFF_FOR_DTMIN,), options=options)
    dataset, summary = run_sweep(spec, workers=1)
    assert summary.complete and summary.failures == 1
    assert_failed(dataset.sel({KAPPA: STIFF_FOR_DTMIN}), r"minimum step size")
    # Another compiled program (the controller changed): same steps, last-bit differences.
    compare_cases(reference, dataset.sel({KAPPA: list(SOUND_KAPPA_HATS)}), exact=False)


def test_nan_case_gives_up_at_the_minimum_step_not_the_step_limit():
    # Without a minimum step a NaN case rejected 424 steps, until the step underflowed,
    # while its batch waited; the minimum step ends it after 9.
    options = BackendOptions(solver="tsit5")
    spec = spec_of((1.0,), rates_deg_s=(0.0, NAN_RATE_DEG_S), chunk_size=2, options=options)
    dataset, summary = run_sweep(spec, workers=1)
    case = dataset.sel({KAPPA: 1.0, RATE: NAN_RATE_DEG_S})
    assert_failed(case, r"non-?finite|nan")
    # dt0 = 1e-4 s shrinks by the controller's factor 0.2 per rejection below 1e-10 s
    assert int(case["num_steps"]) <= 20
    assert summary.failures == 1


def test_faulted_cases_do_not_disturb_their_batch(reference):
    """Three sound and three NaN cases in batches of four: the plan puts the NaN cases
    (NaN spectral radius) last, so one batch mixes three sound cases with a NaN one."""
    spec = spec_of(SOUND_KAPPA_HATS, rates_deg_s=(0.0, NAN_RATE_DEG_S), chunk_size=4)
    dataset, summary = run_sweep(spec, workers=1)
    assert summary.complete and summary.chunks == 2 and summary.failures == 3
    failed = dataset.sel({RATE: NAN_RATE_DEG_S})
    assert set(failed["status"].values) == {"failed"}
    sound = dataset.sel({RATE: 0.0}).drop_vars(RATE)
    # Batch size 4 is another compiled program than batch size 1.
    compare_cases(reference, sound, exact=False)
