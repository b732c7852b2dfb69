"""Preset geometries fitted to the paper's Table 2 with modified Newtonian theory.

The paper gives the shapes only in words (a 70 deg sphere-cone forebody; a scaled Mikulas &
Bohon isotensoid whose flat front panel is not wetted) and Table 1's d, S.  The remaining
parameters were fitted here, as docs/theory.md D3 describes (docs/aerodynamics.md), six
of them to seven of Table 2's eight entries (:data:`TABLE2_FITS`): the agreement of those
seven is a consistency check, not a reproduction.  The eighth, the IAD's C_mQ', was not
tuned; it is the one prediction, and it does not hold (see below).

Aeroshell
    70 deg sphere-cone, R = 2.25 m, nose radius 0.5 R = 1.125 m, shoulder radius
    0.075 R = 0.16875 m; S = 15.9 m^2, d = 4.5 m (Table 1).  The shoulder sets the ratio
    C_A,max / C_N,alpha; the moment reference C = 0.615 m aft of the nose balances the
    residuals of C_m,alpha and C_mQ (both within 0.4 %).
IAD
    Isotensoid, d' = 10.18 m, attached at the aeroshell radius 2.25 m (S' = 65.5 m^2, the
    annulus); the curved surface starts at r = 2.872 m, fixed by the exact identity
    C_A + C_N,alpha = C_p,max S_wet,projected / S'; tau = 1.107 gives C_A'; C sits 0.708 m
    ahead of the plane of the curved surface's inner edge, which gives C_m,alpha'.
    Table 2's C_mQ' = -0.311 is then out of reach: any Newtonian body with Table 2's
    C_N,alpha' and C_m,alpha' has C_mQ' <= -2 C_m,alpha'^2 / C_N,alpha' = -0.387.
Flow
    C_p,max from the Rayleigh pitot formula at Mach 4.6 with gamma = 1.33 (1.8252),
    consistent with Table 2's C_A + C_N,alpha = 1.8259 for the aeroshell.
"""

from dataclasses import dataclass

from iadsim import checks, constants
from iadsim.aero.geometry import DEFAULT_PANELS, Isotensoid, SphereCone
from iadsim.aero.newtonian import (
    alpha_grid_deg,
    coefficient_table,
    pitot_cp_max,
    small_alpha_derivatives,
)
from iadsim.aero.tabulated import TabulatedAero
from iadsim.presets import paper_aero

BODIES = ("aeroshell", "iad")

#: Flow condition at which Table 2 is reproduced: Mach and ratio of specific heats
#: (docs/theory.md D3: C_p,max ~ 1.826 for gamma ~ 1.33 at Mach ~ 4.6).
TABLE2_MACH = 4.6
TABLE2_GAMMA = constants.MARS_GAMMA

#: Mach grid of the flight tables built from the preset geometries (covers the paper's
#: Mach 5 -> 2.5 free flight and the Mach 4.5 constant-velocity case; clamped outside).
FLIGHT_MACH = (2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0)

#: Quantities compared with Table 2, in the order printed.
TABLE2_QUANTITIES = ("ca_max", "cn_alpha_per_rad", "cm_alpha_per_rad", "cmq_per_rad")

#: How the quantities are printed.
TABLE2_LABELS = {
    "ca_max": "C_A,max",
    "cn_alpha_per_rad": "C_N,alpha [1/rad]",
    "cm_alpha_per_rad": "C_m,alpha [1/rad]",
    "cmq_per_rad": "C_mQ [1/rad]",
}


@dataclass(frozen=True)
class Table2Fit:
    """One preset parameter and the Table 2 entries it was chosen to match.

    ``body`` and ``field`` name the parameter (``field`` an attribute of the body's
    geometry; body "flow" with field "cp_max" for the flow condition), ``value`` is how it
    is printed, ``entries`` the Table 2 quantities of ``target_body`` it was fitted to and
    ``rule`` how it fixes them.
    """

    body: str
    field: str
    value: str
    target_body: str
    entries: tuple[str, ...]
    rule: str


