"""Free-flight stability regimes of the aeroshell angle of attack (paper Sec. III.C,
docs/theory.md D7), from a precisely defined oscillation-amplitude measure.

Amplitude measure (also in docs/analysis.md)
--------------------------------------------
Zero crossings of alpha split the record into half-cycles (a crossing is a sign change
between consecutive samples; exact zeros take the sign of the sample before).  With k >= 4
crossings c_1 < ... < c_k:

- start amplitude = max |alpha| over the first cycle: from the first sample up to c_2;
- end amplitude = max |alpha| from c_(k-2) to the last sample: the last two complete
  half-cycles plus the trailing partial one (so an oscillation stopped while growing
  through the angle limit is measured at the stop).

With fewer than 4 crossings there are not two separate cycles; the windows are then the
first and last quarter of the record's duration.  The windows never overlap.

Regimes
-------
- ``divergent``: the run stopped on the angle limit (termination ``alpha`` or
  ``alpha_iad``) and alpha never changed sign (driven past the limit by the offset IAD drag
  without oscillating about zero);
- ``limit-cycle``: the oscillation about zero has settled at a finite amplitude it
  approached (rule below);
- ``stable`` (statically and dynamically stable): otherwise, end amplitude < start
  amplitude;
- ``dynamically-unstable`` (statically stable, dynamically unstable): otherwise,
  including an oscillation that grew through the angle limit (the stop reason is kept in
  ``termination``).

Limit cycle
-----------
From the envelope's local growth rate sigma (:func:`iadsim.analysis.growth.envelope_growth`,
one two-cycle window per cycle), a run is ``limit-cycle`` when all of:

1. it stopped on neither angle limit, and alpha changed sign;
2. **settled**: the last :data:`SETTLED_WINDOWS` windows (its last ten cycles) are all
   fitted, and in each the envelope changes by at most :data:`SETTLED_GROWTH_PER_CYCLE` of
   itself per cycle, |sigma| 2 pi / omega <= 1e-3;
3. **approached**: the settled amplitude (the mean fitted amplitude of those windows)
   differs from the first fitted window's amplitude by at least :data:`APPROACH_FACTOR`
   (1.5) either way;
4. **not reversing**: sigma keeps one sign over those windows, apart from noise below
   :data:`REVERSAL_NOISE_PER_CYCLE` per cycle.

Condition 3 separates a limit cycle from a linear oscillation that is merely neutral (its
envelope never moved).  Conditions 2 and 4 separate it from the moment a decelerating
flight's envelope passes through a maximum or a minimum: sigma crosses zero there with a
non-zero slope, so it leaves the settled band within a few cycles (2) or, where it varies
slowly enough to stay in the band for ten cycles, changes sign inside it (4); the
averaged amplitude equation of a limit cycle, dA/dt = sigma(A) A, approaches its A*
monotonically and sigma keeps its sign.  The amplitude reported
(:attr:`RegimeResult.limit_cycle_amplitude_deg`) is the mean |alpha| of the extrema over
the settled span.
"""

import math
from dataclasses import dataclass

import numpy as np

from iadsim import checks
from iadsim.analysis.growth import EnvelopeGrowth, envelope_growth
from iadsim.analysis.oscillation import checked_record, oscillation_peaks, zero_crossings
from iadsim.stop_rules import ANGLE_STOPS, COMPLETED

REGIMES = ("divergent", "stable", "limit-cycle", "dynamically-unstable")

#: Windows the limit-cycle test reads at the end of the record: windows start one cycle
#: apart and span two, so nine of them cover the last ten cycles.
SETTLED_WINDOWS = 9

#: Largest |sigma| 2 pi / omega (change of ln A per cycle) of a settled envelope: 1e-3, so
#: the amplitude moves by at most 1 % over the ten settled cycles.  The estimator resolves
#: far less (1e-15 on an exact damped sinusoid; 6e-8 per cycle on the 8-degree limit cycle
#: of docs/analysis.md), and the paper's vehicle mostly moves far more (its locked pair at
#: constant velocity, neutral C_mQ, grows 0.019 per cycle); a linear motion slower than
#: this (near a stability boundary) is told from a limit cycle by APPROACH_FACTOR.
SETTLED_GROWTH_PER_CYCLE = 1e-3

#: Factor (either way) between the first fitted window's amplitude and the settled one
#: that makes the settled envelope one the run approached rather than started on.
APPROACH_FACTOR = 1.5

