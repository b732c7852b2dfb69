"""``iadsim.identify.fit`` against R: 3 parameters from one 5 s record, and a 5-shot multi-fit.

1. R: ``python /work/shared/bench/reference.py`` in this sitting, before and after.
2. One record: constant velocity, kappa_hat 5, eta_hat 1, stable C_mQ, 5 s at 200 /s
   (1,001 samples of alpha and Delta theta, 0.02 deg noise); kappa_hat, eta_hat and the
   aeroshell's C_mQ started 50 % off (plus alpha0 and q0 per shot).
3. Five records of the same vehicle (alpha0 = 3, 4, 5, 6, 7 deg, seeds 0-4): a multi-fit
   of the shared three and each record's initial conditions.

Times include the first call's compilation (in a fresh process, as a user's run); the
number of integrations (each one of the state with its sensitivities) is printed.
The issue's targets: one record <= 10 R, the multi-fit <= 30 R.

Usage::

    python benchmarks/bench_identify.py

Not a test: the numbers depend on the machine and its load.
"""

from __future__ import annotations

import time

from reference_time import reference_seconds


def main() -> None:
    from iadsim import config, paths
    from iadsim.identify import fit, synthetic_record
    from iadsim.simulate import simulate

    r_before = reference_seconds()
    estimate = ["interface.kappa_hat", "interface.eta_hat", "vehicle.aeroshell.aero.cmq_per_rad"]

    def tables(alpha0):
        return {"case": {"preset": "constant-velocity", "initial": {"alpha_deg": alpha0}},
                "vehicle": {"preset": "paper", "cmq": "stable"},
                "interface": {"kappa_hat": 5.0, "eta_hat": 1.0}}

    def record(alpha0, seed):
        run = config.from_dict(tables(alpha0))
        trajectory = simulate(run.vehicle, run.environment, run.case, run.solver)
        columns = ["alpha_deg", "delta_theta_deg"]
        return synthetic_record(trajectory, columns, dict.fromkeys(columns, 0.02), seed,
                                f"alpha0 {alpha0}")

    start = config.from_dict(paths.apply(paths.explicit_tables(tables(5.0)), {
        "interface.kappa_hat": 7.5, "interface.eta_hat": 0.5,
        "vehicle.aeroshell.aero.cmq_per_rad": -0.54}))
    one = [record(5.0, 0)]
    began = time.perf_counter()
    single = fit(start, one, estimate)
    single_s = time.perf_counter() - began
    shots = [record(a, s) for s, a in enumerate((3.0, 4.0, 5.0, 6.0, 7.0))]
    began = time.perf_counter()
    multi = fit(start, shots, estimate)
    multi_s = time.perf_counter() - began
    r_after = reference_seconds()
    r = 0.5 * (r_before + r_after)
    print(f"R = {r_before:.2f} s before, {r_after:.2f} s after")
    for name, result, seconds, target in (("one record", single, single_s, 10),
                                          ("5-shot multi-fit", multi, multi_s, 30)):
        print(f"{name}: {seconds:.2f} s = {seconds / r:.2f} R (target <= {target} R), "
              f"{result.integrations} integrations; {result.message}")
        for e in result.estimates[:3]:
            print(f"  {e.path}: {e.value:.5g} +- {e.std_error:.2g}")


if __name__ == "__main__":
    main()
