"""PID on the rod position with the reference's velocity and acceleration fed forward.

The PID's output is a velocity demand [m/s]; the valve's nominal model turns it into a
command (:func:`~hydroknee.control.valve_inverse.velocity_command`, the inverse of the
steady flows (3)), optionally followed by the deadband inverse of (4). With the gains in
these units, ``kp`` is the position loop's bandwidth [1/s] whatever the valve gain.

- derivative: the difference of successive errors, filtered by a first-order lag of time
  constant ``controller.pid.derivative_filter`` (its exact zero-order-hold update);
- integral: forward Euler, ``I <- I + T e`` (the error held over the period);
- anti-windup by clamping (conditional integration): while the command is at the valve's
  rated input ``plant.command_limit`` and the error would drive it further, the
  integrator holds.
"""

from __future__ import annotations

import math

from pydantic import Field

from .._jit import kernel
from .. import layout as L
from ..fields import Record
from .declaration import Law, LoopGain, State, Style
from .valve_inverse import baseline_command

#: The PID's slots of the parameter vector: its own slice from
#: :data:`hydroknee.layout.LAW0`, filled by its declaration's ``pack``.
(PID_KP, PID_KI, PID_KD, PID_FA, PID_KA, PID_AW) = range(
    L.LAW0, L.LAW0 + 6)

#: The PID's states, in the controller's block of ``X`` from
#: :data:`hydroknee.layout.X_LAW0` (after the backstepping law's observers), each logged.
STATES = (
    State("integral", "m s", 3, "the PID's integral of the error x1d - x1m", logged=True),
    State("error_rate", "m/s", 4, "the PID's filtered error rate", logged=True),
    State("last_error", "m", 5, "the PID's error at the last sample", logged=True),
)
#: The indices of those states in ``X``.
PID_XI, PID_XD, PID_XE = (L.X_LAW0 + x.slot for x in STATES)


def derivative_filter_coefficient(time_constant: float, T: float) -> float:
    """``a = exp(-T / time_constant)``: the filter ``tau dD/dt = r - D`` with its input
    ``r`` held over a period ``T`` [s] is ``D <- a D + (1 - a) r`` exactly."""
    return math.exp(-T / time_constant)


@kernel
def pid_sample(e, I, D, e_prev, started, kp, ki, kd, a, T):
    """The PID's output at a sample and its filtered error rate.

    Parameters
    ----------
    e : float
        Error at this sample (reference minus measurement).
    I, D, e_prev : float
        Integral of the error up to this sample, filtered error rate at the previous
        sample and the previous error.
    started : bool
        Whether a previous sample exists; at the first sample the error rate is taken
        as 0 (no derivative kick).
    kp, ki, kd : float
        Gains on the error, its integral and its filtered rate.
    a : float
        Filter coefficient (:func:`derivative_filter_coefficient`).
    T : float
        Sample period [s].

    Returns
    -------
    tuple of float
        ``(kp e + ki I + kd D_new, D_new)`` with ``D_new = a D + (1 - a) (e - e_prev) / T``.
    """
    rate = (e - e_prev) / T if started else 0.0
    D_new = a * D + (1.0 - a) * rate
    return kp * e + ki * I + kd * D_new, D_new


@kernel
def integrator_sample(I, e, T, hold):
    """The integral one period later: ``I + T e``, or ``I`` while ``hold`` (anti-windup)."""
    return I if hold else I + T * e


@kernel
def windup_hold(e, u, limit, anti_windup):
    """Whether the clamping anti-windup holds the integrator: the command ``u`` [V] is at
    or beyond ``limit`` [V] (0: no limit) and the error ``e`` has its sign (the
    integrator would push the command further into saturation)."""
    return anti_windup and limit > 0.0 and abs(u) >= limit and e * u > 0.0


@kernel
def record_sample(S, x1m, u, x2c):
    """Write a baseline's sample into the sampler state ``S``: the measured position
    [m], the command [V], the velocity the law implies [m/s] (logged as ``x2_hat``), no
    disturbance estimate, one more sample."""
    S[L.S_X1M] = x1m
    S[L.S_UCMD] = u
    S[L.S_X2C] = x2c
    S[L.S_DHAT] = 0.0
    S[L.S_COUNT] += 1.0


