"""The P + feed-forward law of examples/p_feedforward.py, compiled with numba
(docs/your-controller.md, "A law compiled with numba").

The same law, ``u = kp (x1d - x1) + kff dx1d`` [V], as a numba function
``step_array(t, y, state)``: ``y`` is the float64 array of the channels
``hydroknee.Y_CHANNELS`` (indexed by name through their positions), ``state`` the law's
own float64 array, here ``[kp, kff, error]``: its two gains and its memory, the last
error, which the loop logs as the column ``state.error``. The whole closed loop then
runs in compiled code, without a Python call per sample. Run it from the repository's
root directory::

    hydroknee simulate --preset physical --controller examples.p_feedforward_compiled:PFeedForwardCompiled
"""

from __future__ import annotations

import numba
import numpy as np

from hydroknee import Y_CHANNELS

X1, X1D, DX1D = (Y_CHANNELS.index(name) for name in ("x1", "x1d", "dx1d"))
KP, KFF, ERROR = 0, 1, 2  # the slots of the state array


@numba.njit(cache=True)
def p_feedforward_step(t, y, state):
    """The command at time ``t`` [s] from the channels ``y`` [V]; the error [m] is kept
    in ``state[ERROR]``."""
    state[ERROR] = y[X1D] - y[X1]
    return state[KP] * state[ERROR] + state[KFF] * y[DX1D]


class PFeedForwardCompiled:
    """P + velocity feed-forward, compiled.

    Parameters
    ----------
    params : dict
        ``kp`` [V/m] (default 1000) and ``kff`` [V s/m] (default 17.6), from the
        scenario's ``[controller.python.params]`` table.
    sample_period : float
        The period at which ``step_array`` is called [s] (not needed by this law).
    """

    #: The compiled step (a numba function of ``t``, ``y`` and ``state``).
    step_array = p_feedforward_step
    #: The slots of the state array logged as columns ``state.<name>``.
    state_columns = {"error": ERROR}

    def __init__(self, params: dict, sample_period: float):
        self.kp = float(params.get("kp", 1000.0))
        self.kff = float(params.get("kff", 17.6))
        self.state = np.zeros(3)

    def reset(self, seed: int) -> None:
        """Called once before t = 0 with ``simulation.seed``: a fresh state array."""
        self.state = np.array([self.kp, self.kff, 0.0])

    def initial_state(self) -> np.ndarray:
        """The array ``step_array`` reads and updates: the gains and the memory."""
        return self.state
