"""The paper's qualitative claims, each checked against the computed maps and runs.

Every claim is a measurement, a rule with named thresholds (the constants below) and a
minimum count of valid cells.  It has one of three verdicts:

- ``reproduced``: the rule holds even if every failed cell the claim needs disagreed;
- ``not reproduced``: the rule fails even if every failed cell the claim needs agreed;
- ``undetermined``: fewer valid cells (or runs) than the minimum, or the failed cells
  decide the outcome.

A cell is *valid* when its run succeeded (and, for the constant-velocity B, its eq-28 fit
was accepted).  Failed cells are never counted as agreement: a claim's measurement is
bounded with them counted both ways, and only a verdict that holds at both bounds is given.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from iadsim.reproduce.verdicts import (  # noqa: F401 -- the verdicts are claims' too
    NOT_REPRODUCED,
    REPRODUCED,
    UNDETERMINED,
    VERDICTS,
    Count,
    Test,
    at_least,
    changes_at_most,
    judge,
    none_of,
    share_at_least,
    single,
)

#: Regime name of a cell whose solver failed (:func:`iadsim.reproduce.maps.as_maps`).
FAILED = "failed"

#: "a region is X": at least this fraction of its valid cells are X.
MAJORITY = 0.9
#: "no effect": at most this fraction of the cells change.
NEGLIGIBLE = 0.02
#: The stiff region of Figs 6-7a (kappa_hat at or above).
HIGH_KAPPA_HAT = 100.0
#: The soft region of Fig 7a / Fig 11 (kappa_hat at or below).
LOW_KAPPA_HAT = 0.01
#: The stiff part of Fig 7a that stable C_mQ stabilises (kappa_hat at or above).
STIFF_KAPPA_HAT = 1.0
#: The moderately stiff region of the abstract (kappa_hat from, to): between the soft and
#: the stiff regions, a decade inside each (10 LOW_KAPPA_HAT, HIGH_KAPPA_HAT / 10).
MODERATE_KAPPA_HAT = (0.1, 10.0)
#: "through the damping": the rows of the moderate region that are damped (eta_hat at or
#: above).  eta_hat is a damping ratio (paper eq 26): 1 is critical damping; Fig 9 is at 2.
DAMPED_ETA_HAT = 1.0
#: The stiffness that Figs 9-10 hold constant while the damping is removed (kappa_hat from,
#: to): the decade that holds their kappa_hat = 3.
FIG10_KAPPA_HAT = (1.0, 10.0)
#: "the damping reduced significantly": the lowest rows (eta_hat at or below), within a
#: factor 2 of Fig 10's eta_hat = 0.05, the map's lowest, and 20 times below Fig 9's.
UNDAMPED_ETA_HAT = 0.1
#: Fewest valid cells (or eta_hat rows) a map measurement needs.
MIN_VALID_CELLS = 3
#: "the pitch-rate lag damps the motion": Fig 9's largest |Delta theta| exceeds this [deg].
MIN_RATE_LAG_DEG = 0.05
#: "does not diverge at constant velocity": |alpha| stays below this [deg] (the free-flight
#: case's divergence stop, docs/theory.md D7 / presets).
DIVERGENCE_ALPHA_DEG = 30.0
#: "the two bodies move together": |Delta theta| and |alpha - alpha'| stay below this [deg].
TOGETHER_DEG = 0.01


@dataclass(frozen=True)
class Claim:
    """One claim's outcome: what was measured and why the verdict is what it is."""

    name: str
    statement: str
    source: str
    evidence: str
    verdict: str
    reason: str

    def row(self) -> list[str]:
        return [self.statement, self.source, self.evidence, self.verdict, self.reason]

    @property
    def reproduced(self) -> bool:
        return self.verdict == REPRODUCED


@dataclass
class Maps:
    """Map data on a common (eta_hat, kappa_hat) grid: arrays are (n_eta, n_kappa).

    ``ff_regime`` and ``ff_regime_no_gravity`` hold regime names, ``"failed"`` where the
    solver failed; ``cv_status`` the constant-velocity solver status per cell.
    """

    kappa_hat: np.ndarray
    eta_hat: np.ndarray
    cv_fit_b: np.ndarray
    cv_accepted: np.ndarray
    cv_linear_b: np.ndarray
    cv_max_abs_alpha_deg: np.ndarray
    ff_regime: dict  # cmq setting -> array of regime names
    ff_regime_no_gravity: np.ndarray
    cv_status: np.ndarray | None = None

    def cv_failed(self) -> np.ndarray:
        if self.cv_status is None:
            return np.zeros(self.cv_fit_b.shape, dtype=bool)
        return np.asarray(self.cv_status) != "success"


