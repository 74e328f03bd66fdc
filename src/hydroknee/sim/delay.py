"""The valve's delay line: the command reaches the valve ``controller.delay_samples``
samples after the law computed it.

One kernel, :func:`valve_delay`, used by the simulator's sampler
(:func:`hydroknee.sim.closed_loop.sample_controller`) and by every loop that applies
commands of its own at the sample instants (:mod:`hydroknee.gym`).
"""

from __future__ import annotations

from .._jit import kernel
from .. import layout as L


@kernel
def valve_delay(S, u, k, p):
    """Pass the command ``u`` [V] of sample ``k`` through the delay line of ``p[DELAY]``
    samples: ``S[S_UVALVE]`` becomes the command the valve receives from this sample on
    (``u`` itself without delay; the command of sample ``k - d``, or 0 V before the first
    one arrives, with a delay of ``d`` samples held in ``S[S_DELAY0:]``)."""
    d = int(p[L.DELAY])
    if d == 0:
        S[L.S_UVALVE] = u
    else:
        i = L.S_DELAY0 + k % d
        S[L.S_UVALVE] = S[i]
        S[i] = u


__all__ = ["valve_delay"]
