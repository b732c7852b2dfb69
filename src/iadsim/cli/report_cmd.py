"""``iadsim report OUT.nc -o DIR``: a sweep dataset as interactive maps in one HTML file."""

from pathlib import Path

import numpy as np

from iadsim.errors import InputError
from iadsim.sweep import dataset as sweep_dataset


def register(commands) -> None:
    parser = commands.add_parser(
        "report", help="interactive maps of a sweep dataset (one self-contained HTML file)",
        description="Write DIR/report.html: every map of the sweep in OUT.nc, hover a cell "
                    "for its values, click it for its decimated alpha(t) and Delta theta(t). "
                    "Opens offline (Plotly embedded).  PNG maps of a kappa_hat x eta_hat "
                    "sweep beside it and, for a 3-D sweep, the alpha-beta rosette and "
                    "alpha_T(t) of one case per regime (simulated again).")
    parser.add_argument("dataset", type=Path, help="sweep dataset (.nc) from 'iadsim sweep'")
    parser.add_argument("-o", "--output", type=Path, default=None,
                        help="output folder (default: DATASET without .nc, plus '-report')")
    parser.set_defaults(handler=run)


def run(args) -> int:
    from iadsim.explorer import write_dataset_report  # in the handler: see iadsim.cli

    if args.dataset.suffix != ".nc":
        raise InputError("dataset", "end in .nc (NetCDF)", str(args.dataset))
    if not args.dataset.is_file():
        raise InputError("dataset", "be an existing file", str(args.dataset))
    output = args.output or args.dataset.with_name(args.dataset.stem + "-report")
    path = write_dataset_report(args.dataset, output)
    print(f"report: {path} ({path.stat().st_size / 1e6:.1f} MB)")
    for figure in static_maps(args.dataset, output) + three_d_cases(args.dataset, output):
        print(f"figure: {figure}")
    return 0


def three_d_cases(dataset_path: Path, output: Path) -> list[Path]:
    """PNG rosette and alpha_T(t) of a few representative cases of a 3-D sweep, simulated
    again (:func:`iadsim.reproduce.report3d.case_figures`); nothing for a planar sweep."""
    from iadsim.reproduce import report3d  # imports JAX: see iadsim.cli

    return report3d.case_figures(sweep_dataset.read(dataset_path), output)


def static_maps(dataset_path: Path, output: Path) -> list[Path]:
    """PNG maps (decay constant and regime, as the reproduction's Figs 6-7) of a sweep over
    exactly interface.kappa_hat x interface.eta_hat; nothing for other sweeps."""
    from iadsim.reproduce import figures  # imports JAX: see iadsim.cli

    dataset = sweep_dataset.read(dataset_path)
    rows, columns = "interface.eta_hat", "interface.kappa_hat"
    if {rows, columns} - set(dataset.dims) or len(dataset["linear_decay_per_s"].dims) != 2:
        return []

    def grid(name):
        return np.asarray(dataset[name].transpose(rows, columns).values)

    kappa, eta = dataset[columns].values, dataset[rows].values
    out = []
    if "regime" in dataset:  # not in a --linear-only sweep
        regimes = grid("regime").astype(object)
        regimes[grid("status") != "success"] = "failed"
        out.append(figures.regime_maps(kappa, eta, {dataset.attrs.get("title", ""): regimes},
                                       output / "regimes.png"))
    if "b_long_per_s" in dataset:
        out.append(figures.decay_maps(kappa, eta, grid("b_long_per_s"),
                                      grid("fit_accepted").astype(bool),
                                      grid("linear_decay_per_s"), output / "decay.png"))
    out += _limit_cycle_maps(dataset, kappa, eta, grid, output)
    return out


def _limit_cycle_maps(dataset, kappa, eta, grid, output: Path) -> list[Path]:
    """limit-cycle.png: the predicted settled amplitude (constant velocity, a C_mQ(alpha))
    beside the sweep's simulated one, whichever of the two exist."""
    from iadsim.design import figures as design_figures
    from iadsim.design.limit_cycle_map import predicted_for_sweep

    panels = {}
    predicted = predicted_for_sweep(dataset)
    if predicted is not None:
        panels["predicted (describing function, no integration)"] = (
            kappa, eta, predicted.settled_amplitude_deg)
    if "limit_cycle_amplitude_deg" in dataset and np.isfinite(
            grid("limit_cycle_amplitude_deg")).any():
        panels["simulated (limit-cycle regime)"] = (kappa, eta,
                                                    grid("limit_cycle_amplitude_deg"))
    if not panels:
        return []
    missing = {"simulated (limit-cycle regime)": "another regime (or failed)"}
    return [design_figures.save_amplitude_maps(output / "limit-cycle.png", panels,
                                               dataset.attrs.get("title", ""), missing)]