def _claim(name, statement, source, evidence, tests, counts) -> Claim:
    verdict, reason = judge(tests, counts)
    return Claim(name, statement, source, evidence, verdict, reason)


# ----------------------------------------------------------------------------- helpers


def _columns(maps: Maps, predicate) -> np.ndarray:
    return np.broadcast_to(predicate(np.asarray(maps.kappa_hat))[None, :],
                           np.shape(maps.cv_fit_b))


def _cells(maps: Maps, kappa_range, eta_predicate) -> np.ndarray:
    """Cells with kappa_hat in ``kappa_range`` (both ends included) whose eta_hat satisfies
    ``eta_predicate``."""
    kappa, eta = np.asarray(maps.kappa_hat), np.asarray(maps.eta_hat)
    columns = (kappa >= kappa_range[0]) & (kappa <= kappa_range[1])
    return eta_predicate(eta)[:, None] & columns[None, :]


def _valid_regime(regimes) -> np.ndarray:
    regimes = np.asarray(regimes)
    return (regimes != FAILED) & (regimes != "")


def _percent(count, total) -> str:
    return f"{100 * count / total:.0f} %" if total else "no cells"


def _range(values) -> str:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return f"{values.min():+.3g} to {values.max():+.3g} 1/s" if values.size else "none"


def _run(runs, figure):
    return next(r for r in runs if r.figure == figure)


def _run_known(run) -> bool:
    return bool(run.trajectory.ok) and run.regime is not None and bool(run.regime.regime)


# ----------------------------------------------------------------------------- the claims


def stiff_constant_velocity(maps: Maps) -> Claim:
    high = _columns(maps, lambda k: k >= HIGH_KAPPA_HAT)
    failed = maps.cv_failed() & high
    valid = high & ~maps.cv_failed() & np.asarray(maps.cv_accepted, dtype=bool)
    unaccepted = int(np.sum(high & ~maps.cv_failed())) - int(valid.sum())
    agree = int(np.sum(valid & (np.asarray(maps.cv_fit_b) > 0)))
    n_valid, n_failed = int(valid.sum()), int(failed.sum())
    return _claim(
        "stiff_constant_velocity",
        "Highly stiff interfaces are statically stable but dynamically unstable (B > 0) at "
        "constant velocity", "Abstract; Sec. III.B, Fig 6",
        f"{agree} of {n_valid} accepted cells with kappa_hat >= {HIGH_KAPPA_HAT:g} have B > 0 "
        f"({_percent(agree, n_valid)}); B there spans "
        f"{_range(np.asarray(maps.cv_fit_b)[valid])}; {unaccepted} fits rejected, "
        f"{n_failed} solver failures",
        [share_at_least(f"B > 0 in at least {100 * MAJORITY:g} % of the cells", agree,
                        n_valid, n_failed, MAJORITY)],
        [Count(f"accepted cells with kappa_hat >= {HIGH_KAPPA_HAT:g}", n_valid, n_failed,
               MIN_VALID_CELLS)])


def stiff_free_flight(maps: Maps) -> Claim:
    regimes = np.asarray(maps.ff_regime["neutral"])
    high = _columns(maps, lambda k: k >= HIGH_KAPPA_HAT)
    valid = high & _valid_regime(regimes)
    n_valid, n_failed = int(valid.sum()), int(np.sum(high & ~_valid_regime(regimes)))
    agree = int(np.sum(valid & (regimes == "dynamically-unstable")))
    return _claim(
        "stiff_free_flight",
        "Highly stiff interfaces are statically stable, dynamically unstable in free flight "
        "(the rigid-body behaviour)", "Abstract; Sec. III.C, Fig 7a",
        f"{agree} of {n_valid} free-flight cells with kappa_hat >= {HIGH_KAPPA_HAT:g} are "
        f"dynamically unstable ({_percent(agree, n_valid)}); {n_failed} failed",
        [share_at_least(f"dynamically unstable in at least {100 * MAJORITY:g} % of the cells",
                        agree, n_valid, n_failed, MAJORITY)],
        [Count(f"free-flight cells with kappa_hat >= {HIGH_KAPPA_HAT:g}", n_valid, n_failed,
               MIN_VALID_CELLS)])


