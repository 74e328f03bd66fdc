"""Numeric columns of a CSV table, read and checked once for every table a scenario or
a command reads: a recorded reference (:mod:`hydroknee.reference_table`), a recorded
open-loop input (:mod:`hydroknee.input_table`) and a rig's record
(``hydroknee identify``).

The file has a header row naming its columns; lines that start with ``#`` and blank
lines are skipped. Every problem is a :class:`~hydroknee.scenario.ScenarioError`
naming the key that chose the file or the column, the file, the column and the row
with its line: a missing or unreadable file, text that is not UTF-8, an empty table, a
missing column, a cell that is not a finite number, a time that does not increase, too
few rows.
"""

from __future__ import annotations

import csv
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .scenario import Problem, ScenarioError


@dataclass(frozen=True)
class Columns:
    """Columns read by :func:`read_columns`.

    Attributes
    ----------
    path : str
        The file read.
    names : list of str
        Every column the header row names.
    values : dict
        ``{column name: ndarray}`` of the columns asked for [their own units].
    lines : ndarray of int
        Line of the file of each row (1-based).
    header_line : int
        Line of the header row.
    sha256 : str
        SHA-256 of the file's bytes.
    """

    path: str
    names: list
    values: dict
    lines: np.ndarray
    header_line: int
    sha256: str


def problem(key: str, value, allowed: str, reason: str) -> ScenarioError:
    """A :class:`ScenarioError` with one problem."""
    return ScenarioError([Problem(key, value, allowed, reason)])


def read_columns(path: str, file_key: str, columns: list[tuple[str, str]], *,
                 time: str | None = None, min_rows: int = 1,
                 min_rows_reason: str = "") -> Columns:
    """Read the named columns of a CSV file, each cell a finite number.

    Parameters
    ----------
    path : str
        The file.
    file_key : str
        The key (or option) that named the file, for the file's problems
        (``reference.file``, ``input.file``, ``--data``).
    columns : list of (str, str)
        ``(key, column name)`` of each column to read; ``key`` (``reference.time_column``)
        is named when the header lacks the column.
    time : str, optional
        The name of the column that holds the time [s]: its values must increase strictly.
    min_rows : int
        The fewest rows below the header.
    min_rows_reason : str
        Why (``a cubic spline's points``).

    Returns
    -------
    Columns

    Raises
    ------
    ScenarioError
    """
    key = file_key
    if not path:
        raise problem(key, path, "a CSV file with a header row", f"{key} names no file")
    if "\x00" in path:
        raise problem(key, path, "a file path", "a path cannot contain a NUL character")
    what = key.split(".")[0].lstrip("-")
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise problem(key, path, "an existing CSV file (a relative path is read from the "
                      "scenario file's directory)", f"{what} table not found") from None
    except IsADirectoryError:
        raise problem(key, path, "a CSV file", "is a directory, not a table") from None
    except OSError as exc:
        raise problem(key, path, "a readable CSV file",
                      f"cannot be read ({exc.strerror})") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise problem(key, path, "UTF-8 text",
                      f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    rows = [(i + 1, line) for i, line in enumerate(text.splitlines())
            if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise problem(key, path, "a header row naming the columns, then one row per sample",
                      "the table is empty")
    header_line, header = rows[0]
    names = [c.strip() for c in next(csv.reader([header]))]
    index = {}
    for ck, name in columns:
        if name not in names:
            raise problem(ck, name, "one of the columns of " + path + ": "
                          + ", ".join(map(repr, names)),
                          f"{path}: no column {name!r} in the header row (line {header_line})")
        index[name] = names.index(name)
    wanted = list(dict.fromkeys(name for _, name in columns))
    out = {name: [] for name in wanted}
    lines = []
    allowed = ("finite numbers in every row of the " + ("column" if len(wanted) == 1 else
               "two columns" if len(wanted) == 2 else f"{len(wanted)} columns"))
    for row, (line, text_row) in enumerate(rows[1:], start=1):
        cells = next(csv.reader([text_row]))
        for name in wanted:
            j = index[name]
            cell = cells[j].strip() if j < len(cells) else ""
            try:
                v = float(cell)
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise problem(key, path, allowed,
                              f"{path}: column {name!r}, row {row} (line {line}): "
                              f"{cell!r} is not a finite number")
            out[name].append(v)
        lines.append(line)
    values = {name: np.array(v, dtype=float) for name, v in out.items()}
    n = len(lines)
    if n < min_rows:
        why = f" ({min_rows_reason})" if min_rows_reason else ""
        raise problem(key, path, f"at least {min_rows} rows{why}",
                      f"{path}: {n} row(s) below the header (line {header_line})")
    if time is not None and n > 1:
        t = values[time]
        dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.argmax(dt <= 0)) + 1
            raise problem(key, path, f"strictly increasing values of column {time!r}",
                          f"{path}: column {time!r}, row {i + 1} (line {lines[i]}): "
                          f"the time {float(t[i])!r} s does not increase from row {i} "
                          f"({float(t[i - 1])!r} s)")
    return Columns(path=path, names=names, values=values, lines=np.array(lines, dtype=int),
                   header_line=header_line, sha256=hashlib.sha256(data).hexdigest())


__all__ = ["Columns", "read_columns", "problem"]
