"""What a run keeps: a row of its log, and the metric accumulators updated at every
plant step (the error, the command, the pressures, the saturated, cavitating and
relieving time, then the reviewer's metrics of :mod:`hydroknee.sim.review`)."""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from .. import layout as L
from ..plant.cylinder import chamber_pressure
from ..plant.valve import command_saturation
from .review import accumulate_leg, accumulate_review, init_review


@kernel
def log_row(log, row, t, X, u, u_valve, z1, x2c, D_hat, f_total, x1d, dx1d, n_w, p):
    """Write the log's row ``row`` at time ``t``: the channels of
    :data:`hydroknee.layout.LOG_CHANNELS` (``W_norm``: the norm of ``X``'s last ``n_w``
    entries, the backstepping law's weights) and, where the log has the columns, the
    running law's logged states after them (``p[LOG_N]`` states of ``X`` from
    ``p[LOG_X0]``, :func:`hydroknee.sim.packing.log_width`)."""
    log[row, L.L_T] = t
    log[row, L.L_X1] = X[L.XP]
    log[row, L.L_X2] = X[L.VP]
    log[row, L.L_X2HAT] = x2c
    log[row, L.L_PB] = chamber_pressure(X[L.PB], p[L.P_CLAMP], p[L.P_MIN], p[L.P_MAX])
    log[row, L.L_PS] = chamber_pressure(X[L.PS], p[L.P_CLAMP], p[L.P_MIN], p[L.P_MAX])
    log[row, L.L_X1D] = x1d
    log[row, L.L_DX1D] = dx1d
    log[row, L.L_Z1] = z1
    log[row, L.L_U] = u
    log[row, L.L_DHAT] = D_hat
    s = 0.0
    w0 = X.shape[0] - n_w
    for i in range(n_w):
        s += X[w0 + i] * X[w0 + i]
    log[row, L.L_WNORM] = np.sqrt(s)
    log[row, L.L_FTOT] = f_total
    log[row, L.L_UVALVE] = command_saturation(u_valve, p[L.U_LIM])
    n_log = int(p[L.LOG_N])
    if log.shape[1] >= L.N_CHANNELS + n_log:
        x0 = int(p[L.LOG_X0])
        for j in range(n_log):
            log[row, L.N_CHANNELS + j] = X[x0 + j]


@kernel
def accumulate(acc, t, z1, u, u_v, X, p, settle, kb, h, new_sample, dx1d, th=0.0):
    """Add the state at the start of a step (lasting ``h``) to the metric accumulators:
    the error, the controller's command ``u``, the physical pressures, and the time the
    valve's command ``u_v`` is saturated and a chamber is at its cavitation floor or
    its relief pressure; then the reviewer's metrics
    (:func:`~hydroknee.sim.review.accumulate_review`: ``new_sample``, the controller
    sampled at ``t``; ``dx1d``, the reference's rod velocity [m/s]) and, with the leg
    as the load, the knee's (:func:`~hydroknee.sim.review.accumulate_leg`; ``th``, the
    human's torque [N m])."""
    az = abs(z1)
    acc[L.A_N] += 1.0
    acc[L.A_SUM_Z1SQ] += z1 * z1
    if az > acc[L.A_MAX_Z1]:
        acc[L.A_MAX_Z1] = az
    if t >= settle:
        acc[L.A_N_AFTER] += 1.0
        acc[L.A_SUM_Z1SQ_AFTER] += z1 * z1
        if az > acc[L.A_MAX_Z1_AFTER]:
            acc[L.A_MAX_Z1_AFTER] = az
        if abs(u) > acc[L.A_MAX_U_AFTER]:
            acc[L.A_MAX_U_AFTER] = abs(u)
    if az >= kb and acc[L.A_FIRST_VIOLATION] < 0.0:
        acc[L.A_FIRST_VIOLATION] = t
    acc[L.A_SUM_USQ] += u * u
    if abs(u) > acc[L.A_MAX_U]:
        acc[L.A_MAX_U] = abs(u)
    clamp = p[L.P_CLAMP]
    Pb = chamber_pressure(X[L.PB], clamp, p[L.P_MIN], p[L.P_MAX])
    Ps = chamber_pressure(X[L.PS], clamp, p[L.P_MIN], p[L.P_MAX])
    p_lo = min(Pb, Ps)
    p_hi = max(Pb, Ps)
    if p_lo < acc[L.A_MIN_P]:
        acc[L.A_MIN_P] = p_lo
    if p_hi > acc[L.A_MAX_P]:
        acc[L.A_MAX_P] = p_hi
    lim = p[L.U_LIM]
    if lim > 0.0 and abs(u_v) > lim:
        acc[L.A_SAT_T] += h
    if clamp != 0.0:
        cav_b = X[L.PB] <= p[L.P_MIN]
        cav_s = X[L.PS] <= p[L.P_MIN]
        if cav_b:
            acc[L.A_CAV_B] += h
        if cav_s:
            acc[L.A_CAV_S] += h
        if (cav_b or cav_s) and acc[L.A_FIRST_CAV] < 0.0:
            acc[L.A_FIRST_CAV] = t
        if X[L.PB] >= p[L.P_MAX]:
            acc[L.A_RELIEF_B] += h
        if X[L.PS] >= p[L.P_MAX]:
            acc[L.A_RELIEF_S] += h
    accumulate_review(acc, t, u, new_sample, dx1d, X, Pb, Ps, u_v, p, settle, h)
    if p[L.LOAD] == L.LOAD_LEG:
        accumulate_leg(acc, X, th, p)


@kernel
def init_accumulators(acc):
    """Reset the metric accumulators of :func:`run_closed_loop`."""
    for i in range(L.N_ACC):
        acc[i] = 0.0
    acc[L.A_FIRST_VIOLATION] = -1.0
    acc[L.A_EVENT_T] = -1.0
    acc[L.A_MIN_P] = np.inf
    acc[L.A_MAX_P] = -np.inf
    acc[L.A_FIRST_CAV] = -1.0
    init_review(acc)


__all__ = ["log_row", "accumulate", "init_accumulators"]
