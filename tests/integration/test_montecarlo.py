"""Monte Carlo runs on the batched backend: the dispersions reach the simulation, a known
answer from the linearised modes, and reproducibility.

Every run here is the paper vehicle's constant-velocity case (5 s, C_mQ neutral) with one
solver (Tsit5) and one chunk size, so the process compiles one program.

Known answer: at eta_hat = 1 the linearised motion has its B = 0 boundary at
kappa_hat* ~ 14.69 (``iadsim.design.min_stiffness``: the margin B <= 0 is lost above it,
the dynamically unstable high-stiffness region of the paper's Fig 6).  With kappa_hat
log-uniform on [5, 30], the probability of the *simulated* regime 'dynamically-unstable'
must match ln(30 / kappa_hat*) / ln(6) ~ 0.40 within its 95 % Wilson interval (the side
is checked too: 1 - 0.40 would not).
"""

import math
import os
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from iadsim import config, design, presets
from iadsim import montecarlo as mc
from iadsim.backends import program_cache
from iadsim.cli import main
from iadsim.cli.montecarlo_cmd import SAMPLER_HELP
from iadsim.montecarlo import statistics
from iadsim.simulate import simulate
from iadsim.sweep import dataset as sweep_dataset

LOW, HIGH = 5.0, 30.0
SOLVER = {"solver": "tsit5"}
CHUNK = 16


def tables(dispersions, n, seed=11):
    return {"case": {"preset": "constant-velocity"},
            "vehicle": {"preset": "paper", "cmq": "neutral"},
            "interface": {"kappa_hat": 10.0, "eta_hat": 1.0},
            "montecarlo": {"seed": seed, "sampler": "random", "n": n, "chunk_size": CHUNK,
                           "solver": SOLVER, "dispersion": dispersions}}


KAPPA = {"path": "interface.kappa_hat", "distribution": "log-uniform", "low": LOW,
         "high": HIGH}
MIXED = [KAPPA,
         {"path": "case.initial.alpha_deg", "distribution": "uniform", "low": 2.0, "high": 8.0},
         {"path": "vehicle.iad.mass_kg", "distribution": "normal", "mean": 29.0, "sigma": 3.0}]


@pytest.fixture(scope="module")
def mixed():
    spec = mc.from_dict(tables(MIXED, 32))
    return spec, mc.run(spec, workers=1)


def test_unstable_probability_matches_the_linear_boundary():
    s = presets.paper_scenario("constant-velocity", 1.0, 1.0, "neutral")
    answer = design.min_stiffness(design.trim_reference(s.vehicle, s.environment, s.case), 1.0)
    boundary = answer.lost_again_at_kappa_hat  # B > 0 above it
    assert LOW < boundary < HIGH
    expected = math.log(HIGH / boundary) / math.log(HIGH / LOW)
    dataset = mc.run(mc.from_dict(tables([KAPPA], 160)), workers=1)
    row = next(r for r in statistics.probabilities(dataset)
               if r["outcome"] == "dynamically-unstable")
    assert row["low"] <= expected <= row["high"], (expected, row)
    assert not row["low"] <= 1 - expected <= row["high"]  # the unstable side is above
    assert np.all(dataset["status"] == "success")
    # each run's regime agrees with the sign of its linear decay rate
    unstable = dataset["regime"].values == "dynamically-unstable"
    decay = dataset["least_damped_decay_per_s"].values
    clear = np.abs(decay) > 0.003
    np.testing.assert_array_equal(unstable[clear], decay[clear] > 0)


