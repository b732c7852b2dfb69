"""Small validators used at construction time.  They raise :class:`InputError`."""

import math
from numbers import Real

from iadsim.errors import InputError


def finite(field: str, value: object) -> float:
    """Return ``value`` as a float, requiring a finite real number."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise InputError(field, "be a real number", value)
    number = float(value)
    if not math.isfinite(number):
        raise InputError(field, "be finite", value)
    return number


def positive(field: str, value: object) -> float:
    number = finite(field, value)
    if number <= 0.0:
        raise InputError(field, "be > 0", value)
    return number


def non_negative(field: str, value: object) -> float:
    number = finite(field, value)
    if number < 0.0:
        raise InputError(field, "be >= 0", value)
    return number


def in_range(field: str, value: object, low: float, high: float) -> float:
    number = finite(field, value)
    if not low <= number <= high:
        raise InputError(field, f"lie in [{low}, {high}]", value)
    return number


def one_of(field: str, value: object, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise InputError(field, f"be one of {', '.join(choices)}", value)
    return value  # type: ignore[return-value]
