"""Monte Carlo spec, sampling, statistics and sensitivity -- nothing here integrates.

- Every distribution: the sampled inputs *as stored in the dataset variables*
  (:func:`iadsim.montecarlo.inputs_dataset`, the function the run's dataset is built with)
  pass a Kolmogorov--Smirnov test against the distribution at 5,000 samples, for each
  sampler; a choice matches its weights by a chi-square test.
- Rank correlations (Iman--Conover) reach their target and leave the marginals alone.
- Sobol' indices of the Ishigami function (a = 7, b = 0.1) against the analytic values
  S1 = (0.3139, 0.4424, 0), ST = (0.5576, 0.4424, 0.2437) (Ishigami & Homma 1990; values
  as tabulated by Saltelli et al., Global Sensitivity Analysis: The Primer, 2008), and a
  dummy input with indices within their interval of 0.
- Bad specs fail with an InputError naming the entry; the CLI prints it without a traceback.
"""

import copy
import math

import numpy as np
import pytest
from scipy import stats

from iadsim import config
from iadsim import montecarlo as mc
from iadsim.cli import main
from iadsim.errors import InputError
from iadsim.montecarlo import sampling, sensitivity, statistics

KS_SAMPLES = 5000
BASE = {"case": {"preset": "constant-velocity"},
        "vehicle": {"preset": "paper", "cmq": "neutral"},
        "interface": {"kappa_hat": 10.0, "eta_hat": 1.0}}
DISPERSIONS = [
    {"path": "interface.kappa_hat", "distribution": "log-uniform", "low": 1.0, "high": 100.0},
    {"path": "vehicle.iad.mass_kg", "distribution": "normal", "mean": 29.0, "sigma": 1.5},
    {"path": "vehicle.aeroshell.mass_kg", "distribution": "truncated-normal", "mean": 2500.0,
     "sigma": 100.0, "low": 2400.0, "high": 2700.0},
    {"path": "case.initial.alpha_deg", "distribution": "uniform", "low": 2.0, "high": 8.0},
    {"path": "vehicle.iad.inertia_kg_m2", "distribution": "lognormal", "median": 294.0,
     "sigma": 0.1},
    {"path": "interface.eta_hat", "distribution": "choice", "values": [0.5, 1.0, 2.0],
     "weights": [0.2, 0.5, 0.3]},
]


def tables(dispersions=None, **montecarlo):
    return {**copy.deepcopy(BASE), "montecarlo": {
        "seed": 7, "sampler": "random",
        "dispersion": copy.deepcopy(DISPERSIONS if dispersions is None else dispersions),
        **montecarlo}}


@pytest.mark.parametrize("sampler", ["random", "lhs", "sobol"])
def test_stored_inputs_follow_their_distributions(sampler):
    spec = mc.from_dict(tables(sampler=sampler))
    dataset = mc.inputs_dataset(spec, KS_SAMPLES)
    assert dataset.sizes["run"] == KS_SAMPLES
    for dispersion in spec.dispersions:
        values = dataset[dispersion.path].values
        if dispersion.distribution == "choice":
            expected = np.asarray(dispersion.parameters["weights"]) * KS_SAMPLES
            counts = [np.sum(values == v) for v in dispersion.parameters["values"]]
            assert stats.chisquare(counts, expected).pvalue > 1e-3, dispersion.path
            continue
        result = stats.kstest(values, dispersion.frozen().cdf)
        assert result.pvalue > 1e-3, (dispersion.path, result)
        # and not some other distribution: a shift by 0.2 standard deviations is detected
        shifted = stats.kstest(values + 0.2 * dispersion.frozen().std(),
                               dispersion.frozen().cdf)
        assert shifted.pvalue < 1e-6, dispersion.path
    bounded = dataset["vehicle.aeroshell.mass_kg"].values
    assert bounded.min() >= 2400.0 and bounded.max() <= 2700.0