#: |sigma| 2 pi / omega below which a settled window's sign is noise: the 8-degree limit
#: cycle's windows alternate in sign at 2e-8 per cycle once converged, 1/500 of this.
REVERSAL_NOISE_PER_CYCLE = 1e-5

#: Zero crossings needed for cycle windows (two separate cycles); fewer: quarter windows.
MIN_CROSSINGS = 4
FALLBACK_WINDOW_FRACTION = 0.25


@dataclass(frozen=True)
class RegimeResult:
    """Regime of one run and the amplitudes it was decided on.

    Attributes
    ----------
    regime
        One of :data:`REGIMES`.
    start_amplitude_deg, end_amplitude_deg
        The amplitude measure of the module docstring [deg].
    crossed_zero
        Whether alpha changed sign anywhere in the record.
    termination
        The run's stop reason, kept alongside the regime.
    explanation
        One sentence: the rule that decided.
    zero_crossings
        Number of sign changes of alpha.
    start_window_s, end_window_s
        (first, last) time of the samples each amplitude was taken over.
    limit_cycle_amplitude_deg
        Mean |alpha| of the extrema over the settled span of a ``limit-cycle`` run [deg];
        NaN for every other regime.
    settled_growth_per_cycle
        Largest |sigma| 2 pi / omega over the last :data:`SETTLED_WINDOWS` windows (the
        limit-cycle test's quantity); NaN when they are not all fitted.
    """

    regime: str
    start_amplitude_deg: float
    end_amplitude_deg: float
    crossed_zero: bool
    termination: str
    explanation: str
    zero_crossings: int
    start_window_s: tuple
    end_window_s: tuple
    limit_cycle_amplitude_deg: float = math.nan
    settled_growth_per_cycle: float = math.nan

    @property
    def amplitude_ratio(self) -> float:
        return self.end_amplitude_deg / self.start_amplitude_deg \
            if self.start_amplitude_deg > 0 else math.inf

    def as_dict(self) -> dict:
        return {"regime": self.regime, "start_amplitude_deg": self.start_amplitude_deg,
                "end_amplitude_deg": self.end_amplitude_deg,
                "amplitude_ratio": self.amplitude_ratio, "crossed_zero": self.crossed_zero,
                "termination": self.termination, "zero_crossings": self.zero_crossings,
                "start_window_s": list(self.start_window_s),
                "end_window_s": list(self.end_window_s),
                "limit_cycle_amplitude_deg": _finite_or_none(self.limit_cycle_amplitude_deg),
                "settled_growth_per_cycle": _finite_or_none(self.settled_growth_per_cycle),
                "explanation": self.explanation}


def _finite_or_none(value: float):
    return value if math.isfinite(value) else None


def amplitude_windows(time_s, alpha_deg):
    """(start slice, end slice, crossings) of the amplitude measure (module docstring)."""
    time, alpha = checked_record(time_s, alpha_deg)
    crossings = zero_crossings(alpha)
    if crossings.size >= MIN_CROSSINGS:
        start = slice(0, crossings[1] + 1)
        end = slice(crossings[-3] + 1, time.size)
    else:
        span = time[-1] - time[0]
        first = int(np.searchsorted(time, time[0] + FALLBACK_WINDOW_FRACTION * span, "right"))
        last = int(np.searchsorted(time, time[-1] - FALLBACK_WINDOW_FRACTION * span, "left"))
        start, end = slice(0, max(first, 1)), slice(min(last, time.size - 1), time.size)
    return start, end, crossings


