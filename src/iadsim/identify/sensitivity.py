"""Simulated outputs and their sensitivities to the estimated parameters, through the
integrator: the forward sensitivity equations.

For y' = f(t, y; p) the sensitivity S = dy/dp obeys S' = (df/dy) S + df/dp, S(t0) =
dy0/dp.  Both products are exact forward-mode derivatives (``jax.jvp``) of the one vector
field of :mod:`iadsim.dynamics`, the parameter's direction being the change of the equations'
numbers (masses, coefficients, the interface's kappa and eta...) per unit of the
configuration value, which comes from building the configuration at p +- dp (an algebraic
map: accurate to ~1e-10 relative).  The augmented system [y, S] is integrated at the run's
tolerances by diffrax (Dopri8, a PID controller) in one compiled program per model
structure, so the sensitivities are those of the integrated solution, not finite
differences of whole runs (checked against them: tests/validation/test_identify.py).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from iadsim import config, paths
from iadsim.case import initial_state_vector
from iadsim.dynamics import equations_for
from iadsim.errors import InputError

DEG = math.pi / 180.0
#: Relative step of the configuration value for the direction of the equations' numbers.
DIRECTION_STEP = 1e-6


def run_at(explicit: dict, values: dict):
    """The validated run of the explicit tables with ``values`` ({path: number}) set."""
    return config.from_dict(paths.apply(explicit, values))


def _model(run):
    eom = equations_for(run.vehicle, run.environment, run.case)
    sound = float(run.environment.atmosphere.speed_of_sound(run.case.initial.altitude_m))
    return eom, initial_state_vector(run.case.initial, sound)


def directions(explicit: dict, values: dict, names: list[str]):
    """(eom, y0, [(eom tangent leaves, y0 tangent)] per name) at ``values``."""
    import jax

    eom, y0 = _model(run_at(explicit, values))
    _register(eom)
    leaves, tree = jax.tree_util.tree_flatten(eom)
    out = []
    for name in names:
        value = float(values[name])
        step = DIRECTION_STEP * max(abs(value), 1e-3)
        sides = []
        for sign in (1.0, -1.0):
            try:
                sides.append(_model(run_at(explicit, {**values, name: value + sign * step})))
            except InputError:  # at a bound (0 for a positive value): one-sided
                sides.append(None)
        if sides[0] is None and sides[1] is None:
            raise InputError(name, "be a value the configuration accepts on either side",
                             value)
        plus, minus = (sides[0] or (eom, y0)), (sides[1] or (eom, y0))
        width = step * (2.0 if sides[0] and sides[1] else 1.0)
        plus_leaves, plus_tree = jax.tree_util.tree_flatten(plus[0])
        minus_leaves, _ = jax.tree_util.tree_flatten(minus[0])
        if plus_tree != tree:
            raise InputError(name, "change numbers of the model, not its structure "
                             "(e.g. not a model name)", value)
        tangent = [(np.asarray(a, dtype=float) - np.asarray(b, dtype=float)) / width
                   for a, b in zip(plus_leaves, minus_leaves, strict=True)]
        out.append((tangent, (plus[1] - minus[1]) / width))
    return eom, y0, tree, out


def _register(eom) -> None:
    from iadsim.backends.jax_linalg import register_pytrees

    register_pytrees(eom)


#: Directions and samples are padded to multiples of these (zero directions, the last time
#: repeated), so that fits of a few parameters and records of similar length share one
#: compiled program.
DIRECTION_BUCKET = 4
SAMPLE_BUCKET = 1024
#: Most steps of one integration (a stiff hinge, kappa_hat 1e3, needs ~1e4 over 5 s).
MAX_STEPS = 1_000_000


@functools.cache
def _program():
    """The jitted solve of the augmented system (compiled once per model structure and
    number of samples): diffrax's Dopri8 with a PID controller at the run's tolerances,
    saving at the record's times, then the outputs and their sensitivities."""
    import diffrax
    import jax
    import jax.numpy as jnp

    from iadsim.backends.jax_linalg import XP

    def augmented(t, z, args):
        eom, tangents = args
        y, s = z[0], z[1]
        f = eom(t, y, xp=XP)

        def column(s_i, d_i):
            return jax.jvp(lambda yy, ee: ee(t, yy, xp=XP), (y, eom), (s_i, d_i))[1]

        return f, jax.vmap(column)(s, tangents)

    def outputs(y):
        u, w = y[0], y[1]
        delta = y[4] - y[5]
        u_iad = u * jnp.cos(delta) + w * jnp.sin(delta)
        w_iad = -u * jnp.sin(delta) + w * jnp.cos(delta)
        return jnp.stack([jnp.arctan2(w, u), jnp.arctan2(w_iad, u_iad), delta, y[2], y[3],
                          y[4], y[5]]) / DEG

    def output_sensitivities(y, s):
        return outputs(y), jax.vmap(lambda s_i: jax.jvp(outputs, (y,), (s_i,))[1])(s)

    def solve(eom, tangents, y0, s0, times, rtol, atol):
        solution = diffrax.diffeqsolve(
            diffrax.ODETerm(augmented), diffrax.Dopri8(), times[0], times[-1], None,
            (y0, s0), args=(eom, tangents), saveat=diffrax.SaveAt(ts=times),
            stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol),
            max_steps=MAX_STEPS, throw=False)
        states, sens = solution.ys
        value, d_value = jax.vmap(output_sensitivities)(states, sens)
        return value, d_value, solution.result == diffrax.RESULTS.successful, \
            solution.stats["num_steps"]

    return jax.jit(solve)


