"""High-gain observer of eq (51): ``eps dw1 = w2``, ``eps dw2 = -beta1 w2 - w1 + x1``."""

from __future__ import annotations

from .._jit import kernel


@kernel
def hgo_rates(w1, w2, x1, eps, beta1):
    """Observer rates ``(dw1/dt, dw2/dt)``, eq (51)."""
    return w2 / eps, (-beta1 * w2 - w1 + x1) / eps  # (51)


@kernel
def hgo_velocity(w2, eps):
    """Velocity estimate ``x2_hat = w2 / eps`` [m/s], eq (51)."""
    return w2 / eps
