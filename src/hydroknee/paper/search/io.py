"""Search results as JSON files: :func:`save_json` and :func:`load_json`.

A file holds :meth:`~hydroknee.paper.search.record.CalibrationResult.to_dict`
(or the retune's), written by :func:`json.dump` with one-space indentation, numpy
numbers as Python numbers and non-finite numbers as ``null``. A calibration keeps
its rows as :func:`~hydroknee.paper.search.calibration.calibration_table`
(``table``), to keep the file small; loading it gives a record without ``rows``.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from ...outputs import atomic_file
from .record import SearchResult, from_dict

#: Indentation of the JSON files.
INDENT = 1


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def save_json(result: SearchResult, path: str | os.PathLike) -> Path:
    """Write a search result as JSON (non-finite numbers as ``null``).

    A calibration's ``rows`` are written as its ``table``
    (:func:`~hydroknee.paper.search.calibration.calibration_table`, one list
    per row), to keep the file small.

    Parameters
    ----------
    result : CalibrationResult or RetuneResult
        What :func:`~hydroknee.paper.search.calibration.calibrate` or
        :func:`~hydroknee.paper.search.retune.retune` returned, or
        :func:`load_json` read.
    path : path
        File to write; its directory is created.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    data = _jsonable(result.to_dict())
    path.parent.mkdir(parents=True, exist_ok=True)  # documented: the directory is created
    with atomic_file(path) as fh:  # hydroknee.outputs: complete or not at all
        json.dump(data, fh, indent=INDENT, allow_nan=False)
        fh.write("\n")
    return path


def load_json(path: str | os.PathLike) -> SearchResult:
    """Read a file :func:`save_json` wrote.

    Returns
    -------
    CalibrationResult or RetuneResult
        By the file's ``"search"`` key; a calibration's ``rows`` are ``None`` (the
        file keeps them only as ``table``).
    """
    with open(path) as fh:
        return from_dict(json.load(fh))
