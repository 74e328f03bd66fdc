"""The closed loop: plant (1)-(4) driven by a controller of section 3, integrated by RK4.

One right-hand side, :func:`closed_loop_rhs`, serves the compiled fixed-step kernel
:func:`run_closed_loop`, the uncompiled path (``NUMBA_DISABLE_JIT=1``) and the
``scipy.integrate.solve_ivp`` cross-check: there is no second copy of the dynamics.
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from ..control.backstepping import control_voltage, virtual_laws
from ..control.disturbance_observer import dob_rate
from ..control.rbf import rbf_update
from ..disturbance import periodic_disturbances_phase, random_disturbance
from ..observers.high_gain import hgo_rates, hgo_velocity
from ..plant.cylinder import leakage_flows, load_acceleration, pressure_rates, rod_acceleration
from ..plant.valve import deadband, valve_flows
from ..reference import rod_reference_phase
from . import layout as L
from .integrators import rk4_combine, rk4_stage


@kernel
def exogenous(t, p):
    """Signals that depend on time only: ``(x1d, dx1d, fd without its random term, fe)``.

    The reference of section 4 through the linkage map, and the disturbances' periodic
    parts; the kernel evaluates them once per distinct stage time. When both have the
    same frequency (as in the paper) they share one evaluation of the phase.
    """
    w = 2.0 * np.pi * p[L.Q_FREQ]
    s = np.sin(w * t)
    c = np.cos(w * t)
    x1d, dx1d, _ = rod_reference_phase(s, c, w, p[L.Q_MEAN], p[L.Q_AMP],
                                       p[L.D5], p[L.D6], p[L.D7], p[L.Q_OFF])
    if p[L.DIST_FREQ] != p[L.Q_FREQ]:
        w = 2.0 * np.pi * p[L.DIST_FREQ]
        s = np.sin(w * t)
        c = np.cos(w * t)
    fd0, fe = periodic_disturbances_phase(s, c, p[L.DIST_SCALE], p[L.FD_SIN], p[L.FD_COS],
                                          p[L.FD_CONST], p[L.FE_SIN], p[L.FE_COS],
                                          p[L.FE_CONST])
    return x1d, dx1d, fd0, fe


@kernel
def chamber_status(xp, p):
    """``OK``, or the end stop at which a chamber volume of (2) is no longer positive."""
    if xp <= p[L.X_MIN]:
        return L.END_STOP_B
    if xp >= p[L.X_MAX]:
        return L.END_STOP_S
    return L.OK


@kernel
def closed_loop_rhs(X, x1d, dx1d, fd, fe, u_in, use_u_in, p, dX):
    """Time derivative of the closed-loop state: the controller of section 3, then the
    plant (1)-(4) driven by its command.

    The controller reads the measured plant state (the velocity only under state
    feedback) and its own states, and writes the rates of ``Z_hat`` (27), of the
    high-gain observer (51) and of the RBF weights (38); the plant writes the rates of
    rod position, velocity and chamber pressures. (Both live in this one function: the
    compiled loop is a third slower when they are two functions.)

    Parameters
    ----------
    X : ndarray
        Closed-loop state (layout in :mod:`hydroknee.sim.layout`).
    x1d, dx1d : float
        Desired rod position [m] and velocity [m/s] at this time.
    fd, fe : float
        Disturbance and interaction force per unit mass at this time [m/s^2].
    u_in : float
        Valve command to apply when ``use_u_in`` (a held control) [V].
    use_u_in : bool
        Apply ``u_in`` instead of evaluating the control law (37)/(63).
    p : ndarray
        Parameter vector (:func:`hydroknee.sim.packing.pack`).
    dX : ndarray
        Output: the derivative, overwritten (left as it was when the status is not OK).

    Returns
    -------
    tuple
        ``(status, u, z1, x2c, D_hat)``: ``OK``, an end stop (:func:`chamber_status`) or
        ``BARRIER`` when ``|z1| >= kb`` under a barrier law (the law is undefined
        there); the valve command [V], the tracking error [m], the velocity the
        controller used [m/s] and the disturbance estimate [m/s^2].
    """
    xp = X[L.XP]
    vp = X[L.VP]
    Pb = X[L.PB]
    Ps = X[L.PS]
    m = p[L.M]
    c = p[L.C]
    Ab = p[L.AB]
    As = p[L.AS]
    Vb = p[L.VB]
    Vs = p[L.VS]
    beta_e = p[L.BETA_E]
    kv = p[L.KV]
    tau = p[L.TAU]
    st = chamber_status(xp, p)
    if st != L.OK:
        return st, u_in, xp - x1d, vp, 0.0

    # ---- controller (section 3) --------------------------------------------------
    output_feedback = p[L.OF] != 0.0
    use_dob = p[L.DOB] != 0.0
    use_barrier = p[L.BLF] != 0.0
    x2c = hgo_velocity(X[L.W2], p[L.EPS]) if output_feedback else vp  # (51)
    x3 = load_acceleration(Pb, Ps, Ab, As, m)  # (5)
    z1, dz1, alpha1, z2, D_hat, alpha2 = virtual_laws(
        xp, x2c, x1d, dx1d, X[L.ZHAT], m, c, p[L.K1], p[L.K2], p[L.KD], p[L.KB],
        use_dob, use_barrier)
    if use_barrier and abs(z1) >= p[L.KB]:
        return L.BARRIER, u_in, z1, x2c, D_hat
    z3 = x3 - alpha2  # (15)
    W_Pi = rbf_update(xp, x2c, z1, dz1, alpha1, alpha2, X, dX, L.W0, X.shape[0] - L.W0,
                      p[L.RBF_V0], p[L.RBF_DV], p[L.RBF_INV_C2], p[L.RBF_DECAY],
                      z3, p[L.PHI], p[L.SIGMA])  # Lemma 3, (38)
    if use_u_in:
        u = u_in
    else:
        u = control_voltage(xp, x2c, z3, W_Pi, p[L.K3], m, Ab, As, Vb, Vs, beta_e, kv, tau,
                            p[L.DAG] != 0.0)  # (37)
    dX[L.ZHAT] = dob_rate(x3, x2c, D_hat, c / m, p[L.KD]) if use_dob else 0.0  # (27)
    if output_feedback:
        dw1, dw2 = hgo_rates(X[L.W1], X[L.W2], xp, p[L.EPS], p[L.BETA1])  # (51)
        dX[L.W1] = dw1
        dX[L.W2] = dw2
    else:
        dX[L.W1] = 0.0
        dX[L.W2] = 0.0

    # ---- plant (1)-(4) -----------------------------------------------------------
    xn = deadband(u, p[L.B_UP], p[L.B_LO])  # (4)
    Qb, Qs = valve_flows(xn, vp, kv, tau)  # (3)
    Qli, Qle1, Qle2 = leakage_flows(Pb, Ps, p[L.CLI], p[L.CLE])
    dX[L.XP] = vp
    dX[L.VP] = rod_acceleration(Pb, Ps, vp, m * fd, m * fe, m, c, Ab, As)  # (1), (6)
    dPb, dPs = pressure_rates(xp, vp, Pb, Ps, Qb, Qs, Qli, Qle1, Qle2, Ab, As, Vb, Vs, beta_e)
    dX[L.PB] = dPb  # (2)
    dX[L.PS] = dPs  # (2)
    return L.OK, u, z1, x2c, D_hat


@kernel
def closed_loop_rhs_at(t, X, rand, p, dX):
    """:func:`closed_loop_rhs` at time ``t`` with the control evaluated from ``X``
    (continuous control) and the random sample ``rand``: the form an adaptive ODE
    solver needs. Returns the same tuple."""
    x1d, dx1d, fd0, fe = exogenous(t, p)
    fd = fd0 + random_disturbance(rand, p[L.DIST_SCALE], p[L.FD_RAND])
    return closed_loop_rhs(X, x1d, dx1d, fd, fe, 0.0, False, p, dX)


@kernel
def state_status(X, p):
    """Validity of a state after a step: ``OK`` or the event code it triggers."""
    for i in range(X.shape[0]):
        if not np.isfinite(X[i]):
            return L.NON_FINITE
    xp = X[L.XP]
    st = chamber_status(xp, p)
    if st != L.OK:
        return st
    length = p[L.D7] + xp
    if length <= p[L.L_MIN] or length >= p[L.L_MAX]:
        return L.OUT_OF_REACH
    return L.OK


@kernel
def classify_step_failure(st, X, dX0, Xs, h, p):
    """Tell a physical end stop from a diverging integration.

    An end stop or a reach event found inside a step (at an RK4 stage or at its end,
    ``Xs``) is physical only if the rod could get there within the step: the valid state
    at the step's start ``X`` must be within ten times the Taylor bound
    ``|vp| h + |dvp/dt| h^2 / 2`` of the nearest limit. Otherwise the step itself
    diverged (the step is too large for the dynamics) and the event is ``UNSTABLE``;
    a stage state or a start derivative that is not finite is ``NON_FINITE``.
    """
    if st != L.END_STOP_B and st != L.END_STOP_S and st != L.OUT_OF_REACH:
        return st
    for i in range(Xs.shape[0]):
        if not np.isfinite(Xs[i]):
            return L.NON_FINITE
    if not (np.isfinite(dX0[L.VP]) and np.isfinite(dX0[L.XP])):
        return L.NON_FINITE
    xp = X[L.XP]
    length = p[L.D7] + xp
    gap = min(xp - p[L.X_MIN], p[L.X_MAX] - xp, length - p[L.L_MIN], p[L.L_MAX] - length)
    travel = abs(X[L.VP]) * h + 0.5 * abs(dX0[L.VP]) * h * h
    if gap > 10.0 * travel:
        return L.UNSTABLE
    return st


@kernel
def _log_row(log, row, t, X, u, z1, x2c, D_hat, f_total, x1d, dx1d, n_w):
    log[row, L.L_T] = t
    log[row, L.L_X1] = X[L.XP]
    log[row, L.L_X2] = X[L.VP]
    log[row, L.L_X2HAT] = x2c
    log[row, L.L_PB] = X[L.PB]
    log[row, L.L_PS] = X[L.PS]
    log[row, L.L_X1D] = x1d
    log[row, L.L_DX1D] = dx1d
    log[row, L.L_Z1] = z1
    log[row, L.L_U] = u
    log[row, L.L_DHAT] = D_hat
    s = 0.0
    for i in range(n_w):
        s += X[L.W0 + i] * X[L.W0 + i]
    log[row, L.L_WNORM] = np.sqrt(s)
    log[row, L.L_FTOT] = f_total


@kernel
def run_closed_loop(X, p, rand, step_start, step_stop, n_steps, hold_steps, log_every,
                    log, row, acc):
    """Integrate the closed loop from step ``step_start`` up to ``step_stop`` (fixed RK4
    steps of ``p[DT]``) of a run of ``n_steps`` steps.

    The valve command is computed from the state at the start of each step and held
    over it (``p[HOLD] != 0``), or evaluated at every stage. The controller's own
    states (disturbance observer, high-gain observer, RBF weights) are integrated
    alongside the plant. The time-dependent inputs are evaluated once per distinct
    stage time (start, middle, end of a step; the end is the next step's start). The
    run stops at the first event (``layout`` status codes), keeping the last valid
    state in ``X``.

    Parameters
    ----------
    X : ndarray
        Initial state; overwritten with the final (or last valid) state.
    p : ndarray
        Parameter vector.
    rand : ndarray
        Random disturbance samples, one per ``hold_steps`` steps.
    step_start, step_stop : int
        Global index of the first step of this call and the step to stop before (a run
        is integrated in chunks so that a caller can report progress).
    n_steps, hold_steps, log_every : int
        Steps of the whole run; steps per random sample; steps per log row.
    log : ndarray, shape (n_rows, N_CHANNELS)
        Log, filled row by row: every ``log_every``-th step and the final state.
    row : int
        Next row of ``log`` to write.
    acc : ndarray, shape (N_ACC,)
        Metric accumulators (initialised by :func:`init_accumulators`), updated.

    Returns
    -------
    tuple of int
        ``(status, next_step, next_row)``; the run is complete when ``status`` is
        ``OK`` and ``next_step > n_steps``.
    """
    n = X.shape[0]
    n_w = n - L.W0
    h = p[L.DT]
    hold = p[L.HOLD] != 0.0
    settle = p[L.SETTLE]
    kb = p[L.KB]
    scale = p[L.DIST_SCALE]
    fd_rand = p[L.FD_RAND]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    Xs = np.empty(n)
    status = L.OK
    step = step_start
    t = step * h
    x1d, dx1d, fd0, fe = exogenous(t, p)
    while step < step_stop:
        t = step * h
        t_mid = t + 0.5 * h
        t_end = (step + 1) * h
        fr = random_disturbance(rand[min(step, n_steps - 1) // hold_steps], scale, fd_rand)
        st, u, z1, x2c, D_hat = closed_loop_rhs(X, x1d, dx1d, fd0 + fr, fe, 0.0, False, p, k1)
        if st == L.OK and not np.isfinite(u):
            st = L.NON_FINITE
        if st != L.OK or step == n_steps:
            if row < log.shape[0]:
                _log_row(log, row, t, X, u, z1, x2c, D_hat, fd0 + fr + fe, x1d, dx1d, n_w)
                row += 1
            status = st
            step += 1
            break
        # metrics of the state at the start of this step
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
        if az >= kb and acc[L.A_FIRST_VIOLATION] < 0.0:
            acc[L.A_FIRST_VIOLATION] = t
        acc[L.A_SUM_USQ] += u * u
        if abs(u) > acc[L.A_MAX_U]:
            acc[L.A_MAX_U] = abs(u)
        p_lo = min(X[L.PB], X[L.PS])
        p_hi = max(X[L.PB], X[L.PS])
        if p_lo < acc[L.A_MIN_P]:
            acc[L.A_MIN_P] = p_lo
        if p_hi > acc[L.A_MAX_P]:
            acc[L.A_MAX_P] = p_hi
        if step % log_every == 0 and row < log.shape[0]:
            _log_row(log, row, t, X, u, z1, x2c, D_hat, fd0 + fr + fe, x1d, dx1d, n_w)
            row += 1
        # RK4 stages; the held command u is applied at every stage
        m_x1d, m_dx1d, m_fd0, m_fe = exogenous(t_mid, p)
        e_x1d, e_dx1d, e_fd0, e_fe = exogenous(t_end, p)
        rk4_stage(Xs, X, 0.5 * h, k1)
        st = closed_loop_rhs(Xs, m_x1d, m_dx1d, m_fd0 + fr, m_fe, u, hold, p, k2)[0]
        if st == L.OK:
            rk4_stage(Xs, X, 0.5 * h, k2)
            st = closed_loop_rhs(Xs, m_x1d, m_dx1d, m_fd0 + fr, m_fe, u, hold, p, k3)[0]
        if st == L.OK:
            rk4_stage(Xs, X, h, k3)
            st = closed_loop_rhs(Xs, e_x1d, e_dx1d, e_fd0 + fr, e_fe, u, hold, p, k4)[0]
        if st == L.OK:
            for i in range(n):
                Xs[i] = X[i]
            rk4_combine(Xs, h, k1, k2, k3, k4)
            st = state_status(Xs, p)
        if st != L.OK:
            # the step cannot be completed: stop at its start, keep the valid state
            status = classify_step_failure(st, X, k1, Xs, h, p)
            if row < log.shape[0] and (step % log_every != 0):
                _log_row(log, row, t, X, u, z1, x2c, D_hat, fd0 + fr + fe, x1d, dx1d, n_w)
                row += 1
            break
        for i in range(n):
            X[i] = Xs[i]
        x1d, dx1d, fd0, fe = e_x1d, e_dx1d, e_fd0, e_fe
        step += 1
    if status != L.OK:
        acc[L.A_EVENT_T] = t
    return status, step, row


@kernel
def init_accumulators(acc):
    """Reset the metric accumulators of :func:`run_closed_loop`."""
    for i in range(L.N_ACC):
        acc[i] = 0.0
    acc[L.A_FIRST_VIOLATION] = -1.0
    acc[L.A_EVENT_T] = -1.0
    acc[L.A_MIN_P] = np.inf
    acc[L.A_MAX_P] = -np.inf
