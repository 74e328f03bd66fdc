"""The closed loop: plant (1)-(4) driven by a controller of section 3, integrated by RK4.

Two modes, chosen by ``controller.sample_period`` (``p[SAMPLE_N]``, the period in steps):

- **sampled-data control** (the default, a period of ``N >= 1`` steps): at every sample
  the sensor model (:func:`hydroknee.sensors.measure`) gives the measurement, the law
  (:func:`hydroknee.control.law.law_sample`) computes the command and advances its own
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
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from ..control.law import law_rates, law_sample
from ..disturbance import periodic_disturbances_phase, random_disturbance
from ..plant.cylinder import (chamber_pressure, chamber_volumes, leakage_flows, pressure_rates,
                              relief_rate,
                              rod_acceleration)
from ..plant.fluid import mixture_pressure_rate
from ..plant.friction import friction_force
from ..plant.servo_valve import orifice_flows, spool_opening, spool_rates
from ..plant.valve import command_saturation, deadband, valve_flows
from ..plant.linkage import rod_from_angle
from ..reference import rod_reference_phase
from ..reference_table import table_knee_reference
from ..sensors import measure
from .. import layout as L
from .delay import valve_delay
from .review import accumulate_review, init_review
from .integrators import rk4_combine, rk4_stage


@kernel
def rod_reference_table(t, p):
    """Desired rod motion ``(x1d [m], dx1d/dt [m/s], d2x1d/dt2 [m/s^2])`` of a table
    reference (``p[REF_KIND] = REF_TABLE``): the spline at ``p[REF_BASE:]``
    (:func:`hydroknee.reference_table.table_knee_reference`) through the linkage map,
    by the chain rule with its analytic Jacobian and Hessian."""
    qd, dqd, ddqd = table_knee_reference(t, p, L.REF_BASE, int(p[L.REF_N]), p[L.REF_T0],
                                         p[L.REF_PERIOD])
    x1d, J, H = rod_from_angle(qd, p[L.D5], p[L.D6], p[L.D7], p[L.Q_OFF])
    return x1d, J * dqd, H * dqd * dqd + J * ddqd


@kernel
def disturbances_at(t, p):
    """The disturbances' periodic parts at time ``t``: ``(fd without its random term, fe)``
    [m/s^2] (the plant's only time input between samples)."""
    w = 2.0 * np.pi * p[L.DIST_FREQ]
    return periodic_disturbances_phase(np.sin(w * t), np.cos(w * t), p[L.DIST_SCALE],
                                       p[L.FD_SIN], p[L.FD_COS], p[L.FD_CONST], p[L.FE_SIN],
                                       p[L.FE_COS], p[L.FE_CONST])


@kernel
def exogenous(t, p):
    """Signals that depend on time only: ``(x1d, dx1d, fd without its random term, fe)``.

    The reference (section 4's sinusoid, or a table) through the linkage map, and the
    disturbances' periodic parts; the kernel evaluates them once per distinct stage
    time. When the sinusoid and the disturbances have the same frequency (as in the
    paper) they share one evaluation of the phase.
    """
    if p[L.REF_KIND] == L.REF_TABLE:
        x1d, dx1d, _ = rod_reference_table(t, p)
        fd0, fe = disturbances_at(t, p)
        return x1d, dx1d, fd0, fe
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
def reference_at(t, p):
    """Desired rod motion ``(x1d [m], dx1d/dt [m/s], d2x1d/dt2 [m/s^2])`` at time ``t``.

    The one evaluation of the reference that every law reads: section 4's sinusoid
    (``p[REF_KIND] = REF_SINE``) through the linkage map by the chain rule
    (:func:`hydroknee.reference.rod_reference_phase`), or a table's spline
    (:func:`rod_reference_table`). :func:`exogenous` evaluates the same functions for
    the plant's time inputs, sharing the sinusoid's phase with the disturbances.
    """
    if p[L.REF_KIND] == L.REF_TABLE:
        return rod_reference_table(t, p)
    w = 2.0 * np.pi * p[L.Q_FREQ]
    return rod_reference_phase(np.sin(w * t), np.cos(w * t), w, p[L.Q_MEAN], p[L.Q_AMP],
                               p[L.D5], p[L.D6], p[L.D7], p[L.Q_OFF])


@kernel
def chamber_status(xp, p):
    """``OK``, or the end stop at which a chamber volume of (2) is no longer positive."""
    if xp <= p[L.X_MIN]:
        return L.END_STOP_B
    if xp >= p[L.X_MAX]:
        return L.END_STOP_S
    return L.OK


@kernel
def plant_rhs(X, u, fd, fe, p, dX):
    """Time derivative of the plant under the valve command ``u`` [V].

    The paper's plant (1)-(4) and the rungs of the fidelity ladder, each a kernel chosen
    by a code in ``p`` (``docs/fidelity.md``):

    - the command saturation (:func:`~hydroknee.plant.valve.command_saturation`);
    - the spool's second-order lag (:func:`~hydroknee.plant.servo_valve.spool_rates`)
      or, without it, a spool at the command;
    - the valve: the paper's deadband (4) and flows (3), or the critically lapped servo
      valve's orifice flows (:func:`~hydroknee.plant.servo_valve.orifice_flows`);
    - the pressures' cavitation and relief clamps
      (:func:`~hydroknee.plant.cylinder.chamber_pressure`,
      :func:`~hydroknee.plant.cylinder.relief_rate`);
    - Coulomb and Stribeck friction (:func:`~hydroknee.plant.friction.friction_force`);
    - oil with entrained air (``p[AIR_X0] > 0``): the pressure states' rates with the
      effective modulus of the state's pressure
      (:func:`~hydroknee.plant.fluid.mixture_pressure_rate`) instead of the constant one;

    then the cylinder (1)-(2) with its leakage.

    Parameters
    ----------
    X : ndarray
        State; the plant's entries (rod position and velocity, chamber pressure states,
        spool position and velocity) are read.
    u : float
        Valve command [V].
    fd, fe : float
        Disturbance and interaction force per unit mass [m/s^2].
    p : ndarray
        Parameter vector (:func:`hydroknee.sim.packing.pack`).
    dX : ndarray
        Output: the plant's rates (left as they were when the status is not OK).

    Returns
    -------
    int
        ``OK``, or the end stop at which a chamber volume is no longer positive.
    """
    xp = X[L.XP]
    st = chamber_status(xp, p)
    if st != L.OK:
        return st
    vp = X[L.VP]
    clamp = p[L.P_CLAMP]
    Pb = chamber_pressure(X[L.PB], clamp, p[L.P_MIN], p[L.P_MAX])
    Ps = chamber_pressure(X[L.PS], clamp, p[L.P_MIN], p[L.P_MAX])
    m = p[L.M]
    lim = p[L.U_LIM]
    xs = command_saturation(u, lim)
    if p[L.SP_W] > 0.0:  # the spool lags behind the command
        dxs, dvs = spool_rates(X[L.XSP], X[L.VSP], xs, p[L.SP_W], p[L.SP_Z])
        dX[L.XSP] = dxs
        dX[L.VSP] = dvs
        xs = X[L.XSP] if lim == 0.0 else command_saturation(X[L.XSP], lim)
    else:
        dX[L.XSP] = 0.0
        dX[L.VSP] = 0.0
    if p[L.VALVE_MODEL] == L.VALVE_ORIFICE:
        x = spool_opening(xs, p[L.B_UP], p[L.B_LO], p[L.E_POS], p[L.E_NEG])
        Qb, Qs = orifice_flows(x, Pb, Ps, p[L.P_SUP], p[L.P_TANK], p[L.Q_RATED],
                               p[L.INV_SQRT_DPN], p[L.DP_LAM])
    else:
        xn = deadband(xs, p[L.B_UP], p[L.B_LO])  # (4)
        Qb, Qs = valve_flows(xn, vp, p[L.KV], p[L.TAU])  # (3)
    Qli, Qle1, Qle2 = leakage_flows(Pb, Ps, p[L.CLI], p[L.CLE], p[L.P_TANK])
    dX[L.XP] = vp
    if p[L.FRICTION] != 0.0:
        Ff = friction_force(vp, p[L.F_COULOMB], p[L.F_STRIBECK], p[L.V_STRIBECK],
                            p[L.V_FRICTION])
        dX[L.VP] = rod_acceleration(Pb, Ps, vp, m * fd + Ff, m * fe, m, p[L.C], p[L.AB],
                                    p[L.AS])  # (1) with seal friction
    else:
        dX[L.VP] = rod_acceleration(Pb, Ps, vp, m * fd, m * fe, m, p[L.C], p[L.AB],
                                    p[L.AS])  # (1)
    if p[L.AIR_X0] == 0.0:  # the constant modulus
        dPb, dPs = pressure_rates(xp, vp, Pb, Ps, Qb, Qs, Qli, Qle1, Qle2, p[L.AB], p[L.AS],
                                  p[L.VB], p[L.VS], p[L.BETA_E])
    else:  # oil with entrained air, beta_e(P) (F2) on the content states (F3)
        vb, vs = chamber_volumes(xp, p[L.AB], p[L.AS], p[L.VB], p[L.VS])
        x0, n, beta_l, floor = p[L.AIR_X0], p[L.AIR_N], p[L.BETA_E], p[L.P_MIN]
        dPb = mixture_pressure_rate(X[L.PB], Qb - Qli - Qle1, p[L.AB] * vp, vb, beta_l, x0,
                                    n, floor)  # (2), (F3)
        dPs = mixture_pressure_rate(X[L.PS], Qli - Qs - Qle2, -p[L.AS] * vp, vs, beta_l, x0,
                                    n, floor)  # (2), (F3)
    dX[L.PB] = relief_rate(X[L.PB], dPb, clamp, p[L.P_MAX])  # (2)
    dX[L.PS] = relief_rate(X[L.PS], dPs, clamp, p[L.P_MAX])  # (2)
    return L.OK


@kernel
def project_plant(X, p):
    """The relief valve at the end of a step: pressure states above ``p[P_MAX]`` are set
    to it (the excess flowed to tank). Nothing happens without the pressure clamp."""
    if p[L.P_CLAMP] != 0.0:
        if X[L.PB] > p[L.P_MAX]:
            X[L.PB] = p[L.P_MAX]
        if X[L.PS] > p[L.P_MAX]:
            X[L.PS] = p[L.P_MAX]


@kernel
def closed_loop_rhs(X, x1d, dx1d, fd, fe, p, dX):
    """Time derivative of the closed-loop state under continuous control: the law of
    section 3 from the state (:func:`hydroknee.control.law.law_rates`), then the plant
    (:func:`plant_rhs`) driven by its command.

    Parameters
    ----------
    X : ndarray
        Closed-loop state (layout in :mod:`hydroknee.layout`).
    x1d, dx1d : float
        Desired rod position [m] and velocity [m/s] at this time.
    fd, fe : float
        Disturbance and interaction force per unit mass at this time [m/s^2].
    p : ndarray
        Parameter vector.
    dX : ndarray
        Output: the derivative, overwritten (left as it was when the status is not OK).

    Returns
    -------
    tuple
        ``(status, u, z1, x2c, D_hat)``: ``OK``, an end stop (:func:`chamber_status`) or
        ``BARRIER`` when ``|z1| >= kb`` under a barrier law; the valve command [V], the
        tracking error [m], the velocity the law used [m/s] and the disturbance
        estimate [m/s^2].
    """
    st = chamber_status(X[L.XP], p)
    if st != L.OK:
        return st, 0.0, X[L.XP] - x1d, X[L.VP], 0.0
    st, u, z1, x2c, D_hat = law_rates(X, x1d, dx1d, p, dX)
    if st != L.OK:
        return st, u, z1, x2c, D_hat
    plant_rhs(X, u, fd, fe, p, dX)
    return L.OK, u, z1, x2c, D_hat


@kernel
def closed_loop_rhs_at(t, X, rand, p, dX):
    """:func:`closed_loop_rhs` at time ``t`` with the control evaluated from ``X``
    (continuous control) and the random sample ``rand``: the form an adaptive ODE
    solver needs. Returns the same tuple."""
    x1d, dx1d, fd0, fe = exogenous(t, p)
    fd = fd0 + random_disturbance(rand, p[L.DIST_SCALE], p[L.FD_RAND])
    return closed_loop_rhs(X, x1d, dx1d, fd, fe, p, dX)


@kernel
def state_status(X, p, n):
    """Validity of a state after a step (its first ``n`` entries, the integrated ones):
    ``OK`` or the event code it triggers."""
    for i in range(n):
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
#: stop, triggers it (tests/test_faults.py); over the physical preset's runs ``dt rate``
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
def _log_row(log, row, t, X, u, u_valve, z1, x2c, D_hat, f_total, x1d, dx1d, n_w, p):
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
    for i in range(n_w):
        s += X[L.W0 + i] * X[L.W0 + i]
    log[row, L.L_WNORM] = np.sqrt(s)
    log[row, L.L_FTOT] = f_total
    log[row, L.L_UVALVE] = command_saturation(u_valve, p[L.U_LIM])


@kernel
def _plant_stages(X, Xs, k1, k2, k3, k4, u, fd_mid, fe_mid, fd_end, fe_end, h, p):
    """Stages 2-4 of an RK4 step of the plant alone under the held command ``u``, from
    the start rates ``k1``; ``Xs`` holds the last stage's state. Returns the status."""
    n = L.N_PLANT
    rk4_stage(Xs, X, 0.5 * h, k1, n)
    st = plant_rhs(Xs, u, fd_mid, fe_mid, p, k2)
    if st == L.OK:
        rk4_stage(Xs, X, 0.5 * h, k2, n)
        st = plant_rhs(Xs, u, fd_mid, fe_mid, p, k3)
    if st == L.OK:
        rk4_stage(Xs, X, h, k3, n)
        st = plant_rhs(Xs, u, fd_end, fe_end, p, k4)
    return st


@kernel
def _rk4_stages(X, Xs, k1, k2, k3, k4, h, u_v, fr, sampled, n_int, m_x1d, m_dx1d, m_fd0,
                m_fe, e_x1d, e_dx1d, e_fd0, e_fe, p):
    """Stages 2-4 of an RK4 step of ``h`` from ``X`` (rates ``k1`` at ``X`` given) and
    their combination into ``Xs``, with the relief projection and the validity check.

    Sampled-data control (``sampled``): the plant alone under the valve's held command
    ``u_v``; otherwise the law at every stage. ``m_*`` and ``e_*`` are the time inputs at
    the step's middle and end (the reference's unused under sampled-data control);
    ``fr`` is the random term of the step's draw, read by every stage. Returns the
    status (``Xs`` holds the failing stage's or end state when it is not OK).
    """
    if sampled:  # the plant alone, under the valve's held command
        st = _plant_stages(X, Xs, k1, k2, k3, k4, u_v, m_fd0 + fr, m_fe, e_fd0 + fr, e_fe,
                           h, p)
    else:  # the law at every stage, the whole state integrated
        rk4_stage(Xs, X, 0.5 * h, k1, n_int)
        st = closed_loop_rhs(Xs, m_x1d, m_dx1d, m_fd0 + fr, m_fe, p, k2)[0]
        if st == L.OK:
            rk4_stage(Xs, X, 0.5 * h, k2, n_int)
            st = closed_loop_rhs(Xs, m_x1d, m_dx1d, m_fd0 + fr, m_fe, p, k3)[0]
        if st == L.OK:
            rk4_stage(Xs, X, h, k3, n_int)
            st = closed_loop_rhs(Xs, e_x1d, e_dx1d, e_fd0 + fr, e_fe, p, k4)[0]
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
                st = plant_rhs(Xw, u_v, fd0 + fr, fe, p, k1)
            else:
                x1d, dx1d, fd0, fe = exogenous(ts, p)
                st, u, _, _, _ = closed_loop_rhs(Xw, x1d, dx1d, fd0 + fr, fe, p, k1)
                if st == L.OK and not np.isfinite(u):
                    st = L.NON_FINITE
            if st != L.OK:
                return st
        first = False
        t_mid = ts + 0.5 * hs
        t_end = ts + hs
        if sampled:
            m_fd0, m_fe = disturbances_at(t_mid, p)
            e_fd0, e_fe = disturbances_at(t_end, p)
            st = _rk4_stages(Xw, Xs, k1, k2, k3, k4, hs, u_v, fr, sampled, n_int, 0.0, 0.0,
                             m_fd0, m_fe, 0.0, 0.0, e_fd0, e_fe, p)
        else:
            m_x1d, m_dx1d, m_fd0, m_fe = exogenous(t_mid, p)
            e_x1d, e_dx1d, e_fd0, e_fe = exogenous(t_end, p)
            st = _rk4_stages(Xw, Xs, k1, k2, k3, k4, hs, u_v, fr, sampled, n_int, m_x1d,
                             m_dx1d, m_fd0, m_fe, e_x1d, e_dx1d, e_fd0, e_fe, p)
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
        st = plant_rhs(X, u, fd0 + fr, fe, p, k1)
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
                             m_fd0, m_fe, 0.0, 0.0, e_fd0, e_fe, p)
            if st != L.OK:
                return classify_step_failure(st, X, k1, Xs, h, p, L.N_PLANT)
        for i in range(L.N_PLANT):
            X[i] = Xs[i]
    return L.OK


