"""Gaussian radial-basis-function network of Lemma 3 and its adaptation law (38).

``Pi_i(X) = exp(-||X - b_i||^2 / c^2)`` with centres ``b_i = v_i [1, ..., 1]``, the
``v_i`` evenly spaced on ``[center_min, center_max]``, and one width ``c``.
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel


@kernel
def rbf_activations(X, v, width, Pi):
    """Fill ``Pi`` with the activations of the network at input ``X`` (Lemma 3).

    Parameters
    ----------
    X : ndarray, shape (n,)
        Network input ``Xh`` (mixed units; the paper applies no scaling).
    v : ndarray, shape (N,)
        Centre values: node ``i`` sits at ``v[i] * ones(n)``.
    width : float
        Common width ``c`` of the nodes.
    Pi : ndarray, shape (N,)
        Output, overwritten.
    """
    n = X.shape[0]
    S1 = 0.0
    S2 = 0.0
    for j in range(n):
        S1 += X[j]
        S2 += X[j] * X[j]
    inv_c2 = 1.0 / (width * width)
    for i in range(v.shape[0]):
        # ||X - v_i 1||^2 = S2 - 2 v_i S1 + n v_i^2
        d2 = S2 - 2.0 * v[i] * S1 + n * v[i] * v[i]
        Pi[i] = np.exp(-d2 * inv_c2)  # Lemma 3


@kernel
def weight_rates(W, Pi, z3, Phi, sigma, dW):
    """Fill ``dW`` with the sigma-modified adaptation law (38),
    ``dW/dt = Phi (Pi z3 - sigma W)``; returns ``W . Pi``."""
    out = 0.0
    for i in range(W.shape[0]):
        out += W[i] * Pi[i]
        dW[i] = Phi * (Pi[i] * z3 - sigma * W[i])  # (38)
    return out


def centers(n_nodes: int, center_min: float, center_max: float) -> np.ndarray:
    """Centre values ``v_i``, evenly spaced on ``[center_min, center_max]``."""
    if n_nodes == 1:
        return np.array([0.5 * (center_min + center_max)])
    return np.linspace(center_min, center_max, n_nodes)
