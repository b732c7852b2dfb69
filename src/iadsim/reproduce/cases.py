"""The single-run parts of the reproduction: Table 2, the rigid-body validation, the named
time histories (Figs 8-11) and the moment breakdown (Fig 12)."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from iadsim import io, presets, validation
from iadsim.analysis import rigid_body
from iadsim.analysis.oscillation import oscillation_peaks
from iadsim.analysis.regime import classify_regime
from iadsim.presets.paper_geometry import TABLE2_FITS, table2_comparison, table2_fit_summary
from iadsim.reproduce import figures
from iadsim.reproduce.report import Section
from iadsim.simulate import simulate

#: The paper's named free-flight cases: figure -> (kappa_hat, eta_hat, what it shows).
NAMED_CASES = {
    "fig08": (1000.0, 2.0, "statically stable, dynamically unstable (stiff interface)"),
    "fig09": (3.0, 2.0, "statically and dynamically stable (rate-lag damping)"),
    "fig10": (3.0, 0.05, "statically stable, dynamically unstable (little damping)"),
    "fig11": (0.001, 2.0, "divergent (soft interface)"),
}


@dataclass
class NamedRun:
    figure: str
    kappa_hat: float
    eta_hat: float
    trajectory: object
    regime: object


def table2_section() -> Section:
    comparison = table2_comparison()
    rows = []
    for body in ("aeroshell", "iad"):
        for name, values in comparison[body].items():
            if isinstance(values, dict):
                fitted = "; ".join(values["fitted_by"]) or "not tuned: the prediction"
                rows.append([body, name, f"{values['computed']:.4f}", f"{values['paper']:.4f}",
                             f"{100 * values['relative_difference']:+.2f} %", fitted])
    flow = comparison["flow"]
    *_, prediction = table2_fit_summary(comparison)
    return Section(
        "Table 2: modified Newtonian coefficients (fitted geometries)",
        [f"Modified Newtonian coefficients of the preset geometries at Mach {flow['mach']:g}, "
         f"gamma {flow['gamma']:g} (C_p,max {flow['cp_max']:.4f}), {flow['panels']} panels, "
         "moments about the attachment point C. The paper gives the shapes only in words, so "
         f"{len(TABLE2_FITS)} preset parameters (last column) were fitted to seven of the "
         "eight entries: their agreement is a consistency check of the fit, not a "
         "reproduction (docs/aerodynamics.md, section 5).", prediction,
         _cmq_bound_sentence("aeroshell", comparison["aeroshell"])],
        [(["body", "quantity", "computed", "Table 2", "difference", "fitted to match it"],
          rows)])


def _cmq_bound_sentence(body: str, rows: dict) -> str:
    """Whether Table 2's C_mQ of ``body`` satisfies the Newtonian bound (docs/theory.md D3)."""
    cmq = rows["cmq_per_rad"]["paper"]
    bound = rows["paper_cmq_newtonian_bound_per_rad"]
    name = {"aeroshell": "aeroshell's", "iad": "IAD's"}[body]
    if cmq <= bound:
        return (f"The {name} Table 2 C_mQ = {cmq:.3f} satisfies the Newtonian bound C_mQ <= "
                f"-2 C_m,alpha^2 / C_N,alpha = {bound:.3f} (docs/theory.md D3).")
    return (f"The {name} Table 2 C_mQ = {cmq:.3f} violates the Newtonian bound C_mQ <= "
            f"-2 C_m,alpha^2 / C_N,alpha = {bound:.3f} (docs/theory.md D3): no Newtonian body "
            "with Table 2's slopes can reach it; see docs/aerodynamics.md.")


def validation_section(root: Path) -> tuple[Section, list]:
    table = validation.validation_table()
    rows = [[row.quantity, f"{row.closed_form:.6g}", f"{row.simulated:.6g}",
             f"{100 * row.relative_difference:+.3f} %", f"{100 * row.tolerance:g} % "
             f"({row.tolerance_name})", "pass" if row.passed else "FAIL"] for row in table]
    settings = validation.ValidationSettings()
    scenario = presets.paper_scenario("free-flight", settings.stiff_kappa_hat, 2.0,
                                      settings.cmq)
    case = settings.linear_case(scenario.case)
    locked = scenario.vehicle.locked()
    trajectory = simulate(locked, scenario.environment, case, settings.solver)
    coefficients = rigid_body.locked_coefficients(locked, case.initial.mach)
    ratio = rigid_body.slowly_varying_amplitude_ratio(
        coefficients, trajectory.time_s, trajectory["density_kg_m3"], trajectory["speed_m_s"])
    peaks_t, peaks = oscillation_peaks(trajectory.time_s, trajectory["alpha_deg"])
    start = float(np.abs(peaks[0]) / np.interp(peaks_t[0], trajectory.time_s, ratio))
    path = figures.validation(trajectory, start * ratio,
                              "Rigid-body validation: locked hinge, Mars free flight",
                              root / "validation.png")
    descent = validation.exponential_descent_comparison(settings)
    descent_path = figures.validation_curve(
        descent.trajectory.time_s, descent.simulated_alpha_deg, descent.closed_alpha_deg,
        "Rigid-body validation: constant V, exponential atmosphere",
        root / "validation_descent.png")
    section = Section(
        "Validation (Sec. III.A): rigid-body closed forms",
        ["The locked-hinge vehicle (one rigid body, coefficients transferred from C to the "
         "pair's centre of mass) is compared with the closed forms of docs/theory.md D8, "
         f"starting at alpha = {settings.alpha_deg:g} deg so the linear theory applies."],
        [(["quantity", "closed form", "simulated", "difference", "tolerance", "result"], rows)],
        [(path.relative_to(root).as_posix(), "Simulated alpha(t) of the locked hinge in the "
          "paper's Mars free flight with the slowly-varying closed-form envelope "
          "(q0/q)^(1/4) exp(-1/2 int f1 dt), anchored at the first peak."),
         (descent_path.relative_to(root).as_posix(), "Simulated alpha(t) of the locked hinge "
          "at constant velocity on a straight path 60 deg down through the exponential "
          "atmosphere (alpha at the pair's centre of mass), with Allen's Bessel J0/Y0 "
          "solution from the same initial alpha and alpha'; below, their difference.")])
    return section, table


