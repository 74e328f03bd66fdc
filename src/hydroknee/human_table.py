"""The wearer's knee torque from a table (``[human] kind = "table"``).

A CSV table as the reference's (:mod:`hydroknee.csv_columns`): the time
``human.time_column`` [s] and the torque ``human.torque_column`` [N m], > 0 extending
the knee. Run time 0 is the table's first row; the torque is the cubic spline through
(``human.smoothing = 0``) or near (the smoothest within that RMS departure) the rows,
periodic with ``human.periodic`` (the last row closes the cycle: its torque repeats the
first within :data:`CLOSURE_TOLERANCE`). The spline is packed after the reference's
(:func:`hydroknee.sim.packing.pack`) and evaluated in the kernel by the reference's own
Horner kernel (:func:`hydroknee.reference_table.table_knee_reference`).
"""

from __future__ import annotations

import functools
import os

import numpy as np

from .csv_columns import read_columns
from .reference_table import MIN_ROWS, Table, fit_spline
from .scenario import Problem, ScenarioError

#: Largest gap between a periodic table's last and first torque [N m].
CLOSURE_TOLERANCE = 0.05


def read_human(human) -> Table:
    """Read and check the table of a ``[human]`` section (its ``angles`` are the torques
    [N m]).

    Raises
    ------
    ScenarioError
        As :func:`hydroknee.csv_columns.read_columns`, and for a smoothing not below the
        torques' RMS about their mean or a periodic table that does not close its cycle.
    """
    path = str(human.file)
    cols = read_columns(path, "human.file", [("human.time_column", human.time_column),
                                             ("human.torque_column", human.torque_column)],
                        time=human.time_column, min_rows=MIN_ROWS,
                        min_rows_reason="a cubic spline's points")
    t, tau, lines, sha = (cols.values[human.time_column], cols.values[human.torque_column],
                          cols.lines, cols.sha256)
    spread = float(np.std(tau))
    if human.smoothing > 0.0 and not human.smoothing < spread:
        raise ScenarioError([Problem(
            "human.smoothing", human.smoothing,
            f"< {spread:.6g} N m, the RMS of column {human.torque_column!r} about its mean "
            "(or 0: interpolation)",
            f"{path}: a departure as large as the torques' own spread lets the smoothest "
            "spline be a constant or a straight line")])
    if human.periodic and abs(tau[-1] - tau[0]) > CLOSURE_TOLERANCE:
        raise ScenarioError([Problem(
            "human.periodic", True,
            f"a last row repeating the first torque within {CLOSURE_TOLERANCE:g} N m, or "
            "human.periodic = false",
            f"{path}: column {human.torque_column!r}, row {len(tau)} (line {lines[-1]}): "
            f"a periodic table's last row closes the cycle, but its torque differs from "
            f"row 1's by {abs(tau[-1] - tau[0]):.4g} N m")])
    return Table(path=path, times=t, angles=tau, lines=np.array(lines), sha256=sha,
                 column=tau)


@functools.lru_cache(maxsize=16)
def _cached(path, stamp, time_column, torque_column, periodic, smoothing):
    from .leg_params import HumanParams

    human = HumanParams(kind="table", file=path, time_column=time_column,
                        torque_column=torque_column, periodic=periodic, smoothing=smoothing)
    table = read_human(human)
    breaks, coefs = fit_spline(table, periodic, smoothing)
    return table, breaks, coefs


def load_human(human):
    """``(table, breaks, coefs)`` of a human's table, cached while the file is unchanged."""
    path = str(human.file)
    try:
        st = os.stat(path)
        stamp = (st.st_size, st.st_mtime_ns)
    except (OSError, ValueError):
        stamp = ()
    return _cached(path, stamp, human.time_column, human.torque_column,
                   bool(human.periodic), float(human.smoothing))


def human_spline(human) -> tuple[np.ndarray, float, float]:
    """What the kernels read of a human's table: ``(array, t0, period)`` as
    :func:`hydroknee.reference_table.spline_array` (the breaks [s], then the
    coefficients [N m/s^k]; the first time [s]; the period, 0 when not repeated [s])."""
    table, breaks, coefs = load_human(human)
    period = table.span if human.periodic else 0.0
    return np.concatenate([breaks, coefs.ravel()]), float(table.times[0]), period


def human_torque_series(human, t) -> np.ndarray:
    """The human's torque [N m] at run times ``t`` [s] (zero for ``kind = "none"``),
    by the loop's kernel."""
    from .reference_table import _table_many

    t = np.atleast_1d(np.asarray(t, dtype=float))
    if human.kind != "table":
        return np.zeros_like(t)
    arr, t0, period = human_spline(human)
    out = np.empty((3, len(t)))
    _table_many(t, arr, (len(arr) - 1) // 5, t0, period, out)
    return out[0]


__all__ = ["read_human", "load_human", "human_spline", "human_torque_series",
           "CLOSURE_TOLERANCE"]
