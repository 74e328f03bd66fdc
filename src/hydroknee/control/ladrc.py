"""Linear active disturbance rejection control (LADRC) of the rod position, in the
reduced-order form for a valve-controlled cylinder.

The valve commands a flow, and the flow a velocity: below the hydraulic natural frequency
(about 110 Hz for the paper's cylinder) the rod follows ``dx1/dt = v + f``, where ``v`` is
the velocity the valve's nominal model gives the command
(:func:`~hydroknee.control.valve_inverse.command_velocity`, steady flows (3); ``b0`` is
that model's gain ``kv/Ab`` or ``kv/As``) and ``f`` the total disturbance: the deadband,
the load, leakage, compressibility and every model error. A second-order extended state
observer (ESO) estimates ``z1 ~ x1`` and ``z2 ~ f``, its estimation error with a double
pole at ``-omega_o`` (``exp(-omega_o T)`` per sample of period ``T``). The law cancels
the estimate and closes a first-order loop of bandwidth ``omega_c``:

    v = dx1d + ka d2x1d + omega_c (x1d - z1) - z2.

The ESO is sampled in one of two forms (``controller.ladrc.observer``):

- ``"current"`` (the default): the current discrete ESO of Miklosovic, Radke & Gao
  (2006), the standard discrete LADRC. At sample ``k`` the prediction ``zbar`` is
  corrected by the measurement ``y_k`` before the command is computed,

      zhat = zbar + L (y_k - zbar1),   L = [1 - beta^2, (1 - beta)^2 / T],

  and then predicted over the period by the model's exact discretisation,
  ``zbar <- Phi zhat + Gamma v`` with ``Phi = [[1, T], [0, 1]]``, ``Gamma = [T, 0]``
  (``v`` held, ``f`` constant). The error ``x - zhat`` evolves by ``(I - L C) Phi``,
  whose double eigenvalue is ``beta = exp(-omega_o T)``.
- ``"prediction"``: the zero-order-hold discretisation of the continuous ESO
  ``dz1/dt = z2 + v + 2 omega_o (x1 - z1)``, ``dz2/dt = omega_o^2 (x1 - z1)``, updated
  after the command: the command at ``t_k`` uses an estimate that has not seen
  ``y_k``, one sample late. On the signals of a closed-loop run of the physical-2026a preset
  (1 kHz) its position estimate is about 0.1 mm from the rod whatever ``omega_o``; the
  current form's is closer by a factor that grows with ``omega_o T``
  (``tests/control-laws/test_ladrc_observer.py``).

Both are one kernel (:func:`ladrc_law_sample`): the correction gain ``L`` (zero for the
prediction form) and the update ``z <- F z + G [v, y]`` are data in the parameter
vector (:func:`eso_sample_constants`).

This replaces the third-order ESO of a second-order model (``d2x1/dt2 = b0 u + f``), whose
``b0`` a flow-controlled actuator does not have: the command sets the velocity, not the
acceleration.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from .._jit import kernel
from ..plant.valve import command_saturation, deadband
from .. import layout as L
from ..fields import Record
from .declaration import Law, LoopGain, State, Style
from .pid import record_sample
from .valve_inverse import baseline_command, command_velocity

#: The LADRC's slots of the parameter vector: its own slice from
#: :data:`hydroknee.layout.LAW0`, filled by its declaration's ``pack``.
(LADRC_WC, LADRC_KA, ESO_F11, ESO_F12, ESO_F21, ESO_F22, ESO_GV1, ESO_GV2, ESO_GY1,
 ESO_GY2, ESO_L1, ESO_L2) = range(
    L.LAW0, L.LAW0 + 12)

#: The ESO's states, in the controller's block of ``X`` from
#: :data:`hydroknee.layout.X_LAW0` (after the backstepping law's observers), logged: the
#: estimate before the sample's measurement; the first sample sets ``z1`` to the
#: measurement and ``z2`` to 0.
STATES = (
    State("z1", "m", 3, "the extended state observer's estimate of x1", logged=True),
    State("z2", "m/s", 4, "the extended state observer's estimate of the total "
          "disturbance f", logged=True),
)
#: The indices of those states in ``X``.
ESO_Z1, ESO_Z2 = (L.X_LAW0 + x.slot for x in STATES)

#: The ESO's sampled forms (``controller.ladrc.observer``).
OBSERVER_FORMS = ("current", "prediction")


def eso_sample_matrices(omega_o: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """``(F, G)`` of the zero-order-hold discretisation of the ESO over ``T`` [s] (the
    prediction form).

    The ESO is ``dz/dt = A z + B [v, x1]`` with ``A = [[-2 w, 1], [-w^2, 0]]`` and
    ``B = [[1, 2 w], [0, w^2]]`` (``w = omega_o``). ``A + w I`` is nilpotent, so
    ``F = exp(A T) = exp(-w T) (I + (A + w I) T)``; ``G = A^-1 (F - I) B`` (``det A =
    w^2 > 0``). For inputs held over the period the update ``z <- F z + G [v, x1]`` is
    exact; ``F``'s double eigenvalue ``exp(-w T)`` is inside the unit circle for every
    ``T``.

    Returns
    -------
    tuple of ndarray
        ``F`` (2x2) and ``G`` (2x2, columns for ``v`` and ``x1``).
    """
    w = float(omega_o)
    A = np.array([[-2.0 * w, 1.0], [-w * w, 0.0]])
    B = np.array([[1.0, 2.0 * w], [0.0, w * w]])
    F = np.exp(-w * T) * (np.eye(2) + (A + w * np.eye(2)) * T)
    G = np.linalg.solve(A, (F - np.eye(2)) @ B)
    return F, G


def eso_current_gains(omega_o: float, T: float) -> np.ndarray:
    """Correction gains ``L = [1 - beta^2, (1 - beta)^2 / T]`` of the current discrete
    ESO, ``beta = exp(-omega_o T)`` (Miklosovic, Radke & Gao 2006).

    With ``Phi = [[1, T], [0, 1]]`` and ``C = [1, 0]``, the error matrix ``(I - L C) Phi
    = [[1 - l1, (1 - l1) T], [-l2, 1 - l2 T]]`` has determinant ``1 - l1`` and trace
    ``2 - l1 - l2 T``; setting them to ``beta^2`` and ``2 beta`` (a double eigenvalue
    ``beta``) gives ``L``.

    Returns
    -------
    ndarray
        ``[l1 [-], l2 [1/s]]``.
    """
    beta = np.exp(-float(omega_o) * T)
    return np.array([1.0 - beta * beta, (1.0 - beta) ** 2 / T])


def eso_sample_constants(omega_o: float, T: float, form: str = "current"
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What :func:`ladrc_law_sample` reads of the ESO in either form.

    Parameters
    ----------
    omega_o : float
        Observer bandwidth [rad/s].
    T : float
        Sample period [s].
    form : {"current", "prediction"}
        ``controller.ladrc.observer``.

    Returns
    -------
    (F, G, Lc)
        The update ``z <- F z + G [v, y]`` after the command (``G``'s columns for the
        velocity ``v`` and the measurement ``y``) and the correction gain ``Lc`` applied
        before it: for the current form ``F = Phi``, ``G = [[T, 0], [0, 0]]`` and
        ``Lc`` of :func:`eso_current_gains`; for the prediction form
        :func:`eso_sample_matrices` and ``Lc = 0``.
    """
    if form == "prediction":
        F, G = eso_sample_matrices(omega_o, T)
        return F, G, np.zeros(2)
    if form != "current":
        raise ValueError(f"controller.ladrc.observer = {form!r}: expected one of "
                         f"{', '.join(map(repr, OBSERVER_FORMS))}")
    F = np.array([[1.0, T], [0.0, 1.0]])
    G = np.array([[T, 0.0], [0.0, 0.0]])
    return F, G, eso_current_gains(omega_o, T)


