"""Sliding mode on the rod position with a boundary layer (Slotine & Li).

The model is the LADRC's reduced order one: the valve commands a flow, so the rod
follows ``dx1/dt = v + f`` with ``v`` [m/s] the velocity the nominal valve gives for the
command (the inverse of the steady flows (3),
:func:`~hydroknee.control.valve_inverse.velocity_command`) and ``f`` [m/s] what that
model leaves out (load, compressibility, leakage, deadband, model errors). For this first
order model the sliding surface is an integral one, on the tracking error
``e = x1d - x1m`` [m] and its integral ``I`` [m s]::

    s = e + lambda I,
    v = dx1d + ka d2x1d + lambda e + K sat(s / phi),      sat(y) = clip(y, -1, 1).

With ``dx1/dt = v + f`` (and ``ka = 0``) this gives ``ds/dt = -K sat(s/phi) - f``:

- outside the boundary layer ``|s| > phi`` the switching term is ``K sign(s)``, so
  ``d|s|/dt <= -(K - |f|)`` and ``s`` reaches ``|s| <= phi`` within
  ``(|s(0)| - phi) / (K - |f|)`` when ``K > |f|`` (the reaching condition);
- inside it the term is linear, ``K s / phi``, and ``s`` settles at ``-phi f / K``:
  ``|s| <= phi |f| / K``. The boundary layer trades the chattering of the discontinuous
  law (its switching at the sample rate) for this residual, and on ``s`` the error obeys
  ``de/dt = -lambda e``: the bandwidth ``lambda`` [1/s] of the motion on the surface.

In the boundary layer the law is a PI on the error with gains ``lambda + K/phi`` and
``lambda K/phi``; its sampled loop is checked like the PID's
(:mod:`hydroknee.validation`). Sampled-data only, period ``T = controller.sample_period``:

- integral: forward Euler, ``I <- I + T e`` (the error held over the period), with the
  PID's clamping anti-windup (:func:`~hydroknee.control.pid.windup_hold`);
- the command, optionally followed by the deadband inverse of (4) with the controller's
  model of the deadband widths.
"""

from __future__ import annotations

from pydantic import Field

from .._jit import kernel
from ..fields import Record
from .. import layout as L
from .declaration import Law, LoopGain, State, Style
from .pid import integrator_sample, record_sample, windup_hold
from .valve_inverse import baseline_command

#: The sliding mode's slots of the parameter vector: its own slice from
#: :data:`hydroknee.layout.LAW0`, filled by its declaration's ``pack``.
(SMC_LAM, SMC_K, SMC_PHI, SMC_KA, SMC_AW) = range(
    L.LAW0, L.LAW0 + 5)

#: The sliding mode's state, in the controller's block of ``X`` from
#: :data:`hydroknee.layout.X_LAW0` (after the backstepping law's observers), logged.
STATES = (State("integral", "m s", 3, "the sliding surface's integral of the error "
                "x1d - x1m", logged=True),)
#: Its index in ``X``.
SMC_XI = L.X_LAW0 + STATES[0].slot


@kernel
def saturation(y):
    """``sat(y) = clip(y, -1, 1)``: the boundary layer's switching function [-]."""
    return -1.0 if y < -1.0 else (1.0 if y > 1.0 else y)


@kernel
def smc_sample(e, I, dx1d, d2x1d, ka, lam, K, phi, T, hold):
    """The sliding mode's velocity demand at a sample and its integral one period later.

    Parameters
    ----------
    e : float
        Tracking error at this sample, reference minus measurement [m].
    I : float
        Integral of the error up to this sample [m s].
    dx1d, d2x1d : float
        The reference's rod velocity [m/s] and acceleration [m/s^2].
    ka : float
        Acceleration feed-forward [s].
    lam : float
        lambda: surface bandwidth, ``s = e + lambda I`` [1/s].
    K : float
        Switching gain [m/s].
    phi : float
        Half-width of the boundary layer [m].
    T : float
        Sample period [s].
    hold : bool
        Whether the integrator holds (anti-windup).

    Returns
    -------
    tuple of float
        ``(v, s, I_next)``: the velocity demand
        ``v = dx1d + ka d2x1d + lambda e + K sat(s/phi)`` [m/s], the surface
        ``s = e + lambda I`` [m] and ``I_next = I + T e`` (``I`` while ``hold``) [m s].
    """
    s = e + lam * I
    v = dx1d + ka * d2x1d + lam * e + K * saturation(s / phi)
    return v, s, integrator_sample(I, e, T, hold)