#: Output columns in the order of the jitted output map (iadsim.identify.OUTPUT_COLUMNS).
OUTPUT_ORDER = ("alpha_deg", "alpha_iad_deg", "delta_theta_deg", "q_rate_deg_s",
                "q_rate_iad_deg_s", "theta_deg", "theta_iad_deg")


class IntegrationError(RuntimeError):
    """The augmented system could not be integrated over the record (reason in args)."""


def simulate_with_sensitivities(eom, y0, tree, tangents, times, solver):
    """(outputs (T, 7), d outputs / dp (T, n, 7), steps) at ``times``, y0 at times[0].

    ``tangents``: [(eom tangent leaves, y0 tangent)] per parameter (:func:`directions`);
    an empty list integrates the state alone (n = 0).
    """
    import jax
    import jax.numpy as jnp

    n = len(tangents)
    width = DIRECTION_BUCKET * max(1, -(-n // DIRECTION_BUCKET))  # zero directions pad n
    samples = len(times)
    length = SAMPLE_BUCKET * max(1, -(-samples // SAMPLE_BUCKET))  # the last time repeated
    leaves = jax.tree_util.tree_leaves(eom)
    stacked = jax.tree_util.tree_unflatten(tree, [
        jnp.asarray(np.stack([t[0][k] for t in tangents]
                             + [np.zeros(np.shape(leaves[k]))] * (width - n)))
        for k in range(tree.num_leaves)])
    s0 = np.zeros((width, 8))
    s0[:n] = np.array([t[1] for t in tangents], dtype=float).reshape(n, 8)
    padded = np.concatenate([np.asarray(times, dtype=float),
                             np.full(length - samples, float(times[-1]))])
    value, d_value, ok, steps = _program()(eom, stacked, jnp.asarray(y0), jnp.asarray(s0),
                                          jnp.asarray(padded), solver.rtol, solver.atol)
    value, d_value = np.asarray(value)[:samples], np.asarray(d_value)[:samples, :n]
    if not bool(ok) or not (np.all(np.isfinite(value)) and np.all(np.isfinite(d_value))):
        raise IntegrationError(f"the integration over the record failed after "
                               f"{int(steps)} steps")
    return value, d_value, int(steps)