@kernel
def eso_correct(z1, z2, y, L1, L2):
    """The estimate corrected by the measurement ``y`` [m]: ``z + L (y - z1)``
    (:func:`eso_current_gains`; ``L = 0``: the prediction form, ``z`` unchanged)."""
    innovation = y - z1
    return z1 + L1 * innovation, z2 + L2 * innovation


@kernel
def eso_sample(z1, z2, v, y, F11, F12, F21, F22, GV1, GV2, GY1, GY2):
    """The ESO's state one sample later, ``F z + G [v, y]`` (:func:`eso_sample_constants`),
    for the velocity ``v`` [m/s] the applied command gives and the measured position
    ``y`` [m], both held over the period."""
    return (F11 * z1 + F12 * z2 + GV1 * v + GY1 * y,
            F21 * z1 + F22 * z2 + GV2 * v + GY2 * y)


@kernel
def ladrc_law_sample(t, x1d, dx1d, ddx1d, x1m, X, S, p):
    """One sample of the LADRC law: the ESO's correction, the command and the ESO's
    update.

    The ESO's states are ``X[ESO_Z1] = z1`` [m] and ``X[ESO_Z2] = z2`` [m/s]
    (:data:`STATES`), the estimate
    before this sample's measurement; at the first sample ``z1`` starts at the
    measurement and ``z2`` at 0. The estimate is corrected by the measurement
    (:func:`eso_correct`, the current form; no change in the prediction form), the
    command computed from it, and the ESO advanced over the period (:func:`eso_sample`)
    by the velocity of the command the valve receives: the command saturated at
    ``plant.command_limit`` and, with the deadband inverse on, passed through the
    deadband (4) that the inverse compensates. ``x1d``, ``dx1d``, ``ddx1d`` [m, m/s,
    m/s^2] are the reference at the sample time ``t`` [s]
    (:func:`hydroknee.sim.closed_loop.reference_at`).

    Returns
    -------
    tuple
        ``(OK, u [V], z1 [m])`` with ``z1 = x1m - x1d`` the tracking error.
    """
    if S[L.S_COUNT] == 0.0:
        X[ESO_Z1] = x1m
        X[ESO_Z2] = 0.0
    z1, z2 = eso_correct(X[ESO_Z1], X[ESO_Z2], x1m, p[ESO_L1], p[ESO_L2])
    kv = p[L.KV_CTRL]
    v = dx1d + p[LADRC_KA] * ddx1d + p[LADRC_WC] * (x1d - z1) - z2
    u = baseline_command(v, p)  # (3), (4) inverted
    dbi = p[L.DBI] != 0.0
    lim = p[L.U_LIM]
    if lim > 0.0 and abs(u) > lim:  # the velocity the saturated command gives
        u_open = command_saturation(u, lim)
        if dbi:
            u_open = deadband(u_open, p[L.B_UP_CTRL], p[L.B_LO_CTRL])  # (4)
        v = command_velocity(u_open, kv, p[L.AB], p[L.AS])
    z1n, z2n = eso_sample(z1, z2, v, x1m, p[ESO_F11], p[ESO_F12], p[ESO_F21],
                          p[ESO_F22], p[ESO_GV1], p[ESO_GV2], p[ESO_GY1],
                          p[ESO_GY2])
    X[ESO_Z1] = z1n
    X[ESO_Z2] = z2n
    record_sample(S, x1m, u, v + z2)  # the ESO's velocity estimate
    return L.OK, u, x1m - x1d


