"""The compiled dispatch of the control laws: one sample of the law ``p[CTRL_KIND]``.

Written by ``python tools/dispatch.py`` from the laws' declarations
(:mod:`hydroknee.control.registry`); do not edit it by hand. It is an if-chain on the
law's code because numba compiles a branch on a constant into a direct call that it can
inline, where a table of functions would be called indirectly.
"""

from __future__ import annotations

from .._jit import kernel
from .. import layout as L
from .ladrc import ladrc_law_sample
from .law import backstepping_law_sample
from .open_loop import open_loop_sample
from .pid import pid_law_sample
from .python_law import python_law_sample
from .smc import smc_law_sample


@kernel
def law_sample(t, x1d, dx1d, ddx1d, x1m, x2m, Pbm, Psm, X, S, p):
    """One control sample: the open-loop controller's (``p[OPEN_LOOP]``,
    :func:`~hydroknee.control.open_loop.open_loop_sample`) or the law of
    ``p[CTRL_KIND]``: backstepping (:func:`~hydroknee.control.law.backstepping_law_sample`), pid (:func:`~hydroknee.control.pid.pid_law_sample`), ladrc (:func:`~hydroknee.control.ladrc.ladrc_law_sample`), smc (:func:`~hydroknee.control.smc.smc_law_sample`), python (:func:`~hydroknee.control.python_law.python_law_sample`).

    Parameters
    ----------
    t : float
        Time of the sample [s].
    x1d, dx1d, ddx1d : float
        Desired rod position [m], velocity [m/s] and acceleration [m/s^2] at the sample
        time (:func:`hydroknee.sim.closed_loop.reference_at`).
    x1m, x2m, Pbm, Psm : float
        Measured rod position [m], the plant's velocity [m/s] (a law reads it only where
        ``sensor.velocity = "exact"``), measured chamber pressures [Pa].
    X : ndarray
        Controller states at their layout positions; advanced by one period in place.
    S : ndarray
        Sampler state (layout ``S_*``).
    p : ndarray
        Parameter vector.

    Returns
    -------
    tuple
        ``(status, u [V], z1 [m])`` of the law's sample function.
    """
    if p[L.OPEN_LOOP] != 0.0:
        return open_loop_sample(t, x1d, x1m, x2m, S, p)
    kind = p[L.CTRL_KIND]
    if kind == 1:  # pid
        return pid_law_sample(t, x1d, dx1d, ddx1d, x1m, X, S, p)
    if kind == 2:  # ladrc
        return ladrc_law_sample(t, x1d, dx1d, ddx1d, x1m, X, S, p)
    if kind == 3:  # smc
        return smc_law_sample(t, x1d, dx1d, ddx1d, x1m, X, S, p)
    if kind == 4:  # python
        return python_law_sample(t, x1d, x1m, x2m, S, p)
    # backstepping: code 0, the law a zero vector selects
    return backstepping_law_sample(t, x1d, dx1d, ddx1d, x1m, x2m, Pbm, Psm, X, S, p)


__all__ = ["law_sample"]
