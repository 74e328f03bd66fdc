"""The fluid: oil with entrained air, whose effective bulk modulus falls with the pressure.

The derivation, the state and its mass balance are in docs/fluid.md. ``plant.air_fraction`` ``x0`` is the volume fraction of undissolved air
in the mixture at the atmospheric pressure ``P0`` (:data:`P_ATMOSPHERE`);
``plant.polytropic_exponent`` ``n`` (1: isothermal, 1.4: adiabatic) its compression law;
``plant.bulk_modulus`` the liquid's modulus ``beta_l``. Every pressure is absolute [Pa].

- (F1) the air's volume fraction at ``P``, the air compressed polytropically from ``P0``
  and the liquid's volume taken at its ``P0`` value::

      x(P) = a(P) / (a(P) + 1 - x0),   a(P) = x0 (P0 / P)^(1/n)

- (F2) the effective modulus, the compliances of the two phases in series::

      1 / beta_e(P) = (1 - x(P)) / beta_l + x(P) / (n P)

- (F3) the rate of a chamber's pressure state ``S``, its content of mixture expressed
  as a pressure as on the cavitation rung (:func:`hydroknee.plant.cylinder.chamber_pressure`
  gives the physical pressure ``P = max(S, Pf)`` at the floor ``Pf``), with the net
  inflow ``q`` at ``P`` and the chamber's volume ``V`` changing at ``dV/dt``::

      dS/dt = beta_e(S) / V (q - dV/dt)                                  S >= Pf
      dS/dt = beta_f / V (r q - dV/dt),   r = exp((Pf - S) / beta_f)     S <  Pf

  Below the floor the content-pressure law continues with the floor's modulus
  ``beta_f = beta_e(Pf)``: the state is then ``Pf - beta_f ln(V / V_m)``, ``V_m`` the
  volume the mixture fills at ``Pf`` (the rest is vapour), and ``r = V / V_m`` counts the
  inflow at the floor's density.

With ``x0 = 0`` every function returns the liquid's value exactly, and the plant takes
the constant-modulus code path of (2) (:func:`hydroknee.sim.rhs.plant_rhs`).
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import kernel

#: The pressure at which ``plant.air_fraction`` is given, one standard atmosphere [Pa].
P_ATMOSPHERE = 101325.0
LOG_P_ATMOSPHERE = math.log(P_ATMOSPHERE)
#: The lowest floor (F3) uses [Pa] (validation refuses a lower plant.min_pressure with
#: air): a configuration run without the clamp still has a finite floor modulus.
FLOOR_MIN = 1e3


@kernel
def air_constants(x0, n):
    """``(k, A) = (1 / n, ln x0 + ln(P0) / n)``, with which (F1)'s air volume is
    ``a(P) = exp(A - k ln P)``: computed once per run (:func:`hydroknee.sim.packing.pack`)
    so that a pressure's air volume takes one logarithm, one product and one exponential
    [-]. ``A = -inf`` (``a = 0``) without air."""
    k = 1.0 / n
    if x0 <= 0.0:
        return k, -np.inf
    return k, np.log(x0) + LOG_P_ATMOSPHERE * k


@kernel
def air_volume_from(P, x0, k, A):
    """``a(P) = x0 (P0/P)^(1/n)`` of (F1) [-] at the absolute pressure ``P`` [Pa], from
    :func:`air_constants`' ``k = 1/n`` and ``A``: ``exp(A - k ln P)``, or ``x0 P0 / P``
    when ``n = 1`` (isothermal: no power to take)."""
    if k == 1.0:
        return x0 * P_ATMOSPHERE / P  # (F1)
    return np.exp(A - k * np.log(P))  # (F1)


@kernel
def air_volume(P, x0, n):
    """``a(P) = x0 (P0/P)^(1/n)`` of (F1): the volume of the air that occupies ``x0`` of
    a unit of mixture at ``P0``, at the absolute pressure ``P`` [Pa] [-]."""
    k, A = air_constants(x0, n)
    return air_volume_from(P, x0, k, A)


@kernel
def air_fraction(P, x0, n):
    """The air's volume fraction ``x(P)`` of the mixture at the absolute pressure ``P``
    [Pa], eq (F1) [-]; ``x0`` at ``P0``."""
    a = air_volume(P, x0, n)
    return a / (a + 1.0 - x0)  # (F1)


@kernel
def modulus_terms(P, a, beta_l, x0, n):
    """``(num, den)`` with ``beta_e(P) = num / den`` [Pa], eq (F2) over one denominator:
    ``n P beta_l (a + c) / (n P c + a beta_l)``, ``c = 1 - x0``, ``x = a / (a + c)``
    (one division instead of four, left to the caller), from the air volume ``a = a(P)``
    of (F1) [-]."""
    c = 1.0 - x0
    nP = n * P
    return nP * beta_l * (a + c), nP * c + a * beta_l  # (F2)


@kernel
def modulus_fraction(P, beta_l, x0, n):
    """:func:`modulus_terms` at the absolute pressure ``P`` [Pa] with its air volume."""
    return modulus_terms(P, air_volume(P, x0, n), beta_l, x0, n)


@kernel
def effective_bulk_modulus(P, beta_l, x0, n):
    """Effective bulk modulus ``beta_e(P)`` [Pa] of oil of modulus ``beta_l`` [Pa] with
    the air fraction ``x0`` at ``P0``, at the absolute pressure ``P > 0`` [Pa], eq (F2)
    (docs/fluid.md): ``1/beta_e = (1 - x)/beta_l + x/(n P)``. ``beta_l`` exactly when
    ``x0 = 0``; it tends to ``beta_l`` as ``P`` grows and to 0 as ``P`` falls to 0."""
    if x0 == 0.0:
        return beta_l
    num, den = modulus_fraction(P, beta_l, x0, n)
    return num / den  # (F2)


@kernel
def floor_pressure(p_floor):
    """The floor (F3) uses [Pa]: ``plant.min_pressure``, at least :data:`FLOOR_MIN`."""
    return p_floor if p_floor > FLOOR_MIN else FLOOR_MIN


@kernel
def floor_modulus(beta_l, x0, n, p_floor):
    """``beta_f = beta_e(Pf)`` [Pa] of (F3) at the floor :func:`floor_pressure` of
    ``p_floor`` [Pa], computed once per run (:func:`hydroknee.sim.packing.pack`)."""
    return effective_bulk_modulus(floor_pressure(p_floor), beta_l, x0, n)  # (F2)


@kernel
def air_volumes(Sb, Ss, x0, k, A, floor):
    """(F1)'s air volumes ``(a(Pb), a(Ps))`` [-] of the two chambers, at their states
    ``Sb``, ``Ss`` held at the floor [Pa] (:func:`mixture_rate` reads them above it only),
    from :func:`air_constants`' ``k``, ``A``: the two logarithms first, then the two
    exponentials, so that the chambers' evaluations overlap in the processor."""
    Pb = Sb if Sb > floor else floor
    Ps = Ss if Ss > floor else floor
    if k == 1.0:
        return x0 * P_ATMOSPHERE / Pb, x0 * P_ATMOSPHERE / Ps  # (F1), isothermal
    lb = np.log(Pb)
    ls = np.log(Ps)
    return np.exp(A - k * lb), np.exp(A - k * ls)  # (F1)


