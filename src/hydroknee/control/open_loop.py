"""The open-loop controller's command: a given signal, no feedback (``[input]``).

It characterises a plant before the loop is closed: a step response, the steady rod
speed at full command, a frequency response from a chirp
(:mod:`hydroknee.experiments.bode`), the replay of a rig's recorded command
(``input.kind = "table"``, :mod:`hydroknee.input_table`; ``hydroknee identify``). The
signal is applied by the sampler at every ``controller.sample_period``, as a DAC would.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from .._jit import kernel
from .. import layout as L
from ..fields import Record
from .declaration import Style


class InputParams(Record):
    """The open-loop controller's valve command (controller.open_loop = true).

    Before ``start_time`` the command is ``offset``; from it on ``constant`` stays at
    ``offset``, ``step`` is ``offset + amplitude``, ``sine`` is ``offset + amplitude
    sin(2 pi frequency (t - start_time))`` and ``chirp`` a linear sweep from
    ``frequency`` at ``start_time`` to ``frequency_end`` at the end of the run
    (:func:`input_command`). ``table`` replays a recorded command, each row's value held
    from its time until the next row's (:func:`table_command`); offset, amplitude,
    frequencies and start time do not apply to it.
    """

    kind: Literal["constant", "step", "sine", "chirp", "table"] = Field(
        "constant", description="the signal: constant, step, sine, a linear chirp, or a "
        "table of recorded commands (file, time_column, value_column)")
    offset: float = Field(0.0, description="command before start_time and mean of the signal [V]")
    amplitude: float = Field(0.0, description="step height, or amplitude of the sine and chirp [V]")
    frequency: float = Field(1.0, gt=0, description="frequency of the sine; start frequency of "
                             "the chirp [Hz]")
    frequency_end: float = Field(100.0, gt=0, description="frequency of the chirp at the end "
                                 "of the run [Hz]")
    start_time: float = Field(0.0, ge=0, description="time at which the step, sine or chirp "
                              "starts [s]")
    file: str = Field(
        "", description="CSV table of the recorded command (kind = \"table\"); a relative "
        "path is read from the scenario file's directory (from the working directory for "
        "--set) [path]")
    time_column: str = Field("time", description="column of the table holding the time [s]")
    value_column: str = Field("u", description="column of the table holding the command [V]")
    table_start: float = Field(
        0.0, ge=0, description="run time 0 replays the table from its first time plus this "
        "(a part of a record) [s]")


@kernel
def input_command(t, kind, offset, amplitude, f0, f1, t0, t1):
    """The open-loop command at time ``t`` [V].

    Parameters
    ----------
    t : float
        Time [s].
    kind : float
        ``layout.IN_CONSTANT``, ``IN_STEP``, ``IN_SINE`` or ``IN_CHIRP``.
    offset, amplitude : float
        Mean (and value before ``t0``) and amplitude or step height [V].
    f0, f1 : float
        Frequency of the sine, and the chirp's start and end frequencies [Hz].
    t0, t1 : float
        Start time of the signal and end of the chirp's sweep (the run's end) [s].

    Returns
    -------
    float
        ``offset`` before ``t0`` and for ``constant``; from ``t0`` on ``offset +
        amplitude`` (step), ``offset + amplitude sin(2 pi f0 (t - t0))`` (sine), or the
        linear chirp ``offset + amplitude sin(2 pi (f0 s + (f1 - f0) s^2 / (2 T)))``,
        ``s = t - t0``, ``T = t1 - t0``, whose instantaneous frequency rises from ``f0``
        to ``f1`` at ``t1`` (and stays at ``f1`` after it).
    """
    if kind == L.IN_CONSTANT or t < t0:
        return offset
    if kind == L.IN_STEP:
        return offset + amplitude
    s = t - t0
    if kind == L.IN_SINE:
        return offset + amplitude * np.sin(2.0 * np.pi * f0 * s)
    T = t1 - t0
    if T <= 0.0:
        return offset + amplitude * np.sin(2.0 * np.pi * f0 * s)
    if s <= T:
        phase = f0 * s + 0.5 * (f1 - f0) * s * s / T
    else:
        phase = 0.5 * (f0 + f1) * T + f1 * (s - T)
    return offset + amplitude * np.sin(2.0 * np.pi * phase)


@kernel
def table_command(t, p, base, n, tol):
    """A recorded command at run time ``t``, held per row [V].

    Parameters
    ----------
    t : float
        Run time [s].
    p : ndarray
        Array holding the ``n`` row times [s] (from the run's start, increasing) at
        ``p[base:base + n]`` and their commands [V] at ``p[base + n:base + 2 n]``
        (:func:`hydroknee.input_table.input_array`).
    base, n : int
        Where the rows start and how many there are.
    tol : float
        How early a row counts as reached [s]: a sample at ``t`` reads the last row with
        time ``<= t + tol`` (the first row before the first time).

    Returns
    -------
    float
        The command of that row: a zero-order hold, as a rig's DAC holds each sample.
    """
    lo = 0
    hi = n - 1
    tau = t + tol
    while lo < hi:  # the last row i with time_i <= tau (row 0 before the first)
        mid = (lo + hi + 1) // 2
        if p[base + mid] <= tau:
            lo = mid
        else:
            hi = mid - 1
    return p[base + n + lo]


@kernel
def open_loop_command(t, p):
    """:func:`input_command`, or :func:`table_command` for ``input.kind = "table"``, with
    the signal's parameters from ``p``."""
    if p[L.IN_KIND] == L.IN_TABLE:
        return table_command(t, p, int(p[L.IN_BASE]), int(p[L.IN_N]), p[L.IN_TOL])
    return input_command(t, p[L.IN_KIND], p[L.IN_OFFSET], p[L.IN_AMP], p[L.IN_F0],
                         p[L.IN_F1], p[L.IN_T0], p[L.IN_T1])


@kernel
def open_loop_sample(t, x1d, x1m, x2m, S, p):
    """One sample of the open-loop controller: the ``[input]`` signal at ``t`` [s]
    (:func:`open_loop_command`), no states to advance, and the sampler's bookkeeping
    (``S_X1M``, ``S_UCMD``, ``S_X2C``: the plant's velocity ``x2m``, ``S_DHAT = 0``,
    ``S_COUNT``). The compiled dispatch
    (:func:`hydroknee.control.dispatch.law_sample`) calls it whatever the law when
    ``controller.open_loop`` is set.

    Returns
    -------
    tuple
        ``(OK, u [V], z1 [m])`` with ``z1 = x1m - x1d``.
    """
    u = open_loop_command(t, p)
    S[L.S_X1M] = x1m
    S[L.S_UCMD] = u
    S[L.S_X2C] = x2m
    S[L.S_DHAT] = 0.0
    S[L.S_COUNT] += 1.0
    return L.OK, u, x1m - x1d


__all__ = ["InputParams", "input_command", "table_command", "open_loop_command",
           "open_loop_sample"]


#: The open-loop controller, named as the laws' controllers are: the valve command is
#: the ``[input]`` signal, no feedback (the backstepping law's barrier, observers and
#: network off).
CONTROLLERS: dict[str, dict[str, object]] = {
    "open-loop": dict(open_loop=True, output_feedback=False, disturbance_observer=False,
                      barrier=False, kind="backstepping", deadband_inverse=False),
}
#: How it is drawn.
STYLES = {"open-loop": Style("black", "open loop", "-")}
