"""The search records as JSON Lines: :func:`write_record` and :func:`read_record`, the one
writer and the one reader of every record in the repository's ``data/search/`` (the
presets' searches, :mod:`hydroknee.paper.search.io`, and the fair tuning,
``tools/fair_search.py``).

A record is a JSON object (a dict). Its file ``NAME.jsonl`` holds one JSON value per
line, written with compact separators, keys in the record's own order, non-ASCII text
as it is (UTF-8), numpy numbers as Python numbers and non-finite numbers as ``null``:

- line 1, the header: ``{"format": "hydroknee-search-record", "version": 1, "record":
  R}``, ``R`` the record with every list stored under a key named ``"rows"`` (at any
  depth: ``searches.<controller>.rows``, a calibration's ``table.rows``, a retune's
  ``rows``) replaced by an empty list, so that the header keeps every key in its place;
- then one line per row, in the rows' order, list after list in the order of the
  record's keys: ``{"at": PATH, "row": ROW}``, ``PATH`` the keys (and, inside a list,
  the indices) from the record down to the ``"rows"`` key, e.g. ``["searches", "sf",
  "rows"]``.

A list under ``"rows"`` is taken out whole, rows inside its rows stay in their row's
line. Reading puts every row back in place, so that reading a file gives the record
written, and writing what was read gives the same bytes.

A file that is not such a record is refused with a :class:`ValueError` naming the file
and the line (a line that is not JSON, a first line without the format, a row whose
``at`` does not lead to one of the header's emptied ``"rows"`` lists).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .outputs import atomic_file

#: The header's ``"format"``.
FORMAT = "hydroknee-search-record"
#: The header's ``"version"``, the one this module writes and reads.
VERSION = 1
#: The key whose lists are written one row a line.
ROWS = "rows"
#: The separators of every line (no spaces).
SEPARATORS = (",", ":")


def jsonable(obj: Any) -> Any:
    """``obj`` with tuples as lists, dict keys as strings, numpy numbers as Python
    numbers and non-finite floats as ``None``."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _split(obj: Any, at: list, rows: list[tuple[list, list]]) -> Any:
    """``obj`` with its ``"rows"`` lists emptied, each appended to ``rows`` with its
    path."""
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            if k == ROWS and isinstance(v, list):
                rows.append(([*at, k], v))
                out[k] = []
            else:
                out[k] = _split(v, [*at, k], rows)
        return out
    if isinstance(obj, list):
        return [_split(v, [*at, i], rows) for i, v in enumerate(obj)]
    return obj


def record_lines(record: Mapping[str, Any]) -> Iterator[str]:
    """The lines of ``record``'s file, without their line ends."""
    rows: list[tuple[list, list]] = []
    header = _split(jsonable(record), [], rows)

    def dump(value: Any) -> str:
        return json.dumps(value, separators=SEPARATORS, ensure_ascii=False, allow_nan=False)

    yield dump({"format": FORMAT, "version": VERSION, "record": header})
    for at, values in rows:
        for row in values:
            yield dump({"at": at, "row": row})


def write_record(record: Mapping[str, Any], path: str | os.PathLike) -> Path:
    """Write ``record`` as JSON Lines (the module's format), atomically.

    Parameters
    ----------
    record : mapping
        The record, JSON values with numpy numbers and tuples allowed.
    path : path
        File to write (``data/search/NAME.jsonl``); its directory is created.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)  # documented: the directory is created
    with atomic_file(path) as fh:  # hydroknee.outputs: complete or not at all
        for line in record_lines(record):
            fh.write(line + "\n")
    return path


def _target(record: dict, at: Any) -> list | None:
    """The emptied ``"rows"`` list ``at`` leads to in ``record``, or ``None``."""
    if not isinstance(at, list) or not at or at[-1] != ROWS:
        return None
    node: Any = record
    for key in at:
        if isinstance(node, dict) and isinstance(key, str) and key in node:
            node = node[key]
        elif (isinstance(node, list) and isinstance(key, int) and not isinstance(key, bool)
              and 0 <= key < len(node)):
            node = node[key]
        else:
            return None
    return node if isinstance(node, list) else None


def read_record(path: str | os.PathLike) -> dict[str, Any]:
    """Read a record :func:`write_record` wrote.

    Returns
    -------
    dict
        The record, every row back in its ``"rows"`` list.

    Raises
    ------
    ValueError
        The file is not a record of this format; the message names the file and line.
    """
    path = Path(path)
    record: dict[str, Any] | None = None
    filled: set[int] = set()
    with open(path, encoding="utf-8") as fh:
        for n, line in enumerate(fh, start=1):
            try:
                value = json.loads(line)
            except json.JSONDecodeError as e:
                raise ValueError(f"{path}, line {n}: not JSON ({e.msg}, column {e.colno}); "
                                 f"a search record has one JSON value per line") from None
            if record is None:
                if not (isinstance(value, dict) and value.get("format") == FORMAT
                        and isinstance(value.get("record"), dict)):
                    raise ValueError(
                        f"{path}, line 1: not a search record; its first line holds "
                        f'{{"format": "{FORMAT}", "version": {VERSION}, "record": {{...}}}}')
                if value.get("version") != VERSION:
                    raise ValueError(f"{path}, line 1: version {value.get('version')!r}; "
                                     f"this reader reads version {VERSION}")
                record = value["record"]
                continue
            rows = _target(record, value.get("at")) if isinstance(value, dict) else None
            if rows is None or set(value) != {"at", "row"}:
                raise ValueError(
                    f'{path}, line {n}: not a row {{"at": [..., "{ROWS}"], "row": ...}} '
                    f"of a \"{ROWS}\" list in the record's first line")
            if id(rows) not in filled and rows:
                raise ValueError(f"{path}, line {n}: at {value['at']} is a list the first "
                                 f"line holds in full, not an emptied \"{ROWS}\" list")
            filled.add(id(rows))
            rows.append(value["row"])
    if record is None:
        raise ValueError(f"{path}: empty, not a search record")
    return record
