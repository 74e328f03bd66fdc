"""Reading a CSV table of two columns over time: the one reader of the reference's
table (:mod:`hydroknee.reference_table`) and the human's torque
(:mod:`hydroknee.human_table`), each error naming its section's key, the file, the
column and the row with its line."""

from __future__ import annotations

import csv
import hashlib
import math
from pathlib import Path

import numpy as np

from .scenario import Problem, ScenarioError

#: The fewest rows a table may have: a cubic spline needs four points.
MIN_ROWS = 4


def _problem(key: str, value, allowed: str, reason: str) -> ScenarioError:
    return ScenarioError([Problem(key, value, allowed, reason)])


def read_columns(section: str, file: str, columns: tuple[tuple[str, str], ...]):
    """Read the time and one value column of a CSV table with a header row.

    Parameters
    ----------
    section : str
        The scenario section whose keys the errors name (``reference``, ``human``).
    file : str
        The table's path (the key ``<section>.file``).
    columns : ((str, str), (str, str))
        ``((key, column name), ...)`` of the time column then the value column, the key
        the section's (``time_column``, ``angle_column``).

    Returns
    -------
    tuple
        ``(path, times [s], values, lines, sha256)``: the rows' times and values as
        read, the file's line of each row (1-based) and the SHA-256 of its bytes.

    Raises
    ------
    ScenarioError
        A missing or unreadable file, a missing column, a cell that is not a finite
        number, a time that does not increase, fewer than :data:`MIN_ROWS` rows.
    """
    path = str(file)
    key = f"{section}.file"
    if not path:
        raise _problem(key, path, "a CSV file with a header row",
                       f'{section}.kind = "table" needs a file')
    if "\x00" in path:
        raise _problem(key, path, "a file path", "a path cannot contain a NUL character")
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise _problem(key, path, "an existing CSV file (a relative path is read from the "
                       "scenario file's directory)", "reference table not found") from None
    except IsADirectoryError:
        raise _problem(key, path, "a CSV file", "is a directory, not a table") from None
    except OSError as exc:
        raise _problem(key, path, "a readable CSV file",
                       f"cannot be read ({exc.strerror})") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise _problem(key, path, "UTF-8 text",
                       f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    rows = [(i + 1, line) for i, line in enumerate(text.splitlines())
            if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise _problem(key, path, "a header row naming the columns, then one row per sample",
                       "the table is empty")
    header_line, header = rows[0]
    names = [c.strip() for c in next(csv.reader([header]))]
    cols = {}
    for ck, name in columns:
        if name not in names:
            raise _problem(f"{section}.{ck}", name,
                           "one of the columns of " + path + ": " + ", ".join(map(repr, names)),
                           f"{path}: no column {name!r} in the header row (line {header_line})")
        cols[ck] = names.index(name)
    times, angles, lines = [], [], []
    for row, (line, text_row) in enumerate(rows[1:], start=1):
        cells = next(csv.reader([text_row]))
        values = []
        for ck, name in columns:
            j = cols[ck]
            cell = cells[j].strip() if j < len(cells) else ""
            try:
                v = float(cell)
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise _problem(key, path, "finite numbers in every row of the two columns",
                               f"{path}: column {name!r}, row {row} (line {line}): "
                               f"{cell!r} is not a finite number")
            values.append(v)
        times.append(values[0])
        angles.append(values[1])
        lines.append(line)
    t = np.array(times)
    if len(t) < MIN_ROWS:
        raise _problem(key, path, f"at least {MIN_ROWS} rows (a cubic spline's points)",
                       f"{path}: {len(t)} row(s) below the header (line {header_line})")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0)) + 1
        raise _problem(key, path, f"strictly increasing values of column {columns[0][1]!r}",
                       f"{path}: column {columns[0][1]!r}, row {i + 1} (line {lines[i]}): "
                       f"the time {float(t[i])!r} s does not increase from row {i} "
                       f"({float(t[i - 1])!r} s)")
    return path, t, np.array(angles), lines, hashlib.sha256(data).hexdigest()
