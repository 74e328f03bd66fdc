"""The metrics a reviewer reads, accumulated at every plant step: chatter, cavitation
episodes, the command's variation, the supply energy and the mechanical work.

:func:`accumulate_review` is called by :func:`hydroknee.sim.accounting.accumulate` at
the start of every plant step (lasting ``h``), with the state there, so each integral
is a left Riemann sum over the steps, like the cavitation and saturation times.

- **Chatter.** The true rod velocity ``x2`` passes, at every plant step, a second-order
  Butterworth high-pass at ``simulation.chatter_frequency`` ``fc``, discretised by the
  bilinear transform with the cut-off prewarped (:func:`highpass_coefficients`): its
  gain at a frequency ``f`` is exactly :func:`highpass_gain`. After
  ``simulation.settle_time`` the filter's output ``y`` gives
  ``chatter_velocity_rms = sqrt(mean y^2)``, and its sign changes ``n`` over the
  settled window of length ``T`` give ``chatter_peak_frequency = n / (2 T)``: the
  frequency of a dominant tone, and in general the zero-crossing (Rice) frequency
  ``sqrt(int f^2 S(f) df / int S(f) df)`` of the high-passed content, an estimate of
  its peak that costs one comparison per step. The decimated log cannot give either:
  a 165 Hz cycle is aliased at its 1 kHz rows.
- **Cavitation episodes.** Per chamber, an entry into the cavitation floor (a step
  that starts at it) after at least :data:`EPISODE_GAP` above it; the run starts with
  the chamber's history above the floor, so the first entry counts.
- **Command variation.** ``mean |u[k] - u[k-1]|`` over the controller's samples ``k``
  at or after the settle time (each with a predecessor), of the command ``u`` the law
  computes, before the command limit and the delay.
- **Supply energy.** ``int (Psup - Ptank) Q_supply dt``, with ``Q_supply`` the flow
  the orifice valve passes from its supply port (:func:`supply_flow`); the paper's
  valve has no supply.
- **Mechanical work.** ``int F x2 dt`` of the cylinder's net force on the rod ``F``
  (the pressures, the rod's viscous damping and the seal friction:
  :func:`cylinder_force`), split by the sign of ``F x2``.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import kernel
from ..plant.cylinder import rod_acceleration
from ..plant.friction import friction_force
from ..plant.linkage import arm_terms
from ..plant.servo_valve import orifice_flows, spool_opening, underlapped_flows
from ..plant.valve import command_saturation
from .. import layout as L
from ..tracking import LIMIT_CYCLE_FRACTION

#: Time above the cavitation floor after which an entry into it is a new episode [s].
EPISODE_GAP = 1e-3


def highpass_coefficients(fc: float, dt: float) -> tuple[float, float, float]:
    """Coefficients ``(b0, a1, a2)`` of the second-order Butterworth high-pass at ``fc``
    [Hz] for the step ``dt`` [s], by the bilinear transform with the cut-off prewarped:
    ``H(z) = b0 (1 - 2 z^-1 + z^-2) / (1 + a1 z^-1 + a2 z^-2)``.

    With ``K = tan(pi fc dt)``: ``b0 = 1 / (1 + sqrt(2) K + K^2)``,
    ``a1 = 2 (K^2 - 1) b0``, ``a2 = (1 - sqrt(2) K + K^2) b0``. ``fc`` must be below the
    Nyquist frequency ``1 / (2 dt)``.
    """
    if not 0.0 < fc < 0.5 / dt:
        raise ValueError(f"the high-pass cut-off {fc!r} Hz must be in (0, {0.5 / dt!r}) Hz, "
                         f"below the Nyquist frequency of the step {dt!r} s")
    K = math.tan(math.pi * fc * dt)
    b0 = 1.0 / (1.0 + math.sqrt(2.0) * K + K * K)
    return b0, 2.0 * (K * K - 1.0) * b0, (1.0 - math.sqrt(2.0) * K + K * K) * b0


def highpass_gain(f: float, fc: float, dt: float) -> float:
    """The gain ``|H|`` [-] of :func:`highpass_coefficients`'s filter at ``f`` [Hz]
    (``0 <= f < 1/(2 dt)``): the analog Butterworth's ``w^2 / sqrt(1 + w^4)`` at the
    warped frequency ratio ``w = tan(pi f dt) / tan(pi fc dt)``."""
    w = math.tan(math.pi * f * dt) / math.tan(math.pi * fc * dt)
    return w * w / math.sqrt(1.0 + w ** 4)


@kernel
def highpass_step(acc, x, b0, a1, a2):
    """One sample ``x`` through the high-pass (transposed direct form II, its states in
    ``acc[A_HP_S1]``, ``acc[A_HP_S2]``); returns the output."""
    y = b0 * x + acc[L.A_HP_S1]
    acc[L.A_HP_S1] = -2.0 * b0 * x - a1 * y + acc[L.A_HP_S2]
    acc[L.A_HP_S2] = b0 * x - a2 * y
    return y


@kernel
def count_episode(acc, i_above, i_count, at_floor, h):
    """Per chamber: count an entry into the cavitation floor (``at_floor`` at a step
    that lasts ``h`` [s]) after at least :data:`EPISODE_GAP` above it; ``acc[i_above]``
    is the time above the floor since the chamber's last step at it. (The gap is
    compared to within a millionth of a step, so that a whole number of steps summing
    to 1 ms counts.)"""
    if at_floor:
        if acc[i_above] >= EPISODE_GAP - 1e-6 * h:
            acc[i_count] += 1.0
        acc[i_above] = 0.0
    else:
        acc[i_above] += h


@kernel
def spool_position(X, u_v, p):
    """The spool position the valve meters with [V]: the saturated command, or with the
    spool's lag (``p[SP_W] > 0``) its state, saturated (as in
    :func:`hydroknee.sim.closed_loop.plant_rhs`)."""
    lim = p[L.U_LIM]
    if p[L.SP_W] > 0.0:
        return X[L.XSP] if lim == 0.0 else command_saturation(X[L.XSP], lim)
    return command_saturation(u_v, lim)


@kernel
def supply_flow(X, u_v, Pb, Ps, p):
    """The flow out of the orifice valve's supply port [m^3/s] at the state ``X`` under
    the valve command ``u_v`` [V], at the physical pressures ``Pb``, ``Ps`` [Pa]: the
    flow into chamber b while the spool extends (:func:`orifice_flows`' ``Qb``), into
    chamber s while it retracts (``-Qs``); negative when the chamber is above supply.
    Without null leakage nothing flows at a closed spool; with it (``p[UNDERLAP] > 0``)
    the supply port's flow is both supply lands' (:func:`underlapped_flows`). 0 for the
    paper's valve, which has no supply."""
    if p[L.VALVE_MODEL] != L.VALVE_ORIFICE:
        return 0.0
    x = spool_opening(spool_position(X, u_v, p), p[L.B_UP], p[L.B_LO], p[L.E_POS],
                      p[L.E_NEG])
    if p[L.UNDERLAP] != 0.0:
        return underlapped_flows(x, p[L.UNDERLAP], Pb, Ps, p[L.P_SUP], p[L.P_TANK],
                                 p[L.Q_RATED], p[L.INV_SQRT_DPN], p[L.DP_LAM])[2]
    Qb, Qs = orifice_flows(x, Pb, Ps, p[L.P_SUP], p[L.P_TANK], p[L.Q_RATED],
                           p[L.INV_SQRT_DPN], p[L.DP_LAM])
    return Qb if x >= 0.0 else -Qs


@kernel
def cylinder_force(Pb, Ps, vp, p):
    """The cylinder's net force on the rod [N]: ``Pb Ab - Ps As`` less the rod's viscous
    damping and the seal friction, the terms of (1) that the cylinder exerts (the
    rod's acceleration of (1) for a unit mass without the disturbances)."""
    Ff = 0.0
    if p[L.FRICTION] != 0.0:
        Ff = friction_force(vp, p[L.F_COULOMB], p[L.F_STRIBECK], p[L.V_STRIBECK],
                            p[L.V_FRICTION])
    return rod_acceleration(Pb, Ps, vp, Ff, 0.0, 1.0, p[L.C], p[L.AB], p[L.AS])


@kernel
def accumulate_review(acc, t, u, new_sample, dx1d, X, Pb, Ps, u_v, p, settle, h):
    """Add a plant step (starting at ``t``, lasting ``h``) to the reviewer's
    accumulators (:mod:`hydroknee.sim.review`).

    Parameters
    ----------
    acc : ndarray
        Metric accumulators, updated.
    t : float
        Time of the step's start [s].
    u : float
        The controller's command [V] (before the limit and the delay).
    new_sample : bool
        The controller sampled at ``t`` (sampled-data control only).
    dx1d : float
        The reference's rod velocity at ``t`` [m/s].
    X : ndarray
        State at ``t``.
    Pb, Ps : float
        Physical chamber pressures at ``t`` [Pa].
    u_v : float
        Command at the valve [V] (delayed, not yet saturated).
    p : ndarray
        Parameter vector.
    settle, h : float
        Settle time and step [s].
    """
    vp = X[L.VP]
    y = highpass_step(acc, vp, p[L.HP_B0], p[L.HP_A1], p[L.HP_A2])
    settled = t >= settle
    if settled:
        acc[L.A_SUM_HPSQ_AFTER] += y * y
        acc[L.A_SUM_VREFSQ_AFTER] += dx1d * dx1d
        if (y >= 0.0) != (acc[L.A_HP_Y] >= 0.0):
            acc[L.A_HP_CROSS] += 1.0
    acc[L.A_HP_Y] = y
    if p[L.P_CLAMP] != 0.0:
        count_episode(acc, L.A_ABOVE_B, L.A_EPISODES_B, X[L.PB] <= p[L.P_MIN], h)
        count_episode(acc, L.A_ABOVE_S, L.A_EPISODES_S, X[L.PS] <= p[L.P_MIN], h)
    if new_sample:
        if settled and not np.isnan(acc[L.A_U_LAST]):
            acc[L.A_SUM_DU] += abs(u - acc[L.A_U_LAST])
            acc[L.A_N_DU] += 1.0
        acc[L.A_U_LAST] = u
    Q = supply_flow(X, u_v, Pb, Ps, p)
    acc[L.A_SUPPLY_E] += (p[L.P_SUP] - p[L.P_TANK]) * Q * h
    w = cylinder_force(Pb, Ps, vp, p) * vp * h
    if w > 0.0:
        acc[L.A_WORK_POS] += w
    else:
        acc[L.A_WORK_NEG] += w


@kernel
def accumulate_leg(acc, X, th, p):
    """The knee's accumulators at the state ``X`` with the leg as the load: its largest
    speed ``|q'| = |x2 / r|`` [rad/s], the smallest and largest rod position [m] (the
    knee angle grows with it, ``r > 0``: :func:`leg_metrics` maps them through (11)),
    and the human's torque ``th`` [N m], its square summed and its largest magnitude.

    The speed is compared on squares first, ``x2^2 L^2 > (|q'|_max d5 d6)^2 sin^2 q2``
    with ``r = d5 d6 sin q2 / L`` (12): no square root and no division at a step that
    sets no new largest speed, which is nearly every step."""
    x, v = X[L.XP], X[L.VP]
    length = p[L.D7] + x
    c = (p[L.LINK_SQ] - length * length) * p[L.LINK_INV_2K]  # cos q2 (12)
    bound = acc[L.A_LEG_SPEED] * p[L.LINK_K]
    if v * v * length * length > bound * bound * (1.0 - c * c):
        _, _, r, _, _ = arm_terms(length, p[L.LINK_K], p[L.LINK_INV_2K], p[L.LINK_SQ])
        speed = abs(v / r)
        if speed > acc[L.A_LEG_SPEED]:
            acc[L.A_LEG_SPEED] = speed
    if X[L.XP] < acc[L.A_LEG_QMIN]:
        acc[L.A_LEG_QMIN] = X[L.XP]
    if X[L.XP] > acc[L.A_LEG_QMAX]:
        acc[L.A_LEG_QMAX] = X[L.XP]
    acc[L.A_HUMAN_SQ] += th * th
    if abs(th) > acc[L.A_HUMAN_MAX]:
        acc[L.A_HUMAN_MAX] = abs(th)


@kernel
def init_review(acc):
    """Initial values of the reviewer's accumulators (besides zeros): no command yet,
    the chambers' history above the cavitation floor, no knee angle yet."""
    acc[L.A_U_LAST] = np.nan
    acc[L.A_ABOVE_B] = np.inf
    acc[L.A_ABOVE_S] = np.inf
    acc[L.A_LEG_QMIN] = np.inf
    acc[L.A_LEG_QMAX] = -np.inf


def leg_metrics(acc: np.ndarray, config) -> dict:
    """The knee's metrics with the leg as the load (:func:`accumulate_leg`), against the
    safe limits of :mod:`hydroknee.plant.leg`; ``{}`` for the paper's load. The human's
    torque's RMS and peak need a ``[human]`` table (None without)."""
    from ..plant.leg import SAFE_ANGLES, SAFE_SPEED
    from ..plant.linkage import angle_from_rod, geometry

    if config.plant.load != "leg":
        return {}
    n = acc[L.A_N]
    g = geometry(config.kinematics)
    speed = float(acc[L.A_LEG_SPEED])
    q_lo, q_hi = (float(angle_from_rod(acc[i], g.d5, g.d6, g.d7, g.q_offset)) if n else None
                  for i in (L.A_LEG_QMIN, L.A_LEG_QMAX))
    human = config.human.kind == "table" and n > 0
    return {
        "knee_speed_peak": speed,
        "knee_angle_min": q_lo,
        "knee_angle_max": q_hi,
        "knee_limits_exceeded": bool(n and (speed > SAFE_SPEED or q_lo < SAFE_ANGLES[0]
                                            or q_hi > SAFE_ANGLES[1])),
        "interaction_torque_rms": math.sqrt(acc[L.A_HUMAN_SQ] / n) if human else None,
        "interaction_torque_peak": float(acc[L.A_HUMAN_MAX]) if human else None,
    }


def review_metrics(acc: np.ndarray, config) -> dict:
    """The reviewer's metrics from the accumulators (:func:`accumulate_review`), in the
    order :func:`hydroknee.sim.results.metrics_from` lists them."""
    n_after = acc[L.A_N_AFTER]
    dt = config.simulation.dt
    sampled = config.controller.sample_period > 0.0
    fc = config.simulation.chatter_frequency
    resolved = fc < 0.5 / dt
    chatter = math.sqrt(acc[L.A_SUM_HPSQ_AFTER] / n_after) if n_after and resolved else None
    vref = math.sqrt(acc[L.A_SUM_VREFSQ_AFTER] / n_after) if n_after else None
    orifice = config.plant.valve_model == "orifice"
    supply = float(acc[L.A_SUPPLY_E]) if orifice else None
    work_pos = float(acc[L.A_WORK_POS])
    return {
        "chatter_velocity_rms": chatter,
        "chatter_peak_frequency": float(acc[L.A_HP_CROSS] / (2.0 * n_after * dt))
        if chatter is not None else None,
        "reference_velocity_rms": vref,
        "limit_cycle": bool(chatter is not None and vref is not None
                            and chatter > LIMIT_CYCLE_FRACTION * vref),
        "cavitation_episodes": {"b": int(acc[L.A_EPISODES_B]), "s": int(acc[L.A_EPISODES_S])},
        "command_variation": float(acc[L.A_SUM_DU] / acc[L.A_N_DU])
        if sampled and acc[L.A_N_DU] > 0 else None,
        "supply_energy": supply,
        "mechanical_work_positive": work_pos,
        "mechanical_work_negative": float(acc[L.A_WORK_NEG]),
        "efficiency": work_pos / supply if supply is not None and supply > 0.0 else None,
    }
