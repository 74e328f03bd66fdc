"""A recorded valve command replayed by the open-loop controller (``input.kind = "table"``).

The table is a CSV file with a header row naming its columns (lines that start with
``#`` are comments), read and checked as a table reference is
(:mod:`hydroknee.csv_columns`): the time ``input.time_column`` [s] and the command
``input.value_column`` [V]. Run time 0 is the table's first time plus
``input.table_start``; each row's command is held from its time until the next row's
(the last row's to the end of the run), as a rig's DAC holds each sample:

    u(t) = u_i  for  t_i <= t0 + table_start + t < t_{i+1}.

The open-loop controller applies it at every ``controller.sample_period``. A sample
reads the last row whose time is at most :data:`EARLY_FRACTION` of the table's smallest
spacing after it, so that times written with rounding, or a rig clock's jitter, do not
shift the hold by one sample. The rows are packed into the kernels' parameter vector
after the parameters and a table reference's spline (:func:`input_array`) and read
there (:func:`hydroknee.control.open_loop.table_command`).
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass

import numpy as np

from .csv_columns import problem, read_columns
from .scenario import Problem, ScenarioError

#: How early, as a fraction of the table's smallest spacing, a row counts as reached [-].
EARLY_FRACTION = 0.01
#: The fewest rows a table may have.
MIN_ROWS = 2


@dataclass(frozen=True)
class InputTable:
    """A recorded command read and checked (:func:`read_input_table`).

    Attributes
    ----------
    path : str
    times : ndarray
        Times of the rows [s], strictly increasing.
    values : ndarray
        The commands [V].
    lines : ndarray of int
        Line of the file of each row (1-based).
    sha256 : str
        SHA-256 of the file's bytes.
    """

    path: str
    times: np.ndarray
    values: np.ndarray
    lines: np.ndarray
    sha256: str

    @property
    def spacing(self) -> float:
        """The smallest time between two rows [s]."""
        return float(np.min(np.diff(self.times)))

    @property
    def covers(self) -> float:
        """The time the table drives from its first row [s]: to its last row, plus the
        last row held for one spacing."""
        return float(self.times[-1] - self.times[0] + (self.times[-1] - self.times[-2]))


def read_input_table(inp) -> InputTable:
    """Read and check the table of an ``input`` section.

    Parameters
    ----------
    inp : InputParams
        The input section (``file``, ``time_column``, ``value_column``).

    Returns
    -------
    InputTable

    Raises
    ------
    ScenarioError
        Naming the file, the column and the row (with its line) of what is wrong: a
        missing or unreadable file, a missing column, a cell that is not a finite
        number, a time that does not increase, fewer than two rows.
    """
    path = str(inp.file)
    if not path:
        raise problem("input.file", path, "a CSV file with a header row",
                      'input.kind = "table" needs a file')
    cols = read_columns(path, "input.file", [("input.time_column", inp.time_column),
                                             ("input.value_column", inp.value_column)],
                        time=inp.time_column, min_rows=MIN_ROWS,
                        min_rows_reason="a time between rows")
    return InputTable(path=path, times=cols.values[inp.time_column],
                      values=cols.values[inp.value_column], lines=cols.lines,
                      sha256=cols.sha256)


@functools.lru_cache(maxsize=32)
def _cached(path: str, stamp: tuple, time_column: str, value_column: str) -> InputTable:
    from .control.open_loop import InputParams

    return read_input_table(InputParams(kind="table", file=path, time_column=time_column,
                                        value_column=value_column))


def load(inp) -> InputTable:
    """The table of an ``input`` section, cached while the file is unchanged (its path,
    size and modification time)."""
    path = str(inp.file)
    try:
        st = os.stat(path)
        stamp = (st.st_size, st.st_mtime_ns)
    except (OSError, ValueError):  # ValueError: a NUL in the path (read_input_table says so)
        stamp = ()
    return _cached(path, stamp, inp.time_column, inp.value_column)


def forget() -> None:
    """Drop the cached tables (a file rewritten within one clock tick keeps its stamp)."""
    _cached.cache_clear()


def input_array(inp) -> tuple[np.ndarray, int, float]:
    """What the kernels read of a recorded command.

    Returns
    -------
    (array, n, tol)
        ``array``: the ``n`` row times from the run's start [s] (``t_i - t_0 -
        input.table_start``) then their ``n`` commands [V]; ``tol`` how early a row counts
        as reached [s] (:data:`EARLY_FRACTION` of the smallest spacing).
    """
    table = load(inp)
    times = table.times - table.times[0] - float(inp.table_start)
    return (np.concatenate([times, table.values]), len(times),
            EARLY_FRACTION * table.spacing)


def input_problems(scenario) -> list[Problem]:
    """The problems of a scenario's recorded command (``input.kind = "table"``): the
    table's own (:func:`read_input_table`), a run longer than the table drives, a
    ``table_start`` beyond it, and (a warning) rows closer than the sample period, some
    of which the sampler then never applies."""
    inp = scenario.input
    if inp.kind != "table":
        return []
    try:
        table = load(inp)
    except ScenarioError as exc:
        return list(exc.problems)
    problems = []
    covers = table.covers - inp.table_start
    if not inp.table_start < table.covers:
        problems.append(Problem(
            "input.table_start", inp.table_start, f"< {table.covers!r} s, the time "
            f"{table.path} drives", "the replay would start after the table's end"))
    elif scenario.simulation.duration > covers * (1.0 + 1e-9):
        problems.append(Problem(
            "simulation.duration", scenario.simulation.duration,
            f"<= {covers!r} s, what {table.path} drives from input.table_start "
            "(its last row held one spacing)",
            "the recorded command ends before the run does"))
    T = scenario.controller.sample_period
    if T > 0.0 and table.spacing < T * (1.0 - EARLY_FRACTION):
        i = int(np.argmin(np.diff(table.times))) + 1
        problems.append(Problem(
            "controller.sample_period", T,
            f"<= {table.spacing!r} s, the smallest spacing of {table.path}",
            f"{table.path}: column {inp.time_column!r}, row {i + 1} (line {table.lines[i]}): "
            f"rows {table.spacing:.6g} s apart, closer than the sample period: the "
            "sampler holds one command per period and skips the rows between",
            severity="warning"))
    return problems


__all__ = ["InputTable", "read_input_table", "load", "forget", "input_array", "input_problems",
           "EARLY_FRACTION", "MIN_ROWS"]