__all__ = ["OBSERVER_FORMS", "eso_sample_matrices", "eso_current_gains",
           "eso_sample_constants", "eso_correct", "eso_sample", "ladrc_law_sample"]


class LadrcParams(Record):
    """Gains of the linear ADRC baseline (controller.kind = "ladrc", control.ladrc)."""

    controller_bandwidth: float = Field(
        20.0, gt=0, description="omega_c: bandwidth of the LADRC's position loop [rad/s]")
    observer_bandwidth: float = Field(
        200.0, gt=0, description="omega_o: bandwidth of the LADRC's extended state observer, "
        "its double pole [rad/s]")
    acceleration_feedforward: float = Field(
        0.0, ge=0, description="ka: the LADRC's velocity demand leads by ka times the "
        "reference's rod acceleration [s]")
    observer: Literal["current", "prediction"] = Field(
        "current", description="sampled form of the extended state observer: \"current\" "
        "(corrected by the sample's measurement before the command, Miklosovic, Radke & "
        "Gao 2006) or \"prediction\" (the continuous observer's zero-order hold, updated "
        "after the command: the command uses an estimate one sample old)")


def _pack(controller, T: float) -> dict[int, float]:
    """The LADRC's slots of the parameter vector: its gains and its observer's sampled
    form (:func:`eso_sample_constants`; zero under continuous control, where the law
    does not run, and for another law)."""
    lad = controller.ladrc
    if T > 0 and controller.kind == "ladrc":
        F, G, Lc = eso_sample_constants(lad.observer_bandwidth, T, lad.observer)
    else:
        F, G, Lc = np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2)
    return {LADRC_WC: lad.controller_bandwidth, LADRC_KA: lad.acceleration_feedforward,
            ESO_F11: F[0, 0], ESO_F12: F[0, 1], ESO_F21: F[1, 0], ESO_F22: F[1, 1],
            ESO_GV1: G[0, 0], ESO_GV2: G[1, 0], ESO_GY1: G[0, 1], ESO_GY2: G[1, 1],
            ESO_L1: Lc[0], ESO_L2: Lc[1]}


#: The LADRC's declaration (:mod:`hydroknee.control.registry`).
LAW = Law(
    kind="ladrc", code=2, slots=12, summary="linear ADRC (control.ladrc)",
    module=__name__, record=LadrcParams,
    controllers={"ladrc": dict(kind="ladrc", output_feedback=False,
                               disturbance_observer=False, barrier=False)},
    styles={"ladrc": Style("tab:olive", "linear ADRC", "-.")},
    pack=_pack, sample=ladrc_law_sample, states=STATES,
    loop_gain=LoopGain("controller.ladrc.controller_bandwidth",
                       lambda c: c.ladrc.controller_bandwidth,
                       lambda c: c.ladrc.controller_bandwidth,
                       "controller.ladrc.controller_bandwidth",
                       lambda c, limit: f"< {limit:.4g} 1/s"),
    search_box={
        "controller.ladrc.controller_bandwidth": (0.0, 3.0),      # 1 ... 1000 rad/s
        "controller.ladrc.observer_bandwidth": (1.0, 3.7),        # 10 ... 5000 rad/s
        "controller.ladrc.acceleration_feedforward": (-5.0, -1.0),  # 10 us ... 100 ms
    },
    search_start={"controller.ladrc.controller_bandwidth": 20.0,
                  "controller.ladrc.observer_bandwidth": 200.0,
                  "controller.ladrc.acceleration_feedforward": 1e-3},
    fair=("ladrc",),
)
