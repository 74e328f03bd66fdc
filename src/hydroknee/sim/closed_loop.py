"""The closed loop: plant (1)-(4) driven by a controller of section 3, integrated by RK4.

Two modes, chosen by ``controller.sample_period`` (``p[SAMPLE_N]``, the period in steps):

- **sampled-data control** (the default, a period of ``N >= 1`` steps): at every sample
  the sensor model (:func:`hydroknee.sensors.measure`) gives the measurement, the law
  (:func:`hydroknee.control.dispatch.law_sample`) computes the command and advances its own
  states by one period, and the command reaches the valve through a delay line of
  ``controller.delay_samples`` samples; between samples the plant alone,
  :func:`plant_rhs`, is integrated by RK4 sub-steps of ``simulation.dt`` under the held command
  (the relief valve acts at the end of each step, :func:`project_plant`).
- **continuous control** (``sample_period = 0``): :func:`closed_loop_rhs` evaluates the
  law at every RK4 stage and the controller's states are integrated with the plant. This
  is the form an adaptive ODE solver needs (:func:`closed_loop_rhs_at`, used by the
  ``solve_ivp`` cross-check).

In both modes every RK4 stage of step ``n`` reads the random disturbance's draw
``n // per_draw`` (``per_draw = disturbance.random_period / dt``, integers:
:func:`hydroknee.disturbance.steps_per_draw`), and a step where the chamber pressures
are too stiff for it, near an end stop (:func:`halvings_needed`), is integrated in
sub-steps (:func:`_substepped_step`), so that an end stop is met by states that have
not diverged.

There is no second copy of the dynamics: the plant's right-hand side is
:func:`plant_rhs` in both modes, the law is :mod:`hydroknee.control.law` in both.

The module is split by job: :mod:`.exogenous` (the reference and the disturbances'
time inputs), :mod:`.rhs` (the right-hand sides and a state's validity),
:mod:`.accounting` (the log and the metric accumulators) and, here, the steps, the
sub-steps near an end stop and the two loops; their names are importable from here too.
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from .. import layout as L
from ..control.dispatch import law_sample
from ..control.law import W0
from ..disturbance import random_disturbance
from ..plant.cylinder import chamber_volumes
from ..sensors import measure
from .accounting import accumulate, init_accumulators, log_row
from .delay import valve_delay
from .exogenous import (disturbances_at, exogenous, human_torque, reference_at,
                        rod_reference_table)
from .integrators import rk4_combine, rk4_stage
from .rhs import (chamber_status, closed_loop_rhs, closed_loop_rhs_at, plant_rhs,
                  project_plant, state_status)

#: The accumulator update under its former name (benchmarks call it directly).
_accumulate = accumulate


@kernel
def classify_step_failure(st, X, dX0, Xs, h, p, n):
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
    for i in range(n):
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


#: A step of ``dt`` is split into sub-steps (halved until it holds) where ``dt`` times the
#: stiffness of the chamber pressures at the rod's position (:func:`chamber_rate`)
#: exceeds this. RK4's stability limit is ``dt rate = 2.78`` on the real axis and 2.83
#: on the imaginary one; validation keeps ``dt rate <= 0.5`` at the initial position, so
#: only a chamber compressed to a quarter of its initial volume or less, near an end
#: stop, triggers it (tests/test_faults.py); over the physical-2026a preset's runs ``dt rate``
#: reaches 0.97 (the orifice valve's laminar stiffness at x1 = +7.7 mm).


STIFF_STEP = 2.0


#: Most halvings of one step: a chamber whose volume needs more is, to this resolution,
#: at its end stop (with Table 1 and dt = 1e-5 s: within a few nanometres of it).


MAX_HALVINGS = 24


@kernel
def chamber_rate(xp, p):
    """The fastest rate of the cylinder's pressure dynamics (2) at rod position ``xp``
    [1/s]: the larger of the hydraulic natural frequency
    ``sqrt(beta_e/m (Ab^2/Vb' + As^2/Vs'))``, the leakage rate
    ``beta_e (Cli + Cle) (1/Vb' + 1/Vs')`` and, for the orifice valve, its laminar
    stiffness ``beta_e/min(Vb', Vs') QN/sqrt(dpN delta)`` (the slope of the flow at
    ``dp = 0``), with the chamber volumes ``Vb' = Vb + Ab xp``, ``Vs' = Vs - As xp``. Each
    grows as one over a volume: without bound at an end stop. (The rates the step rule of
    :func:`hydroknee.validation.time_scales` takes at ``x1(0)``.)"""
    vb, vs = chamber_volumes(xp, p[L.AB], p[L.AS], p[L.VB], p[L.VS])
    beta = p[L.BETA_E]
    rate = np.sqrt(beta / p[L.M] * (p[L.AB] * p[L.AB] / vb + p[L.AS] * p[L.AS] / vs))
    leak = beta * (p[L.CLI] + p[L.CLE]) * (1.0 / vb + 1.0 / vs)
    if leak > rate:
        rate = leak
    if p[L.VALVE_MODEL] == L.VALVE_ORIFICE:
        lam = beta / min(vb, vs) * p[L.Q_RATED] * p[L.INV_SQRT_DPN] / np.sqrt(p[L.DP_LAM])
        if lam > rate:
            rate = lam
    return rate


@kernel
def halvings_needed(X, h, p):
    """How many times the step ``h`` must be halved at state ``X`` for ``h rate <=
    STIFF_STEP`` (:func:`chamber_rate`): 0 almost everywhere; ``-1`` when more than
    :data:`MAX_HALVINGS` would be needed (the chamber is at its end stop)."""
    xp = X[L.XP]
    if chamber_status(xp, p) != L.OK:
        return 0  # reported by the step's own checks
    r = h * chamber_rate(xp, p)
    k = 0
    while r > STIFF_STEP:
        if k == MAX_HALVINGS:
            return -1
        r *= 0.5
        k += 1
    return k


@kernel
def _plant_stages(X, Xs, k1, k2, k3, k4, u, fd_mid, fe_mid, fd_end, fe_end, h, p, th_mid,
                  th_end):
    """Stages 2-4 of an RK4 step of the plant alone under the held command ``u``, from
    the start rates ``k1``; ``Xs`` holds the last stage's state; ``th_*``, the human's
    torque. Returns the status."""
    n = L.N_PLANT
    rk4_stage(Xs, X, 0.5 * h, k1, n)
    st = plant_rhs(Xs, u, fd_mid, fe_mid, p, k2, th_mid)
    if st == L.OK:
        rk4_stage(Xs, X, 0.5 * h, k2, n)
        st = plant_rhs(Xs, u, fd_mid, fe_mid, p, k3, th_mid)
    if st == L.OK:
        rk4_stage(Xs, X, h, k3, n)
        st = plant_rhs(Xs, u, fd_end, fe_end, p, k4, th_end)
    return st


@kernel
def _rk4_stages(X, Xs, k1, k2, k3, k4, h, u_v, fr, sampled, n_int, m_x1d, m_dx1d, m_fd0,
                m_fe, e_x1d, e_dx1d, e_fd0, e_fe, p, m_th, e_th):
    """Stages 2-4 of an RK4 step of ``h`` from ``X`` (rates ``k1`` at ``X`` given) and
    their combination into ``Xs``, with the relief projection and the validity check.

    Sampled-data control (``sampled``): the plant alone under the valve's held command
    ``u_v``; otherwise the law at every stage. ``m_*`` and ``e_*`` are the time inputs at
    the step's middle and end (the reference's unused under sampled-data control);
    ``fr`` is the random term of the step's draw, read by every stage; ``m_th``,
    ``e_th`` the human's torque at the middle and the end. Returns the
    status (``Xs`` holds the failing stage's or end state when it is not OK).
    """
    if sampled:  # the plant alone, under the valve's held command
        st = _plant_stages(X, Xs, k1, k2, k3, k4, u_v, m_fd0 + fr, m_fe, e_fd0 + fr, e_fe,
                           h, p, m_th, e_th)
    else:  # the law at every stage, the whole state integrated
        rk4_stage(Xs, X, 0.5 * h, k1, n_int)
        st = closed_loop_rhs(Xs, m_x1d, m_dx1d, m_fd0 + fr, m_fe, p, k2, m_th)[0]
        if st == L.OK:
            rk4_stage(Xs, X, 0.5 * h, k2, n_int)
            st = closed_loop_rhs(Xs, m_x1d, m_dx1d, m_fd0 + fr, m_fe, p, k3, m_th)[0]
        if st == L.OK:
            rk4_stage(Xs, X, h, k3, n_int)
            st = closed_loop_rhs(Xs, e_x1d, e_dx1d, e_fd0 + fr, e_fe, p, k4, e_th)[0]
    if st == L.OK:
        for i in range(n_int):
            Xs[i] = X[i]
        rk4_combine(Xs, h, k1, k2, k3, k4, n_int)
        project_plant(Xs, p)
        st = state_status(Xs, p, n_int)
    return st


@kernel
def _substepped_step(X, Xs, Xw, k1, k2, k3, k4, t0, h, u_v, fr, sampled, n_int, halvings, p):
    """One step of ``h`` from ``X`` at ``t0`` in sub-steps, near an end stop.

    The step is cut into sub-steps of ``h / 2^k``, ``k`` from :func:`halvings_needed`
    at each sub-step's start (``halvings`` at ``X``), never decreased within the step,
    so the sub-steps tile it exactly (positions counted in units of
    ``h / 2^MAX_HALVINGS``, integers). Every sub-step is the same RK4 step as a whole
    one (:func:`_rk4_stages`), with the time inputs at its own stage times and the
    step's random draw ``fr``. ``k1`` holds the rates at ``X`` on entry.

    Returns
    -------
    int
        ``OK``, with ``Xs`` the step's end state; or the event found in a sub-step,
        classified against that sub-step's valid start (:func:`classify_step_failure`),
        or the end stop a sub-step start is at (more than :data:`MAX_HALVINGS` halvings
        needed). ``Xw`` holds the last valid sub-step start.
    """
    for i in range(n_int):
        Xw[i] = X[i]
    total = np.int64(1) << MAX_HALVINGS
    done = np.int64(0)
    k = halvings
    first = True
    while done < total:
        if not first:
            need = halvings_needed(Xw, h, p)
            if need < 0:
                k = -1
            elif need > k:
                k = need
        if k < 0:  # the chamber volume is below what the step can resolve: the stop
            if p[L.X_MAX] - Xw[L.XP] < Xw[L.XP] - p[L.X_MIN]:
                return L.END_STOP_S
            return L.END_STOP_B
        size = total >> k
        hs = h * (size / total)  # a power of two times h: exact
        ts = t0 + h * (done / total)
        if not first:  # the rates at the sub-step's start
            if sampled:
                fd0, fe = disturbances_at(ts, p)
                st = plant_rhs(Xw, u_v, fd0 + fr, fe, p, k1, human_torque(ts, p))
            else:
                x1d, dx1d, fd0, fe = exogenous(ts, p)
                st, u, _, _, _ = closed_loop_rhs(Xw, x1d, dx1d, fd0 + fr, fe, p, k1,
                                                 human_torque(ts, p))
                if st == L.OK and not np.isfinite(u):
                    st = L.NON_FINITE
            if st != L.OK:
                return st
        first = False
        t_mid = ts + 0.5 * hs
        t_end = ts + hs
        m_th, e_th = human_torque(t_mid, p), human_torque(t_end, p)
        if sampled:
            m_fd0, m_fe = disturbances_at(t_mid, p)
            e_fd0, e_fe = disturbances_at(t_end, p)
            st = _rk4_stages(Xw, Xs, k1, k2, k3, k4, hs, u_v, fr, sampled, n_int, 0.0, 0.0,
                             m_fd0, m_fe, 0.0, 0.0, e_fd0, e_fe, p, m_th, e_th)
        else:
            m_x1d, m_dx1d, m_fd0, m_fe = exogenous(t_mid, p)
            e_x1d, e_dx1d, e_fd0, e_fe = exogenous(t_end, p)
            st = _rk4_stages(Xw, Xs, k1, k2, k3, k4, hs, u_v, fr, sampled, n_int, m_x1d,
                             m_dx1d, m_fd0, m_fe, e_x1d, e_dx1d, e_fd0, e_fe, p, m_th, e_th)
        if st != L.OK:
            return classify_step_failure(st, Xw, k1, Xs, hs, p, n_int)
        for i in range(n_int):
            Xw[i] = Xs[i]
        done += size
    return L.OK


@kernel(allocates=True)
def plant_steps(X, u, p, rand, step_start, n, n_steps, per_draw):
    """Advance the plant alone by ``n`` RK4 steps of ``p[DT]`` under the held valve
    command ``u`` [V], from global step ``step_start`` of a run of ``n_steps`` steps
    (every stage of step ``step`` reads the random draw ``rand[step // per_draw]``,
    ``per_draw = random_period / dt``: :func:`hydroknee.disturbance.steps_per_draw`).

    The same stages as :func:`run_closed_loop`'s sampled-data loop, for a caller that
    runs its own controller at the sample instants (a hardware-in-the-loop rig, or
    :class:`hydroknee.realtime.Controller`). Returns the status; on an event ``X`` keeps
    the last valid state.
    """
    h = p[L.DT]
    m = X.shape[0]
    k1 = np.empty(m)
    k2 = np.empty(m)
    k3 = np.empty(m)
    k4 = np.empty(m)
    Xs = np.empty(m)
    Xw = np.empty(m)
    for step in range(step_start, step_start + n):
        t = step * h
        fr = random_disturbance(rand[min(step, n_steps - 1) // per_draw], p[L.DIST_SCALE],
                                p[L.FD_RAND])
        fd0, fe = disturbances_at(t, p)
        st = plant_rhs(X, u, fd0 + fr, fe, p, k1, human_torque(t, p))
        if st != L.OK:
            return st
        halvings = halvings_needed(X, h, p)
        if halvings != 0:  # near an end stop: sub-steps, each event classified there
            st = _substepped_step(X, Xs, Xw, k1, k2, k3, k4, t, h, u, fr, True, L.N_PLANT,
                                  halvings, p)
            if st != L.OK:
                return st
        else:
            m_fd0, m_fe = disturbances_at(t + 0.5 * h, p)
            e_fd0, e_fe = disturbances_at((step + 1) * h, p)
            st = _rk4_stages(X, Xs, k1, k2, k3, k4, h, u, fr, True, L.N_PLANT, 0.0, 0.0,
                             m_fd0, m_fe, 0.0, 0.0, e_fd0, e_fe, p,
                             human_torque(t + 0.5 * h, p), human_torque((step + 1) * h, p))
            if st != L.OK:
                return classify_step_failure(st, X, k1, Xs, h, p, L.N_PLANT)
        for i in range(L.N_PLANT):
            X[i] = Xs[i]
    return L.OK


@kernel
def sample_controller(t, X, S, p, noise):
    """One sample of the sampled-data controller at time ``t``: evaluate the reference
    (:func:`reference_at`, once per sample), measure, evaluate the law and advance its
    states (:func:`hydroknee.control.dispatch.law_sample`), and pass the command through
    the delay line of ``p[DELAY]`` samples to the valve
    (:func:`~hydroknee.sim.delay.valve_delay`; the valve receives 0 V until the first
    command arrives). Returns the law's status, or ``NON_FINITE`` for a command that is
    not finite."""
    k = int(S[L.S_COUNT])
    x1d, dx1d, ddx1d = reference_at(t, p)
    x1m, x2m, Pbm, Psm = measure(X, noise, k, p)
    st, u, _ = law_sample(t, x1d, dx1d, ddx1d, x1m, x2m, Pbm, Psm, X, S, p)
    if st != L.OK:
        return st
    if not np.isfinite(u):
        return L.NON_FINITE
    valve_delay(S, u, k, p)
    return L.OK


@kernel(allocates=True)
def run_closed_loop(X, S, p, rand, noise, step_start, step_stop, n_steps, per_draw,
                    log_every, log, row, acc):
    """Integrate the closed loop from step ``step_start`` up to ``step_stop`` (fixed RK4
    steps of ``p[DT]``) of a run of ``n_steps`` steps.

    Sampled-data control (``p[SAMPLE_N] = N >= 1``): at every ``N``-th step the
    controller samples (:func:`sample_controller`) and the plant's states are
    integrated under the valve's held command. Continuous control (``N = 0``): the law
    is evaluated at every stage and the whole state is integrated. The time-dependent
    inputs are evaluated once per distinct stage time (start, middle, end of a step; the
    end is the next step's start). The run stops at the first event (``layout`` status
    codes), keeping the last valid state in ``X``.

    Parameters
    ----------
    X : ndarray
        Initial state; overwritten with the final (or last valid) state.
    S : ndarray
        Sampler state (:func:`hydroknee.sim.packing.sampler_state`), updated.
    p : ndarray
        Parameter vector.
    rand : ndarray
        Random disturbance draws, one per ``per_draw`` steps: every RK4 stage of step
        ``n`` reads ``rand[n // per_draw]`` (integer arithmetic; the draw is piecewise
        constant in time, :func:`hydroknee.disturbance.steps_per_draw`).
    noise : ndarray, shape (n_samples, 3)
        Standard normal sensor noise, one row per sample (:mod:`hydroknee.sensors`).
    step_start, step_stop : int
        Global index of the first step of this call and the step to stop before (a run
        is integrated in chunks so that a caller can report progress).
    n_steps, per_draw, log_every : int
        Steps of the whole run; steps per random draw (``random_period / dt``); steps
        per log row.
    log : ndarray, shape (n_rows, N_CHANNELS) or (n_rows, N_CHANNELS + p[LOG_N])
        Log, filled row by row: every ``log_every``-th step and the final state; with the
        wider shape also the running law's logged states
        (:func:`hydroknee.sim.packing.log_width`).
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
    n_w = n - W0  # the backstepping law's weights, logged as W_norm
    h = p[L.DT]
    N = int(p[L.SAMPLE_N])
    sampled = N > 0
    n_int = L.N_PLANT if sampled else n
    settle = p[L.SETTLE]
    kb = p[L.KB]
    barrier = p[L.BLF] != 0.0
    scale = p[L.DIST_SCALE]
    fd_rand = p[L.FD_RAND]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    Xs = np.empty(n)
    Xw = np.empty(n)
    status = L.OK
    step = step_start
    t = step * h
    x1d, dx1d, fd0, fe = exogenous(t, p)
    th = human_torque(t, p)
    u = S[L.S_UCMD]
    u_v = S[L.S_UVALVE]
    while step < step_stop:
        t = step * h
        t_mid = t + 0.5 * h
        t_end = (step + 1) * h
        fr = random_disturbance(rand[min(step, n_steps - 1) // per_draw], scale, fd_rand)
        new_sample = False
        if sampled:
            st = L.OK
            if step % N == 0 and step < n_steps:
                st = sample_controller(t, X, S, p, noise)
                new_sample = True
            u = S[L.S_UCMD]
            u_v = S[L.S_UVALVE]
            x2c = S[L.S_X2C]
            D_hat = S[L.S_DHAT]
            z1 = X[L.XP] - x1d
            if st == L.OK:
                st = plant_rhs(X, u_v, fd0 + fr, fe, p, k1, th)
            if st == L.OK and barrier and abs(z1) >= kb:
                st = L.BARRIER
        else:
            st, u, z1, x2c, D_hat = closed_loop_rhs(X, x1d, dx1d, fd0 + fr, fe, p, k1, th)
            u_v = u
            if st == L.OK and not np.isfinite(u):
                st = L.NON_FINITE
        if st != L.OK or step == n_steps:
            if row < log.shape[0]:
                log_row(log, row, t, X, u, u_v, z1, x2c, D_hat, fd0 + fr + fe, x1d, dx1d,
                         n_w, p)
                row += 1
            status = st
            step += 1
            break
        accumulate(acc, t, z1, u, u_v, X, p, settle, kb, h, new_sample, dx1d, th)
        if step % log_every == 0 and row < log.shape[0]:
            log_row(log, row, t, X, u, u_v, z1, x2c, D_hat, fd0 + fr + fe, x1d, dx1d, n_w,
                     p)
            row += 1
        # RK4 stages
        e_x1d, e_dx1d, e_fd0, e_fe = exogenous(t_end, p)
        e_th = human_torque(t_end, p)
        halvings = halvings_needed(X, h, p)
        if halvings != 0:  # near an end stop: sub-steps, each event classified there
            st = _substepped_step(X, Xs, Xw, k1, k2, k3, k4, t, h, u_v, fr, sampled, n_int,
                                  halvings, p)
        else:
            if sampled:  # the plant alone: its time inputs only
                m_x1d, m_dx1d = 0.0, 0.0
                m_fd0, m_fe = disturbances_at(t_mid, p)
            else:
                m_x1d, m_dx1d, m_fd0, m_fe = exogenous(t_mid, p)
            st = _rk4_stages(X, Xs, k1, k2, k3, k4, h, u_v, fr, sampled, n_int, m_x1d,
                             m_dx1d, m_fd0, m_fe, e_x1d, e_dx1d, e_fd0, e_fe, p,
                             human_torque(t_mid, p), e_th)
            if st != L.OK:
                st = classify_step_failure(st, X, k1, Xs, h, p, n_int)
        if st == L.OK and sampled and barrier and abs(Xs[L.XP] - e_x1d) >= kb:
            st = L.BARRIER  # the step would end beyond the bound: stop before it
        if st != L.OK:
            # the step cannot be completed: stop at its start, keep the valid state
            status = st
            if row < log.shape[0] and (step % log_every != 0):
                log_row(log, row, t, X, u, u_v, z1, x2c, D_hat, fd0 + fr + fe, x1d, dx1d,
                         n_w, p)
                row += 1
            break
        for i in range(n_int):
            X[i] = Xs[i]
        x1d, dx1d, fd0, fe, th = e_x1d, e_dx1d, e_fd0, e_fe, e_th
        step += 1
    if status != L.OK:
        acc[L.A_EVENT_T] = t
    return status, step, row


__all__ = ["rod_reference_table", "disturbances_at", "exogenous", "reference_at",
           "chamber_status", "plant_rhs", "project_plant", "closed_loop_rhs",
           "closed_loop_rhs_at", "state_status", "classify_step_failure", "chamber_rate",
           "halvings_needed", "plant_steps", "sample_controller", "run_closed_loop",
           "init_accumulators", "STIFF_STEP", "MAX_HALVINGS"]