@kernel
def mixture_rate(S, a, q, dV, V, beta_l, x0, n, floor, beta_f):
    """:func:`mixture_pressure_rate` with the run's constants computed once: the air
    volume ``a`` at the state (:func:`air_volume_from`, :func:`air_volumes`; read only at
    or above the floor) [-], the floor :func:`floor_pressure` [Pa] and its modulus
    :func:`floor_modulus` [Pa] (the plant's right-hand side,
    :func:`hydroknee.sim.rhs.plant_rhs`, reads them from ``p``) [Pa/s]."""
    if S >= floor:
        num, den = modulus_terms(S, a, beta_l, x0, n)  # (F2) at the state
        return num * (q - dV) / (den * V)  # (F3)
    return beta_f / V * (np.exp((floor - S) / beta_f) * q - dV)  # (F3), vapour in the chamber


@kernel
def mixture_pressure_rate(S, q, dV, V, beta_l, x0, n, p_floor):
    """Rate of a chamber's pressure state ``S`` [Pa/s], eq (F3) (docs/fluid.md).

    Parameters
    ----------
    S : float
        The pressure state: the chamber's content of mixture expressed as a pressure
        [Pa]; the physical pressure is ``max(S, p_floor)``.
    q : float
        Net volume flow into the chamber at its physical pressure (valve and leakages)
        [m^3/s].
    dV, V : float
        The chamber's volume rate [m^3/s] and volume [m^3].
    beta_l, x0, n : float
        The liquid's modulus [Pa], the air fraction at ``P0`` [-], the polytropic
        exponent [-].
    p_floor : float
        The cavitation floor, absolute (``plant.min_pressure``; at least
        :data:`FLOOR_MIN`) [Pa].
    """
    k, A = air_constants(x0, n)
    floor = floor_pressure(p_floor)
    a = air_volume_from(S if S > floor else floor, x0, k, A)  # (F1), read above the floor
    return mixture_rate(S, a, q, dV, V, beta_l, x0, n, floor,
                        floor_modulus(beta_l, x0, n, p_floor))


__all__ = ["FLOOR_MIN", "P_ATMOSPHERE", "air_constants", "air_fraction", "air_volume",
           "air_volume_from", "air_volumes", "effective_bulk_modulus", "floor_modulus",
           "floor_pressure", "mixture_pressure_rate", "mixture_rate", "modulus_fraction",
           "modulus_terms"]
