"""Exceptions raised for bad input; the CLI turns them into one-line messages."""


class IadsimError(Exception):
    """Base class of every error iadsim raises on purpose."""


class InputError(IadsimError, ValueError):
    """A value breaks a rule.  The message names the field, the rule and the value."""

    def __init__(self, field: str, rule: str, value: object, hint: str = "") -> None:
        self.field = field
        self.rule = rule
        self.value = value
        message = f"{field}: must {rule}; got {value!r}"
        if hint:
            message += f" ({hint})"
        super().__init__(message)

    def within(self, prefix: str) -> "InputError":
        """The same error with its field placed under ``prefix`` (``a.b`` style)."""
        return InputError(f"{prefix}.{self.field}" if prefix else self.field, self.rule, self.value)
