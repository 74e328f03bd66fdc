"""Inverses of the valve's nominal model that the baseline controllers use: the
deadband inverse of (4) and the command that makes the steady flows (3) move the rod at
a demanded velocity."""

from __future__ import annotations

from .._jit import kernel
from .. import layout as L


@kernel
def deadband_inverse(u, b_upper, b_lower, band):
    """The command whose deadband (4) output is ``u``: the standard inverse [V].

    Parameters
    ----------
    u : float
        Desired valve opening ``xn`` [V].
    b_upper, b_lower : float
        Widths b-bar and b of the deadband (4) [V].
    band : float
        Half-width delta of the band around 0 V inside which the inverse is linear
        (``controller.deadband_band``) [V], > 0.

    Returns
    -------
    float
        ``u + b_upper`` for ``u >= band``, ``u - b_lower`` for ``u <= -band``; inside the
        band the line through 0 and the band's edges, ``u (b_upper + band) / band`` or
        ``u (b_lower + band) / band``, so that the inverse is continuous. Outside the band
        ``deadband(deadband_inverse(u)) = u``: (4) gives ``(u + b_upper) - b_upper``.
    """
    if u >= band:
        return u + b_upper
    if u <= -band:
        return u - b_lower
    if u >= 0.0:
        return u * (b_upper + band) / band
    return u * (b_lower + band) / band


@kernel
def velocity_command(v, kv, Ab, As):
    """The opening ``xn`` whose steady flows (3) move the rod at velocity ``v`` [V].

    With the pressures steady, chamber b's flow equals its volume change, ``Qb = Ab v``.
    (3) gives ``Qb = kv xn`` when extending, so ``xn = Ab v / kv``; and ``Qb = tau kv xn``
    with ``tau = Ab / As`` when retracting, so ``xn = As v / kv``.

    Parameters
    ----------
    v : float
        Demanded rod velocity [m/s].
    kv : float
        Valve gain of the controller's model (``controller.valve_gain``) [m^3/(s V)].
    Ab, As : float
        Piston areas [m^2].
    """
    if v >= 0.0:  # (3), extending
        return Ab * v / kv
    return As * v / kv  # (3), retracting


@kernel
def command_velocity(u, kv, Ab, As):
    """The rod velocity of the steady flows (3) at the opening ``u`` [m/s]: the inverse of
    :func:`velocity_command` (``kv u / Ab`` extending, ``kv u / As`` retracting)."""
    if u >= 0.0:
        return kv * u / Ab
    return kv * u / As


@kernel
def model_deadband_inverse(u, p):
    """``u`` [V] through the deadband inverse of (4) with the controller's model widths
    when ``controller.deadband_inverse`` is set (``p[DBI]``), else ``u`` itself."""
    if p[L.DBI] != 0.0:
        return deadband_inverse(u, p[L.B_UP_CTRL], p[L.B_LO_CTRL], p[L.DBI_BAND])
    return u


@kernel
def baseline_command(v, p):
    """The valve command [V] of a baseline for the velocity demand ``v`` [m/s]: the
    inverse of the steady flows (3) with the controller's model ``kv``
    (:func:`velocity_command`), then :func:`model_deadband_inverse` (4)."""
    u = velocity_command(v, p[L.KV_CTRL], p[L.AB], p[L.AS])  # (3) inverted
    return model_deadband_inverse(u, p)  # (4) inverted

__all__ = ["deadband_inverse", "velocity_command", "command_velocity",
           "model_deadband_inverse", "baseline_command"]
