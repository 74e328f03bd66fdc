"""The record of one thing wrong with a scenario, and of one cross-field check that finds
such things: a leaf of the package (it imports nothing of hydroknee), so that a law's
own module (:mod:`hydroknee.control`) can declare its checks
(:attr:`hydroknee.control.declaration.Law.checks`) without importing validation, which
sits above the laws. :mod:`hydroknee.scenario` and :mod:`hydroknee.validation`
re-export both names.
"""

from __future__ import annotations

from collections.abc import Callable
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


#: Key groups the checks read (a check's :attr:`Check.reads`): the cylinder's areas and
#: volumes, a table reference's keys, the linkage's, the reference's, and all that fix
#: the rod's stroke and the reference's rod positions.
PLANT_KEYS = tuple(f"plant.{k}" for k in ("area_b", "area_s", "volume_b", "volume_s"))
TABLE_KEYS = tuple(f"reference.{k}" for k in (
    "kind", "file", "time_column", "angle_column", "angle_unit", "periodic", "smoothing",
    "offset"))
LINKAGE_KEYS = ("kinematics.d1", "kinematics.d2", "kinematics.d3", "kinematics.d4")
REFERENCE_KEYS = ("reference.mean_angle", "reference.amplitude") + TABLE_KEYS
STROKE_KEYS = LINKAGE_KEYS + ("kinematics.d7",) + REFERENCE_KEYS + PLANT_KEYS

#: The places of the law's own checks among validation's
#: (:data:`hydroknee.validation.registry.CHECKS`): ``"initial"`` after the reference's
#: and the leg's checks (the initial state), ``"gains"`` after the reference's flow
#: margin, ``"sampled"`` after the sampling checks (the sampled loop).
STAGES = ("initial", "gains", "sampled")


@dataclass(frozen=True)
class Check:
    """One cross-field check.

    Attributes
    ----------
    name : str
        Short name (the list in the module docstring).
    reads : tuple of str
        Every key the check reads; it is skipped when one of them is invalid on its own,
        and its problems carry these keys as ``depends``.
    run : callable
        ``run(context) -> list of Problem``, ``context`` a
        :class:`hydroknee.validation.context.Context`.
    stage : str or None
        For a law's own check (:attr:`hydroknee.control.declaration.Law.checks`), the
        place among validation's checks where it runs, one of :data:`STAGES`; ``None``
        for validation's own.
    """

    name: str
    reads: tuple[str, ...]
    run: Callable[[Any], list[Problem]]
    stage: str | None = None

    def __post_init__(self):
        if self.stage is not None and self.stage not in STAGES:
            raise ValueError(f"check {self.name!r}: stage {self.stage!r}, expected one of "
                             f"{STAGES}")


__all__ = ["Problem", "NO_VALUE", "Check", "STAGES", "PLANT_KEYS", "TABLE_KEYS", "LINKAGE_KEYS",
           "REFERENCE_KEYS", "STROKE_KEYS"]
