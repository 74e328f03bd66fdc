"""The barrier Lyapunov function of eq (17) and the term it puts into (31)."""

from __future__ import annotations

import numpy as np

from .._jit import kernel


@kernel
def barrier_term(z1, kb, use_barrier):
    """The coupling term of the virtual law (31).

    ``z1 / (kb^2 - z1^2)`` under the barrier Lyapunov function (17), which the
    caller evaluates only for ``|z1| < kb``; ``z1`` under the quadratic Lyapunov
    function ``z1^2 / 2`` (the "no BLF" ablation).
    """
    if use_barrier:
        return z1 / (kb * kb - z1 * z1)  # (31)
    return z1


@kernel
def barrier_value(z1, kb):
    """``V1 = 1/2 ln(kb^2 / (kb^2 - z1^2))``, eq (17); infinite at ``|z1| >= kb``."""
    d = kb * kb - z1 * z1
    if d <= 0.0:
        return np.inf
    return 0.5 * np.log(kb * kb / d)  # (17)
