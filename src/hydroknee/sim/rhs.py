"""The plant's one right-hand side (1)-(4) and the closed loop's under continuous
control, with the checks of a state's validity (end stops, reach, non-finite values)
and the relief valve's projection at the end of a step."""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from .. import layout as L
from ..control.law import law_rates
from ..disturbance import random_disturbance
from ..plant.cylinder import (chamber_pressure, chamber_volumes, cylinder_force, leakage_flows,
                              pressure_rates, relief_rate, rod_acceleration)
from ..plant.fluid import air_volumes, mixture_rate
from ..plant.friction import friction_force
from ..plant.leg import elastic_torque, gravity_torque, leg_acceleration, shank_angle_sin
from ..plant.linkage import arm_terms
from ..plant.servo_valve import (orifice_flows, slew_limited, spool_opening, spool_rates,
                                 underlapped_flows)
from ..plant.valve import command_saturation, deadband, valve_flows
from .exogenous import exogenous, human_torque


@kernel
def chamber_status(xp, p):
    """``OK``, or the end stop at which a chamber volume of (2) is no longer positive."""
    if xp <= p[L.X_MIN]:
        return L.END_STOP_B
    if xp >= p[L.X_MAX]:
        return L.END_STOP_S
    return L.OK


@kernel
def leg_rod_acceleration(xp, vp, F, th, p):
    """The rod's acceleration with the leg as the load (``p[LOAD] = LOAD_LEG``) [m/s^2]:
    the knee's torques at the state (:mod:`hydroknee.plant.leg`: gravity (G2), the
    passive elastic moment (G3) and damping, the human's ``th`` [N m]) and the
    equivalent mass of (G5), under the cylinder's net force ``F`` [N] at the rod
    position ``xp`` [m] and velocity ``vp`` [m/s]."""
    cq2, sq2, r, r2, dr = arm_terms(p[L.D7] + xp, p[L.LINK_K], p[L.LINK_INV_2K],
                                    p[L.LINK_SQ])  # (11)-(12)
    tau = th  # tau_h of (G4)
    if p[L.LEG_ELASTIC] != 0.0:
        q = p[L.Q_OFF] + np.arccos(min(max(cq2, -1.0), 1.0))  # (11)
        tau += elastic_torque(q, p[L.LEG_FLEX_M], p[L.LEG_FLEX_RATE], p[L.LEG_FLEX_ANGLE],
                              p[L.LEG_EXT_M], p[L.LEG_EXT_RATE], p[L.LEG_EXT_ANGLE])  # (G3)
    sin_phi = shank_angle_sin(cq2, sq2, p[L.LEG_SIN_A], p[L.LEG_COS_A])  # (G1)
    tau += gravity_torque(sin_phi, p[L.LEG_M], p[L.LEG_G], p[L.LEG_D])  # (G2), last: it
    # is the one torque that waits for the square root of sin q2
    return leg_acceleration(F, tau, vp, r, r2, dr, p[L.LEG_J], p[L.M], p[L.LEG_B])  # (G5)


