"""Linear active disturbance rejection control (LADRC) of the rod position, in the
reduced-order form for a valve-controlled cylinder.

The valve commands a flow, and the flow a velocity: below the hydraulic natural frequency
(about 110 Hz for the paper's cylinder) the rod follows ``dx1/dt = v + f``, where ``v`` is
the velocity the valve's nominal model gives the command
(:func:`~hydroknee.control.valve_inverse.command_velocity`, steady flows (3); ``b0`` is
that model's gain ``kv/Ab`` or ``kv/As``) and ``f`` the total disturbance: the deadband,
the load, leakage, compressibility and every model error. A second-order extended state
observer (ESO) estimates ``z1 ~ x1`` and ``z2 ~ f``:

    dz1/dt = z2 + v + beta1 (x1 - z1),   dz2/dt = beta2 (x1 - z1),

with the bandwidth parameterisation ``beta1 = 2 omega_o``, ``beta2 = omega_o^2`` (a
double pole of the estimation error at ``-omega_o``). The law cancels the estimate and
closes a first-order loop of bandwidth ``omega_c``:

    v = dx1d + ka d2x1d + omega_c (x1d - z1) - z2.

This replaces the third-order ESO of a second-order model (``d2x1/dt2 = b0 u + f``), whose
``b0`` a flow-controlled actuator does not have: the command sets the velocity, not the
acceleration.
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from ..plant.valve import command_saturation, deadband
from ..sim import layout as L
from .pid import record_sample
from .valve_inverse import baseline_command, command_velocity


def eso_sample_matrices(omega_o: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """``(F, G)`` of the zero-order-hold discretisation of the ESO over ``T`` [s].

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


@kernel
def eso_sample(z1, z2, v, y, F11, F12, F21, F22, GV1, GV2, GY1, GY2):
    """The ESO's state one sample later, ``F z + G [v, y]`` (:func:`eso_sample_matrices`),
    for the velocity ``v`` [m/s] the applied command gives and the measured position
    ``y`` [m], both held over the period."""
    return (F11 * z1 + F12 * z2 + GV1 * v + GY1 * y,
            F21 * z1 + F22 * z2 + GV2 * v + GY2 * y)


@kernel
def ladrc_law_sample(t, x1d, dx1d, ddx1d, x1m, X, S, p):
    """One sample of the LADRC law: the command and the ESO's update.

    The ESO's states are ``X[C0] = z1`` [m] and ``X[C1] = z2`` [m/s]; at the first sample
    ``z1`` starts at the measurement and ``z2`` at 0. The ESO is driven by the velocity
    of the command the valve receives: the command saturated at ``plant.command_limit``
    and, with the deadband inverse on, passed through the deadband (4) that the inverse
    compensates. ``x1d``, ``dx1d``, ``ddx1d`` [m, m/s, m/s^2] are the reference at the
    sample time ``t`` [s] (:func:`hydroknee.sim.closed_loop.reference_at`).

    Returns
    -------
    tuple
        ``(OK, u [V], z1 [m])`` with ``z1 = x1m - x1d`` the tracking error.
    """
    if S[L.S_COUNT] == 0.0:
        X[L.C0] = x1m
        X[L.C1] = 0.0
    z1 = X[L.C0]
    z2 = X[L.C1]
    kv = p[L.KV_CTRL]
    v = dx1d + p[L.LADRC_KA] * ddx1d + p[L.LADRC_WC] * (x1d - z1) - z2
    u = baseline_command(v, p)  # (3), (4) inverted
    dbi = p[L.DBI] != 0.0
    lim = p[L.U_LIM]
    if lim > 0.0 and abs(u) > lim:  # the velocity the saturated command gives
        u_open = command_saturation(u, lim)
        if dbi:
            u_open = deadband(u_open, p[L.B_UP_CTRL], p[L.B_LO_CTRL])  # (4)
        v = command_velocity(u_open, kv, p[L.AB], p[L.AS])
    z1n, z2n = eso_sample(z1, z2, v, x1m, p[L.ESO_F11], p[L.ESO_F12], p[L.ESO_F21],
                          p[L.ESO_F22], p[L.ESO_GV1], p[L.ESO_GV2], p[L.ESO_GY1],
                          p[L.ESO_GY2])
    X[L.C0] = z1n
    X[L.C1] = z2n
    record_sample(S, x1m, u, v + z2)  # the ESO's velocity estimate
    return L.OK, u, x1m - x1d


__all__ = ["eso_sample_matrices", "eso_sample", "ladrc_law_sample"]
