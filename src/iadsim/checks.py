"""Small validators used at construction time.  They raise :class:`InputError`."""

import csv
import math
from numbers import Real
from pathlib import Path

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


def known_keys(table: object, allowed: tuple[str, ...], prefix: str) -> None:
    """A TOML table holds only ``allowed`` keys (``prefix`` names it in the error)."""
    if not isinstance(table, dict):
        raise InputError(prefix, "be a table", table)
    for key in table:
        if key not in allowed:
            raise InputError(f"{prefix}.{key}", f"be a known key ({', '.join(allowed)})", key)


def csv_header_and_rows(path, columns_hint: str):
    """Header cells and numbered data lines of a CSV text file; ``#`` lines and blank lines
    are skipped.  Returns ``(header_line_number, header_cells, [(number, line), ...])``."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(str(path), "be UTF-8 text", "binary data") from None
    rows = [(number, line) for number, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise InputError(str(path), f"have a header row ({columns_hint})", "empty file")
    header_number, header_text = rows[0]
    header = [name.strip() for name in next(csv.reader([header_text]))]
    return header_number, header, rows[1:]


def integer_at_least(field: str, value: object, low: int) -> int:
    """An ``int`` (not a bool) of at least ``low``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise InputError(field, f"be an integer >= {low}", value)
    return value
