"""Problems with a scenario: one record per wrong key, and the error that carries them."""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a scenario.

    Attributes
    ----------
    key : str
        Dotted key the problem is about (``plant.mass``), or a file name / option.
    value : object
        The value given (``None`` when there is none, e.g. an unreadable file).
    allowed : str
        What is allowed, with units (``> 0 kg``).
    reason : str
        Why the value is wrong.
    severity : str
        ``"error"`` or ``"warning"`` (a warning becomes an error with ``--strict`` or
        ``validation.strict = true``).
    depends : tuple of str
        Every key the check read (used to drop a cross-field check that read a key
        already reported as invalid).
    """

    key: str
    value: Any
    allowed: str
    reason: str
    severity: str = "error"
    depends: tuple[str, ...] = field(default=(), compare=False)

    def __str__(self) -> str:
        value = "" if self.value is NO_VALUE else f" = {_show(self.value)}"
        allowed = f"; allowed: {self.allowed}" if self.allowed else ""
        return f"{self.key}{value}: {self.reason}{allowed}"

    def within(self, where: str) -> Problem:
        """This problem with ``where`` (e.g. the batch variation it is in) added to its
        reason."""
        return Problem(self.key, self.value, self.allowed, f"{self.reason} ({where})",
                       self.severity, self.depends)

    def as_error(self, why: str) -> Problem:
        """This problem with severity ``error`` (a warning made an error by ``why``)."""
        return Problem(self.key, self.value, self.allowed, f"{self.reason} ({why})", "error",
                       self.depends)


class _NoValue:
    """Marks a problem without a value (an unreadable file, a missing key)."""

    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return "<no value>"


#: The value of a :class:`Problem` about something that has none.
NO_VALUE = _NoValue()


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, dict):
        return "{...}"
    if isinstance(value, str):
        return repr(value)
    return repr(value)


class ScenarioError(ValueError):
    """A scenario that cannot be run; :attr:`problems` lists every reason."""

    def __init__(self, problems: list[Problem], warnings: list[Problem] | None = None):
        self.problems = list(problems)
        self.warnings = list(warnings or [])
        super().__init__(self.message())

    def message(self) -> str:
        """All problems, one per line."""
        n = len(self.problems)
        head = "invalid scenario" if n == 1 else f"invalid scenario ({n} problems)"
        return head + ":\n  " + "\n  ".join(str(p) for p in self.problems)


class ScenarioWarning(UserWarning):
    """A warning about a scenario (the Python API's form of a CLI warning)."""


def split(problems: Iterable[Problem], strict: bool) -> tuple[list[Problem], list[Problem]]:
    """``(errors, warnings)``; with ``strict`` every warning is an error."""
    errors, warnings = [], []
    for p in problems:
        if p.severity == "error":
            errors.append(p)
        elif strict:
            errors.append(p.as_error("a warning, an error under --strict / validation.strict"))
        else:
            warnings.append(p)
    return errors, warnings


def did_you_mean(word: str, candidates) -> str:
    close = difflib.get_close_matches(str(word), list(candidates), n=3, cutoff=0.6)
    if not close:
        return ""
    return "; did you mean " + " or ".join(repr(c) for c in close) + "?"
