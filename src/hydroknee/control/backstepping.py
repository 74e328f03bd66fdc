"""The backstepping laws of section 3.1 (state feedback, (15)-(38)) and 3.2 (output
feedback, (53)-(64), the same equations with the velocity estimate in place of x2)."""

from __future__ import annotations

from .._jit import kernel
from ..plant.cylinder import f_drift, g_gain
from .barrier import barrier_term
from .disturbance_observer import dob_estimate


@kernel
def virtual_laws(x1, x2, x1d, dx1d, Z_hat, m, c, k1, k2, kd, kb, use_dob, use_barrier):
    """Errors and virtual laws of steps 1 and 2.

    Parameters
    ----------
    x1, x2 : float
        Rod position [m] and the velocity the controller uses (measured or
        estimated) [m/s].
    x1d, dx1d : float
        Desired rod position [m] and velocity [m/s].
    Z_hat : float
        Disturbance-observer state [m/s^2].

    Returns
    -------
    tuple of float
        ``(z1, dz1, alpha1, z2, D_hat, alpha2)``.
    """
    z1 = x1 - x1d  # (15)
    dz1 = x2 - dx1d  # (16)
    alpha1 = -k1 * z1 + dx1d  # (19)
    z2 = x2 - alpha1  # (15)
    D_hat = dob_estimate(Z_hat, z2, kd) if use_dob else 0.0  # (28)
    alpha2 = -k2 * z2 - barrier_term(z1, kb, use_barrier) - D_hat + c / m * x2  # (31), (60)
    return z1, dz1, alpha1, z2, D_hat, alpha2


@kernel
def control_voltage(x1, x2, z3, W_Pi, k3, m, Ab, As, Vb, Vs, beta_e, kv, tau, direction_aware):
    """Valve command of the control law (37) / (63) [V].

    ``u = (-k3 z3 - f(x1, x2) - W^T Pi) / g``. The paper divides by ``g(x1)`` in both
    directions; with ``direction_aware`` the divisor is ``tau g(x1)`` when the
    velocity the controller uses is negative, matching the plant's input map (10).
    """
    gain = g_gain(x1, m, Ab, As, Vb, Vs, beta_e, kv, tau)  # (8)
    if direction_aware and x2 < 0.0:
        gain *= tau  # (10)
    return (-k3 * z3 - f_drift(x1, x2, m, Ab, As, Vb, Vs, beta_e) - W_Pi) / gain  # (37)
