"""Verdicts of the paper's claims: each claim's rule is a conjunction of tests, each test
evaluated with the failed cells counted against the claim and for it
(:mod:`iadsim.reproduce.claims` states the claims).

- ``reproduced``: the rule holds even if every failed cell the claim needs disagreed;
- ``not reproduced``: the rule fails even if every failed cell the claim needs agreed;
- ``undetermined``: fewer valid cells (or runs) than the minimum, or the failed cells
  decide the outcome.
"""

from __future__ import annotations

from dataclasses import dataclass

REPRODUCED = "reproduced"
NOT_REPRODUCED = "not reproduced"
UNDETERMINED = "undetermined"
VERDICTS = (REPRODUCED, NOT_REPRODUCED, UNDETERMINED)


@dataclass(frozen=True)
class Test:
    """One condition of a claim, evaluated with the failed cells counted against the claim
    (``worst``) and for it (``best``); ``what`` names it for the reason."""

    what: str
    worst: bool
    best: bool


@dataclass(frozen=True)
class Count:
    """A measured count: ``valid`` cells measured, ``failed`` cells that the measurement
    needs but could not use."""

    what: str
    valid: int
    failed: int
    minimum: int


def share_at_least(what, agree, valid, failed, threshold) -> Test:
    """At least ``threshold`` of the cells agree (failed cells in the denominator)."""
    total = valid + failed
    return Test(what, bool(total) and agree >= threshold * total,
                bool(total) and agree + failed >= threshold * total)


def changes_at_most(what, changed, valid, failed, threshold) -> Test:
    """At most ``threshold`` of the cells change (failed cells may have changed)."""
    total = valid + failed
    return Test(what, changed + failed <= threshold * total, changed <= threshold * total)


def at_least(what, count, failed, minimum) -> Test:
    """At least ``minimum`` cells of a kind (a failed cell may have been one)."""
    return Test(what, count >= minimum, count + failed >= minimum)


def none_of(what, count, failed) -> Test:
    """No cell of a kind (a failed cell may have been one)."""
    return Test(what, count == 0 and failed == 0, count == 0)


def single(what, holds: bool, known: bool) -> Test:
    """A condition on one run: unknown when the run failed."""
    return Test(what, known and holds, (not known) or holds)


def judge(tests: list[Test], counts: list[Count]) -> tuple[str, str]:
    """(verdict, reason) of a claim whose rule is the conjunction of ``tests``.

    Too few valid cells for any count: undetermined.  Otherwise a test that fails even with
    the failed cells counted for the claim: not reproduced; a test that holds only with
    them counted for it: undetermined; else reproduced."""
    short = [c for c in counts if c.valid < c.minimum]
    if short:
        return UNDETERMINED, "too few valid: " + "; ".join(
            f"{c.what}: {c.valid}, fewer than the {c.minimum} needed"
            + (f" ({c.failed} failed)" if c.failed else "") for c in short)
    failing = [t.what for t in tests if not t.best]
    if failing:
        return NOT_REPRODUCED, "fails: " + "; ".join(failing)
    open_tests = [t.what for t in tests if not t.worst]
    if open_tests:
        failed = sum(c.failed for c in counts)
        return UNDETERMINED, (f"failed cells or runs decide it ({failed} failed): holds "
                              "only if they agree: " + "; ".join(open_tests))
    return REPRODUCED, "holds: " + "; ".join(t.what for t in tests)