@kernel
def pid_law_sample(t, x1d, dx1d, ddx1d, x1m, X, S, p):
    """One sample of the PID law: the command and the update of its states.

    ``u = V(dx1d + ka d2x1d + kp e + ki I + kd D)`` with ``e = x1d - x1m`` and ``V`` the
    valve's inverse (:func:`~hydroknee.control.valve_inverse.velocity_command`), then
    the deadband inverse when ``controller.deadband_inverse`` is set. The states are in
    ``X[PID_XI]`` (integral), ``X[PID_XD]`` (filtered error rate) and ``X[PID_XE]`` (last
    error), :data:`STATES`.
    ``x1d``, ``dx1d``, ``ddx1d`` [m, m/s, m/s^2] are the reference at the sample time
    ``t`` [s] (:func:`hydroknee.sim.closed_loop.reference_at`).

    Returns
    -------
    tuple
        ``(OK, u [V], z1 [m])`` with ``z1 = x1m - x1d``.
    """
    T = p[L.T_S]
    e = x1d - x1m
    started = S[L.S_COUNT] > 0.0
    v_pid, D_new = pid_sample(e, X[PID_XI], X[PID_XD], X[PID_XE], started, p[PID_KP],
                              p[PID_KI], p[PID_KD], p[PID_FA], T)
    v = dx1d + p[PID_KA] * ddx1d + v_pid
    u = baseline_command(v, p)  # (3), (4) inverted
    hold = windup_hold(e, u, p[L.U_LIM], p[PID_AW] != 0.0)
    X[PID_XI] = integrator_sample(X[PID_XI], e, T, hold)
    X[PID_XD] = D_new
    X[PID_XE] = e
    record_sample(S, x1m, u, dx1d - D_new)  # the velocity the filtered error rate implies
    return L.OK, u, -e


__all__ = ["pid_sample", "integrator_sample", "windup_hold", "pid_law_sample", "record_sample",
           "derivative_filter_coefficient"]


class PidParams(Record):
    """Gains of the PID baseline with feed-forward (controller.kind = "pid", control.pid)."""

    kp: float = Field(20.0, gt=0, description="kp: proportional gain of the PID's "
                      "velocity demand on the rod position error [1/s]")
    ki: float = Field(100.0, ge=0, description="ki: integral gain of the PID [1/s^2]")
    kd: float = Field(0.0, ge=0, description="kd: derivative gain of the PID on the "
                      "filtered error rate [-]")
    derivative_filter: float = Field(
        0.002, gt=0, description="time constant of the first-order filter of the PID's "
        "error rate [s]")
    acceleration_feedforward: float = Field(
        0.0, ge=0, description="ka: the PID's velocity demand leads by ka times the "
        "reference's rod acceleration (the lag of the valve-cylinder) [s]")
    anti_windup: bool = Field(
        True, description="clamping anti-windup: the PID's integrator holds while the "
        "command is at plant.command_limit and the error pushes it further")


def _pack(controller, T: float) -> dict[int, float]:
    """The PID's slots of the parameter vector (``T``: the sample period [s])."""
    pid = controller.pid
    return {PID_KP: pid.kp, PID_KI: pid.ki, PID_KD: pid.kd,
            PID_FA: derivative_filter_coefficient(pid.derivative_filter, T) if T > 0 else 0.0,
            PID_KA: pid.acceleration_feedforward, PID_AW: pid.anti_windup}


#: The PID's declaration (:mod:`hydroknee.control.registry`).
LAW = Law(
    kind="pid", code=1, slots=6, summary="PID with feed-forward (control.pid)",
    module=__name__, record=PidParams,
    controllers={"pid": dict(kind="pid", output_feedback=False, disturbance_observer=False,
                             barrier=False)},
    styles={"pid": Style("tab:gray", "PID with feed-forward", "-.")},
    pack=_pack, sample=pid_law_sample, states=STATES,
    loop_gain=LoopGain("controller.pid.kp", lambda c: c.pid.kp, lambda c: c.pid.kp,
                       "controller.pid.kp", lambda c, limit: f"< {limit:.4g} 1/s"),
    search_box={
        "controller.pid.kp": (0.0, 3.0),                        # 1 ... 1000 1/s
        "controller.pid.ki": (0.0, 5.0),                        # 1 ... 1e5 1/s^2
        "controller.pid.kd": (-3.0, 0.0),                       # 1e-3 ... 1
        "controller.pid.acceleration_feedforward": (-5.0, -1.0),  # 10 us ... 100 ms
    },
    search_start={"controller.pid.kp": 20.0, "controller.pid.ki": 100.0,
                  "controller.pid.kd": 0.01,
                  "controller.pid.acceleration_feedforward": 1e-3},
    fair=("pid",),
)
