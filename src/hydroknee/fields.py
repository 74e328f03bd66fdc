"""The base of every parameter record (:mod:`hydroknee.params` and each law's own
record in :mod:`hydroknee.control`): frozen, strict about unknown keys, finite numbers.

It sits below both, so that a law module declares its record without importing
:mod:`hydroknee.params`, which collects the laws' records from the registry
(:mod:`hydroknee.control.registry`).
"""

from __future__ import annotations

import warnings

from pydantic import BaseModel, ConfigDict


class Record(BaseModel):
    """Base of all parameter records: frozen, strict about unknown keys, finite numbers."""

    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True,
                              allow_inf_nan=False)


#: The sections' former names, still read (with a ``FutureWarning`` naming the new one)
#: in scenario files, ``--set`` keys, override dicts and ``Config(...)`` keywords.
RENAMED_SECTIONS: dict[str, str] = {"linkage": "kinematics", "sim": "simulation"}


def warn_renamed(old: str, new: str, stacklevel: int = 3, hint: str = "") -> None:
    """Issue the ``FutureWarning`` of a key or section given by its former name."""
    warnings.warn(f"{old} is deprecated: it is read as {new}; write {new} instead{hint}",
                  FutureWarning, stacklevel=stacklevel + 1)


__all__ = ["Record", "RENAMED_SECTIONS", "warn_renamed"]