@kernel
def smc_law_sample(t, x1d, dx1d, ddx1d, x1m, X, S, p):
    """One sample of the sliding-mode law: the command and the update of its state.

    ``u = V(v)`` with ``v`` the velocity demand of :func:`smc_sample` and ``V`` the
    valve's inverse (:func:`~hydroknee.control.valve_inverse.velocity_command`), then
    the deadband inverse when ``controller.deadband_inverse`` is set. The integral of the
    error is ``X[SMC_XI]`` (:data:`STATES`); the integrator holds while the command is at
    ``plant.command_limit`` and the error pushes it further (``controller.smc.anti_windup``).
    ``x1d``, ``dx1d``, ``ddx1d`` [m, m/s, m/s^2] are the reference at the sample time
    ``t`` [s] (:func:`hydroknee.sim.closed_loop.reference_at`).

    Returns
    -------
    tuple
        ``(OK, u [V], z1 [m])`` with ``z1 = x1m - x1d``.
    """
    T = p[L.T_S]
    e = x1d - x1m
    I = X[SMC_XI]
    v, s, I_free = smc_sample(e, I, dx1d, ddx1d, p[SMC_KA],
                              p[SMC_LAM], p[SMC_K], p[SMC_PHI], T, False)
    u = baseline_command(v, p)  # (3), (4) inverted
    hold = windup_hold(e, u, p[L.U_LIM], p[SMC_AW] != 0.0)
    X[SMC_XI] = I if hold else I_free
    record_sample(S, x1m, u, v)  # the velocity the demand implies
    return L.OK, u, -e


__all__ = ["saturation", "smc_sample", "smc_law_sample"]


class SmcParams(Record):
    """Gains of the sliding-mode baseline (controller.kind = "smc", control.smc)."""

    surface_bandwidth: float = Field(
        20.0, gt=0, description="lambda: weight of the error's integral in the sliding "
        "surface s = e + lambda I, the bandwidth of the motion on s = 0 [1/s]")
    switching_gain: float = Field(
        0.02, gt=0, description="K: amplitude of the switching velocity demand "
        "K sat(s/phi); reaching needs K above the unmodelled velocity |f| [m/s]")
    boundary_layer: float = Field(
        0.001, gt=0, description="phi: half-width of the boundary layer |s| <= phi inside "
        "which the switching term is linear, K s/phi [m]")
    acceleration_feedforward: float = Field(
        0.0, ge=0, description="ka: the sliding mode's velocity demand leads by ka times "
        "the reference's rod acceleration [s]")
    anti_windup: bool = Field(
        True, description="clamping anti-windup: the integral in the sliding surface holds "
        "while the command is at plant.command_limit and the error pushes it further")


def _pack(controller, T: float) -> dict[int, float]:
    """The sliding mode's slots of the parameter vector."""
    sm = controller.smc
    return {SMC_LAM: sm.surface_bandwidth, SMC_K: sm.switching_gain,
            SMC_PHI: sm.boundary_layer, SMC_KA: sm.acceleration_feedforward,
            SMC_AW: sm.anti_windup}


#: The sliding mode's declaration (:mod:`hydroknee.control.registry`). Inside the
#: boundary layer the switching term is linear, K s / phi: the position loop's
#: proportional gain is lambda + K/phi.
LAW = Law(
    kind="smc", code=3, slots=5, summary="sliding mode with a boundary layer (control.smc)",
    module=__name__, record=SmcParams,
    controllers={"smc": dict(kind="smc", output_feedback=False, disturbance_observer=False,
                             barrier=False)},
    styles={"smc": Style("tab:pink", "sliding mode (boundary layer)", "-.")},
    pack=_pack, sample=smc_law_sample, states=STATES,
    loop_gain=LoopGain(
        "controller.smc.switching_gain", lambda c: c.smc.switching_gain,
        lambda c: c.smc.surface_bandwidth + c.smc.switching_gain / c.smc.boundary_layer,
        "the boundary layer's gain controller.smc.surface_bandwidth + "
        "controller.smc.switching_gain / controller.smc.boundary_layer",
        lambda c, limit: (f"< {(limit - c.smc.surface_bandwidth) * c.smc.boundary_layer:.4g}"
                          f" m/s (lambda + K/phi < {limit:.4g} 1/s)"),
        depends=("controller.smc.surface_bandwidth", "controller.smc.boundary_layer")),
    search_box={
        "controller.smc.surface_bandwidth": (0.0, 3.0),          # 1 ... 1000 1/s
        "controller.smc.switching_gain": (-4.0, 0.0),            # 1e-4 ... 1 m/s
        "controller.smc.boundary_layer": (-6.0, -2.0),           # 1 um ... 10 mm
        "controller.smc.acceleration_feedforward": (-5.0, -1.0),  # 10 us ... 100 ms
    },
    search_start={"controller.smc.surface_bandwidth": 20.0,
                  "controller.smc.switching_gain": 0.02,
                  "controller.smc.boundary_layer": 1e-3,
                  "controller.smc.acceleration_feedforward": 1e-3},
    fair=("smc",),
)