def stiff_bodies_move_together(runs) -> Claim:
    fig8 = _run(runs, "fig08")
    known = bool(fig8.trajectory.ok)
    lag = gap = float("nan")
    if known:
        lag = float(np.abs(fig8.trajectory["delta_theta_deg"]).max())
        gap = float(np.abs(fig8.trajectory["alpha_deg"] - fig8.trajectory["alpha_iad_deg"])
                    .max())
    return _claim(
        "stiff_bodies_move_together",
        "At kappa_hat = 1000 the aeroshell and IAD angles of attack are the same and Delta "
        "theta stays at zero", "Fig 8 caption",
        f"max |dtheta| {lag:.2g} deg, max |alpha - alpha'| {gap:.2g} deg"
        + ("" if known else f" (run failed: {fig8.trajectory.message})"),
        [single(f"max |dtheta| < {TOGETHER_DEG:g} deg", lag < TOGETHER_DEG, known),
         single(f"max |alpha - alpha'| < {TOGETHER_DEG:g} deg", gap < TOGETHER_DEG, known)],
        [Count("Fig 8 run", int(known), int(not known), 1)])


def moderate_stable(maps: Maps, runs) -> Claim:
    """The Fig 9 run, and the damped moderate region (:data:`MODERATE_KAPPA_HAT`, eta_hat
    >= :data:`DAMPED_ETA_HAT`) stable in both maps: B < 0 at constant velocity (accepted
    fits) and the "stable" regime in free flight, each in :data:`MAJORITY` of its cells."""
    fig9 = _run(runs, "fig09")
    known = _run_known(fig9)
    lo, hi = MODERATE_KAPPA_HAT
    where = f"{lo:g} <= kappa_hat <= {hi:g}, eta_hat >= {DAMPED_ETA_HAT:g}"
    region = _cells(maps, MODERATE_KAPPA_HAT, lambda eta: eta >= DAMPED_ETA_HAT)
    regimes = np.asarray(maps.ff_regime["neutral"])
    ff_valid = region & _valid_regime(regimes)
    n_ff, ff_failed = int(ff_valid.sum()), int(np.sum(region & ~_valid_regime(regimes)))
    stable_ff = int(np.sum(ff_valid & (regimes == "stable")))
    cv_valid = region & ~maps.cv_failed() & np.asarray(maps.cv_accepted, dtype=bool)
    n_cv, cv_failed = int(cv_valid.sum()), int(np.sum(region & maps.cv_failed()))
    unaccepted = int(np.sum(region & ~maps.cv_failed())) - n_cv
    stable_cv = int(np.sum(cv_valid & (np.asarray(maps.cv_fit_b) < 0)))
    lag = float(np.abs(fig9.trajectory["delta_theta_deg"]).max()) if fig9.trajectory.ok \
        else float("nan")
    regime = fig9.regime.regime if known else "failed"
    amplitude = (f", amplitude {fig9.regime.start_amplitude_deg:.2f} -> "
                 f"{fig9.regime.end_amplitude_deg:.2f} deg" if known else "")
    return _claim(
        "moderate_stable",
        "Moderately stiff interfaces are statically and dynamically stable through the "
        "damping of the pitch-rate lag", "Abstract; Sec. III.D, Fig 9",
        f"kappa_hat 3, eta_hat 2: {regime}{amplitude}, max |dtheta| {lag:.2f} deg; with "
        f"{where}: {stable_cv} of {n_cv} accepted constant-velocity cells have B < 0 "
        f"({_percent(stable_cv, n_cv)}; {unaccepted} fits rejected, {cv_failed} solver "
        f"failures), {stable_ff} of {n_ff} free-flight cells are stable "
        f"({_percent(stable_ff, n_ff)}; {ff_failed} failed)",
        [single("Fig 9 is stable", regime == "stable", known),
         single(f"Fig 9's max |dtheta| > {MIN_RATE_LAG_DEG:g} deg", lag > MIN_RATE_LAG_DEG,
                known),
         share_at_least(f"B < 0 in at least {100 * MAJORITY:g} % of the constant-velocity "
                        "cells", stable_cv, n_cv, cv_failed, MAJORITY),
         share_at_least(f"stable in at least {100 * MAJORITY:g} % of the free-flight cells",
                        stable_ff, n_ff, ff_failed, MAJORITY)],
        [Count("Fig 9 run", int(known), int(not known), 1),
         Count(f"accepted constant-velocity cells with {where}", n_cv, cv_failed,
               MIN_VALID_CELLS),
         Count(f"free-flight cells with {where}", n_ff, ff_failed, MIN_VALID_CELLS)])


