"""A recorded knee-angle trajectory as the reference (``reference.kind = "table"``).

The table is a CSV file with a header row naming its columns (lines that start with
``#`` are comments). Two of its columns are read: the time ``reference.time_column``
[s] and the knee angle ``reference.angle_column`` [``reference.angle_unit``]. The
desired knee angle of the linkage is

    qd(t) = S(t0 + t) + offset,

where ``t0`` is the table's first time (run time 0 is the table's first row), ``S``
is a cubic spline through (or near) the table's angles and ``offset`` is
``reference.offset`` (from the data's zero to the linkage's knee angle, in
``reference.angle_unit``). ``qd``, ``dqd/dt`` and ``d2qd/dt2`` are continuous:

- **interpolation** (``reference.smoothing = 0``): the cubic spline through every row;
  with ``reference.periodic`` the periodic one (the last row closes the cycle: its
  time is the period after the first row and its angle must repeat the first within
  :data:`CLOSURE_TOLERANCE`), continuous in value, slope and curvature across the wrap;
  otherwise the not-a-knot spline, and the run may not outlast the table.
- **smoothing** (``reference.smoothing = sigma > 0``): the smoothest cubic spline
  (FITPACK's ``splrep``, periodic when the table is) whose RMS departure from the
  table's angles is at most ``sigma`` (``sum (S(t_i) - q_i)^2 <= n sigma^2``). A
  measured trajectory carries noise and quantisation that the second derivative
  amplifies by about ``1/h^2`` for a sample spacing ``h``; smoothing by a few times
  the noise level removes it and lowers the peak acceleration the laws feed forward
  (``docs/your-exoskeleton.md`` shows by how much on the shipped example).

The spline's piecewise polynomials are packed into the kernels' parameter vector
(:func:`spline_array`) and evaluated there by Horner's rule
(:func:`table_knee_reference`), so the compiled loop never calls back into Python.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass

import numpy as np

from ._jit import kernel
from .csv_columns import problem as _problem, read_columns
from .scenario import Problem

#: The fewest rows a table may have: a cubic spline needs four points.
MIN_ROWS = 4
#: Largest gap between a periodic table's last and first angle [rad] (0.5 deg): the last
#: row closes the cycle.
CLOSURE_TOLERANCE = math.radians(0.5)
#: A table in ``rad`` whose angles exceed this in magnitude is taken for degrees [rad].
RADIAN_LIMIT = 2.0 * math.pi
#: A table in ``deg`` whose column spans less than this, all within +-:data:`RADIAN_LIMIT`,
#: looks like radians [deg]: a knee's whole range of motion is below 180 deg, so a knee
#: trajectory in radians spans less than pi in its numbers, while one in degrees that
#: spans less than pi degrees is a nearly constant posture (:func:`unit_problems`).
DEGREE_SPAN_LIMIT = math.pi

_UNIT = {"deg": math.pi / 180.0, "rad": 1.0}


@dataclass(frozen=True)
class Table:
    """A reference table read and checked (:func:`read_table`).

    Attributes
    ----------
    path : str
        The file read.
    times : ndarray
        Times of the rows [s], strictly increasing.
    angles : ndarray
        Knee angles of the linkage, ``unit x (angle column + offset)`` [rad].
    lines : ndarray of int
        Line of the file of each row (1-based, the header is line 1 or later).
    column : ndarray
        The angle column as read, without the offset [``reference.angle_unit``].
    sha256 : str
        SHA-256 of the file's bytes.
    """

    path: str
    times: np.ndarray
    angles: np.ndarray
    lines: np.ndarray
    sha256: str
    column: np.ndarray

    @property
    def span(self) -> float:
        """Time from the first to the last row [s] (the period of a periodic table)."""
        return float(self.times[-1] - self.times[0])


def read_table(ref) -> Table:
    """Read and check the table of a ``reference`` section.

    Parameters
    ----------
    ref : ReferenceParams
        The reference section (``file``, ``time_column``, ``angle_column``,
        ``angle_unit``, ``offset``, ``periodic``).

    Returns
    -------
    Table

    Raises
    ------
    ScenarioError
        Naming the file, the column and the row (with its line) of what is wrong: a
        missing or unreadable file, a missing column, a cell that is not a finite
        number, a time that does not increase, too few rows, angles in ``rad`` that
        can only be degrees, a smoothing not below the angles' RMS about their mean, a
        periodic table whose last row does not close the cycle.
    """
    path = str(ref.file)
    if not path:
        raise _problem("reference.file", path, "a CSV file with a header row",
                       'reference.kind = "table" needs a file')
    cols = read_columns(path, "reference.file",
                        [("reference.time_column", ref.time_column),
                         ("reference.angle_column", ref.angle_column)],
                        time=ref.time_column, min_rows=MIN_ROWS,
                        min_rows_reason="a cubic spline's points")
    t = cols.values[ref.time_column]
    lines = cols.lines
    raw = cols.values[ref.angle_column]
    if ref.angle_unit == "rad" and np.max(np.abs(raw + ref.offset)) > RADIAN_LIMIT:
        i = int(np.argmax(np.abs(raw + ref.offset)))
        raise _problem("reference.angle_unit", ref.angle_unit,
                       '"deg" for angles in degrees; "rad" for |angle + offset| <= 2 pi',
                       f"{path}: column {ref.angle_column!r}, row {i + 1} (line {lines[i]}): "
                       f"{float(raw[i])!r} + offset {ref.offset!r} exceeds 2 pi: these are "
                       "degrees")
    spread = float(np.std(raw))
    if ref.smoothing > 0.0 and not ref.smoothing < spread:
        raise _problem(
            "reference.smoothing", ref.smoothing,
            f"< {spread:.6g} {ref.angle_unit}, the RMS of column {ref.angle_column!r} about its "
            "mean (or 0: interpolation)",
            f"{path}: a departure as large as the angles' own spread lets the smoothest "
            "spline be a constant (periodic) or a straight line: the reference would not "
            "follow the table")
    q = _UNIT[ref.angle_unit] * (raw + ref.offset)
    if ref.periodic and abs(q[-1] - q[0]) > CLOSURE_TOLERANCE:
        raise _problem(
            "reference.periodic", True,
            f"a last row repeating the first angle within "
            f"{math.degrees(CLOSURE_TOLERANCE):g} deg, or reference.periodic = false",
            f"{path}: column {ref.angle_column!r}, row {len(q)} (line {lines[-1]}): a periodic "
            f"table's last row closes the cycle, but its angle differs from row 1's by "
            f"{math.degrees(abs(q[-1] - q[0])):.4g} deg")
    return Table(path=path, times=t, angles=q, lines=lines, sha256=cols.sha256, column=raw)


def unit_problems(ref, table: Table) -> list[Problem]:
    """Warnings about the unit of a table that :func:`read_table` accepted.

    A ``deg`` table whose column spans less than :data:`DEGREE_SPAN_LIMIT` with every
    value within +-2 pi holds, most likely, radians: an offset in degrees can bring such
    numbers into the linkage's reach, and the run then tracks an almost constant knee
    angle. It may also be a genuine small motion in degrees, hence a warning (an error
    under ``--strict``), naming ``reference.angle_unit``.

    Returns
    -------
    list of Problem
    """
    col = table.column
    if ref.angle_unit != "deg" or not np.all(np.abs(col) <= RADIAN_LIMIT):
        return []
    lo, hi = float(np.min(col)), float(np.max(col))
    if not hi - lo < DEGREE_SPAN_LIMIT:
        return []
    return [Problem(
        "reference.angle_unit", ref.angle_unit,
        f'"rad" for a column in radians; "deg" if the knee really moves less than '
        f"{DEGREE_SPAN_LIMIT:.3g} deg",
        f"{table.path}: column {ref.angle_column!r} spans {hi - lo:.4g} (from {lo:.4g} to "
        f"{hi:.4g}), every value within +-2 pi: these look like radians, which read as "
        f"degrees make a knee angle that moves {hi - lo:.4g} deg (reference.offset = "
        f"{ref.offset!r} deg brings it into the linkage's reach)", severity="warning")]


def fit_spline(table: Table, periodic: bool, smoothing: float) -> tuple[np.ndarray, np.ndarray]:
    """The cubic spline of a table as piecewise polynomials.

    Parameters
    ----------
    table : Table
    periodic : bool
        The periodic spline (period :attr:`Table.span`; the last row's angle is replaced
        by the first's), or the not-a-knot one.
    smoothing : float
        Largest RMS departure from the table's angles [rad]; 0 interpolates.

    Returns
    -------
    (breaks, coefs)
        ``breaks`` (n + 1,) [s] from the first to the last row; ``coefs`` (n, 4), the
        polynomial of interval ``i`` is ``c0 d^3 + c1 d^2 + c2 d + c3`` with
        ``d = t - breaks[i]`` [rad, rad/s^k].
    """
    from scipy.interpolate import PPoly, splrep

    t, q = table.times, table.angles.copy()
    if periodic:
        q[-1] = q[0]
    s = len(q) * smoothing ** 2
    tck = splrep(t, q, k=3, s=s, per=1 if periodic else 0)
    pp = PPoly.from_spline(tck)
    x, c = pp.x, pp.c
    lo, hi = t[0], t[-1]
    tol = 1e-12 * max(1.0, abs(hi - lo))
    keep = [i for i in range(len(x) - 1)
            if x[i + 1] > x[i] and x[i] >= lo - tol and x[i + 1] <= hi + tol]
    breaks = np.append(x[keep], x[keep[-1] + 1])
    return breaks, np.ascontiguousarray(c[:, keep].T)


@functools.lru_cache(maxsize=32)
def _cached(path: str, stamp: tuple, time_column: str, angle_column: str, angle_unit: str,
            offset: float, periodic: bool, smoothing: float):
    from .params import ReferenceParams

    ref = ReferenceParams(kind="table", file=path, time_column=time_column,
                          angle_column=angle_column, angle_unit=angle_unit, offset=offset,
                          periodic=periodic, smoothing=smoothing)
    table = read_table(ref)
    breaks, coefs = fit_spline(table, periodic, _UNIT[angle_unit] * smoothing)
    return table, breaks, coefs


def load(ref) -> tuple[Table, np.ndarray, np.ndarray]:
    """``(table, breaks, coefs)`` of a table reference, cached while the file is
    unchanged (its path, size and modification time)."""
    path = str(ref.file)
    try:
        st = os.stat(path)
        stamp = (st.st_size, st.st_mtime_ns)
    except (OSError, ValueError):  # ValueError: a NUL in the path (read_table says so)
        stamp = ()
    return _cached(path, stamp, ref.time_column, ref.angle_column, ref.angle_unit,
                   float(ref.offset), bool(ref.periodic), float(ref.smoothing))


def spline_array(ref) -> tuple[np.ndarray, float, float]:
    """What the kernels read of a table reference.

    Returns
    -------
    (array, t0, period)
        ``array``: the ``n + 1`` breaks [s] then the ``4 n`` coefficients, interval by
        interval (:func:`fit_spline`); ``t0`` the first time [s]; ``period`` the span of
        a periodic table [s], 0 for a table that is not repeated.
    """
    table, breaks, coefs = load(ref)
    period = table.span if ref.periodic else 0.0
    return np.concatenate([breaks, coefs.ravel()]), float(table.times[0]), period


@kernel
def table_knee_reference(t, p, base, n, t0, period):
    """Desired knee angle of a table and its derivatives at run time ``t`` [s].

    Parameters
    ----------
    t : float
        Run time [s]; the table's time is ``t0 + t``, wrapped into one period when
        ``period > 0``.
    p : ndarray
        Array holding the spline at ``p[base:]`` (:func:`spline_array`).
    base, n : int
        Where the spline starts and its number of intervals.
    t0, period : float
        The table's first time and its period (0: not repeated; beyond its ends the
        end polynomials extend it) [s].

    Returns
    -------
    tuple of float
        ``(qd [rad], dqd/dt [rad/s], d2qd/dt2 [rad/s^2])``.
    """
    if period > 0.0:
        tau = t - period * np.floor(t / period)
    else:
        tau = t
    tau += t0
    lo = 0
    hi = n - 1
    while lo < hi:  # the last interval i with breaks[i] <= tau (clamped to [0, n - 1])
        mid = (lo + hi + 1) // 2
        if p[base + mid] <= tau:
            lo = mid
        else:
            hi = mid - 1
    d = tau - p[base + lo]
    k = base + n + 1 + 4 * lo
    a0 = p[k]
    a1 = p[k + 1]
    a2 = p[k + 2]
    a3 = p[k + 3]
    q = ((a0 * d + a1) * d + a2) * d + a3
    dq = (3.0 * a0 * d + 2.0 * a1) * d + a2
    ddq = 6.0 * a0 * d + 2.0 * a1
    return q, dq, ddq


@kernel
def _table_many(t, arr, n, t0, period, out):
    for i in range(t.shape[0]):
        q, dq, ddq = table_knee_reference(t[i], arr, 0, n, t0, period)
        out[0, i] = q
        out[1, i] = dq
        out[2, i] = ddq


def knee_reference_series(ref, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Desired knee angle and its derivatives at run times ``t`` for either kind.

    Parameters
    ----------
    ref : ReferenceParams
    t : array_like
        Run times [s].

    Returns
    -------
    tuple of ndarray
        ``(qd [rad], dqd/dt [rad/s], d2qd/dt2 [rad/s^2])``, the same kernels as the loop
        (:func:`hydroknee.reference.knee_reference`, :func:`table_knee_reference`).
    """
    from .reference import knee_reference

    t = np.atleast_1d(np.asarray(t, dtype=float))
    if ref.kind != "table":
        q, dq, ddq = knee_reference(t, ref.mean_angle, ref.amplitude, ref.frequency)
        return (np.asarray(q, dtype=float), np.asarray(dq, dtype=float),
                np.asarray(ddq, dtype=float))
    arr, t0, period = spline_array(ref)
    out = np.empty((3, len(t)))
    _table_many(t, arr, (len(arr) - 1) // 5, t0, period, out)
    return out[0], out[1], out[2]


def rod_reference_start(ref, linkage) -> tuple[float, float]:
    """Desired rod position and velocity at run time 0, ``(x1d(0) [m], dx1d/dt(0)
    [m/s]``), for either kind of reference: ``qd(0)`` and ``dqd/dt(0)``
    (:func:`knee_reference_series`, the loop's kernels) through the linkage map (11)-(12)
    and its Jacobian, ``dx1d/dt = J qd'``. NaN outside the linkage's reach (validation
    refuses such a reference)."""
    from .plant.linkage import geometry, rod_from_angle

    q, dq, _ = knee_reference_series(ref, 0.0)
    g = geometry(linkage)
    with np.errstate(invalid="ignore"):
        x1d, J, _ = rod_from_angle(q, g.d5, g.d6, g.d7, g.q_offset)
    return float(x1d[0]), float(J[0] * dq[0])


def initial_rod_state(initial, ref, linkage) -> tuple[float, float]:
    """The initial rod position and velocity ``(x1(0) [m], x2(0) [m/s])``.

    Parameters
    ----------
    initial : InitialState
        ``rod_position`` and ``rod_velocity``, each a number or ``"reference"``: the rod
        starts on the reference, ``x1(0) = x1d(0)`` (and ``x2(0) = dx1d/dt(0)``), so that
        ``z1(0) = 0`` whatever the reference's offset or the mounting
        (:func:`rod_reference_start`).
    ref : ReferenceParams
    linkage : LinkageParams
        A configuration's ``linkage`` (a scenario's ``kinematics``).
    """
    x0, v0 = initial.rod_position, initial.rod_velocity
    if x0 == "reference" or v0 == "reference":
        x1d0, dx1d0 = rod_reference_start(ref, linkage)
        x0 = x1d0 if x0 == "reference" else x0
        v0 = dx1d0 if v0 == "reference" else v0
    return float(x0), float(v0)


def cycle(ref, duration: float) -> float:
    """The time over which a reference shows all it does [s]: one period of the
    sinusoid or of a periodic table, else the run's ``duration``."""
    if ref.kind != "table":
        return 1.0 / ref.frequency
    table = load(ref)[0]
    return table.span if ref.periodic else float(duration)


__all__ = ["knee_reference_series", "cycle", "rod_reference_start", "initial_rod_state", "Table", "read_table", "fit_spline", "load", "spline_array",
           "table_knee_reference", "unit_problems", "MIN_ROWS", "CLOSURE_TOLERANCE",
           "RADIAN_LIMIT", "DEGREE_SPAN_LIMIT"]
