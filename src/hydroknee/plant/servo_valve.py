"""A critically lapped 4/3 servo valve with turbulent orifice flow (``plant.valve_model =
"orifice"``), its spool dynamics, and the controller's linearised view of it.

The valve connects the supply (``Psup``), the tank (``Pt``) and the two chambers through
four metering lands. Each land passes the flow of a sharp-edged orifice,
``Q = Cq A sqrt(2 dp / rho)``, written in the datasheet convention: at full opening and
the rated drop ``dpN`` per land a land passes the rated flow ``QN``, so a land opened by
the fraction ``x`` passes ``QN x sqrt(dp / dpN)`` (e.g. Moog D636/D661 data sheets:
``QN`` at 3.5 MPa per land, ``Q = QN sqrt(dp/dpN)``).

- **Opening.** The spool position ``xs`` is measured in volts (the command that holds
  it in steady state). The paper's deadband (4) is the spool's overlap: the opening is
  ``x = E(xs) / E(limit)`` for ``xs >= 0`` and ``E(xs) / |E(-limit)|`` for ``xs < 0``,
  clipped to ``[-1, 1]`` (the spool's stroke), so the full command opens fully.
- **Extending** (``x >= 0``): ``Qb = QN x r(Psup - Pb) / sqrt(dpN)`` into chamber b,
  ``Qs = QN x r(Ps - Pt) / sqrt(dpN)`` out of chamber s.
- **Retracting** (``x < 0``): ``Qb = QN x r(Pb - Pt) / sqrt(dpN)`` (negative: out of b),
  ``Qs = QN x r(Psup - Ps) / sqrt(dpN)`` (negative: into s).
- **The laminar transition.** ``r(dp)`` is ``sign(dp) sqrt(|dp|)`` (a reversed drop,
  a chamber above supply or below tank, reverses the flow) regularised near ``dp = 0``
  as ``r(dp) = dp / (dp^2 + delta^2)^(1/4)`` (Modelica.Fluid.Utilities.regRoot's form;
  Hopsan's turbulent orifices use ``(sqrt(x0 + |dp|) - sqrt(x0)) sign(dp)`` instead).
  ``r`` is infinitely differentiable, so RK4 keeps its order through ``dp = 0``; its
  slope at 0 is ``1/sqrt(delta)`` (a laminar orifice) and its relative error against
  the square root is ``1 - (1 + (delta/dp)^2)^(-1/4)``: 1 % at ``dp = 4.94 delta``,
  0.1 % at ``dp = 15.8 delta``. ``delta = plant.laminar_pressure``.

The flows keep the sign convention of (3) (``Qb`` into b, ``Qs`` out of s), so the
cylinder's (2) takes them unchanged. The spool follows the (saturated) command through a
second-order lag, :func:`spool_rates`, at most as fast as ``plant.spool_slew_rate``
(:func:`slew_limited`).

- **Null leakage** (``plant.null_leakage`` ``QL``, :func:`underlap`,
  :func:`underlapped_flows`). A zero-lapped spool still passes a flow from supply to tank
  at null, through the radial clearances of its lands. It is modelled as an equivalent
  underlap ``u0`` (a normalised opening): each of the four lands is open by
  ``u0 + x`` (P->b, s->T) or ``u0 - x`` (b->T, P->s), clipped to ``[0, 1]``, each passing
  its orifice flow. At null with the chambers at mid-pressure ``(Psup + Pt)/2`` each of
  the two paths supply -> chamber -> tank has two equal lands in series, so
  ``QL = 2 QN u0 sqrt((Psup - Pt) / (2 dpN))`` and ``u0`` follows from ``QL``. The
  blocked chamber's pressure gain at null is then ``dPb/dx = (Psup - Pt) / u0`` (per
  unit of normalised opening; the load pressure's, ``Pb - Ps``, twice that).
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import kernel
from .valve import deadband


@kernel
def reg_root(dp, delta):
    """``sign(dp) sqrt(|dp|)`` [sqrt(Pa)] of the pressure drop ``dp`` [Pa] with a laminar
    transition of width ``delta`` [Pa]: ``dp / (dp^2 + delta^2)^(1/4)`` (smooth; slope
    ``1/sqrt(delta)`` [1/sqrt(Pa)] at ``dp = 0``)."""
    return dp / np.sqrt(np.sqrt(dp * dp + delta * delta))


@kernel
def spool_opening(xs, b_upper, b_lower, e_pos, e_neg):
    """Normalised opening ``x`` in ``[-1, 1]`` of the spool at ``xs`` [V].

    ``E(xs) / e_pos`` for ``E(xs) >= 0`` and ``E(xs) / e_neg`` below, with ``E`` the
    deadband (4) as the spool overlap and ``e_pos = E(limit)``, ``e_neg = |E(-limit)|``
    the openings at full command [V]; clipped to the spool's stroke.
    """
    xn = deadband(xs, b_upper, b_lower)  # (4): the overlap
    x = xn / e_pos if xn >= 0.0 else xn / e_neg
    if x > 1.0:
        return 1.0
    if x < -1.0:
        return -1.0
    return x


@kernel
def orifice_flows(x, Pb, Ps, P_sup, P_tank, q_rated, inv_sqrt_dpn, delta):
    """Flows ``(Qb, Qs)`` [m^3/s] of the critically lapped valve at opening ``x``: ``Qb``
    into chamber b, ``Qs`` out of chamber s (the convention of (3)).

    Parameters
    ----------
    x : float
        Normalised opening (:func:`spool_opening`), ``>= 0`` extends [-].
    Pb, Ps : float
        Chamber pressures [Pa].
    P_sup, P_tank : float
        Supply and tank pressures [Pa].
    q_rated : float
        Rated flow of one land at full opening and the rated drop [m^3/s].
    inv_sqrt_dpn : float
        ``1 / sqrt(dpN)`` of the rated drop per land [1/sqrt(Pa)].
    delta : float
        Width of the laminar transition (:func:`reg_root`) [Pa].
    """
    k = q_rated * x * inv_sqrt_dpn
    if x >= 0.0:  # supply -> b, s -> tank
        return k * reg_root(P_sup - Pb, delta), k * reg_root(Ps - P_tank, delta)
    # b -> tank, supply -> s (x < 0: both flows negative for forward drops)
    return k * reg_root(Pb - P_tank, delta), k * reg_root(P_sup - Ps, delta)


@kernel
def underlapped_flows(x, u0, Pb, Ps, P_sup, P_tank, q_rated, inv_sqrt_dpn, delta):
    """Flows ``(Qb, Qs, Qsup)`` [m^3/s] of the valve with the underlap ``u0`` at opening
    ``x``: ``Qb`` into chamber b, ``Qs`` out of chamber s (the convention of (3)) and
    ``Qsup`` out of the supply port.

    Each land passes ``QN a r(dp) / sqrt(dpN)`` with its opening ``a``: ``u0 + x`` for
    supply -> b and s -> tank, ``u0 - x`` for b -> tank and supply -> s, each clipped to
    ``[0, 1]`` (the module's docstring). With ``u0 = 0`` the flows are
    :func:`orifice_flows`'.

    Parameters
    ----------
    x : float
        Normalised opening (:func:`spool_opening`), ``>= 0`` extends [-].
    u0 : float
        The equivalent underlap, a normalised opening of each land at null [-].
    Pb, Ps : float
        Chamber pressures [Pa].
    P_sup, P_tank : float
        Supply and tank pressures [Pa].
    q_rated : float
        Rated flow of one land at full opening and the rated drop [m^3/s].
    inv_sqrt_dpn : float
        ``1 / sqrt(dpN)`` of the rated drop per land [1/sqrt(Pa)].
    delta : float
        Width of the laminar transition (:func:`reg_root`) [Pa].
    """
    k = q_rated * inv_sqrt_dpn
    a_plus = min(max(u0 + x, 0.0), 1.0)  # supply -> b, s -> tank
    a_minus = min(max(u0 - x, 0.0), 1.0)  # b -> tank, supply -> s
    q_pb = k * a_plus * reg_root(P_sup - Pb, delta)
    q_ps = k * a_minus * reg_root(P_sup - Ps, delta)
    Qb = q_pb - k * a_minus * reg_root(Pb - P_tank, delta)
    Qs = k * a_plus * reg_root(Ps - P_tank, delta) - q_ps
    return Qb, Qs, q_pb + q_ps


@kernel
def slew_limited(vs, dxs, dvs, rate):
    """The spool's rates ``(dxs/dt [V/s], dvs/dt [V/s^2])`` of :func:`spool_rates` with
    its speed limited to ``rate`` [V/s]: the position moves at ``vs`` clipped to
    ``[-rate, rate]``, and the velocity state ``vs`` [V/s] stops growing beyond the limit
    (no wind-up), so that a large step ramps at ``rate`` until the lag's restoring term
    turns the velocity back."""
    if vs > rate:
        dxs = rate
        if dvs > 0.0:
            dvs = 0.0
    elif vs < -rate:
        dxs = -rate
        if dvs < 0.0:
            dvs = 0.0
    return dxs, dvs


@kernel
def spool_rates(xs, vs, u, omega, zeta):
    """Rates ``(dxs/dt [V/s], dvs/dt [V/s^2])`` of the spool's second-order lag behind the
    command ``u`` [V]: ``xs'' = omega^2 (u - xs) - 2 zeta omega xs'``, natural frequency
    ``omega`` [rad/s] (the -90 degree frequency) and damping ratio ``zeta``."""
    return vs, omega * omega * (u - xs) - 2.0 * zeta * omega * vs


# ---- the valve seen from outside (Python level) --------------------------------------

def full_openings(plant) -> tuple[float, float]:
    """``(E(limit), |E(-limit)|)``: the openings of the deadband (4) at full command [V]."""
    lim = plant.command_limit
    return lim - plant.deadband_upper, lim - plant.deadband_lower


def underlap(plant) -> float:
    """The equivalent underlap ``u0`` [-] of ``plant.null_leakage`` (module docstring):
    ``QL / (2 QN sqrt((Psup - Pt) / (2 dpN)))``, the normalised opening of each land at
    null that passes the null leakage ``QL`` at mid-pressure; 0 without null leakage or
    without a supply above the tank (validation refuses those with leakage)."""
    dp = plant.supply_pressure - plant.tank_pressure
    if plant.null_leakage == 0.0 or not dp > 0.0 or not plant.rated_flow > 0.0:
        return 0.0
    return plant.null_leakage / (2.0 * plant.rated_flow
                                 * math.sqrt(dp / (2.0 * plant.rated_pressure_drop)))


def null_pressure_gain(plant) -> float:
    """The load pressure's gain at null ``d(Pb - Ps)/du`` [Pa/V] of the underlapped
    valve with blocked chambers: ``2 (Psup - Pt) / (u0 E(limit))`` (module docstring;
    laminar region neglected, ``u0`` from :func:`underlap`); inf without underlap."""
    u0 = underlap(plant)
    if u0 == 0.0:
        return math.inf
    return 2.0 * (plant.supply_pressure - plant.tank_pressure) / (u0 * full_openings(plant)[0])


def relief_pressure(plant) -> float:
    """The relief pressure of the chambers [Pa]: ``plant.max_pressure``, or 1.1 times the
    supply pressure when it is 0 (a relief valve set 10 % above supply)."""
    return plant.max_pressure if plant.max_pressure > 0.0 else 1.1 * plant.supply_pressure


def steady_pressures(plant, load_force: float, extending: bool) -> tuple[float, float]:
    """Chamber pressures ``(Pb, Ps)`` [Pa] of steady motion against ``load_force`` [N].

    In steady motion both chambers pass the flows of an incompressible rod,
    ``Qb = Ab v`` and ``Qs = As v``; with the two metering lands of the same opening this
    fixes the ratio of their drops to ``(Ab/As)^2 = tau^2`` (turbulent lands, laminar
    region neglected, no leakage), and the force balance ``Pb Ab - Ps As = load_force``
    (1) closes the system:

    - extending: ``Psup - Pb = tau^2 (Ps - Pt)``, so
      ``Ps = (Psup Ab + tau^2 Ab Pt - F) / (tau^2 Ab + As)``;
    - retracting: ``Pb - Pt = tau^2 (Psup - Ps)``, so
      ``Ps = (tau^2 Ab Psup + Ab Pt - F) / (tau^2 Ab + As)``.
    """
    Ab, As = plant.area_b, plant.area_s
    tau = Ab / As
    tau2 = tau * tau  # float products saturate at inf; ** would raise OverflowError
    Psup, Pt = plant.supply_pressure, plant.tank_pressure
    den = tau2 * Ab + As
    if extending:
        Ps = (Psup * Ab + tau2 * Ab * Pt - load_force) / den
        return Psup - tau2 * (Ps - Pt), Ps
    Ps = (tau2 * Ab * Psup + Ab * Pt - load_force) / den
    return Pt + tau2 * (Psup - Ps), Ps


def linearised_flow_gains(plant, load_force: float) -> tuple[float, float]:
    """The valve's flow gains ``(kv_ext, kv_ret)`` [m^3/(s V)] in the form of (3).

    (3) writes the extending flow as ``Qb = kv xn`` and the retracting one as
    ``Qs = kv xn``. Linearised at the steady pressures of motion against ``load_force``
    (:func:`steady_pressures`), the orifice valve gives ``dQb/dxn = QN sqrt((Psup -
    Pb)/dpN) / E(limit)`` extending and ``dQs/dxn = QN sqrt((Psup - Ps)/dpN) /
    |E(-limit)|`` retracting. The two differ by about ``tau^(3/2)`` (3.6 for the paper's
    areas): the small annulus s is fed through the same land size as the large bore b,
    which (3), with one ``kv``, cannot express.
    """
    e_pos, e_neg = full_openings(plant)
    if not (e_pos > 0.0 and e_neg > 0.0):
        return 0.0, 0.0  # no full opening: validation's valve_orifice check says why
    q, dpn = plant.rated_flow, plant.rated_pressure_drop
    Pb_e, _ = steady_pressures(plant, load_force, True)
    _, Ps_r = steady_pressures(plant, load_force, False)
    kv_ext = q * math.sqrt(max(plant.supply_pressure - Pb_e, 0.0) / dpn) / e_pos
    kv_ret = q * math.sqrt(max(plant.supply_pressure - Ps_r, 0.0) / dpn) / e_neg
    return kv_ext, kv_ret


def expected_load_force(config) -> float:
    """The load the rod works against, averaged over a period of the reference [N].

    The inertia ``m x1d''`` and the damping ``c x1d'`` of a periodic reference average
    to zero, so the average is the disturbances' mean, ``m s (fd_const + fd_random / 2
    + fe_const)`` (section 4; ``rand`` has mean 1/2, and so has its replacement when
    ``disturbance.random`` is off).
    """
    ds = config.disturbance
    return config.plant.mass * ds.scale * (ds.fd_const + 0.5 * ds.fd_random + ds.fe_const)


def model_valve_gain(config) -> float:
    """The ``kv`` of the controller's model (8) [m^3/(s V)].

    ``controller.valve_gain`` if set; otherwise the plant's own: ``plant.valve_gain``
    for the paper's valve (the controller's model is then exact), and for the orifice
    valve the geometric mean of its two linearised flow gains at the expected load
    (:func:`linearised_flow_gains`, :func:`expected_load_force`), so that the model's
    relative error is the same, ``sqrt(kv_ext / kv_ret)``, in both directions.
    """
    if config.controller.valve_gain > 0.0:
        return config.controller.valve_gain
    plant = config.plant
    if plant.valve_model == "paper":
        return plant.valve_gain
    kv_ext, kv_ret = linearised_flow_gains(plant, expected_load_force(config))
    return math.sqrt(kv_ext * kv_ret)


__all__ = ["reg_root", "spool_opening", "orifice_flows", "underlapped_flows", "slew_limited",
           "spool_rates", "full_openings", "underlap", "null_pressure_gain",
           "relief_pressure", "steady_pressures", "linearised_flow_gains",
           "expected_load_force", "model_valve_gain"]
