"""The open-loop controller's command: a given signal, no feedback (``[input]``).

It characterises a plant before the loop is closed: a step response, the steady rod
speed at full command, a frequency response from a chirp
(:mod:`hydroknee.experiments.bode`). The signal is applied by the sampler at every
``controller.sample_period``, as a DAC would.
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from .. import layout as L
from .declaration import Style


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
def open_loop_command(t, p):
    """:func:`input_command` with the signal's parameters from ``p``."""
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


__all__ = ["input_command", "open_loop_command", "open_loop_sample"]


#: The open-loop controller, named as the laws' controllers are: the valve command is
#: the ``[input]`` signal, no feedback (the backstepping law's barrier, observers and
#: network off).
CONTROLLERS: dict[str, dict[str, object]] = {
    "open-loop": dict(open_loop=True, output_feedback=False, disturbance_observer=False,
                      barrier=False, kind="backstepping", deadband_inverse=False),
}
#: How it is drawn.
STYLES = {"open-loop": Style("black", "open loop", "-")}
