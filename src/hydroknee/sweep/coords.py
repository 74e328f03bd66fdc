"""A sweep store's coordinates as the report's tables read them: one selection per
combination of some dimensions' values, and a stored value as a plain Python value.
Shared by :mod:`hydroknee.sweep.report` and :mod:`hydroknee.sweep.review`."""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np


def python_value(v):
    """``v`` as a Python scalar when it is a numpy one (a coordinate, a stored metric)."""
    return v.item() if isinstance(v, np.generic) else v


def selections(ds, keep: list[str]) -> Iterator[dict]:
    """``{dimension: value}`` for every combination of the ``keep`` dimensions' values,
    in their order (the rows of a table pooled over the other dimensions)."""
    for combo in itertools.product(*(list(ds[k].values) for k in keep)):
        yield dict(zip(keep, [python_value(v) for v in combo]))


__all__ = ["python_value", "selections"]
