"""The base of every parameter record (:mod:`hydroknee.params` and each law's own
record in :mod:`hydroknee.control`): frozen, strict about unknown keys, finite numbers.

It sits below both, so that a law module declares its record without importing
:mod:`hydroknee.params`, which collects the laws' records from the registry
(:mod:`hydroknee.control.registry`).
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Record(BaseModel):
    """Base of all parameter records: frozen, strict about unknown keys, finite numbers."""

    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True,
                              allow_inf_nan=False)


__all__ = ["Record"]
