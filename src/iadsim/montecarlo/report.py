"""Figures and the report of a Monte Carlo dataset: ``DIR/report.md`` and a self-contained
``DIR/report.html`` (figures embedded), built with the reproduction report's writer
(:mod:`iadsim.reproduce.report`).

Figures (each function draws on the ``ax`` it is given and returns it):

- :func:`histograms` -- one histogram per dispersed input (what was sampled) and of the
  peak |alpha|;
- :func:`cdf` -- the empirical CDF of the peak |alpha| with P50/P90/P99 marked;
- :func:`driver_scatter` -- the two leading drivers (:func:`.sensitivity.ranking`), each
  run coloured by its regime;
- :func:`sobol_bars` -- S1 and ST with their intervals (Saltelli designs).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from iadsim.montecarlo import sensitivity, statistics
from iadsim.plotting import REGIME_STYLE
from iadsim.reproduce.report import Section, write


def _values(dataset, name):
    values = np.asarray(dataset[name].values)
    return values.astype(float) if values.dtype.kind in "fiu" else values.astype(str)


def histogram(ax, dataset, name: str, bins: int = 30):
    """Histogram of one per-run variable (numbers) or bar counts (names)."""
    values = _values(dataset, name)
    units = dataset[name].attrs.get("units", "")
    if values.dtype.kind == "f":
        finite = values[np.isfinite(values)]
        log = bool(finite.size) and finite.min() > 0 and finite.max() / finite.min() > 50
        edges = np.geomspace(finite.min(), finite.max(), bins + 1) if log else bins
        ax.hist(finite, bins=edges, color="#4a7bb7", edgecolor="white")
        if log:
            ax.set_xscale("log")
    else:
        names, counts = np.unique(values, return_counts=True)
        ax.bar(names, counts, color="#4a7bb7")
    ax.set_xlabel(f"{name} [{units}]" if units else name)
    ax.set_ylabel("runs")
    return ax


def cdf(ax, dataset, name: str = "max_abs_alpha_deg", summary: dict | None = None):
    """Empirical CDF of ``name`` over the finished runs, the percentiles marked."""
    values = np.sort(_values(dataset, name)[np.asarray(dataset["status"].values) == "success"])
    values = values[np.isfinite(values)]
    ax.step(values, np.arange(1, values.size + 1) / max(values.size, 1), where="post",
            color="#333333")
    for row in (summary or {}).get("percentiles", {}).get(name, []):
        ax.axvline(row["value"], color="#b2413a", lw=0.8, ls="--")
        ax.axvspan(row["low"], row["high"], color="#b2413a", alpha=0.15)
        ax.text(row["value"], 0.02, f" P{row['percentile']:g}", color="#b2413a",
                rotation=90, va="bottom", fontsize=8)
    ax.set_xlabel(f"{name} [deg]")
    ax.set_ylabel("fraction of runs")
    ax.set_ylim(0, 1.02)
    return ax


def driver_scatter(ax, dataset, drivers: list):
    """Runs over the two leading drivers, coloured by regime."""
    outcome = statistics.outcomes(dataset)
    if len(drivers) < 2:
        x = _values(dataset, drivers[0])
        peak = statistics.percentile_outputs(dataset)[0]
        y = _values(dataset, peak)
        labels = (drivers[0], peak)
    else:
        x, y = _values(dataset, drivers[0]), _values(dataset, drivers[1])
        labels = tuple(drivers[:2])
    for regime, (label, colour) in REGIME_STYLE.items():
        chosen = outcome == regime
        if chosen.any():
            ax.scatter(x[chosen], y[chosen], s=8, color=colour, label=f"{label} "
                       f"({int(chosen.sum())})", edgecolors="none")
    for axis, values in (("x", x), ("y", y)):
        if values.dtype.kind == "f":
            finite = values[np.isfinite(values)]
            if finite.size and finite.min() > 0 and finite.max() / finite.min() > 50:
                getattr(ax, f"set_{axis}scale")("log")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.legend(fontsize=7, loc="best")
    return ax


def sobol_bars(ax, sobol: dict, output: str):
    """S1 and ST of each input with their intervals."""
    names = sobol["names"]
    index = np.arange(len(names))
    ax.bar(index - 0.2, sobol["S1"], 0.4, yerr=sobol["S1_conf"], label="first order S1",
           color="#4a7bb7", capsize=3)
    ax.bar(index + 0.2, sobol["ST"], 0.4, yerr=sobol["ST_conf"], label="total order ST",
           color="#e0a030", capsize=3)
    ax.set_xticks(index, names, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel(f"Sobol' index of {output}")
    ax.axhline(0, color="black", lw=0.6)
    ax.legend(fontsize=8)
    return ax


def _save(figure, path: Path) -> Path:
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def write_figures(dataset, directory: Path, summary: dict) -> list[tuple[str, str]]:
    """The figures as PNG files in ``directory``: [(file name, caption), ...]."""
    directory.mkdir(parents=True, exist_ok=True)
    inputs = [p.strip() for p in str(dataset.attrs["dispersed_paths"]).split(",")]
    peak, final = statistics.percentile_outputs(dataset)
    angle = "alpha_T" if peak != statistics.PERCENTILE_OUTPUTS[0] else "|alpha|"
    shown = inputs + [peak, final]
    columns = min(3, len(shown))
    rows = -(-len(shown) // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.2 * rows),
                                squeeze=False)
    for ax, name in zip(axes.flat, shown, strict=False):
        histogram(ax, dataset, name)
    for ax in list(axes.flat)[len(shown):]:
        ax.set_visible(False)
    out = [(_save(figure, directory / "histograms.png").name,
            f"Histograms of the sampled inputs and of the peak and final {angle}")]
    figure, ax = plt.subplots(figsize=(6, 4))
    cdf(ax, dataset, peak, summary)
    out.append((_save(figure, directory / "cdf_peak_alpha.png").name,
                f"Empirical CDF of the peak {angle} with P50/P90/P99 and their bootstrap "
                "intervals"))
    drivers = sensitivity.leading_drivers(dataset)
    figure, ax = plt.subplots(figsize=(6, 4.5))
    driver_scatter(ax, dataset, drivers)
    out.append((_save(figure, directory / "drivers.png").name,
                f"Runs over the leading drivers ({', '.join(drivers[:2])}) coloured by "
                "regime"))
    for output in sensitivity.OUTPUTS:
        sobol = sensitivity.dataset_sobol(dataset, output)
        if sobol is None or "reason" in sobol:
            continue
        figure, ax = plt.subplots(figsize=(max(5, 1.3 * len(inputs) + 2), 4))
        sobol_bars(ax, sobol, output)
        out.append((_save(figure, directory / f"sobol_{output}.png").name,
                    f"Sobol' first- and total-order indices of {output} (95 % intervals)"))
    return out


def _fmt(value, digits: int = 4) -> str:
    return "" if value is None or (isinstance(value, float) and not np.isfinite(value)) \
        else f"{value:.{digits}g}"


def sections(dataset, summary: dict, figures: list) -> list:
    """The report's sections (:class:`iadsim.reproduce.report.Section`)."""
    spec = json.loads(dataset.attrs["montecarlo_json"])["montecarlo"]
    inputs = Section("Dispersions", [
        f"{dataset.attrs['runs']} runs of the {dataset.attrs.get('case', '')} case, sampler "
        f"{dataset.attrs['sampler']}, seed {dataset.attrs['seed']}"
        + (f"; {dataset.attrs['stop_rule']}" if dataset.attrs.get("stop_rule") else "") + "."])
    inputs.tables.append((["path", "distribution", "sampled mean", "sampled min",
                           "sampled max"], [
        [d["path"], dataset[d["path"]].attrs.get("distribution", d["distribution"]),
         *(_stats(dataset[d["path"]].values))] for d in spec["dispersion"]]))
    if spec.get("correlation"):
        inputs.tables.append((["paths", "target rank correlation"], [
            [", ".join(c["paths"]), _fmt(c["rank"])] for c in spec["correlation"]]))
    level = f"{100 * summary['confidence']:g} %"
    outcomes = Section("Outcomes", [f"Probability of each outcome with its {level} "
                                    f"{summary['interval']} interval."])
    outcomes.tables.append((["outcome", "runs", "P", "low", "high"], [
        [row["outcome"], f"{row['count']} of {row['runs']}", _fmt(row["p"]), _fmt(row["low"]),
         _fmt(row["high"])] for row in summary["probabilities"]]))
    for name, rows in summary["percentiles"].items():
        outcomes.tables.append(([f"{name} [deg]", "value", f"{level} bootstrap low", "high"],
                                [[f"P{row['percentile']:g}", _fmt(row["value"]),
                                  _fmt(row["low"]), _fmt(row["high"])] for row in rows]))
    drivers = Section("Sensitivity", ["Inputs ranked by their effect on the peak |alpha| "
                                      "(Sobol' total index for a Saltelli design, else "
                                      "|Spearman rank correlation|)."])
    for output in sensitivity.OUTPUTS:
        rows = sensitivity.ranking(dataset, output)
        drivers.tables.append(([f"rank ({output})", "path", "measure", "value", "low", "high",
                                "S1 / p-value"], [
            [str(row["rank"]), row["path"], row["measure"], _fmt(row["value"]),
             _fmt(row["low"]), _fmt(row["high"]),
             _fmt(row.get("s1", row.get("p_value")))] for row in rows]))
        sobol = sensitivity.dataset_sobol(dataset, output)
        if sobol is not None and "reason" in sobol:
            drivers.paragraphs.append(f"Sobol' indices of {output} not computed: "
                                      f"{sobol['reason']}.")
    figures_section = Section("Figures", figures=figures)
    spec_section = Section("Spec", [dataset.attrs["montecarlo_toml"]])
    return [inputs, outcomes, drivers, figures_section, spec_section]


def _stats(values) -> list[str]:
    values = np.asarray(values)
    if values.dtype.kind not in "fiu":
        names, counts = np.unique(values.astype(str), return_counts=True)
        return [", ".join(f"{n}: {c}" for n, c in zip(names, counts, strict=True)), "", ""]
    return [_fmt(float(np.mean(values))), _fmt(float(np.min(values))),
            _fmt(float(np.max(values)))]


def write_report(dataset, directory: Path | str, summary: dict | None = None):
    """Figures, ``report.md`` and ``report.html`` in ``directory``; returns (md, html)."""
    directory = Path(directory)
    summary = statistics.summarise(dataset) if summary is None else summary
    figures = write_figures(dataset, directory, summary)
    return write(directory, dataset.attrs.get("title", "iadsim Monte Carlo"),
                 sections(dataset, summary, figures))


__all__ = ["cdf", "driver_scatter", "histogram", "sections", "sobol_bars", "write_figures",
           "write_report"]