def named_runs(root: Path) -> list[NamedRun]:
    runs = []
    for figure, (kappa_hat, eta_hat, _) in NAMED_CASES.items():
        scenario = presets.paper_scenario("free-flight", kappa_hat, eta_hat)
        trajectory = simulate(scenario.vehicle, scenario.environment, scenario.case)
        io.write_trajectory(trajectory, root / "data" / f"{figure}.csv")
        regime = classify_regime(trajectory.time_s, trajectory["alpha_deg"],
                                 trajectory.termination)
        runs.append(NamedRun(figure, kappa_hat, eta_hat, trajectory, regime))
    return runs


def time_history_section(root: Path, runs: list[NamedRun]) -> Section:
    figures_out, rows = [], []
    for run in runs:
        what = NAMED_CASES[run.figure][2]
        title = (f"Fig {int(run.figure[3:])}: kappa_hat = {run.kappa_hat:g}, eta_hat = "
                 f"{run.eta_hat:g}, C_mQ = 0")
        figure_title = (f"Fig {int(run.figure[3:])}: $\\hat\\kappa$ = {run.kappa_hat:g}, "
                        f"$\\hat\\eta$ = {run.eta_hat:g}, $C_{{m_Q}}$ = 0")
        path = figures.time_history(run.trajectory, figure_title, root / f"{run.figure}.png")
        figures_out.append((path.relative_to(root).as_posix(), f"{title} — paper: {what}."))
        rows.append([run.figure, f"{run.kappa_hat:g}", f"{run.eta_hat:g}", run.regime.regime,
                     f"{run.regime.start_amplitude_deg:.2f}",
                     f"{run.regime.end_amplitude_deg:.2f}", run.trajectory.termination,
                     f"{run.trajectory.final_time_s:.2f}",
                     f"{np.abs(run.trajectory['delta_theta_deg']).max():.3g}"])
    return Section(
        "Figs 8-11: free-flight time histories",
        ["Aeroshell and IAD angles of attack and the pitch difference for the paper's four "
         "named cases (neutral pitch damping). Amplitudes are the regime measure of "
         "docs/analysis.md."],
        [(["figure", "kappa_hat", "eta_hat", "regime", "start amplitude [deg]",
           "end amplitude [deg]", "stopped by", "final time [s]", "max |dtheta| [deg]"], rows)],
        figures_out)


def moment_section(root: Path, runs: list[NamedRun]) -> Section:
    run = next(r for r in runs if r.figure == "fig11")
    title = "Fig 12: $\\hat\\kappa$ = 0.001, $\\hat\\eta$ = 2, $C_{m_Q}$ = 0"
    figures.moment_breakdown(run.trajectory, title, root / "fig12a.png", root / "fig12b.png")
    trajectory = run.trajectory
    half = trajectory.time_s > trajectory.final_time_s / 2
    mean = {name: float(np.mean(trajectory[name][half])) for name in (
        "moment_aero_cm_nm", "moment_interface_cm_nm", "moment_iad_force_cm_nm",
        "moment_total_cm_nm")}
    return Section(
        "Fig 12: moments about the aeroshell centre of mass",
        ["Mean over the second half of the run [N m]: " + ", ".join(
            f"{k.replace('moment_', '').replace('_cm_nm', '')} {v:+.0f}"
            for k, v in mean.items()) + ". " + moment_sentence(mean, run.regime.regime)],
        [],
        [("fig12a.png", "Fig 12a: components of the moment about the aeroshell CM."),
         ("fig12b.png", "Fig 12b: their total (gravity has no moment about the CM).")])


def moment_sentence(mean: dict, regime: str) -> str:
    """What the mean moments of Fig 12 show, stated from their values and signs."""
    iad = mean["moment_iad_force_cm_nm"]
    others = mean["moment_aero_cm_nm"] + mean["moment_interface_cm_nm"]
    total = mean["moment_total_cm_nm"]
    direction = "up (positive)" if iad > 0 else "down (negative)"
    compare = "outweighs" if abs(iad) > abs(others) else "is outweighed by"
    sign = "positive" if total > 0 else "negative" if total < 0 else "zero"
    return (f"The moment of the IAD force transmitted through C pitches the aeroshell "
            f"{direction} and {compare} the aerodynamic and interface moments together "
            f"({others:+.0f} N m); the mean total is {sign} ({total:+.0f} N m), and the run's "
            f"regime is {regime or 'unclassified'}.")