def test_same_seed_same_samples_other_seed_other_samples():
    spec = mc.from_dict(tables())
    first = mc.inputs_dataset(spec, 64)
    again = mc.inputs_dataset(mc.from_dict(tables()), 64)
    other = mc.inputs_dataset(spec.replace(seed=8), 64)
    for path in spec.paths:
        np.testing.assert_array_equal(first[path].values, again[path].values)
        assert not np.array_equal(first[path].values, other[path].values), path
    # The first runs of a longer random / Sobol' design are the shorter design (stop rule).
    for sampler in ("random", "sobol"):
        short = mc.sample_values(spec.replace(sampler=sampler), 32)
        long = mc.sample_values(spec.replace(sampler=sampler), 64)
        for path in spec.paths:
            np.testing.assert_array_equal(short[path], long[path][:32])


def test_rank_correlation_is_imposed_and_marginals_kept():
    dispersions = DISPERSIONS[:2] + [DISPERSIONS[4]]
    correlated = [{"paths": ["vehicle.iad.mass_kg", "vehicle.iad.inertia_kg_m2"],
                   "rank": 0.8},
                  {"paths": ["interface.kappa_hat", "vehicle.iad.mass_kg"], "rank": -0.3}]
    spec = mc.from_dict(tables(dispersions, sampler="lhs", correlation=correlated))
    values = mc.sample_values(spec, KS_SAMPLES)
    free = mc.sample_values(spec.replace(correlations=()), KS_SAMPLES)
    rho = stats.spearmanr(values["vehicle.iad.mass_kg"],
                          values["vehicle.iad.inertia_kg_m2"]).statistic
    assert rho == pytest.approx(0.8, abs=0.02)
    rho = stats.spearmanr(values["interface.kappa_hat"], values["vehicle.iad.mass_kg"]).statistic
    assert rho == pytest.approx(-0.3, abs=0.03)
    for path in spec.paths:  # the same values (the LHS strata), reordered
        np.testing.assert_array_equal(np.sort(values[path]), np.sort(free[path]))
    assert abs(stats.spearmanr(free["vehicle.iad.mass_kg"],
                               free["vehicle.iad.inertia_kg_m2"]).statistic) < 0.05


def ishigami(x, a=7.0, b=0.1):
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def test_sobol_indices_of_the_ishigami_function():
    base = 4096
    units = sampling.unit_points("saltelli", base * 6, 4, seed=3, base=base)
    x = -np.pi + 2 * np.pi * units  # x4: a dummy input the function ignores
    indices = sensitivity.sobol_indices(ishigami(x), ["x1", "x2", "x3", "dummy"], base,
                                        seed=3)
    s1 = np.array([0.3139, 0.4424, 0.0, 0.0])
    st = np.array([0.5576, 0.4424, 0.2437, 0.0])
    assert np.all(np.abs(indices["S1"] - s1) <= indices["S1_conf"]), indices
    assert np.all(np.abs(indices["ST"] - st) <= indices["ST_conf"]), indices
    assert np.all(indices["ST_conf"][:3] < 0.05)  # intervals narrow enough to mean it
    # the index moves when the model does: x3 with a larger b matters more
    stronger = sensitivity.sobol_indices(ishigami(x, b=0.3), ["x1", "x2", "x3", "d"], base, 3)
    assert stronger["ST"][2] > indices["ST"][2] + 0.1


def test_proportion_intervals():
    # Wilson (1927) for 8 of 20: centre (8 + 1.92) / 23.84, tabulated [0.2188, 0.6134]
    p, low, high = statistics.proportion_interval(8, 20)
    assert (p, round(low, 4), round(high, 4)) == (0.4, 0.2188, 0.6134)
    exact = stats.binomtest(8, 20).proportion_ci(0.95, method="exact")
    _, low, high = statistics.proportion_interval(8, 20, method="clopper-pearson")
    assert (low, high) == pytest.approx((exact.low, exact.high), rel=1e-12)
    _, low, high = statistics.proportion_interval(0, 50)
    assert low == 0.0 and 0.0 < high < 0.08


def test_percentiles_have_bootstrap_intervals():
    values = np.random.default_rng(1).normal(size=2000)
    rows = statistics.percentiles(values, seed=1)
    for row, z in zip(rows, (0.0, 1.2816, 2.3263), strict=True):
        assert row["low"] < row["value"] < row["high"]
        assert row["low"] - 0.02 < z < row["high"] + 0.02
    assert rows == statistics.percentiles(values, seed=1)  # repeatable


