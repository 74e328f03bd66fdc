"""Nonlinear disturbance observer of eqs (25)-(28) (and (54)-(57) with the velocity estimate)."""

from __future__ import annotations

from .._jit import kernel


@kernel
def dob_estimate(Z_hat, z2, kd):
    """Estimate of the lumped disturbance, ``D_hat = Z_hat + kd z2``, eq (28) [m/s^2]."""
    return Z_hat + kd * z2  # (28)


@kernel
def dob_rate(x3, x2, D_hat, c_over_m, kd):
    """Rate of the auxiliary state, eq (27) [m/s^3].

    ``dZ_hat/dt = -kd (z3 + alpha2 - (c/m) x2 + D_hat)`` with ``z3 + alpha2 = x3``,
    so the observer needs no value of the control law and has no algebraic loop.
    """
    return -kd * (x3 - c_over_m * x2 + D_hat)  # (27)