def test_dispersions_reach_the_simulation(mixed):
    spec, dataset = mixed
    assert dataset.sizes["run"] == 32
    for path in spec.paths:
        assert dataset[path].dims == ("run",)
        assert dataset[path].attrs["distribution"].startswith(
            next(d.distribution for d in spec.dispersions if d.path == path))
    # the sampled alpha_0 is where every run starts
    np.testing.assert_allclose(dataset["history_alpha_deg"].values[:, 0],
                               dataset["case.initial.alpha_deg"].values, rtol=1e-6)
    # each run's configuration holds its sampled values, and simulating that configuration
    # with the SciPy path reproduces the batched run
    for index in (0, 7):
        tables_ = mc.run_configuration(dataset, index)
        run = config.from_dict(tables_)
        assert run.vehicle.iad.mass_kg == float(dataset["vehicle.iad.mass_kg"][index])
        assert run.case.initial.alpha_deg == float(dataset["case.initial.alpha_deg"][index])
        assert float(dataset["interface.kappa_hat"][index]) == tables_["interface"]["kappa_hat"]
        trajectory = simulate(run.vehicle, run.environment, run.case)
        alpha = np.degrees(np.arctan2(trajectory.states[1], trajectory.states[0]))
        assert np.max(np.abs(alpha)) == pytest.approx(
            float(dataset["max_abs_alpha_deg"][index]), abs=2e-3)
    # a parameter that matters moves the outputs: the initial angle sets the peak |alpha|
    rho = np.corrcoef(dataset["case.initial.alpha_deg"], dataset["max_abs_alpha_deg"])[0, 1]
    assert rho > 0.95
    assert np.ptp(dataset["least_damped_decay_per_s"].values) > 0.05  # kappa_hat moves B
    for name in ("regime", "linear_decay_per_s", "max_abs_alpha_deg", "final_time_s",
                 "termination", "status", "final_amplitude_deg", "max_abs_delta_theta_deg",
                 "final_mach", "final_altitude_m"):
        assert dataset[name].dims == ("run",), name
    assert np.all(np.isfinite(dataset["linear_decay_per_s"]))
    assert np.all(dataset["max_abs_delta_theta_deg"] > 0)


def test_runs_carry_the_envelope_growth_rate_and_no_limit_cycle(mixed):
    """The sweep's growth-rate variables, per run: the 5 s runs (seven two-cycle windows,
    fewer than the limit-cycle test's nine) grow or decay at the linearised pitch mode's
    rate, and none is a limit cycle."""
    _, dataset = mixed
    units = {"growth_rate_at_stop_per_s": "1/s", "growth_rate_min_per_s": "1/s",
             "growth_rate_max_per_s": "1/s", "limit_cycle_amplitude_deg": "deg",
             "growth_windows": "1", "settled_growth_per_cycle": "1"}
    for name, unit in units.items():
        assert dataset[name].dims == ("run",) and dataset[name].attrs["units"] == unit
        assert dataset[name].attrs["long_name"]
    assert dataset["growth_reason"].dims == ("run",)
    assert np.all(dataset["growth_windows"] == 7) and np.all(dataset["growth_reason"] == "")
    at_stop = dataset["growth_rate_at_stop_per_s"].values
    assert np.all(dataset["growth_rate_min_per_s"] <= at_stop)
    assert np.all(at_stop <= dataset["growth_rate_max_per_s"])
    # alpha_0 2-8 deg: the amplitude moves the rate a little (measured 5.3e-5 1/s at most)
    np.testing.assert_allclose(at_stop, dataset["least_damped_decay_per_s"], rtol=0,
                               atol=3e-4)
    assert np.all(np.isnan(dataset["limit_cycle_amplitude_deg"]))
    assert np.all(np.isnan(dataset["settled_growth_per_cycle"]))  # 7 < 9 windows
    assert "limit-cycle" in {row["outcome"] for row in statistics.probabilities(dataset)}


class ReversedRunner:
    """Runs the chunks in this process in the reverse order of their submission, as two
    workers finishing out of order would (the chunk function is the workers')."""

    name = "reversed"

    def __init__(self):
        self.jobs = []

    def submit(self, fn, *args):
        handle = object()
        self.jobs.append((handle, fn, args))
        return handle

    def as_completed(self, handles):
        for handle, fn, args in reversed(self.jobs):
            yield handle, fn(*args)

    def close(self, cancel=False):
        pass


def test_same_seed_same_dataset_other_seed_other_samples(mixed, tmp_path,
                                                        assert_datasets_identical):
    spec, reference = mixed
    runner = ReversedRunner()
    assert_datasets_identical(reference, mc.run(spec, runner=runner))
    assert len(runner.jobs) >= 2
    other = mc.run(spec.replace(seed=12), output=tmp_path / "other.nc", workers=1)
    assert not np.array_equal(other["vehicle.iad.mass_kg"], reference["vehicle.iad.mass_kg"])
    assert_datasets_identical(other, sweep_dataset.read(tmp_path / "other.nc"))