@pytest.mark.parametrize(("change", "field"), [
    ({"path": "vehicle.iad.mas_kg"}, "montecarlo.dispersion[vehicle.iad.mas_kg].path"),
    ({"sigma": 0.0}, "montecarlo.dispersion[vehicle.iad.mass_kg].sigma"),
    ({"sigma": -1.0}, "montecarlo.dispersion[vehicle.iad.mass_kg].sigma"),
    ({"distribution": "gamma"}, "montecarlo.dispersion[vehicle.iad.mass_kg].distribution"),
])
def test_bad_normal_entry_names_the_entry(change, field):
    entry = {"path": "vehicle.iad.mass_kg", "distribution": "normal", "mean": 29.0,
             "sigma": 1.0, **change}
    with pytest.raises(InputError) as error:
        mc.from_dict(tables([entry]))
    assert error.value.field == field


@pytest.mark.parametrize(("entry", "field"), [
    ({"distribution": "uniform", "low": 3.0, "high": 2.0}, ".low"),
    ({"distribution": "log-uniform", "low": 10.0, "high": 10.0}, ".low"),
    ({"distribution": "truncated-normal", "mean": 5.0, "sigma": 1.0, "low": 6.0,
      "high": 4.0}, ".low"),
    ({"distribution": "choice", "values": [1.0, 2.0], "weights": [0.5, 0.6]}, ".weights"),
    ({"distribution": "choice", "values": [1.0, 2.0], "weights": [1.0]}, ".weights"),
    ({"distribution": "lognormal", "sigma": 0.1}, ""),
    ({"distribution": "uniform", "low": 1.0, "high": 2.0, "sigma": 1.0}, ".sigma"),
])
def test_bad_parameters_name_the_entry(entry, field):
    with pytest.raises(InputError) as error:
        mc.from_dict(tables([{"path": "case.initial.alpha_deg", **entry}]))
    assert error.value.field == f"montecarlo.dispersion[case.initial.alpha_deg]{field}"


@pytest.mark.parametrize(("montecarlo", "field"), [
    ({"n": 0}, "montecarlo.n"), ({"n": -5}, "montecarlo.n"), ({"n": 2.5}, "montecarlo.n"),
    ({"sampler": "halton"}, "montecarlo.sampler"), ({"seed": -1}, "montecarlo.seed"),
    ({"dispersion": []}, "montecarlo.dispersion"), ({"colour": 1}, "montecarlo.colour"),
    ({"correlation": [{"paths": ["interface.kappa_hat", "case.initial.alpha_deg"],
                       "rank": 1.5}]},
     "montecarlo.correlation[interface.kappa_hat, case.initial.alpha_deg].paths"),
])
def test_bad_montecarlo_table(montecarlo, field):
    with pytest.raises(InputError) as error:
        mc.from_dict(tables(DISPERSIONS[:1], **montecarlo))
    assert error.value.field == field


def test_names_must_be_allowed_for_the_path():
    entry = {"path": "vehicle.cmq", "distribution": "choice", "values": ["stable", "neutral"]}
    spec = mc.from_dict(tables([entry]))
    assert set(mc.inputs_dataset(spec, 50)["vehicle.cmq"].values) == {"stable", "neutral"}
    with pytest.raises(InputError, match="vehicle.cmq"):
        mc.from_dict(tables([{**entry, "values": ["stable", "wobbly"]}]))
    with pytest.raises(InputError, match=r"dispersion\[vehicle.cmq\]"):
        mc.from_dict(tables([{"path": "vehicle.cmq", "distribution": "normal", "mean": 1.0,
                              "sigma": 1.0}]))


def test_spec_round_trips_and_simulate_reads_the_file(tmp_path):
    spec = mc.from_dict(tables(n=12))
    assert mc.from_dict(spec.to_dict()) == spec
    assert spec.runs() == 12 and spec.replace(sampler="saltelli").runs() == 12 * 8
    path = tmp_path / "mc.toml"
    path.write_text(spec.to_toml())
    assert mc.load(path) == spec
    run = config.from_dict(config.read_toml(path))  # what iadsim simulate reads
    assert run.case.initial.alpha_deg == 5.0