@kernel
def plant_rhs(X, u, fd, fe, p, dX, th=0.0):
    """Time derivative of the plant under the valve command ``u`` [V].

    The paper's plant (1)-(4) and the rungs of the fidelity ladder, each a kernel chosen
    by a code in ``p`` (``docs/fidelity.md``):

    - the command saturation (:func:`~hydroknee.plant.valve.command_saturation`);
    - the spool's second-order lag (:func:`~hydroknee.plant.servo_valve.spool_rates`),
      with its slew-rate limit (:func:`~hydroknee.plant.servo_valve.slew_limited`), or,
      without it, a spool at the command;
    - the valve: the paper's deadband (4) and flows (3), or the critically lapped servo
      valve's orifice flows (:func:`~hydroknee.plant.servo_valve.orifice_flows`), with
      null leakage an underlapped spool's
      (:func:`~hydroknee.plant.servo_valve.underlapped_flows`);
    - the pressures' cavitation and relief clamps
      (:func:`~hydroknee.plant.cylinder.chamber_pressure`,
      :func:`~hydroknee.plant.cylinder.relief_rate`);
    - Coulomb and Stribeck friction (:func:`~hydroknee.plant.friction.friction_force`);
    - oil with entrained air (``p[AIR_X0] > 0``): the pressure states' rates with the
      effective modulus of the state's pressure
      (:func:`~hydroknee.plant.fluid.mixture_rate`) instead of the constant one;
    - the leg as the load (``p[LOAD] = LOAD_LEG``, :func:`leg_rod_acceleration`): the
      rod's acceleration of (G5) under the same net force, ``plant.mass`` the rod's;

    then the cylinder (1)-(2) with its leakage.

    Parameters
    ----------
    X : ndarray
        State; the plant's entries (rod position and velocity, chamber pressure states,
        spool position and velocity) are read.
    u : float
        Valve command [V].
    fd, fe : float
        Disturbance and interaction force per unit mass [m/s^2]; the force ``m (fd +
        fe)`` with ``m = plant.mass`` acts on the rod, with either load.
    p : ndarray
        Parameter vector (:func:`hydroknee.sim.packing.pack`).
    dX : ndarray
        Output: the plant's rates (left as they were when the status is not OK).
    th : float
        The human's knee torque [N m] (read with the leg only).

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
        if p[L.SP_SLEW] > 0.0:  # the pilot stage limits the spool's speed
            dxs, dvs = slew_limited(X[L.VSP], dxs, dvs, p[L.SP_SLEW])
        dX[L.XSP] = dxs
        dX[L.VSP] = dvs
        xs = X[L.XSP] if lim == 0.0 else command_saturation(X[L.XSP], lim)
    else:
        dX[L.XSP] = 0.0
        dX[L.VSP] = 0.0
    if p[L.VALVE_MODEL] == L.VALVE_ORIFICE:
        x = spool_opening(xs, p[L.B_UP], p[L.B_LO], p[L.E_POS], p[L.E_NEG])
        if p[L.UNDERLAP] == 0.0:  # critically lapped
            Qb, Qs = orifice_flows(x, Pb, Ps, p[L.P_SUP], p[L.P_TANK], p[L.Q_RATED],
                                   p[L.INV_SQRT_DPN], p[L.DP_LAM])
        else:  # zero-lapped with null leakage: the equivalent underlap
            Qb, Qs, _ = underlapped_flows(x, p[L.UNDERLAP], Pb, Ps, p[L.P_SUP], p[L.P_TANK],
                                          p[L.Q_RATED], p[L.INV_SQRT_DPN], p[L.DP_LAM])
    else:
        xn = deadband(xs, p[L.B_UP], p[L.B_LO])  # (4)
        Qb, Qs = valve_flows(xn, vp, p[L.KV], p[L.TAU])  # (3)
    Qli, Qle1, Qle2 = leakage_flows(Pb, Ps, p[L.CLI], p[L.CLE], p[L.P_TANK])
    dX[L.XP] = vp
    if p[L.LOAD] == L.LOAD_LEG:  # the leg about the knee through the linkage
        Ff = 0.0
        if p[L.FRICTION] != 0.0:
            Ff = friction_force(vp, p[L.F_COULOMB], p[L.F_STRIBECK], p[L.V_STRIBECK],
                                p[L.V_FRICTION])
        F = cylinder_force(Pb, Ps, vp, m * fd + Ff, m * fe, p[L.C], p[L.AB], p[L.AS])  # (1)
        dX[L.VP] = leg_rod_acceleration(xp, vp, F, th, p)  # (G5)
    elif p[L.FRICTION] != 0.0:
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
        x0, n, beta_l = p[L.AIR_X0], p[L.AIR_N], p[L.BETA_E]
        k, A, floor, beta_f = p[L.AIR_K], p[L.AIR_A], p[L.AIR_FLOOR], p[L.AIR_BETA_F]
        Sb, Ss = X[L.PB], X[L.PS]
        ab, as_ = air_volumes(Sb, Ss, x0, k, A, floor)  # (F1)
        dPb = mixture_rate(Sb, ab, Qb - Qli - Qle1, p[L.AB] * vp, vb, beta_l, x0, n, floor,
                           beta_f)  # (2), (F3)
        dPs = mixture_rate(Ss, as_, Qli - Qs - Qle2, -p[L.AS] * vp, vs, beta_l, x0, n, floor,
                           beta_f)  # (2), (F3)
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
def closed_loop_rhs(X, x1d, dx1d, fd, fe, p, dX, th=0.0):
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
    th : float
        The human's knee torque at this time [N m] (the leg only).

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
    plant_rhs(X, u, fd, fe, p, dX, th)
    return L.OK, u, z1, x2c, D_hat


@kernel
def closed_loop_rhs_at(t, X, rand, p, dX):
    """:func:`closed_loop_rhs` at time ``t`` with the control evaluated from ``X``
    (continuous control) and the random sample ``rand``: the form an adaptive ODE
    solver needs. Returns the same tuple."""
    x1d, dx1d, fd0, fe = exogenous(t, p)
    fd = fd0 + random_disturbance(rand, p[L.DIST_SCALE], p[L.FD_RAND])
    return closed_loop_rhs(X, x1d, dx1d, fd, fe, p, dX, human_torque(t, p))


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


__all__ = ["chamber_status", "leg_rod_acceleration", "plant_rhs", "project_plant", "closed_loop_rhs",
           "closed_loop_rhs_at", "state_status"]
