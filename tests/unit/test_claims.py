"""The claims table can say no: synthetic maps and runs for which every claim comes out
reproduced, not reproduced and undetermined (failed cells never count as agreement)."""

import copy
from types import SimpleNamespace

import numpy as np
import pytest

from iadsim.reproduce import claims, maps
from iadsim.reproduce.claims import NOT_REPRODUCED, REPRODUCED, UNDETERMINED, Maps

KAPPA_HAT = np.logspace(-3, 3, 7)  # 1e-3 ... 1e3, one column per decade
ETA_HAT = np.logspace(np.log10(0.05), np.log10(5.0), 9)  # 0.05, 0.089, ..., 5
SHAPE = (ETA_HAT.size, KAPPA_HAT.size)
SOFT = KAPPA_HAT <= claims.LOW_KAPPA_HAT  # 1e-3, 1e-2
HIGH = KAPPA_HAT >= claims.HIGH_KAPPA_HAT  # 1e2, 1e3
STIFF = KAPPA_HAT >= claims.STIFF_KAPPA_HAT  # 1 ... 1e3
MODERATE = (KAPPA_HAT >= 0.1) & (KAPPA_HAT <= 10)  # 0.1, 1, 10
FIG10_COLUMNS = (KAPPA_HAT >= 1) & (KAPPA_HAT <= 10)  # 1, 10
DAMPED = ETA_HAT >= claims.DAMPED_ETA_HAT  # 1.58, 2.81, 5
UNDAMPED = ETA_HAT <= claims.UNDAMPED_ETA_HAT  # 0.05, 0.089
#: The damped moderate region (9 cells) and the undamped cells at Fig 10's kappa_hat (4).
DAMPED_MODERATE = np.ix_(DAMPED, MODERATE)
UNDAMPED_FIG10 = np.ix_(UNDAMPED, FIG10_COLUMNS)


def regime_map(divergent_below: float, unstable_from: float) -> np.ndarray:
    """Divergent for kappa_hat < divergent_below, dynamically unstable from unstable_from,
    stable between (the shape of the paper's Fig 7)."""
    row = np.where(KAPPA_HAT < divergent_below, "divergent",
                   np.where(KAPPA_HAT >= unstable_from, "dynamically-unstable", "stable"))
    return np.broadcast_to(row, SHAPE).astype(object).copy()


def fig7a_map() -> np.ndarray:
    """The shape of the paper's Fig 7a: divergent for kappa_hat < 0.05; stable up to the
    stiff region (kappa_hat 100) where damped (eta_hat >= 1), up to kappa_hat 1 below (less
    damping, a lower boundary: Fig 10 is dynamically unstable at kappa_hat 3)."""
    regimes = regime_map(0.05, 100.0)
    regimes[ETA_HAT < 1] = regime_map(0.05, 1.0)[ETA_HAT < 1]
    return regimes


class Trajectory:
    def __init__(self, ok=True, delta_theta_deg=0.0, alpha_gap_deg=0.0):
        self.ok, self.message = ok, "" if ok else "max_steps reached"
        time = np.linspace(0.0, 1.0, 11)
        self.series = {"delta_theta_deg": delta_theta_deg * np.sin(7 * time),
                       "alpha_deg": 5 * np.cos(7 * time)}
        self.series["alpha_iad_deg"] = self.series["alpha_deg"] - alpha_gap_deg

    def __getitem__(self, name):
        return self.series[name]


def run(figure, regime, **trajectory):
    return SimpleNamespace(figure=figure, trajectory=Trajectory(**trajectory),
                           regime=SimpleNamespace(regime=regime, start_amplitude_deg=5.0,
                                                  end_amplitude_deg=1.0))


def paper_world():
    """Maps, runs and validation rows that agree with every claim of the paper."""
    cv_b = np.broadcast_to(np.where(HIGH, 0.2, -0.3), SHAPE).copy()
    maps = Maps(
        kappa_hat=KAPPA_HAT, eta_hat=ETA_HAT, cv_fit_b=cv_b,
        cv_accepted=np.ones(SHAPE, dtype=bool), cv_linear_b=cv_b.copy(),
        cv_max_abs_alpha_deg=np.full(SHAPE, 5.0),
        ff_regime={"neutral": fig7a_map(), "stable": regime_map(0.05, 1e9),
                   "unstable": regime_map(0.05, 0.1)},
        ff_regime_no_gravity=fig7a_map(),
        cv_status=np.full(SHAPE, "success", dtype=object))
    runs = [run("fig08", "dynamically-unstable", delta_theta_deg=1e-4, alpha_gap_deg=1e-4),
            run("fig09", "stable", delta_theta_deg=0.8),
            run("fig10", "dynamically-unstable", delta_theta_deg=2.0),
            run("fig11", "divergent", delta_theta_deg=20.0)]
    table = [SimpleNamespace(relative_difference=d, tolerance=0.01, passed=abs(d) <= 0.01)
             for d in (1e-4, -3e-3, 5e-3)]
    return {"maps": maps, "runs": runs, "table": table}