#: The fit, in the order it was made (module docstring; docs/aerodynamics.md section 5).
#: No parameter changes what an earlier one of its body fixed (a sum C_A + C_N,alpha, a
#: ratio, a slope; tests/validation/test_table2.py), so each is determined in turn.  The
#: aeroshell's nose radius 0.5 R is assumed, not fitted; S, d and the IAD's attachment
#: radius are Table 1's.
TABLE2_FITS = (
    Table2Fit("flow", "cp_max", "C_p,max 1.8252 (Mach 4.6, gamma 1.33)", "aeroshell",
              ("ca_max", "cn_alpha_per_rad"),
              "makes C_A + C_N,alpha = C_p,max S_wet,projected / S match Table 2's 1.8259"),
    Table2Fit("aeroshell", "shoulder_radius_m", "shoulder radius 0.16875 m (0.075 R)",
              "aeroshell", ("ca_max", "cn_alpha_per_rad"), "sets the ratio C_A,max / C_N,alpha"),
    Table2Fit("aeroshell", "reference_station_m", "C 0.615 m aft of the nose", "aeroshell",
              ("cm_alpha_per_rad", "cmq_per_rad"),
              "one point for two entries, placed to split their residuals"),
    Table2Fit("iad", "inner_radius_m", "inner edge of the wetted surface r = 2.872 m", "iad",
              ("ca_max", "cn_alpha_per_rad"),
              "makes C_A' + C_N,alpha' = C_p,max S_wet,projected / S' match Table 2's 1.5461"),
    Table2Fit("iad", "tau", "tau 1.107", "iad", ("ca_max", "cn_alpha_per_rad"),
              "splits that sum: sets C_A' / C_N,alpha'"),
    Table2Fit("iad", "reference_station_m", "C 0.708 m ahead of the inner-edge plane", "iad",
              ("cm_alpha_per_rad",), "sets C_m,alpha'"),
)

#: The Table 2 entry no parameter was fitted to: (body, quantity).
TABLE2_PREDICTION = ("iad", "cmq_per_rad")


def table2_fitted_by(body: str, quantity: str) -> list[str]:
    """The preset parameters fitted to Table 2's ``quantity`` of ``body`` ([] if none)."""
    checks.one_of("body", body, BODIES)
    checks.one_of("quantity", quantity, TABLE2_QUANTITIES)
    return [fit.value for fit in TABLE2_FITS
            if fit.target_body == body and quantity in fit.entries]


def paper_aeroshell_geometry() -> SphereCone:
    """The 70 deg sphere-cone forebody fitted to Table 2 (module docstring)."""
    return SphereCone(half_angle_deg=70.0, nose_radius_m=1.125, base_radius_m=2.25,
                      shoulder_radius_m=0.16875, reference_station_m=0.615,
                      reference_area_m2=15.9, reference_length_m=4.5)


def paper_iad_geometry() -> Isotensoid:
    """The isotensoid IAD's external curved surface fitted to Table 2 (module docstring)."""
    return Isotensoid(outer_diameter_m=10.18, inner_radius_m=2.872, tau=1.107,
                      attachment_radius_m=2.25, reference_station_m=-0.708,
                      reference_area_m2=65.5, reference_length_m=10.18)


#: Named geometry presets (the config's ``geometry = "paper-aeroshell"``).
GEOMETRY_PRESETS = {
    "paper-aeroshell": paper_aeroshell_geometry,
    "paper-iad": paper_iad_geometry,
}


def paper_geometry(body: str):
    """Preset geometry of ``body`` ('aeroshell' or 'iad')."""
    checks.one_of("body", body, BODIES)
    return GEOMETRY_PRESETS[f"paper-{body}"]()


def table2_values(body: str) -> dict[str, float]:
    """Table 2 of the paper for ``body``, with the stable (negative) C_mQ."""
    model = paper_aero(body, "stable")
    return {
        "ca_max": model.ca_max,
        "cn_alpha_per_rad": model.cn_alpha_per_rad,
        "cm_alpha_per_rad": model.cm_alpha_per_rad,
        "cmq_per_rad": model.cmq_per_rad,
    }


def computed_table2(body: str, mach: float = TABLE2_MACH, gamma: float = TABLE2_GAMMA,
                    panels: int = DEFAULT_PANELS, cp_max: float | None = None) -> dict:
    """Newtonian Table 2 quantities of the preset ``body`` (C_A at alpha = 0 as "max C_A").

    Also returns the Newtonian bound on C_mQ implied by the computed slopes and the C_mQ
    about the centre of pressure.
    """
    stagnation = float(pitot_cp_max(mach, gamma)) if cp_max is None else cp_max
    derivatives = small_alpha_derivatives(paper_geometry(body).profile(panels), stagnation)
    return {
        "ca_max": derivatives.ca_zero,
        "cn_alpha_per_rad": derivatives.cn_alpha_per_rad,
        "cm_alpha_per_rad": derivatives.cm_alpha_per_rad,
        "cmq_per_rad": derivatives.cmq_per_rad,
        "cnq_per_rad": derivatives.cnq_per_rad,
        "cmq_at_center_of_pressure_per_rad": derivatives.cmq_at_center_of_pressure_per_rad,
        "center_of_pressure_station_m": derivatives.center_of_pressure_station_m,
        "cp_max": stagnation,
    }


