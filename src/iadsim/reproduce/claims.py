"""The paper's qualitative claims, each checked against the computed maps and runs.

Every check states its measured evidence and its rule for "reproduced"; a claim that does
not hold is reported as such, with what was found instead.
"""

from dataclasses import dataclass

import numpy as np

#: Thresholds of the rules below (fractions of map cells).
MAJORITY = 0.9  # "a region is X": at least this fraction of its cells are X
NEGLIGIBLE = 0.02  # "no effect": at most this fraction of cells change
HIGH_KAPPA_HAT = 100.0
LOW_KAPPA_HAT = 0.01


@dataclass(frozen=True)
class Claim:
    statement: str
    source: str
    evidence: str
    reproduced: bool

    def row(self) -> list[str]:
        return [self.statement, self.source, self.evidence,
                "reproduced" if self.reproduced else "not reproduced"]


@dataclass
class Maps:
    """Map data on a common (eta_hat, kappa_hat) grid: arrays are (n_eta, n_kappa)."""

    kappa_hat: np.ndarray
    eta_hat: np.ndarray
    cv_fit_b: np.ndarray
    cv_accepted: np.ndarray
    cv_linear_b: np.ndarray
    cv_max_abs_alpha_deg: np.ndarray
    ff_regime: dict  # cmq setting -> array of regime names
    ff_regime_no_gravity: np.ndarray


def _fraction(mask, within) -> tuple[int, int, float]:
    count, total = int(np.sum(mask & within)), int(np.sum(within))
    return count, total, (count / total if total else float("nan"))


def _columns(maps: Maps, predicate):
    return np.broadcast_to(predicate(maps.kappa_hat)[None, :], maps.cv_fit_b.shape)


def stiff_constant_velocity(maps: Maps) -> Claim:
    high = _columns(maps, lambda k: k >= HIGH_KAPPA_HAT) & maps.cv_accepted
    count, total, share = _fraction(maps.cv_fit_b > 0, high)
    return Claim("Highly stiff interfaces are statically stable but dynamically unstable "
                 "(B > 0) at constant velocity", "Abstract; Sec. III.B, Fig 6",
                 f"{count} of {total} accepted cells with kappa_hat >= {HIGH_KAPPA_HAT:g} have "
                 f"B > 0 ({100 * share:.0f} %); B there spans "
                 f"{np.nanmin(np.where(high, maps.cv_fit_b, np.nan)):+.3g} to "
                 f"{np.nanmax(np.where(high, maps.cv_fit_b, np.nan)):+.3g} 1/s",
                 bool(total and share >= MAJORITY))


def stiff_free_flight(maps: Maps) -> Claim:
    regimes = maps.ff_regime["neutral"]
    high = _columns(maps, lambda k: k >= HIGH_KAPPA_HAT)
    count, total, share = _fraction(regimes == "dynamically-unstable", high)
    return Claim("Highly stiff interfaces are statically stable, dynamically unstable in free "
                 "flight (the rigid-body behaviour)", "Abstract; Sec. III.C, Fig 7a",
                 f"{count} of {total} free-flight cells with kappa_hat >= {HIGH_KAPPA_HAT:g} "
                 f"are dynamically unstable ({100 * share:.0f} %)",
                 bool(total and share >= MAJORITY))


def moderate_stable(maps: Maps, runs) -> Claim:
    fig9 = next(r for r in runs if r.figure == "fig09")
    regimes = maps.ff_regime["neutral"]
    stable_ff = int(np.sum(regimes == "stable"))
    stable_cv = int(np.sum((maps.cv_fit_b < 0) & maps.cv_accepted))
    lag = float(np.abs(fig9.trajectory["delta_theta_deg"]).max())
    ok = fig9.regime.regime == "stable" and stable_ff > 0 and stable_cv > 0 and lag > 0.05
    return Claim("Moderately stiff interfaces are statically and dynamically stable through "
                 "the damping of the pitch-rate lag", "Abstract; Sec. III.D, Fig 9",
                 f"kappa_hat 3, eta_hat 2: {fig9.regime.regime}, amplitude "
                 f"{fig9.regime.start_amplitude_deg:.2f} -> {fig9.regime.end_amplitude_deg:.2f}"
                 f" deg, max |dtheta| {lag:.2f} deg; {stable_cv} constant-velocity cells with "
                 f"B < 0; {stable_ff} stable free-flight cells", ok)


def low_damping_destabilises(runs) -> Claim:
    fig10 = next(r for r in runs if r.figure == "fig10")
    return Claim("At moderate stiffness, removing interface damping brings back the dynamic "
                 "instability", "Sec. III.D, Fig 10",
                 f"kappa_hat 3, eta_hat 0.05: {fig10.regime.regime}, amplitude "
                 f"{fig10.regime.start_amplitude_deg:.2f} -> "
                 f"{fig10.regime.end_amplitude_deg:.2f} deg",
                 fig10.regime.regime == "dynamically-unstable")


def soft_diverges_in_free_flight_only(maps: Maps) -> Claim:
    regimes = maps.ff_regime["neutral"]
    low = _columns(maps, lambda k: k <= LOW_KAPPA_HAT)
    count, total, share = _fraction(regimes == "divergent", low)
    cv_max = float(np.nanmax(maps.cv_max_abs_alpha_deg))
    ok = bool(total and count > 0 and cv_max < 30.0)
    return Claim("Low stiffness and damping diverge in free flight, but not at constant "
                 "velocity", "Abstract; Sec. III.C-D, Fig 11",
                 f"{count} of {total} free-flight cells with kappa_hat <= {LOW_KAPPA_HAT:g} "
                 f"diverge ({100 * share:.0f} %); the largest |alpha| anywhere in the "
                 f"constant-velocity map is {cv_max:.1f} deg", ok)