def verdicts(world) -> dict[str, claims.Claim]:
    return {c.name: c for c in claims.evaluate(world["maps"], world["runs"], world["table"])}


# --- mutations of the paper world: (claim, expected verdict, what, change) -------------


def set_columns(array, columns, value):
    array[:, columns] = value


def fail_columns(world, name, columns):
    set_columns(world["maps"].ff_regime[name], columns, claims.FAILED)


def fail_all(world):
    for name in world["maps"].ff_regime:
        world["maps"].ff_regime[name][:] = claims.FAILED
    world["maps"].ff_regime_no_gravity[:] = claims.FAILED
    world["maps"].cv_status[:] = "failed"
    world["maps"].cv_fit_b[:] = np.nan


def replace_run(world, figure, *args, **kwargs):
    world["runs"] = [run(figure, *args, **kwargs) if r.figure == figure else r
                     for r in world["runs"]]


def two_high_cv_failures(world):
    # 18 stiff cells: 16 with B > 0 and 2 failed: 89 % <= share <= 100 % around 90 %
    world["maps"].cv_status[:2, -1] = "failed"


def one_high_cv_failure(world):
    world["maps"].cv_status[0, -1] = "failed"  # 17 of 18: still >= 90 % at worst


def set_cells(array, cells, value):
    array[cells] = value


def unstable_where_moderate(world):
    # stable cells are left elsewhere (kappa_hat 0.1 at low damping): one stable cell
    # anywhere no longer reproduces the claim
    set_cells(world["maps"].ff_regime["neutral"], DAMPED_MODERATE, "dynamically-unstable")
    assert np.any(world["maps"].ff_regime["neutral"] == "stable")


def one_moderate_cell_failed(world):
    # 8 of the 9 cells stable, 1 failed: 89 % <= share <= 100 % around 90 %
    row, column = np.flatnonzero(DAMPED)[0], np.flatnonzero(MODERATE)[0]
    world["maps"].ff_regime["neutral"][row, column] = claims.FAILED