def settled_envelope(time_s, alpha_deg, growth: EnvelopeGrowth) -> tuple[float, float, str]:
    """The limit-cycle test (module docstring) on a record and its growth rates.

    Returns
    -------
    (settled growth per cycle or NaN, limit-cycle amplitude [deg] or NaN, why)
        The amplitude is finite only when the envelope settled after approaching; ``why``
        says which condition decided.
    """
    nan = math.nan
    if len(growth.reasons) < SETTLED_WINDOWS:
        return nan, nan, (f"{len(growth.reasons)} growth windows, fewer than the "
                          f"{SETTLED_WINDOWS} of a settled envelope")
    fitted = growth.fitted
    if not fitted[-SETTLED_WINDOWS:].all():
        last = next(r for r in reversed(growth.reasons[-SETTLED_WINDOWS:]) if r)
        return nan, nan, f"a window of the last {SETTLED_WINDOWS} is not fitted: {last}"
    per_cycle = float(np.max(np.abs(growth.growth_per_cycle[-SETTLED_WINDOWS:])))
    if per_cycle > SETTLED_GROWTH_PER_CYCLE:
        return per_cycle, nan, (f"envelope not settled: |sigma| T up to {per_cycle:.3g} per "
                                f"cycle over the last {SETTLED_WINDOWS + 1} cycles (limit "
                                f"{SETTLED_GROWTH_PER_CYCLE:g})")
    rates = growth.growth_per_cycle[-SETTLED_WINDOWS:]
    if rates.max() > REVERSAL_NOISE_PER_CYCLE and rates.min() < -REVERSAL_NOISE_PER_CYCLE:
        return per_cycle, nan, (f"envelope passes through an extremum: sigma T goes from "
                                f"{rates[0]:.3g} to {rates[-1]:.3g} per cycle over the last "
                                f"{SETTLED_WINDOWS + 1} cycles, changing sign: a transient, "
                                "not a limit cycle")
    settled = float(np.mean(growth.amplitude_deg[-SETTLED_WINDOWS:]))
    first = float(growth.amplitude_deg[np.flatnonzero(fitted)[0]])
    moved = max(settled / first, first / settled)
    if moved < APPROACH_FACTOR:
        return per_cycle, nan, (f"envelope settled at {settled:.4g} deg but never moved "
                                f"({moved:.3g}-fold from {first:.4g} deg, under "
                                f"{APPROACH_FACTOR:g}): a neutral oscillation")
    span = (growth.window_start_s[-SETTLED_WINDOWS], growth.window_end_s[-1])
    times, values = oscillation_peaks(time_s, alpha_deg)
    inside = (times >= span[0]) & (times <= span[1])
    amplitude = float(np.mean(np.abs(values[inside])))
    return per_cycle, amplitude, (f"limit cycle at {amplitude:.4g} deg: |sigma| T <= "
                                  f"{per_cycle:.2g} per cycle over the last "
                                  f"{SETTLED_WINDOWS + 1} cycles after the envelope moved "
                                  f"{moved:.3g}-fold from {first:.4g} deg")


def classify_regime(time_s, alpha_deg, termination: str,
                    growth: EnvelopeGrowth | None = None) -> RegimeResult:
    """Free-flight regime of an aeroshell angle-of-attack history.

    Parameters
    ----------
    time_s, alpha_deg
        The record [s], [deg] (at least 3 samples, finite, time increasing).
    termination
        The run's stop reason: 'mach', 'alpha', 'alpha_iad' or 'duration'.  A failed run
        ('solver-failure') has no regime.
    growth
        :func:`iadsim.analysis.growth.envelope_growth` of the record, when the caller has
        it already (computed here otherwise).

    Returns
    -------
    RegimeResult
        See the module docstring for the amplitude measure and the rules.
    """
    checks.one_of("termination", termination, COMPLETED)
    time, alpha = checked_record(time_s, alpha_deg)
    start, end, crossings = amplitude_windows(time, alpha)
    magnitude = np.abs(alpha)
    start_amplitude = float(magnitude[start].max())
    end_amplitude = float(magnitude[end].max())
    crossed = bool(crossings.size)
    windows = ((float(time[start][0]), float(time[start][-1])),
               (float(time[end][0]), float(time[end][-1])))
    growth = envelope_growth(time, alpha) if growth is None else growth
    settled, cycle_amplitude, settled_why = settled_envelope(time, alpha, growth)
    if termination in ANGLE_STOPS and not crossed:
        regime = "divergent"
        why = (f"stopped on the angle limit ({termination}) without alpha changing sign: "
               "driven past the limit, not oscillating about zero")
    elif termination not in ANGLE_STOPS and math.isfinite(cycle_amplitude):
        regime = "limit-cycle"
        why = settled_why
    elif end_amplitude < start_amplitude:
        regime = "stable"
        why = (f"oscillation about zero decays: end amplitude {end_amplitude:.4g} deg < "
               f"start {start_amplitude:.4g} deg")
    else:
        regime = "dynamically-unstable"
        why = (f"oscillation about zero grows: end amplitude {end_amplitude:.4g} deg >= "
               f"start {start_amplitude:.4g} deg")
        if termination in ANGLE_STOPS:
            why += f"; it grew through the angle limit (stop: {termination})"
    return RegimeResult(regime=regime, start_amplitude_deg=start_amplitude,
                        end_amplitude_deg=end_amplitude, crossed_zero=crossed,
                        termination=termination, explanation=why,
                        zero_crossings=int(crossings.size), start_window_s=windows[0],
                        end_window_s=windows[1],
                        limit_cycle_amplitude_deg=cycle_amplitude if regime == "limit-cycle"
                        else math.nan, settled_growth_per_cycle=settled)