def low_damping_destabilises(maps: Maps, runs) -> Claim:
    """The Fig 10 run, and the free-flight map at the stiffness of Figs 9-10
    (:data:`FIG10_KAPPA_HAT`) in its lowest rows (eta_hat <= :data:`UNDAMPED_ETA_HAT`):
    dynamically unstable in :data:`MAJORITY` of the cells.  (That the same stiffness is
    stable with damping is :func:`moderate_stable`'s.)"""
    fig10 = _run(runs, "fig10")
    known = _run_known(fig10)
    found = (f"{fig10.regime.regime}, amplitude {fig10.regime.start_amplitude_deg:.2f} -> "
             f"{fig10.regime.end_amplitude_deg:.2f} deg") if known \
        else f"run failed ({fig10.trajectory.message})"
    lo, hi = FIG10_KAPPA_HAT
    where = f"{lo:g} <= kappa_hat <= {hi:g}, eta_hat <= {UNDAMPED_ETA_HAT:g}"
    region = _cells(maps, FIG10_KAPPA_HAT, lambda eta: eta <= UNDAMPED_ETA_HAT)
    regimes = np.asarray(maps.ff_regime["neutral"])
    valid = region & _valid_regime(regimes)
    n_valid, n_failed = int(valid.sum()), int(np.sum(region & ~_valid_regime(regimes)))
    unstable = int(np.sum(valid & (regimes == "dynamically-unstable")))
    return _claim(
        "low_damping_destabilises",
        "At moderate stiffness, removing interface damping brings back the dynamic "
        "instability", "Sec. III.D, Fig 10",
        f"kappa_hat 3, eta_hat 0.05: {found}; with {where}: {unstable} of {n_valid} "
        f"free-flight cells are dynamically unstable ({_percent(unstable, n_valid)}; "
        f"{n_failed} failed)",
        [single("Fig 10 is dynamically unstable",
                known and fig10.regime.regime == "dynamically-unstable", known),
         share_at_least(f"dynamically unstable in at least {100 * MAJORITY:g} % of the "
                        "free-flight cells", unstable, n_valid, n_failed, MAJORITY)],
        [Count("Fig 10 run", int(known), int(not known), 1),
         Count(f"free-flight cells with {where}", n_valid, n_failed, MIN_VALID_CELLS)])


def soft_diverges_in_free_flight_only(maps: Maps) -> Claim:
    regimes = np.asarray(maps.ff_regime["neutral"])
    low = _columns(maps, lambda k: k <= LOW_KAPPA_HAT)
    ff_valid = low & _valid_regime(regimes)
    n_ff, ff_failed = int(ff_valid.sum()), int(np.sum(low & ~_valid_regime(regimes)))
    divergent = int(np.sum(ff_valid & (regimes == "divergent")))
    cv_valid = low & ~maps.cv_failed()
    n_cv, cv_failed = int(cv_valid.sum()), int(np.sum(low & maps.cv_failed()))
    alpha = np.asarray(maps.cv_max_abs_alpha_deg, dtype=float)
    large = int(np.sum(cv_valid & ~(alpha < DIVERGENCE_ALPHA_DEG)))
    cv_max = float(np.nanmax(alpha[cv_valid])) if n_cv else float("nan")
    return _claim(
        "soft_diverges_in_free_flight_only",
        "Low stiffness and damping diverge in free flight, but not at constant velocity",
        "Abstract; Sec. III.C-D, Fig 11",
        f"{divergent} of {n_ff} free-flight cells with kappa_hat <= {LOW_KAPPA_HAT:g} diverge "
        f"({_percent(divergent, n_ff)}); at constant velocity the largest |alpha| there is "
        f"{cv_max:.1f} deg ({large} of {n_cv} cells reach {DIVERGENCE_ALPHA_DEG:g} deg)",
        [share_at_least(f"at least {100 * MAJORITY:g} % of the soft free-flight cells "
                        "diverge", divergent, n_ff, ff_failed, MAJORITY),
         none_of(f"no soft constant-velocity cell reaches |alpha| = "
                 f"{DIVERGENCE_ALPHA_DEG:g} deg", large, cv_failed)],
        [Count(f"free-flight cells with kappa_hat <= {LOW_KAPPA_HAT:g}", n_ff, ff_failed,
               MIN_VALID_CELLS),
         Count(f"constant-velocity cells with kappa_hat <= {LOW_KAPPA_HAT:g}", n_cv,
               cv_failed, MIN_VALID_CELLS)])