MUTATIONS = [
    ("stiff_constant_velocity", NOT_REPRODUCED, "B < 0 when stiff",
     lambda w: set_columns(w["maps"].cv_fit_b, HIGH, -0.1)),
    ("stiff_constant_velocity", UNDETERMINED, "stiff cells failed",
     lambda w: set_columns(w["maps"].cv_status, HIGH, "failed")),
    ("stiff_constant_velocity", UNDETERMINED, "failed cells decide", two_high_cv_failures),
    ("stiff_constant_velocity", REPRODUCED, "one failure cannot change it",
     one_high_cv_failure),
    ("stiff_constant_velocity", UNDETERMINED, "fits rejected",
     lambda w: set_columns(w["maps"].cv_accepted, HIGH, False)),
    ("stiff_free_flight", NOT_REPRODUCED, "stable when stiff",
     lambda w: set_columns(w["maps"].ff_regime["neutral"], HIGH, "stable")),
    ("stiff_free_flight", UNDETERMINED, "stiff cells failed",
     lambda w: fail_columns(w, "neutral", HIGH)),
    ("stiff_bodies_move_together", NOT_REPRODUCED, "bodies part",
     lambda w: replace_run(w, "fig08", "dynamically-unstable", delta_theta_deg=0.5)),
    ("stiff_bodies_move_together", UNDETERMINED, "Fig 8 failed",
     lambda w: replace_run(w, "fig08", "", ok=False)),
    ("moderate_stable", NOT_REPRODUCED, "Fig 9 unstable",
     lambda w: replace_run(w, "fig09", "dynamically-unstable", delta_theta_deg=0.8)),
    ("moderate_stable", NOT_REPRODUCED, "no rate lag",
     lambda w: replace_run(w, "fig09", "stable", delta_theta_deg=0.01)),
    ("moderate_stable", UNDETERMINED, "Fig 9 failed",
     lambda w: replace_run(w, "fig09", "", ok=False)),
    ("moderate_stable", UNDETERMINED, "every sweep failed", fail_all),
    ("moderate_stable", NOT_REPRODUCED, "unstable in the moderate region",
     unstable_where_moderate),
    ("moderate_stable", NOT_REPRODUCED, "B > 0 in the moderate region",
     lambda w: set_cells(w["maps"].cv_fit_b, DAMPED_MODERATE, 0.1)),
    ("moderate_stable", REPRODUCED, "unstable outside the region",
     lambda w: set_cells(w["maps"].ff_regime["neutral"], np.ix_(~DAMPED, MODERATE),
                         "dynamically-unstable")),
    ("moderate_stable", UNDETERMINED, "one failed cell decides", one_moderate_cell_failed),
    ("moderate_stable", UNDETERMINED, "moderate free flight failed",
     lambda w: set_cells(w["maps"].ff_regime["neutral"], DAMPED_MODERATE, claims.FAILED)),
    ("moderate_stable", UNDETERMINED, "moderate fits rejected",
     lambda w: set_cells(w["maps"].cv_accepted, DAMPED_MODERATE, False)),
    ("low_damping_destabilises", NOT_REPRODUCED, "Fig 10 stable",
     lambda w: replace_run(w, "fig10", "stable")),
    ("low_damping_destabilises", UNDETERMINED, "Fig 10 failed",
     lambda w: replace_run(w, "fig10", "", ok=False)),
    ("low_damping_destabilises", NOT_REPRODUCED, "the undamped map stable",
     lambda w: set_cells(w["maps"].ff_regime["neutral"], UNDAMPED_FIG10, "stable")),
    ("low_damping_destabilises", UNDETERMINED, "the undamped cells failed",
     lambda w: set_cells(w["maps"].ff_regime["neutral"], UNDAMPED_FIG10, claims.FAILED)),
    ("low_damping_destabilises", UNDETERMINED, "every sweep failed", fail_all),
    ("soft_diverges_in_free_flight_only", NOT_REPRODUCED, "diverges at constant velocity",
     lambda w: set_columns(w["maps"].cv_max_abs_alpha_deg, SOFT, claims.DIVERGENCE_ALPHA_DEG)),
    ("soft_diverges_in_free_flight_only", NOT_REPRODUCED, "soft free flight stable",
     lambda w: set_columns(w["maps"].ff_regime["neutral"], SOFT, "stable")),
    ("soft_diverges_in_free_flight_only", UNDETERMINED, "soft free flight failed",
     lambda w: fail_columns(w, "neutral", SOFT)),
    ("soft_diverges_in_free_flight_only", UNDETERMINED, "one soft constant-velocity failure",
     lambda w: w["maps"].cv_status.__setitem__((0, 0), "failed")),
    ("stable_cmq_removes_instability", NOT_REPRODUCED, "stays unstable",
     lambda w: set_columns(w["maps"].ff_regime["stable"], STIFF, "dynamically-unstable")),
    ("stable_cmq_removes_instability", UNDETERMINED, "stable-C_mQ cells failed",
     lambda w: fail_columns(w, "stable", STIFF)),
    ("unstable_cmq_lowers_boundary", NOT_REPRODUCED, "boundary higher",
     lambda w: w["maps"].ff_regime.__setitem__("unstable", regime_map(0.05, 10.0))),
    ("unstable_cmq_lowers_boundary", UNDETERMINED, "unstable-C_mQ map failed",
     lambda w: w["maps"].ff_regime["unstable"].__setitem__(slice(None), claims.FAILED)),
    ("divergence_boundary_unchanged", NOT_REPRODUCED, "stable C_mQ stops divergence",
     lambda w: set_columns(w["maps"].ff_regime["stable"], SOFT, "stable")),
    ("divergence_boundary_unchanged", UNDETERMINED, "every sweep failed", fail_all),
    ("divergence_boundary_unchanged", UNDETERMINED, "no divergent region",
     lambda w: set_columns(w["maps"].ff_regime["neutral"], SOFT, "stable")),
    ("gravity_negligible", NOT_REPRODUCED, "gravity changes regimes",
     lambda w: set_columns(w["maps"].ff_regime_no_gravity, STIFF, "stable")),
    ("gravity_negligible", UNDETERMINED, "every sweep failed", fail_all),
    ("gravity_negligible", UNDETERMINED, "gravity-off map failed",
     lambda w: w["maps"].ff_regime_no_gravity.__setitem__(slice(None), claims.FAILED)),
    ("validation_identical", NOT_REPRODUCED, "a comparison out of tolerance",
     lambda w: w["table"].append(SimpleNamespace(relative_difference=0.05, tolerance=0.01,
                                                 passed=False))),
    ("validation_identical", UNDETERMINED, "a comparison not computed",
     lambda w: w["table"].append(SimpleNamespace(relative_difference=np.nan, tolerance=0.01,
                                                 passed=False))),
]


