"""Classical fourth-order Runge-Kutta, in pieces the closed-loop kernel shares.

``rk4_stage`` and ``rk4_combine`` are the stage update and the weighted sum used
inside :func:`hydroknee.sim.closed_loop.run_closed_loop`; :func:`rk4_integrate`
assembles them into a general fixed-step integrator for any compiled right-hand
side ``rhs(t, x, dx)``, which the tests use to measure the order of convergence.
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel


@kernel
def rk4_stage(out, x, a, k, n):
    """``out = x + a k`` for the first ``n`` entries (the argument of an RK4 stage)."""
    for i in range(n):
        out[i] = x[i] + a * k[i]


@kernel
def rk4_combine(x, h, k1, k2, k3, k4, n):
    """``x += h/6 (k1 + 2 k2 + 2 k3 + k4)`` in place, for the first ``n`` entries."""
    w = h / 6.0
    for i in range(n):
        x[i] += w * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@kernel(allocates=True)
def rk4_integrate(rhs, x0, t0, h, n_steps):
    """Integrate ``dx/dt = rhs(t, x)`` with ``n_steps`` RK4 steps of size ``h``.

    Parameters
    ----------
    rhs : callable
        Compiled ``rhs(t, x, dx)`` that writes the derivative into ``dx``.
    x0 : ndarray
        Initial state (not modified).
    t0, h : float
        Initial time and step [s].
    n_steps : int
        Number of steps.

    Returns
    -------
    ndarray
        State at ``t0 + n_steps h``.
    """
    n = x0.shape[0]
    x = x0.copy()
    xs = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    for s in range(n_steps):
        t = t0 + s * h
        rhs(t, x, k1)
        rk4_stage(xs, x, 0.5 * h, k1, n)
        rhs(t + 0.5 * h, xs, k2)
        rk4_stage(xs, x, 0.5 * h, k2, n)
        rhs(t + 0.5 * h, xs, k3)
        rk4_stage(xs, x, h, k3, n)
        rhs(t + h, xs, k4)
        rk4_combine(x, h, k1, k2, k3, k4, n)
    return x
