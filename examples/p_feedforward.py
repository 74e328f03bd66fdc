"""A P + feed-forward law for hydroknee, written in Python (docs/your-controller.md).

The valve command is the position error times ``kp`` plus the desired rod velocity
times ``kff``::

    u = kp (x1d - x1) + kff dx1d     [V]

``kff`` is the inverse of the valve's velocity gain, the rod speed one volt gives:
``kv / Ab = 3.98e-5 / 7e-4 = 0.0569 m/s per V`` on the ``physical-2026a`` preset (its
linearised orifice gain and bore-side area), so ``kff = 17.6 V s/m``, the default. With
``kp = 1000 V/m`` the position loop's gain is ``kp kv / Ab = 57 1/s``. On the
``physical`` preset (the leg's plant: a 1.1 L/min valve on a 6.7 mm bore) the same
reading gives ``kv / Ab = 1.75e-6 / 3.55e-5 = 0.0492 m/s per V``, ``kff = 20.3 V s/m``
and a loop gain of 49 1/s at the default ``kp``; ``hydroknee tune`` searches the two
gains on a plant (docs/your-controller.md).

Run it from the repository's root directory (the module is found from the current
directory)::

    hydroknee simulate --preset physical --controller examples.p_feedforward:PFeedForward
"""

from __future__ import annotations

from collections.abc import Mapping


class PFeedForward:
    """P + velocity feed-forward.

    Parameters
    ----------
    params : dict
        ``kp`` [V/m] (default 1000) and ``kff`` [V s/m] (default 17.6), from the
        scenario's ``[controller.python.params]`` table.
    sample_period : float
        The period at which :meth:`step` is called [s] (not needed by this law).
    """

    def __init__(self, params: dict, sample_period: float):
        self.kp = float(params.get("kp", 1000.0))
        self.kff = float(params.get("kff", 17.6))
        self.T = sample_period
        self.error = 0.0

    def reset(self, seed: int) -> None:
        """Called once before t = 0 with ``simulation.seed``; this law has no state."""
        self.error = 0.0

    def step(self, t: float, y: Mapping[str, float]) -> float:
        """The command at time ``t`` [s] from the measurement and reference ``y`` [V]."""
        self.error = y["x1d"] - y["x1"]
        return self.kp * self.error + self.kff * y["dx1d"]

    def state(self) -> Mapping[str, float]:
        """Logged as the column ``state.error`` [m]."""
        return {"error": self.error}