def table2_comparison(mach: float = TABLE2_MACH, gamma: float = TABLE2_GAMMA,
                      panels: int = DEFAULT_PANELS) -> dict:
    """Computed vs Table 2 for both bodies: ``{body: {quantity: {computed, paper,
    relative_difference, fitted_by}}}`` (relative_difference = computed / paper - 1, so a
    positive value means a larger magnitude; fitted_by the preset parameters chosen to match
    that entry, :data:`TABLE2_FITS`, empty for the one prediction) plus the flow condition
    and each body's Newtonian C_mQ bound -2 C_m,alpha^2 / C_N,alpha evaluated with Table 2's
    own slopes.  The fit holds at Mach 4.6, gamma 1.33 only."""
    stagnation = float(pitot_cp_max(mach, gamma))
    out: dict = {"flow": {"mach": float(mach), "gamma": float(gamma), "cp_max": stagnation,
                          "panels": int(panels)}}
    for body in BODIES:
        computed = computed_table2(body, panels=panels, cp_max=stagnation)
        paper = table2_values(body)
        rows = {}
        for name in TABLE2_QUANTITIES:
            rows[name] = {
                "computed": computed[name],
                "paper": paper[name],
                "relative_difference": computed[name] / paper[name] - 1.0,
                "fitted_by": table2_fitted_by(body, name),
            }
        rows["paper_cmq_newtonian_bound_per_rad"] = (
            -2.0 * paper["cm_alpha_per_rad"] ** 2 / paper["cn_alpha_per_rad"])
        rows["cmq_at_center_of_pressure_per_rad"] = computed["cmq_at_center_of_pressure_per_rad"]
        out[body] = rows
    return out


def table2_fit_summary(comparison: dict) -> list[str]:
    """What a :func:`table2_comparison` shows, as sentences: which preset parameter was
    fitted to which Table 2 entry, and how the one untuned entry (the prediction) fares."""
    flow = comparison["flow"]
    lines = [f"Fitted, not reproduced: {len(TABLE2_FITS)} preset parameters were chosen at "
             f"Mach {TABLE2_MACH:g}, gamma {TABLE2_GAMMA:g} to match "
             f"{sum(len(table2_fitted_by(b, q)) > 0 for b in BODIES for q in TABLE2_QUANTITIES)}"
             " of Table 2's 8 entries, so their agreement is a consistency check of the fit:"]
    if (flow["mach"], flow["gamma"]) != (TABLE2_MACH, TABLE2_GAMMA):
        lines[0] += (f" (this comparison is at Mach {flow['mach']:g}, gamma "
                     f"{flow['gamma']:g}, away from the fit condition)")
    for fit in TABLE2_FITS:
        entries = ", ".join(TABLE2_LABELS[name].split(" ")[0] for name in fit.entries)
        lines.append(f"  {fit.value} -> {fit.target_body} {entries}: {fit.rule}.")
    body, name = TABLE2_PREDICTION
    row, bound = comparison[body][name], comparison[body]["paper_cmq_newtonian_bound_per_rad"]
    lines.append(
        f"Not tuned, the one prediction: the IAD's C_mQ' = {row['computed']:.4f} against "
        f"Table 2's {row['paper']:.3f} ({100 * row['relative_difference']:+.1f} %). It cannot "
        "agree: with Table 2's own C_N,alpha' and C_m,alpha' (which the fit matches), "
        f"Newtonian damping about C obeys C_mQ' <= -2 C_m,alpha'^2 / C_N,alpha' = {bound:.3f} "
        f"(|C_mQ'| >= {abs(bound):.3f}; docs/theory.md D3), and Table 2's value is on the "
        "wrong side of that bound.")
    return lines


def paper_newtonian_aero(body: str, cmq: str = "neutral", mach=FLIGHT_MACH,
                         gamma: float = TABLE2_GAMMA, alpha_max_deg: float = 90.0,
                         alpha_step_deg: float = 1.0,
                         panels: int = DEFAULT_PANELS) -> TabulatedAero:
    """Flight model of ``body``: Newtonian tables of its preset geometry in (alpha, Mach),
    with the paper's pitch-damping setting applied to the computed C_mQ(alpha, Mach)."""
    checks.one_of("body", body, BODIES)
    source = {"model": "newtonian", "geometry": f"paper-{body}",
              "mach": [float(value) for value in mach], "gamma": float(gamma),
              "alpha_max_deg": float(alpha_max_deg), "alpha_step_deg": float(alpha_step_deg),
              "panels": int(panels)}
    table = coefficient_table(paper_geometry(body), alpha_grid_deg(alpha_max_deg, alpha_step_deg),
                              mach, gamma=gamma, panels=panels)
    return TabulatedAero.from_coefficient_table(table, source).with_cmq_setting(cmq)
