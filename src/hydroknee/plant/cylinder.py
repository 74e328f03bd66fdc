"""Asymmetric hydraulic cylinder: rod dynamics (1), pressure dynamics (2), and the
controller's state-space view (5) with f (7), g (8) and h (9)."""

from __future__ import annotations

from .._jit import kernel


@kernel
def flow_factor(Ab, As):
    """Flow factor ``tau = Ab/As`` of eq (3) [-]."""
    return Ab / As


@kernel
def chamber_volumes(xp, Ab, As, Vb, Vs):
    """Volumes ``(Vb + Ab xp, Vs - As xp)`` of the two chambers [m^3], eq (2)."""
    return Vb + Ab * xp, Vs - As * xp


@kernel
def stroke_limits(Ab, As, Vb, Vs):
    """Rod positions ``(xmin, xmax)`` at which a chamber volume reaches zero [m]."""
    return -Vb / Ab, Vs / As


@kernel
def chamber_pressure(P, clamp, p_min, p_max):
    """The physical pressure of a chamber whose pressure state is ``P`` [Pa].

    Without the clamp (``clamp = 0``, the paper) the state is the pressure. With it the
    pressure is held in ``[p_min, p_max]``:

    - **cavitation**: the state below ``p_min`` is the chamber's liquid content
      expressed as a pressure, ``m = rho(P) V``: (2) keeps integrating it, so the liquid
      mass is exactly what the flows delivered, and the chamber volume it does not fill
      is vapour at ``p_min``. Clamping the state itself (as Hopsan does) would create
      liquid each time a cavity collapses;
    - **relief**: the state never exceeds ``p_max`` (:func:`relief_rate` and the step's
      projection): what would raise it flows to tank through the relief valve.
    """
    if clamp != 0.0:
        if P < p_min:
            return p_min
        if P > p_max:
            return p_max
    return P


@kernel
def relief_rate(P, dP, clamp, p_max):
    """The rate of a pressure state at the relief valve: zero where ``P >= p_max`` and
    ``dP > 0`` (the excess flow leaves to tank), ``dP`` otherwise [Pa/s]."""
    if clamp != 0.0 and P >= p_max and dP > 0.0:
        return 0.0
    return dP


@kernel
def leakage_flows(Pb, Ps, Cli, Cle, P_out):
    """Leakage flows ``(Qli, Qle1, Qle2)`` [m^3/s] of (2), a linear laminar model (the paper
    gives none).

    The internal leakage ``Qli = Cli (Pb - Ps)`` flows from chamber b to chamber s across
    the piston; the external leakages ``Qle1 = Cle (Pb - P_out)`` and
    ``Qle2 = Cle (Ps - P_out)`` flow past the rod seals to the surroundings at the
    absolute pressure ``P_out`` [Pa] (``plant.tank_pressure``: the drain goes to tank),
    so a chamber at the surroundings' pressure does not leak. ``Cli``, ``Cle`` in
    [m^3/(s Pa)], pressures in [Pa].
    """
    return Cli * (Pb - Ps), Cle * (Pb - P_out), Cle * (Ps - P_out)


@kernel
def rod_acceleration(Pb, Ps, vp, Fd, Fe, m, c, Ab, As):
    """Rod acceleration from Newton's law, eq (1) [m/s^2]."""
    return (Pb * Ab - Ps * As - c * vp - Fd - Fe) / m  # (1)


@kernel
def cylinder_force(Pb, Ps, vp, Fd, Fe, c, Ab, As):
    """The net force on the rod of (1) [N]: the pressures, the viscous damping ``c``
    [N s/m] at the velocity ``vp`` [m/s] and the forces ``Fd``, ``Fe`` [N] (the
    disturbances and the seal friction), as ``m`` times the acceleration of (1)."""
    return Pb * Ab - Ps * As - c * vp - Fd - Fe  # (1)


@kernel
def pressure_rates(xp, vp, Pb, Ps, Qb, Qs, Qli, Qle1, Qle2, Ab, As, Vb, Vs, beta_e):
    """Chamber pressure rates ``(dPb/dt, dPs/dt)`` [Pa/s], eq (2)."""
    dPb = beta_e / (Vb + Ab * xp) * (Qb - Ab * vp - Qli - Qle1)  # (2)
    dPs = beta_e / (Vs - As * xp) * (As * vp - Qs + Qli - Qle2)  # (2)
    return dPb, dPs


@kernel
def load_acceleration(Pb, Ps, Ab, As, m):
    """State ``x3 = (Pb Ab - Ps As)/m`` of eq (5) [m/s^2]."""
    return (Pb * Ab - Ps * As) / m


@kernel
def f_drift(x1, x2, m, Ab, As, Vb, Vs, beta_e):
    """Drift ``f(x1, x2)`` of the load-acceleration dynamics, eq (7) [m/s^3]."""
    return (-Ab * Ab * beta_e * x2 / (m * (Vb + Ab * x1))
            - As * As * beta_e * x2 / (m * (Vs - As * x1)))  # (7)


@kernel
def g_gain(x1, m, Ab, As, Vb, Vs, beta_e, kv, tau):
    """Input gain ``g(x1)`` for an extending rod, eq (8) [m/(s^3 V)]."""
    return (Ab * beta_e * kv / (m * (Vb + Ab * x1))
            + As * beta_e * kv / (m * tau * (Vs - As * x1)))  # (8)


@kernel
def h_leakage(x1, Qli, Qle1, Qle2, m, Ab, As, Vb, Vs, beta_e):
    """Leakage term ``h`` of eq (9) [m/s^3]."""
    return (-Ab * beta_e * (Qli + Qle1) / (m * (Vb + Ab * x1))
            - As * beta_e * (Qli - Qle2) / (m * (Vs - As * x1)))  # (9)


@kernel
def input_map(xn, x2, tau):
    """Effective input ``B(u)`` of eq (10): ``E(u)`` extending, ``tau E(u)`` retracting."""
    if x2 >= 0.0:  # (10)
        return xn
    return tau * xn