def test_the_paper_world_reproduces_every_claim():
    found = verdicts(paper_world())
    assert len(found) == 11
    assert {name: c.verdict for name, c in found.items()} == dict.fromkeys(found, REPRODUCED)
    assert claims.failing(list(found.values())) == []


def test_every_claim_can_come_out_every_way():
    outcomes = {(name, verdict) for name, verdict, _, _ in MUTATIONS}
    names = verdicts(paper_world()).keys()
    for name in names:
        for verdict in (NOT_REPRODUCED, UNDETERMINED):
            assert (name, verdict) in outcomes, (name, verdict)


@pytest.mark.parametrize("name, expected, what, change", MUTATIONS,
                         ids=[f"{m[0]}-{m[1].replace(' ', '_')}-{m[2].replace(' ', '_')}"
                              for m in MUTATIONS])
def test_claim_verdict(name, expected, what, change):
    world = copy.deepcopy(paper_world())
    change(world)
    claim = verdicts(world)[name]
    assert claim.verdict == expected, (what, claim.evidence, claim.reason)
    assert claim.reason
    if expected != REPRODUCED:
        summary = claims.summary(list(verdicts(world).values()))
        assert f"{name} is {expected}" in summary


def test_failed_cells_never_agree_with_each_other():
    # the reported case: every cell "failed" in every map used to compare equal
    world = paper_world()
    fail_all(world)
    found = verdicts(world)
    for name in ("stiff_constant_velocity", "stiff_free_flight",
                 "soft_diverges_in_free_flight_only", "stable_cmq_removes_instability",
                 "unstable_cmq_lowers_boundary", "divergence_boundary_unchanged",
                 "gravity_negligible", "moderate_stable", "low_damping_destabilises"):
        assert found[name].verdict == UNDETERMINED, name
        assert "too few valid" in found[name].reason


def test_bounds_of_a_majority_rule():
    # 8 agree of 9 valid with 1 failed: 80 % ... 90 %: open at 0.9, decided below 0.8
    test = claims.share_at_least("x", agree=8, valid=9, failed=1, threshold=0.9)
    assert (test.worst, test.best) == (False, True)
    test = claims.share_at_least("x", agree=8, valid=9, failed=1, threshold=0.8)
    assert (test.worst, test.best) == (True, True)
    test = claims.changes_at_most("x", changed=0, valid=99, failed=1, threshold=0.01)
    assert (test.worst, test.best) == (True, True)
    test = claims.changes_at_most("x", changed=1, valid=99, failed=1, threshold=0.01)
    assert (test.worst, test.best) == (False, True)


def test_the_quick_grid_decides_the_moderate_region_but_not_the_undamped_rows():
    """On the 6 x 5 quick grid the damped moderate region holds 4 cells (kappa_hat 0.25,
    3.98 x eta_hat 1.58, 5), enough for a verdict; the undamped rows at Fig 10's stiffness
    hold 1 (kappa_hat 3.98, eta_hat 0.05), fewer than MIN_VALID_CELLS: that claim is
    undetermined there even when every cell agrees (the full grid has 25)."""
    axes = {axis.path: np.asarray(axis.values)
            for axis in maps.sweep_spec("fig07a_free_flight_neutral", maps.QUICK).axes}
    kappa, eta = axes[maps.COLUMNS], axes[maps.ROWS]
    shape = (eta.size, kappa.size)
    agreeing = np.where(eta[:, None] >= 1, "stable", "dynamically-unstable") \
        * np.ones(shape, dtype=object)
    quick = Maps(kappa_hat=kappa, eta_hat=eta, cv_fit_b=np.full(shape, -0.3),
                 cv_accepted=np.ones(shape, dtype=bool), cv_linear_b=np.full(shape, -0.3),
                 cv_max_abs_alpha_deg=np.full(shape, 5.0),
                 ff_regime={"neutral": agreeing}, ff_regime_no_gravity=agreeing)
    runs = paper_world()["runs"]
    moderate = claims.moderate_stable(quick, runs)
    assert moderate.verdict == REPRODUCED, moderate.reason
    assert "4 of 4 accepted constant-velocity" in moderate.evidence
    assert "4 of 4 free-flight cells are stable" in moderate.evidence
    low = claims.low_damping_destabilises(quick, runs)
    assert low.verdict == UNDETERMINED
    assert low.reason == ("too few valid: free-flight cells with 1 <= kappa_hat <= 10, "
                          "eta_hat <= 0.1: 1, fewer than the 3 needed")
