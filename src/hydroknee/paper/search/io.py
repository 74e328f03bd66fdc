"""Search results as records: :func:`save_record` and :func:`load_record`.

A record holds :meth:`~hydroknee.paper.search.record.CalibrationResult.to_dict`
(or the retune's) in the JSON Lines format of :mod:`hydroknee.search_records`
(``data/search/NAME.jsonl``: a header line, then one line per row), numpy numbers as
Python numbers and non-finite numbers as ``null``. A calibration keeps its rows as
:func:`~hydroknee.paper.search.calibration.calibration_table` (``table``), to keep the
file small; loading it gives a record without ``rows``.
"""

from __future__ import annotations

import os
from pathlib import Path

from ...search_records import read_record, write_record
from .record import SearchResult, from_dict


def save_record(result: SearchResult, path: str | os.PathLike) -> Path:
    """Write a search result as a record (non-finite numbers as ``null``).

    A calibration's ``rows`` are written as its ``table``
    (:func:`~hydroknee.paper.search.calibration.calibration_table`, one list
    per row), to keep the file small.

    Parameters
    ----------
    result : CalibrationResult or RetuneResult
        What :func:`~hydroknee.paper.search.calibration.calibrate` or
        :func:`~hydroknee.paper.search.retune.retune` returned, or
        :func:`load_record` read.
    path : path
        File to write (``data/search/NAME.jsonl``); its directory is created.

    Returns
    -------
    Path
        ``path``.
    """
    return write_record(result.to_dict(), path)


def load_record(path: str | os.PathLike) -> SearchResult:
    """Read a file :func:`save_record` wrote.

    Returns
    -------
    CalibrationResult or RetuneResult
        By the record's ``"search"`` key; a calibration's ``rows`` are ``None`` (the
        file keeps them only as ``table``).

    Raises
    ------
    ValueError
        The file is not a record (naming the file and line), or not a search result.
    """
    return from_dict(read_record(path))