def stable_cmq_removes_instability(maps: Maps) -> Claim:
    """The region meant is the stiff one (kappa_hat >= 1) of Fig 7a; cells next to the
    divergent region are counted separately."""
    stiff = _columns(maps, lambda k: k >= 1.0)
    region = (maps.ff_regime["neutral"] == "dynamically-unstable") & stiff
    remaining = int(np.sum(region & (maps.ff_regime["stable"] == "dynamically-unstable")))
    elsewhere = int(np.sum(~stiff & (maps.ff_regime["stable"] == "dynamically-unstable")))
    return Claim("Stable pitch damping removes the dynamically unstable region (stiff "
                 "interfaces)", "Sec. III.C, Fig 7b",
                 f"of the {int(region.sum())} dynamically unstable cells with kappa_hat >= 1 "
                 f"at C_mQ = 0, {remaining} stay dynamically unstable with stable C_mQ; "
                 f"{elsewhere} dynamically unstable cells with kappa_hat < 1 (beside the "
                 "divergent region) with stable C_mQ",
                 bool(region.sum()) and remaining <= NEGLIGIBLE * int(region.sum()))


def _boundary(regimes, kappa_hat) -> np.ndarray:
    """Per eta row: smallest kappa_hat above which every cell is dynamically unstable."""
    out = np.full(regimes.shape[0], np.nan)
    for row, values in enumerate(regimes):
        unstable = values == "dynamically-unstable"
        for j in range(len(kappa_hat)):
            if unstable[j:].all():
                out[row] = kappa_hat[j]
                break
    return out


def unstable_cmq_lowers_boundary(maps: Maps) -> Claim:
    neutral = _boundary(maps.ff_regime["neutral"], maps.kappa_hat)
    unstable = _boundary(maps.ff_regime["unstable"], maps.kappa_hat)
    both = np.isfinite(neutral) & np.isfinite(unstable)
    lower = int(np.sum(unstable[both] < neutral[both]))
    higher = int(np.sum(unstable[both] > neutral[both]))
    count_n = int(np.sum(maps.ff_regime["neutral"] == "dynamically-unstable"))
    count_u = int(np.sum(maps.ff_regime["unstable"] == "dynamically-unstable"))
    median = (f"; median boundary kappa_hat {np.median(neutral[both]):.3g} -> "
              f"{np.median(unstable[both]):.3g}") if both.any() else ""
    return Claim("Unstable pitch damping lowers the boundary between the stable and the "
                 "dynamically unstable regions", "Sec. III.C, Fig 7c",
                 f"boundary lower in {lower}, higher in {higher} of {int(both.sum())} eta_hat "
                 f"rows{median}; dynamically unstable cells {count_n} -> {count_u}",
                 bool(both.any() and lower > 0 and higher == 0 and count_u >= count_n))


def divergence_boundary_unchanged(maps: Maps) -> Claim:
    base = maps.ff_regime["neutral"] == "divergent"
    changed = {name: int(np.sum((maps.ff_regime[name] == "divergent") != base))
               for name in ("stable", "unstable")}
    return Claim("Pitch damping does not move the boundary of the divergent region",
                 "Sec. III.C, Figs 7b-c",
                 f"cells whose divergent / not-divergent verdict changes: {changed['stable']} "
                 f"(stable C_mQ), {changed['unstable']} (unstable C_mQ) of {base.size}",
                 max(changed.values()) <= NEGLIGIBLE * base.size)


def gravity_negligible(maps: Maps) -> Claim:
    changed = int(np.sum(maps.ff_regime["neutral"] != maps.ff_regime_no_gravity))
    total = maps.ff_regime_no_gravity.size
    return Claim("The effect of gravity on the stability regimes is negligible",
                 "Abstract; Sec. III.C",
                 f"{changed} of {total} free-flight cells change regime when gravity is "
                 "switched off", changed <= NEGLIGIBLE * total)


def validation_identical(table) -> Claim:
    worst = max(abs(row.relative_difference) / row.tolerance for row in table)
    passed = sum(row.passed for row in table)
    return Claim("The simulation at arbitrarily high stiffness matches the rigid-body closed "
                 "form", "Sec. III.A",
                 f"{passed} of {len(table)} comparisons within tolerance; worst difference "
                 f"{worst:.2f} x its tolerance", passed == len(table))


def stiff_bodies_move_together(runs) -> Claim:
    fig8 = next(r for r in runs if r.figure == "fig08")
    lag = float(np.abs(fig8.trajectory["delta_theta_deg"]).max())
    gap = float(np.abs(fig8.trajectory["alpha_deg"] - fig8.trajectory["alpha_iad_deg"]).max())
    return Claim("At kappa_hat = 1000 the aeroshell and IAD angles of attack are the same "
                 "and Delta theta stays at zero", "Fig 8 caption",
                 f"max |dtheta| {lag:.2g} deg, max |alpha - alpha'| {gap:.2g} deg",
                 lag < 0.01 and gap < 0.01)


def evaluate(maps: Maps, runs, validation_table) -> list[Claim]:
    return [
        stiff_constant_velocity(maps),
        stiff_free_flight(maps),
        stiff_bodies_move_together(runs),
        moderate_stable(maps, runs),
        low_damping_destabilises(runs),
        soft_diverges_in_free_flight_only(maps),
        stable_cmq_removes_instability(maps),
        unstable_cmq_lowers_boundary(maps),
        divergence_boundary_unchanged(maps),
        gravity_negligible(maps),
        validation_identical(validation_table),
    ]
