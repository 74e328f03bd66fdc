"""Problems with a scenario: one record per wrong key, and the error that carries them."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


from ..problems import NO_VALUE, Problem  # noqa: F401 - the record's home is the leaf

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