def test_cli_prints_a_bad_spec_without_a_traceback(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    bad = tables([{"path": "vehicle.iad.mass_kg", "distribution": "normal", "mean": 29.0,
                   "sigma": 0.0}])
    import tomli_w

    path.write_text(tomli_w.dumps(bad))
    assert main(["montecarlo", str(path), "-n", "10", "-o", str(tmp_path / "o.nc")]) == 2
    err = capsys.readouterr().err
    assert "montecarlo.dispersion[vehicle.iad.mass_kg].sigma: must be > 0" in err
    assert "Traceback" not in err
    good = tmp_path / "good.toml"
    good.write_text(tomli_w.dumps(tables()))
    assert main(["montecarlo", str(good), "-n", "0", "-o", str(tmp_path / "o.nc")]) == 2
    assert "-n: must be >= 1" in capsys.readouterr().err
    assert not (tmp_path / "o.nc").exists()
    assert math.isfinite(statistics.proportion_interval(1, 2)[1])


def synthetic_dataset(sampler, n):
    """A Monte Carlo dataset whose outputs are a known function of the inputs (no
    integration): peak |alpha| = 2 + 3 x1 + x2^2 over uniform inputs, x3 without effect."""
    dispersions = [{"path": path, "distribution": "uniform", "low": 0.0, "high": 1.0}
                   for path in ("case.initial.alpha_deg", "case.initial.q_deg_s",
                                "case.initial.theta_deg")]
    spec = mc.from_dict(tables(dispersions, sampler=sampler, n=n))
    dataset = mc.inputs_dataset(spec)
    x1, x2 = dataset["case.initial.alpha_deg"].values, dataset["case.initial.q_deg_s"].values
    peak = 2.0 + 3.0 * x1 + x2 ** 2
    runs = dataset.sizes["run"]
    dataset["max_abs_alpha_deg"] = ("run", peak, {"units": "deg"})
    dataset["final_amplitude_deg"] = ("run", 0.5 * peak, {"units": "deg"})
    dataset["least_damped_decay_per_s"] = ("run", x2 - 0.5, {"units": "1/s"})
    dataset["regime"] = ("run", np.where(peak > 4.0, "dynamically-unstable", "stable"))
    dataset["status"] = ("run", np.full(runs, "success"))
    dataset.attrs.update({"sampler": sampler, "n": n, "seed": 7, "runs": runs,
                          "montecarlo_json": spec.to_json(), "montecarlo_toml": spec.to_toml(),
                          "dispersed_paths": ", ".join(spec.paths), "case": "synthetic",
                          "stop_rule": ""})
    return dataset


def test_ranking_and_report_of_a_saltelli_dataset(tmp_path):
    from iadsim.montecarlo import report

    dataset = synthetic_dataset("saltelli", 256)
    assert dataset.sizes["run"] == 256 * 5
    rows = sensitivity.ranking(dataset)
    assert [row["path"] for row in rows] == ["case.initial.alpha_deg", "case.initial.q_deg_s",
                                             "case.initial.theta_deg"]
    # analytic: Var(3 x1) = 0.75, Var(x2^2) = 4/45; ST1 = 0.75 / (0.75 + 4/45)
    assert rows[0]["low"] <= 0.75 / (0.75 + 4 / 45) <= rows[0]["high"]
    assert rows[2]["low"] <= 0.0 <= rows[2]["high"]
    markdown, page = report.write_report(dataset, tmp_path / "report")
    text = markdown.read_text()
    assert "Sobol' total ST" in text and "P(" not in text
    assert (tmp_path / "report" / "sobol_max_abs_alpha_deg.png").is_file()
    assert page.read_text().count("data:image/png;base64,") >= 4
    # another sampler ranks by rank correlation
    rows = sensitivity.ranking(synthetic_dataset("lhs", 400))
    assert rows[0]["path"] == "case.initial.alpha_deg" and rows[0]["value"] > 0.8
    assert rows[2]["p_value"] > 1e-3