def stable_cmq_removes_instability(maps: Maps) -> Claim:
    """The region meant is the stiff one (kappa_hat >= 1) of Fig 7a; cells next to the
    divergent region are counted separately."""
    neutral, stable = np.asarray(maps.ff_regime["neutral"]), np.asarray(maps.ff_regime["stable"])
    stiff = _columns(maps, lambda k: k >= STIFF_KAPPA_HAT)
    region = stiff & (neutral == "dynamically-unstable")
    valid = region & _valid_regime(stable)
    failed = int(np.sum(stiff & ~_valid_regime(neutral))) + int(np.sum(region & ~valid))
    remaining = int(np.sum(valid & (stable == "dynamically-unstable")))
    elsewhere = int(np.sum(~stiff & (stable == "dynamically-unstable")))
    n_valid = int(valid.sum())
    return _claim(
        "stable_cmq_removes_instability",
        "Stable pitch damping removes the dynamically unstable region (stiff interfaces)",
        "Sec. III.C, Fig 7b",
        f"of the {n_valid} dynamically unstable cells with kappa_hat >= {STIFF_KAPPA_HAT:g} at "
        f"C_mQ = 0 (and computed with stable C_mQ), {remaining} stay dynamically unstable "
        f"with stable C_mQ; {elsewhere} dynamically unstable cells with kappa_hat < "
        f"{STIFF_KAPPA_HAT:g} (beside the divergent region) with stable C_mQ; {failed} failed",
        [changes_at_most(f"at most {100 * NEGLIGIBLE:g} % stay dynamically unstable",
                         remaining, n_valid, failed, NEGLIGIBLE)],
        [Count(f"dynamically unstable cells with kappa_hat >= {STIFF_KAPPA_HAT:g}", n_valid,
               failed, MIN_VALID_CELLS)])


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
    neutral_map = np.asarray(maps.ff_regime["neutral"])
    unstable_map = np.asarray(maps.ff_regime["unstable"])
    rows_ok = _valid_regime(neutral_map).all(axis=1) & _valid_regime(unstable_map).all(axis=1)
    neutral = _boundary(neutral_map, maps.kappa_hat)
    unstable = _boundary(unstable_map, maps.kappa_hat)
    both = rows_ok & np.isfinite(neutral) & np.isfinite(unstable)
    failed_rows = int((~rows_ok).sum())
    lower = int(np.sum(unstable[both] < neutral[both]))
    higher = int(np.sum(unstable[both] > neutral[both]))
    count_n = int(np.sum(neutral_map == "dynamically-unstable"))
    count_u = int(np.sum(unstable_map == "dynamically-unstable"))
    failed_n = int(np.sum(~_valid_regime(neutral_map)))
    failed_u = int(np.sum(~_valid_regime(unstable_map)))
    median = (f"; median boundary kappa_hat {np.median(neutral[both]):.3g} -> "
              f"{np.median(unstable[both]):.3g}") if both.any() else ""
    return _claim(
        "unstable_cmq_lowers_boundary",
        "Unstable pitch damping lowers the boundary between the stable and the dynamically "
        "unstable regions", "Sec. III.C, Fig 7c",
        f"boundary lower in {lower}, higher in {higher} of {int(both.sum())} eta_hat rows"
        f"{median}; dynamically unstable cells {count_n} -> {count_u}; {failed_rows} rows "
        "with failed cells",
        [none_of("the boundary is higher in no row", higher, failed_rows),
         at_least("the boundary is lower in at least one row", lower, failed_rows, 1),
         Test("no fewer dynamically unstable cells with unstable C_mQ",
              count_u >= count_n + failed_n, count_u + failed_u >= count_n)],
        [Count("eta_hat rows with a boundary in both maps", int(both.sum()), failed_rows,
               MIN_VALID_CELLS)])