def test_killed_and_resumed_is_identical(mixed, tmp_path, assert_datasets_identical):
    spec, reference = mixed
    output = tmp_path / "mc.nc"
    assert mc.run(spec, output=output, workers=1, stop_after_chunks=1) is None
    assert not output.exists()
    dataset = mc.run(spec, output=output, workers=1)
    assert_datasets_identical(reference, dataset)
    assert_datasets_identical(reference, sweep_dataset.read(output))


def test_stop_rule_and_cli(tmp_path, capsys):
    spec_tables = tables([KAPPA], 160)
    spec_tables["montecarlo"]["stop"] = {"regime": "dynamically-unstable",
                                         "half_width": 0.12, "batch": 32}
    path = tmp_path / "mc.toml"
    path.write_text(tomli_w.dumps(spec_tables))
    output = tmp_path / "mc.nc"
    assert main(["montecarlo", str(path), "-o", str(output), "--workers", "1",
                 "--no-progress", "--report", str(tmp_path / "report")]) == 0
    printed = capsys.readouterr().out
    dataset = sweep_dataset.read(output)
    runs = dataset.sizes["run"]
    assert runs % 32 == 0 and runs < 160  # stopped early, on a batch boundary
    assert statistics.half_width(dataset, "dynamically-unstable") < 0.12
    assert statistics.half_width(dataset.isel(run=slice(0, runs - 32)),
                                 "dynamically-unstable") >= 0.12
    assert "stop rule met" in printed and "P(dynamically-unstable)" in printed.replace(" ", "")
    report = (tmp_path / "report" / "report.md").read_text()
    assert "interface.kappa_hat" in report and "dynamically-unstable" in report
    html = (tmp_path / "report" / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 3


def _assert_workers_give_the_serial_dataset(mixed, assert_datasets_identical):
    """The 32 runs of ``mixed`` (two chunks) in two spawned worker processes: the
    serial dataset, bit for bit (same machine, same kernels)."""
    spec, reference = mixed
    assert_datasets_identical(reference, mc.run(spec, workers=2))


def test_worker_processes_loading_the_programs_give_the_serial_dataset(
        mixed, assert_datasets_identical):
    """The workers load the programs the serial run exported into the suite's cache (as a
    sweep's workers do after its first chunk); the opt-in test below has them compile."""
    programs = Path(os.environ[program_cache.ENVIRONMENT_VARIABLE]) / "programs"
    assert any(programs.glob("solve-batch-*.bin"))
    _assert_workers_give_the_serial_dataset(mixed, assert_datasets_identical)


@pytest.mark.slow
def test_worker_processes_give_the_serial_dataset(mixed, tmp_path, monkeypatch,
                                                  assert_datasets_identical):
    """The same with an empty program cache: the workers trace and compile their programs
    (so opt-in; tests/integration/test_sweep.py checks the same of the sweep machinery by
    default)."""
    cache = tmp_path / "cache"
    monkeypatch.setenv(program_cache.ENVIRONMENT_VARIABLE, str(cache))  # for the workers
    _assert_workers_give_the_serial_dataset(mixed, assert_datasets_identical)
    assert any((cache / "programs").glob("solve-batch-*.bin"))  # they exported their own


def test_an_unknown_sampler_is_refused_naming_it_and_the_help_lists_every_sampler(tmp_path,
                                                                                 capsys):
    spec = tmp_path / "mc.toml"
    spec.write_text(tomli_w.dumps(tables([{"path": "interface.kappa_hat",
                                           "distribution": "uniform", "low": 1.0,
                                           "high": 2.0}], n=4)))
    code = main(["montecarlo", str(spec), "--sampler", "halton", "-o", str(tmp_path / "o.nc")])
    error = capsys.readouterr().err
    assert code == 2 and "Traceback" not in error
    assert "--sampler" in error and "'halton'" in error
    assert all(name in error and name in SAMPLER_HELP for name in mc.SAMPLERS)
    assert not (tmp_path / "o.nc").exists()