@kernel
def sample_controller(t, X, S, p, noise):
    """One sample of the sampled-data controller at time ``t``: evaluate the reference
    (:func:`reference_at`, once per sample), measure, evaluate the law and advance its
    states (:func:`hydroknee.control.law.law_sample`), and pass the command through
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


@kernel
def _accumulate(acc, t, z1, u, u_v, X, p, settle, kb, h, new_sample, dx1d):
    """Add the state at the start of a step (lasting ``h``) to the metric accumulators:
    the error, the controller's command ``u``, the physical pressures, and the time the
    valve's command ``u_v`` is saturated and a chamber is at its cavitation floor or
    its relief pressure; then the reviewer's metrics
    (:func:`~hydroknee.sim.review.accumulate_review`: ``new_sample``, the controller
    sampled at ``t``; ``dx1d``, the reference's rod velocity [m/s])."""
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
                st = plant_rhs(X, u_v, fd0 + fr, fe, p, k1)
            if st == L.OK and barrier and abs(z1) >= kb:
                st = L.BARRIER
        else:
            st, u, z1, x2c, D_hat = closed_loop_rhs(X, x1d, dx1d, fd0 + fr, fe, p, k1)
            u_v = u
            if st == L.OK and not np.isfinite(u):
                st = L.NON_FINITE
        if st != L.OK or step == n_steps:
            if row < log.shape[0]:
                _log_row(log, row, t, X, u, u_v, z1, x2c, D_hat, fd0 + fr + fe, x1d, dx1d,
                         n_w, p)
                row += 1
            status = st
            step += 1
            break
        _accumulate(acc, t, z1, u, u_v, X, p, settle, kb, h, new_sample, dx1d)
        if step % log_every == 0 and row < log.shape[0]:
            _log_row(log, row, t, X, u, u_v, z1, x2c, D_hat, fd0 + fr + fe, x1d, dx1d, n_w,
                     p)
            row += 1
        # RK4 stages
        e_x1d, e_dx1d, e_fd0, e_fe = exogenous(t_end, p)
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
                             m_dx1d, m_fd0, m_fe, e_x1d, e_dx1d, e_fd0, e_fe, p)
            if st != L.OK:
                st = classify_step_failure(st, X, k1, Xs, h, p, n_int)
        if st == L.OK and sampled and barrier and abs(Xs[L.XP] - e_x1d) >= kb:
            st = L.BARRIER  # the step would end beyond the bound: stop before it
        if st != L.OK:
            # the step cannot be completed: stop at its start, keep the valid state
            status = st
            if row < log.shape[0] and (step % log_every != 0):
                _log_row(log, row, t, X, u, u_v, z1, x2c, D_hat, fd0 + fr + fe, x1d, dx1d,
                         n_w, p)
                row += 1
            break
        for i in range(n_int):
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
    acc[L.A_FIRST_CAV] = -1.0
    init_review(acc)