def divergence_boundary_unchanged(maps: Maps) -> Claim:
    neutral = np.asarray(maps.ff_regime["neutral"])
    base = neutral == "divergent"
    tests, counts, found = [], [], []
    for name in ("stable", "unstable"):
        other = np.asarray(maps.ff_regime[name])
        valid = _valid_regime(neutral) & _valid_regime(other)
        changed = int(np.sum(valid & ((other == "divergent") != base)))
        n_valid, failed = int(valid.sum()), int((~valid).sum())
        found.append(f"{changed} of {n_valid} ({name} C_mQ, {failed} failed)")
        tests.append(changes_at_most(f"at most {100 * NEGLIGIBLE:g} % of the cells change "
                                     f"with {name} C_mQ", changed, n_valid, failed, NEGLIGIBLE))
        counts.append(Count(f"cells computed at C_mQ = 0 and {name}", n_valid, failed,
                            MIN_VALID_CELLS))
    divergent = int(np.sum(base & _valid_regime(neutral)))
    counts.append(Count("divergent cells at C_mQ = 0 (a boundary to move)", divergent,
                        int(np.sum(~_valid_regime(neutral))), MIN_VALID_CELLS))
    return _claim(
        "divergence_boundary_unchanged",
        "Pitch damping does not move the boundary of the divergent region",
        "Sec. III.C, Figs 7b-c",
        f"cells whose divergent / not-divergent verdict changes: {'; '.join(found)}; "
        f"{divergent} divergent cells at C_mQ = 0", tests, counts)


def gravity_negligible(maps: Maps) -> Claim:
    on, off = np.asarray(maps.ff_regime["neutral"]), np.asarray(maps.ff_regime_no_gravity)
    valid = _valid_regime(on) & _valid_regime(off)
    changed = int(np.sum(valid & (on != off)))
    n_valid, failed = int(valid.sum()), int((~valid).sum())
    return _claim(
        "gravity_negligible",
        "The effect of gravity on the stability regimes is negligible", "Abstract; Sec. III.C",
        f"{changed} of {n_valid} free-flight cells change regime when gravity is switched off"
        f" ({failed} failed in either map)",
        [changes_at_most(f"at most {100 * NEGLIGIBLE:g} % of the cells change regime",
                         changed, n_valid, failed, NEGLIGIBLE)],
        [Count("cells computed with and without gravity", n_valid, failed, MIN_VALID_CELLS)])


def validation_identical(table) -> Claim:
    known = [row for row in table if np.isfinite(row.relative_difference)]
    failed = len(table) - len(known)
    passed = sum(bool(row.passed) for row in known)
    worst = max((abs(row.relative_difference) / row.tolerance for row in known),
                default=float("nan"))
    return _claim(
        "validation_identical",
        "The simulation at arbitrarily high stiffness matches the rigid-body closed form",
        "Sec. III.A",
        f"{passed} of {len(known)} comparisons within tolerance ({failed} not computed); "
        f"worst difference {worst:.2f} x its tolerance",
        [none_of("every comparison within its tolerance", len(known) - passed, failed)],
        [Count("closed-form comparisons", len(known), failed, 1)])


def evaluate(maps: Maps, runs, validation_table) -> list[Claim]:
    return [
        stiff_constant_velocity(maps),
        stiff_free_flight(maps),
        stiff_bodies_move_together(runs),
        moderate_stable(maps, runs),
        low_damping_destabilises(maps, runs),
        soft_diverges_in_free_flight_only(maps),
        stable_cmq_removes_instability(maps),
        unstable_cmq_lowers_boundary(maps),
        divergence_boundary_unchanged(maps),
        gravity_negligible(maps),
        validation_identical(validation_table),
    ]


def failing(claims: list[Claim]) -> list[Claim]:
    """The claims that are not reproduced or undetermined."""
    return [c for c in claims if c.verdict != REPRODUCED]


def summary(claims: list[Claim]) -> str:
    """One sentence: how many claims reproduced, and which did not, with why."""
    counts = {verdict: sum(c.verdict == verdict for c in claims) for verdict in VERDICTS}
    text = (f"{counts[REPRODUCED]} of {len(claims)} claims reproduced, "
            f"{counts[NOT_REPRODUCED]} not reproduced, {counts[UNDETERMINED]} undetermined.")
    for claim in failing(claims):
        text += f" {claim.name} is {claim.verdict} ({claim.reason})."
    return text
