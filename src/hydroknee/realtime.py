"""The controller as hardware runs it: a sampled-data law to call once per sample.

:class:`Controller` wraps the same compiled functions the simulator runs
(:func:`hydroknee.control.dispatch.law_sample`, with the reference of
:func:`hydroknee.sim.closed_loop.reference_at`), not a second copy: driving the
simulator's plant with :meth:`Controller.step` at the sample period reproduces
:func:`hydroknee.simulate` bit for bit (``tests/test_realtime.py``). It is the object to
put in an exoskeleton's control loop, or to drive from ROS or a hardware-in-the-loop rig.

Examples
--------
>>> from hydroknee import presets, realtime
>>> ctrl = realtime.Controller(presets.get("retuned"), "sf")
>>> ctrl.reset(t0=0.0)
>>> u = ctrl.step(0.0, {"x1": 0.0, "x2": 0.0, "Pb": 3e6, "Ps": 7e6})  # [V]
>>> ctrl.D_hat, ctrl.W_hat.shape, ctrl.observer
... # doctest: +SKIP

From numba-compiled code, call :func:`step_kernel` on the arrays of
:meth:`Controller.arrays` (one call, no Python in between).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ._jit import kernel
from .control.dispatch import law_sample
from .control.law import W0, W1, W2, ZHAT
from .params import Config, with_controller
from . import layout as L
from .sim.closed_loop import reference_at
from .sim.packing import initial_state, pack, sampler_state

#: Names of the measurement a :meth:`Controller.step` reads, in array order.
MEASUREMENT = ("x1", "x2", "Pb", "Ps")


class ControllerError(RuntimeError):
    """The law cannot produce a command: ``|z1| >= kb`` under the barrier law (where it is
    undefined), or a command that is not finite. :attr:`z1` holds the error [m]."""

    def __init__(self, message: str, z1: float):
        super().__init__(message)
        self.z1 = z1


@kernel
def step_kernel(t, x1, x2, Pb, Ps, X, S, p):
    """One sample of the law at time ``t`` [s] on the measurement ``x1`` [m], ``x2``
    [m/s] (read by state feedback with exact velocity only), ``Pb``, ``Ps`` [Pa]:
    ``(status, u [V], z1 [m])``, with the controller's states ``X`` and sampler state
    ``S`` advanced by one period (:func:`hydroknee.control.dispatch.law_sample`)."""
    x1d, dx1d, ddx1d = reference_at(t, p)
    st, u, z1 = law_sample(t, x1d, dx1d, ddx1d, x1, x2, Pb, Ps, X, S, p)
    if st == L.OK and not np.isfinite(u):
        st = L.NON_FINITE
    return st, u, z1


class Controller:
    """A controller of section 3 or a baseline, sampled at ``controller.sample_period``.

    Parameters
    ----------
    config : Config
        The configuration; ``controller.sample_period`` must be positive (the period at
        which :meth:`step` will be called) and the configuration should pass
        :func:`hydroknee.validation.validate` (``Controller`` checks the period only).
    controller : str, optional
        A named controller (:data:`hydroknee.control.registry.ALL_CONTROLLERS`) whose
        switches replace the configuration's;
        default: the configuration's own switches.

    Notes
    -----
    The law assumes it is called every ``sample_period`` seconds: the exact updates of
    its observers and weights are computed for that period. The reference is evaluated
    at the ``t`` passed to :meth:`step`. Sensor noise and the valve's delay are physical:
    they are the simulator's, not the controller's.
    """

    def __init__(self, config: Config, controller: str | None = None):
        if controller is not None:
            config = with_controller(config, controller)
        if config.controller.kind == "python":
            raise ValueError("controller.kind = 'python': a law written in Python is "
                             "already a Python object to call once per sample; "
                             "hydroknee.realtime.Controller runs the built-in laws")
        if not config.controller.sample_period > 0.0:
            raise ValueError("controller.sample_period = 0 is continuous control; a "
                             "real-time controller needs the period at which it is "
                             "called (> 0 s)")
        self.config = config
        self.name = controller or "custom"
        self._p = pack(config)
        self._X0 = initial_state(config)
        self._reads_velocity = (config.controller.kind == "backstepping"
                                and not config.controller.backstepping.output_feedback
                                and config.sensor.velocity == "exact")
        self.reset()

    # ---- the loop -----------------------------------------------------------------------
    def reset(self, t0: float = 0.0) -> None:
        """Restore the initial controller state (the observers as ``initial.observer``
        says, ``W_hat(0)``), with the next sample expected at ``t0`` [s]."""
        self._X = self._X0.copy()
        self._S = sampler_state(self.config)
        self.t = float(t0)
        self.u = 0.0
        self.z1 = float("nan")

    def step(self, t: float, measurement) -> float:
        """Evaluate the law at time ``t`` [s] on a measurement; return the command [V].

        Parameters
        ----------
        t : float
            Time of the sample [s].
        measurement : mapping or sequence
            ``{"x1": m, "x2": m/s, "Pb": Pa, "Ps": Pa}`` or the four values in that
            order. Output feedback (and ``sensor.velocity`` other than ``exact``) does
            not read ``x2``; it may be omitted from a mapping.

        Raises
        ------
        ControllerError
            ``|z1| >= kb`` under the barrier law, or a non-finite command; the state is
            left as it was before the call.
        """
        x1, x2, Pb, Ps = _values(measurement)
        if x2 != x2 and self._reads_velocity:
            raise KeyError("measurement lacks x2, which state feedback with "
                           "sensor.velocity = 'exact' reads")
        X, S = self._X.copy(), self._S.copy()
        st, u, z1 = step_kernel(float(t), x1, x2, Pb, Ps, self._X, self._S, self._p)
        self.t = float(t)
        self.z1 = float(z1)
        if st != L.OK:
            self._X[:], self._S[:] = X, S
            what = L.EVENTS[int(st)]
            raise ControllerError(f"{what} at t = {t!r} s: z1 = {z1!r} m "
                                  f"(kb = {self.config.controller.kb!r} m)", float(z1))
        self.u = float(u)
        return self.u

    # ---- inspection -------------------------------------------------------------------
    @property
    def sample_period(self) -> float:
        """The period the law is discretised for [s]."""
        return float(self._p[L.T_S])

    @property
    def Z_hat(self) -> float:
        """Disturbance-observer state of (27) [m/s^2]."""
        return float(self._X[ZHAT])

    @property
    def D_hat(self) -> float:
        """Disturbance estimate (28) used at the last sample [m/s^2]."""
        return float(self._S[L.S_DHAT])

    @property
    def W_hat(self) -> np.ndarray:
        """RBF weights of (38) (a copy) [-]."""
        return self._X[W0:].copy()

    @property
    def observer(self) -> tuple[float, float]:
        """High-gain observer state ``(w1 [m], w2 [m s])`` of (51)."""
        return float(self._X[W1]), float(self._X[W2])

    @property
    def x2_hat(self) -> float:
        """Velocity the law used at the last sample [m/s]."""
        return float(self._S[L.S_X2C])

    @property
    def samples(self) -> int:
        """Samples taken since :meth:`reset`."""
        return int(self._S[L.S_COUNT])

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(X, S, p)``, the arrays :func:`step_kernel` takes (the live ones, not copies),
        for a numba-compiled caller."""
        return self._X, self._S, self._p


def _values(measurement) -> tuple[float, float, float, float]:
    if isinstance(measurement, Mapping):
        missing = [k for k in ("x1", "Pb", "Ps") if k not in measurement]
        if missing:
            raise KeyError(f"measurement lacks {', '.join(missing)}; expected keys "
                           f"{', '.join(MEASUREMENT)}")
        return (float(measurement["x1"]), float(measurement.get("x2", np.nan)),
                float(measurement["Pb"]), float(measurement["Ps"]))
    if isinstance(measurement, (Sequence, np.ndarray)) and len(measurement) == 4:
        x1, x2, Pb, Ps = (float(v) for v in measurement)
        return x1, x2, Pb, Ps
    raise TypeError("measurement must be a mapping with x1, x2, Pb, Ps or four values "
                    "in that order")


__all__ = ["Controller", "ControllerError", "step_kernel", "MEASUREMENT"]
